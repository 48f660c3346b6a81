//! The solver a user embeds: `generated::<model>::Solver` is this type for that model.

use std::marker::PhantomData;
use std::time::Instant;

use nalgebra::{SMatrix, SVector};

use super::globalisation::{directional_terms, update_penalty};
use super::linearise::{build_qp_cached, cost_and_defects, LinearisationCache};
use super::ocp::Ocp;
use super::settings::{SolverConfig, SqpSettings};
use super::statistics::{KktResiduals, SolveStats, SqpStatus};
use super::termination::kkt_residuals;
use super::SqpError;
use crate::integrator::rk4_step;
use crate::model::LeastSquares;
use crate::qp::{AnyQpSolver, OcpQp, QpBackend, QpSolution, QpSolver, QpStatus};

/// Multiple-shooting SQP / SQP-RTI solver for the model `M` (sizes fixed by the model).
///
/// All memory is taken in [`Solver::new`]; no call after that allocates.
pub struct Solver<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NYN: usize,
> where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    ocp: Ocp<NX, NU, NP, NY, NYN>,
    dt: f64,
    substeps: usize,
    settings: SqpSettings,
    x0: SVector<f64, NX>,
    xs: Vec<SVector<f64, NX>>,
    us: Vec<SVector<f64, NU>>,
    xs_trial: Vec<SVector<f64, NX>>,
    us_trial: Vec<SVector<f64, NU>>,
    /// The NLP multipliers (π, λ) at the current iterate.
    mult: QpSolution<NX, NU>,
    qp: OcpQp<NX, NU>,
    qp_sol: QpSolution<NX, NU>,
    qp_solver: AnyQpSolver<NX, NU>,
    /// The intervals' last linearisations, reused where the iterate recurs exactly (after a
    /// converged solve and a shift, all but the last interval).
    lin_cache: LinearisationCache<NX, NU, NP>,
    /// Merit penalty.
    mu: f64,
    /// RTI: the QP is built at the current iterate and waits for `feedback`.
    prepared: bool,
    prepare_time: f64,
    stats: SolveStats,
    _model: PhantomData<M>,
}

fn finite<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> bool {
    crate::finite::all_finite(m.as_slice())
}

impl<M, const NX: usize, const NU: usize, const NP: usize, const NY: usize, const NYN: usize>
    Solver<M, NX, NU, NP, NY, NYN>
where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    /// A solver for horizon `config.horizon` and interval `config.dt`, with the model's control
    /// bounds and default parameters, zero references, identity weights and a zero initial guess.
    pub fn new(config: SolverConfig) -> Result<Self, SqpError> {
        let n = config.horizon;
        if n == 0 {
            return Err(SqpError::Config("the horizon must be at least 1"));
        }
        if !(config.dt.is_finite() && config.dt > 0.0) {
            return Err(SqpError::Config("dt must be positive and finite"));
        }
        if config.substeps == Some(0) {
            return Err(SqpError::Config("substeps must be at least 1"));
        }
        if !(config.qp_tol.is_finite() && config.qp_tol > 0.0) {
            return Err(SqpError::Config("the QP tolerance must be positive"));
        }
        let u_lb = SVector::from_column_slice(&M::CONTROL_LOWER);
        let u_ub = SVector::from_column_slice(&M::CONTROL_UPPER);
        let p = SVector::from_column_slice(&M::PARAM_DEFAULTS);
        let qp_solver = AnyQpSolver::new(config.qp, n, config.qp_tol, config.qp_max_iter);
        let mut solver = Solver {
            ocp: Ocp::new(n, u_lb, u_ub, p),
            dt: config.dt,
            substeps: config.substeps.unwrap_or(M::SUBSTEPS),
            settings: config.sqp,
            x0: SVector::zeros(),
            xs: vec![SVector::zeros(); n + 1],
            us: vec![SVector::zeros(); n],
            xs_trial: vec![SVector::zeros(); n + 1],
            us_trial: vec![SVector::zeros(); n],
            mult: QpSolution::new(n),
            qp: OcpQp::new(n),
            qp_sol: QpSolution::new(n),
            qp_solver,
            lin_cache: LinearisationCache::new(n),
            mu: 0.0,
            prepared: false,
            prepare_time: 0.0,
            stats: SolveStats::new(),
            _model: PhantomData,
        };
        solver.sync_qp_settings();
        solver.cold_start();
        Ok(solver)
    }

    // ----- setters (validate, then write) ---------------------------------------------------

    /// The measured initial state `x̂_0`.
    pub fn set_x0(&mut self, x0: &SVector<f64, NX>) -> Result<(), SqpError> {
        if !finite(x0) {
            return Err(SqpError::NonFinite {
                what: "x0",
                stage: 0,
            });
        }
        self.x0 = *x0;
        Ok(())
    }

    /// [`Solver::set_x0`] from a slice (length checked).
    pub fn set_x0_slice(&mut self, x0: &[f64]) -> Result<(), SqpError> {
        if x0.len() != NX {
            return Err(SqpError::Length {
                what: "x0",
                expected: NX,
                got: x0.len(),
            });
        }
        self.set_x0(&SVector::from_column_slice(x0))
    }

    /// The stage reference `y_ref,k` of stage `k` (0..N-1).
    pub fn set_reference(&mut self, k: usize, y: &SVector<f64, NY>) -> Result<(), SqpError> {
        self.invalidate();
        self.ocp.set_y_ref(k, y)
    }

    /// The same stage reference at every stage.
    pub fn set_reference_all(&mut self, y: &SVector<f64, NY>) -> Result<(), SqpError> {
        self.invalidate();
        self.ocp.set_y_ref_all(y)
    }

    /// The terminal reference `y_ref,N`.
    pub fn set_terminal_reference(&mut self, y: &SVector<f64, NYN>) -> Result<(), SqpError> {
        self.invalidate();
        self.ocp.set_y_ref_terminal(y)
    }

    /// The stage weight `W_k` of stage `k` (symmetric positive semidefinite).
    pub fn set_weight(&mut self, k: usize, w: &SMatrix<f64, NY, NY>) -> Result<(), SqpError> {
        self.invalidate();
        self.ocp.set_weight(Some(k), w)
    }

    /// The same stage weight at every stage.
    pub fn set_weight_all(&mut self, w: &SMatrix<f64, NY, NY>) -> Result<(), SqpError> {
        self.invalidate();
        self.ocp.set_weight(None, w)
    }

    /// The terminal weight `W_N`.
    pub fn set_terminal_weight(&mut self, w: &SMatrix<f64, NYN, NYN>) -> Result<(), SqpError> {
        self.invalidate();
        self.ocp.set_weight_terminal(w)
    }

    /// Control bounds of stage `k` (±inf for none).
    pub fn set_control_bounds(
        &mut self,
        k: usize,
        lb: &SVector<f64, NU>,
        ub: &SVector<f64, NU>,
    ) -> Result<(), SqpError> {
        self.invalidate();
        self.ocp.set_u_bounds(Some(k), lb, ub)
    }

    /// The same control bounds at every stage.
    pub fn set_control_bounds_all(
        &mut self,
        lb: &SVector<f64, NU>,
        ub: &SVector<f64, NU>,
    ) -> Result<(), SqpError> {
        self.invalidate();
        self.ocp.set_u_bounds(None, lb, ub)
    }

    /// State bounds of stage `k` (1..=N; stage 0 is the fixed initial state).
    pub fn set_state_bounds(
        &mut self,
        k: usize,
        lb: &SVector<f64, NX>,
        ub: &SVector<f64, NX>,
    ) -> Result<(), SqpError> {
        self.invalidate();
        self.ocp.set_x_bounds(Some(k), lb, ub)
    }

    /// The same state bounds at every stage 1..=N.
    pub fn set_state_bounds_all(
        &mut self,
        lb: &SVector<f64, NX>,
        ub: &SVector<f64, NX>,
    ) -> Result<(), SqpError> {
        self.invalidate();
        self.ocp.set_x_bounds(None, lb, ub)
    }

    /// Parameter slots of stage `k` (0..=N).
    pub fn set_params(&mut self, k: usize, p: &SVector<f64, NP>) -> Result<(), SqpError> {
        self.invalidate();
        self.ocp.set_params(Some(k), p)
    }

    /// The same parameter slots at every stage (Algorithm 1, line 12).
    pub fn set_params_all(&mut self, p: &SVector<f64, NP>) -> Result<(), SqpError> {
        self.invalidate();
        self.ocp.set_params(None, p)
    }

    /// The initial guess of state `k` (0..=N).
    pub fn set_state_guess(&mut self, k: usize, x: &SVector<f64, NX>) -> Result<(), SqpError> {
        let last = self.horizon();
        if k > last {
            return Err(SqpError::StageOutOfRange {
                what: "state guess",
                stage: k,
                last,
            });
        }
        if !finite(x) {
            return Err(SqpError::NonFinite {
                what: "state guess",
                stage: k,
            });
        }
        self.invalidate();
        self.xs[k] = *x;
        Ok(())
    }

    /// The initial guess of control `k` (0..N-1).
    pub fn set_control_guess(&mut self, k: usize, u: &SVector<f64, NU>) -> Result<(), SqpError> {
        let last = self.horizon() - 1;
        if k > last {
            return Err(SqpError::StageOutOfRange {
                what: "control guess",
                stage: k,
                last,
            });
        }
        if !finite(u) {
            return Err(SqpError::NonFinite {
                what: "control guess",
                stage: k,
            });
        }
        self.invalidate();
        self.us[k] = *u;
        Ok(())
    }

    /// SQP options (tolerances, iteration limit, line search) for the next calls.
    pub fn settings_mut(&mut self) -> &mut SqpSettings {
        &mut self.settings
    }

    // ----- warm start -------------------------------------------------------------------------

    /// Forgets the solution: states at `x̂_0`, controls at the point of the bounds nearest zero,
    /// multipliers zero.
    pub fn cold_start(&mut self) {
        let x0 = self.x0;
        self.xs.iter_mut().for_each(|x| *x = x0);
        for (k, u) in self.us.iter_mut().enumerate() {
            *u = SVector::<f64, NU>::zeros()
                .sup(&self.ocp.u_lb[k])
                .inf(&self.ocp.u_ub[k]);
        }
        zero_solution(&mut self.mult);
        zero_solution(&mut self.qp_sol);
        self.mu = 0.0;
        self.prepared = false;
    }

    /// Moves the solution one stage forward for the next control step (warm start): stage k takes
    /// stage k+1's values; the last control is repeated and the last state is simulated with it.
    pub fn shift(&mut self) {
        let n = self.horizon();
        self.xs.rotate_left(1);
        self.us.rotate_left(1);
        self.us[n - 1] = if n >= 2 { self.us[n - 2] } else { self.us[0] };
        self.xs[n] = rk4_step::<M, NX, NU, NP>(
            &self.xs[n - 1],
            &self.us[n - 1],
            &self.ocp.p[n - 1],
            self.dt,
            self.substeps,
        );
        if !finite(&self.xs[n]) {
            self.xs[n] = self.xs[n - 1];
        }
        self.lin_cache.shift();
        // Multipliers and the QP's warm start (with its active-set guess) move with the
        // stages; the last stage keeps its values.
        let (m, q) = (&mut self.mult, &mut self.qp_sol);
        for s in [m, q] {
            shift_left(&mut s.x);
            shift_left(&mut s.u);
            shift_left(&mut s.pi);
            shift_left(&mut s.lam_u_lb);
            shift_left(&mut s.lam_u_ub);
            shift_left(&mut s.lam_x_lb);
            shift_left(&mut s.lam_x_ub);
            s.lam_x_lb[0] = SVector::zeros();
            s.lam_x_ub[0] = SVector::zeros();
        }
        self.prepared = false;
    }

    fn invalidate(&mut self) {
        self.prepared = false;
    }

    // ----- solve --------------------------------------------------------------------------------

    /// Full SQP from the current guess to the KKT tolerances (or the iteration limit), starting
    /// from `x̂_0` as set by [`Solver::set_x0`].
    pub fn solve(&mut self) -> SolveStats {
        let start = Instant::now();
        let mut stats = SolveStats::new();
        self.prepared = false;
        for it in 0..=self.settings.max_iter {
            let t = Instant::now();
            let cost = build_qp_cached::<M, NX, NU, NP, NY, NYN>(
                &self.ocp,
                &self.xs,
                &self.us,
                self.dt,
                self.substeps,
                &mut self.lin_cache,
                &mut self.qp,
            );
            self.qp.x0 = self.x0 - self.xs[0];
            stats.time_linearise += t.elapsed().as_secs_f64();
            stats.cost = cost;
            stats.kkt = self.residuals();
            if !cost.is_finite() {
                stats.status = SqpStatus::NonFiniteIterate;
                break;
            }
            if self.converged(&stats.kkt) {
                stats.status = SqpStatus::Converged;
                break;
            }
            if it == self.settings.max_iter {
                break;
            }
            match self.qp_step(&mut stats, false) {
                Ok(()) => {}
                Err(status) => {
                    stats.status = status;
                    break;
                }
            }
            stats.iterations += 1;
            let (alpha, sufficient) = if self.settings.line_search {
                match self.line_search(cost) {
                    Some(step) => step,
                    None => {
                        stats.status = SqpStatus::NonFiniteIterate;
                        break;
                    }
                }
            } else {
                (1.0, true)
            };
            stats.step = alpha;
            self.take_step(alpha);
            stats.status = if sufficient {
                SqpStatus::MaxIterations
            } else {
                SqpStatus::LineSearchFailed
            };
        }
        stats.time_total = start.elapsed().as_secs_f64();
        self.stats = stats;
        stats
    }

    /// RTI preparation: linearise and build the QP at the current (shifted) guess and, with the
    /// `riccati` back end and the active-set guess, factorise it on the guessed active set.
    /// Everything that does not need the new measurement.
    pub fn prepare(&mut self) {
        let t = Instant::now();
        build_qp_cached::<M, NX, NU, NP, NY, NYN>(
            &self.ocp,
            &self.xs,
            &self.us,
            self.dt,
            self.substeps,
            &mut self.lin_cache,
            &mut self.qp,
        );
        // The QP's own preparation (with the active-set guess: its factorisation); `x0` only
        // enters in the feedback. Bad data is reported by the feedback's solve.
        self.sync_qp_settings();
        if let AnyQpSolver::Riccati(s) = &mut self.qp_solver {
            let _ = s.prepare(&self.qp, &self.qp_sol);
        }
        self.prepared = true;
        self.prepare_time = t.elapsed().as_secs_f64();
    }

    /// RTI feedback: embed the measured state `x0`, solve the prepared QP and take the full step.
    /// Calls [`Solver::prepare`] first if the problem changed since the last preparation.
    /// On a rejected `x0` nothing changes.
    pub fn feedback(&mut self, x0: &SVector<f64, NX>) -> Result<SolveStats, SqpError> {
        if !finite(x0) {
            return Err(SqpError::NonFinite {
                what: "x0",
                stage: 0,
            });
        }
        let start = Instant::now();
        let mut stats = SolveStats::new();
        if !self.prepared {
            self.prepare();
        }
        stats.time_linearise = self.prepare_time;
        self.x0 = *x0;
        self.qp.x0 = self.x0 - self.xs[0];
        stats.kkt = self.residuals();
        stats.status = SqpStatus::RtiStep;
        match self.qp_step(&mut stats, true) {
            Ok(()) => {
                self.take_step(1.0);
                stats.iterations = 1;
                stats.step = 1.0;
            }
            Err(status) => stats.status = status,
        }
        self.prepared = false;
        stats.time_total = start.elapsed().as_secs_f64() + self.prepare_time;
        self.prepare_time = 0.0;
        self.stats = stats;
        Ok(stats)
    }

    fn converged(&self, kkt: &KktResiduals) -> bool {
        let s = &self.settings;
        kkt.stat <= s.tol_stat
            && kkt.eq <= s.tol_eq
            && kkt.ineq <= s.tol_ineq
            && kkt.comp <= s.tol_comp
    }

    /// KKT residuals at the current iterate (the QP must be built there); the initial-state
    /// embedding counts as a dynamics residual.
    fn residuals(&self) -> KktResiduals {
        let mut r = kkt_residuals(&self.qp, &self.mult);
        r.eq = r.eq.max(self.qp.x0.amax());
        r
    }

    /// Solves the built QP into `qp_sol`; on failure the iterate is untouched.
    /// With `prepared`, the QP back end's RTI preparation of this QP (all but `x0`) is used.
    fn qp_step(&mut self, stats: &mut SolveStats, prepared: bool) -> Result<(), SqpStatus> {
        let t = Instant::now();
        self.sync_qp_settings();
        let result = match &mut self.qp_solver {
            AnyQpSolver::Riccati(s) if prepared => s.solve_prepared(&self.qp, &mut self.qp_sol),
            other => other.solve(&self.qp, &mut self.qp_sol),
        };
        stats.time_qp += t.elapsed().as_secs_f64();
        match result {
            Ok(info) => {
                stats.qp_iterations += info.iterations;
                stats.qp_active_set_hits += usize::from(info.active_set_guess);
                if info.status != QpStatus::Solved && info.status != QpStatus::MaxIterations {
                    return Err(SqpStatus::QpFailure(info.status));
                }
                if !self.qp_sol.is_finite() {
                    return Err(SqpStatus::NonFiniteIterate);
                }
                Ok(())
            }
            // The QP data was rejected: it is built from the iterate, so the iterate is bad.
            Err(_) => Err(SqpStatus::NonFiniteIterate),
        }
    }

    /// The QP back end's warm-start options from the SQP settings.
    fn sync_qp_settings(&mut self) {
        if let AnyQpSolver::Riccati(s) = &mut self.qp_solver {
            let r = s.settings_mut();
            r.warm_start = self.settings.qp_warm_start;
            r.active_set_guess = self.settings.qp_warm_start && self.settings.qp_active_set_guess;
        }
    }

    /// Backtracking on the ℓ1 merit function: the accepted step and whether it gave sufficient
    /// decrease (`false`: the minimum step, taken anyway); `None` when no finite trial point was
    /// found.
    fn line_search(&mut self, cost: f64) -> Option<(f64, bool)> {
        let (grad_d, defects) = directional_terms(&self.qp, &self.qp_sol);
        self.mu = update_penalty(self.mu, &self.qp_sol.pi);
        let phi0 = cost + self.mu * defects;
        let slope = grad_d - self.mu * defects;
        // Near the solution the decrease is at rounding level: allow for it.
        let roundoff = 16.0 * f64::EPSILON * phi0.abs();
        let mut alpha = 1.0;
        loop {
            for k in 0..self.xs.len() {
                self.xs_trial[k] = self.xs[k] + self.qp_sol.x[k] * alpha;
            }
            for k in 0..self.us.len() {
                self.us_trial[k] = self.us[k] + self.qp_sol.u[k] * alpha;
            }
            let (c, d) = cost_and_defects::<M, NX, NU, NP, NY, NYN>(
                &self.ocp,
                &self.xs_trial,
                &self.us_trial,
                self.dt,
                self.substeps,
            );
            let phi = c + self.mu * d;
            if phi.is_finite()
                && (slope >= 0.0 || phi <= phi0 + self.settings.armijo * alpha * slope + roundoff)
            {
                return Some((alpha, true));
            }
            if 0.5 * alpha < self.settings.min_step {
                return phi.is_finite().then_some((alpha, false));
            }
            alpha *= 0.5;
        }
    }

    /// `z += α d`, multipliers `m += α (m_qp − m)`.
    fn take_step(&mut self, alpha: f64) {
        for (x, dx) in self.xs.iter_mut().zip(&self.qp_sol.x) {
            *x += dx * alpha;
        }
        for (u, du) in self.us.iter_mut().zip(&self.qp_sol.u) {
            *u += du * alpha;
        }
        let (m, q) = (&mut self.mult, &self.qp_sol);
        blend(&mut m.pi, &q.pi, alpha);
        blend(&mut m.lam_u_lb, &q.lam_u_lb, alpha);
        blend(&mut m.lam_u_ub, &q.lam_u_ub, alpha);
        blend(&mut m.lam_x_lb, &q.lam_x_lb, alpha);
        blend(&mut m.lam_x_ub, &q.lam_x_ub, alpha);
    }

    // ----- getters ------------------------------------------------------------------------------

    /// Horizon N.
    pub fn horizon(&self) -> usize {
        self.us.len()
    }

    /// Shooting interval (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The first control of the solution: the input to apply.
    pub fn first_control(&self) -> &SVector<f64, NU> {
        &self.us[0]
    }

    /// Predicted states `x_0..x_N`.
    pub fn states(&self) -> &[SVector<f64, NX>] {
        &self.xs
    }

    /// Planned controls `u_0..u_{N-1}`.
    pub fn controls(&self) -> &[SVector<f64, NU>] {
        &self.us
    }

    /// Multipliers of the dynamics, `π_0..π_{N-1}`.
    pub fn dynamics_multipliers(&self) -> &[SVector<f64, NX>] {
        &self.mult.pi
    }

    /// The OCP data (references, weights, bounds, parameters).
    pub fn ocp(&self) -> &Ocp<NX, NU, NP, NY, NYN> {
        &self.ocp
    }

    /// The current initial state.
    pub fn x0(&self) -> &SVector<f64, NX> {
        &self.x0
    }

    /// Statistics of the last call.
    pub fn stats(&self) -> &SolveStats {
        &self.stats
    }

    /// The QP back end in use.
    pub fn qp_backend(&self) -> QpBackend {
        self.qp_solver.backend()
    }

    /// The objective at the current iterate.
    pub fn cost(&self) -> f64 {
        cost_and_defects::<M, NX, NU, NP, NY, NYN>(
            &self.ocp,
            &self.xs,
            &self.us,
            self.dt,
            self.substeps,
        )
        .0
    }
}

/// `v[i] = v[i+1]`, the last entry kept.
fn shift_left<T: Copy>(v: &mut [T]) {
    if v.len() > 1 {
        v.copy_within(1.., 0);
    }
}

fn blend<const D: usize>(m: &mut [SVector<f64, D>], q: &[SVector<f64, D>], alpha: f64) {
    for (a, b) in m.iter_mut().zip(q) {
        *a += (b - *a) * alpha;
    }
}

fn zero_solution<const NX: usize, const NU: usize>(s: &mut QpSolution<NX, NU>) {
    s.x.iter_mut().for_each(|v| *v = SVector::zeros());
    s.u.iter_mut().for_each(|v| *v = SVector::zeros());
    s.pi.iter_mut().for_each(|v| *v = SVector::zeros());
    s.lam_u_lb.iter_mut().for_each(|v| *v = SVector::zeros());
    s.lam_u_ub.iter_mut().for_each(|v| *v = SVector::zeros());
    s.lam_x_lb.iter_mut().for_each(|v| *v = SVector::zeros());
    s.lam_x_ub.iter_mut().for_each(|v| *v = SVector::zeros());
}
