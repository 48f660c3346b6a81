//! The solver a user embeds: `generated::<model>::Solver` is this type for that model. This
//! file holds its memory, the setters, the warm start and the getters; the full SQP is in
//! `solve.rs`, the real-time iteration in `rti.rs` (as acados keeps `ocp_nlp_sqp` and
//! `ocp_nlp_sqp_rti` apart).

use std::marker::PhantomData;
use std::time::Instant;

use nalgebra::{SMatrix, SVector};

use super::globalisation::Filter;
use super::linearise::{build_qp, cost_and_defects, LinearisationMemory};
use super::ocp::Ocp;
use super::regularise::InertiaCorrection;
use super::settings::{Hessian, SolverConfig, SqpSettings, QP_TOL_FRACTION};
use super::statistics::{SolveStats, SqpStatus};
use super::termination::{kkt_residuals, Residuals};
use super::SqpError;
use crate::integrator::rk4_step;
use crate::model::LeastSquares;
use crate::qp::{AnyQpSolver, KktTolerances, OcpQp, QpBackend, QpSolution, QpSolver, QpStatus};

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
    pub(super) ocp: Ocp<NX, NU, NP, NY, NYN>,
    pub(super) dt: f64,
    pub(super) substeps: usize,
    pub(super) settings: SqpSettings,
    pub(super) x0: SVector<f64, NX>,
    pub(super) xs: Vec<SVector<f64, NX>>,
    pub(super) us: Vec<SVector<f64, NU>>,
    pub(super) xs_trial: Vec<SVector<f64, NX>>,
    pub(super) us_trial: Vec<SVector<f64, NU>>,
    /// Dynamics defects at the trial point (the second-order correction's offsets).
    pub(super) defects_trial: Vec<SVector<f64, NX>>,
    /// The NLP multipliers (π, λ) at the current iterate.
    pub(super) mult: QpSolution<NX, NU>,
    pub(super) qp: OcpQp<NX, NU>,
    /// The QP step and its multipliers.
    pub(super) qp_sol: QpSolution<NX, NU>,
    /// The second-order correction's step.
    pub(super) soc_sol: QpSolution<NX, NU>,
    /// The iterate before the last step, the step and its length: where the full SQP steps
    /// back to when the QP at the new iterate fails ([`Solver::step_back`]).
    pub(super) back_xs: Vec<SVector<f64, NX>>,
    pub(super) back_us: Vec<SVector<f64, NU>>,
    pub(super) back_mult: QpSolution<NX, NU>,
    pub(super) back_step: QpSolution<NX, NU>,
    pub(super) back_alpha: f64,
    pub(super) qp_solver: AnyQpSolver<NX, NU>,
    /// The configured QP tolerances ([`SolverConfig::qp_tol`]), before the SQP's tighten them.
    pub(super) qp_tol: KktTolerances,
    /// The intervals' last linearisations, reused where the iterate recurs exactly (after a
    /// converged solve and a shift, all but the last interval), and the second-order tape.
    pub(super) lin: LinearisationMemory<NX, NU, NP>,
    /// The exact Hessian's convexification.
    pub(super) inertia: InertiaCorrection<NX, NU>,
    /// The filter of the line search.
    pub(super) filter: Filter,
    /// RTI: the QP is built at the current iterate and waits for `feedback`.
    pub(super) prepared: bool,
    /// Whether the preparation built a QP the back end accepted.
    pub(super) prepare_ok: bool,
    pub(super) prepare_time: f64,
    pub(super) stats: SolveStats,
    pub(super) _model: PhantomData<M>,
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
        config.validate()?;
        let n = config.horizon;
        let substeps = config.substeps.unwrap_or(M::SUBSTEPS);
        let u_lb = SVector::from_column_slice(&M::CONTROL_LOWER);
        let u_ub = SVector::from_column_slice(&M::CONTROL_UPPER);
        let p = SVector::from_column_slice(&M::PARAM_DEFAULTS);
        let qp_solver = AnyQpSolver::new(config.qp, n, config.qp_tol, config.qp_max_iter);
        let mut solver = Solver {
            ocp: Ocp::new(n, u_lb, u_ub, p),
            dt: config.dt,
            substeps,
            settings: config.sqp,
            x0: SVector::zeros(),
            xs: vec![SVector::zeros(); n + 1],
            us: vec![SVector::zeros(); n],
            xs_trial: vec![SVector::zeros(); n + 1],
            us_trial: vec![SVector::zeros(); n],
            defects_trial: vec![SVector::zeros(); n],
            mult: QpSolution::new(n),
            qp: OcpQp::new(n),
            qp_sol: QpSolution::new(n),
            soc_sol: QpSolution::new(n),
            back_xs: vec![SVector::zeros(); n + 1],
            back_us: vec![SVector::zeros(); n],
            back_mult: QpSolution::new(n),
            back_step: QpSolution::new(n),
            back_alpha: 0.0,
            qp_solver,
            qp_tol: config.qp_tol,
            lin: LinearisationMemory::new::<M>(n, config.dt, substeps),
            inertia: InertiaCorrection::new(n),
            filter: Filter::new(),
            prepared: false,
            prepare_ok: false,
            prepare_time: 0.0,
            stats: SolveStats::new(),
            _model: PhantomData,
        };
        solver.sync_qp_settings();
        solver.cold_start();
        Ok(solver)
    }

    // ----- setters (validate, then write; a rejected call changes nothing) -------------------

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
        let accepted = self.ocp.set_y_ref(k, y);
        self.changed(accepted)
    }

    /// The same stage reference at every stage.
    pub fn set_reference_all(&mut self, y: &SVector<f64, NY>) -> Result<(), SqpError> {
        let accepted = self.ocp.set_y_ref_all(y);
        self.changed(accepted)
    }

    /// The terminal reference `y_ref,N`.
    pub fn set_terminal_reference(&mut self, y: &SVector<f64, NYN>) -> Result<(), SqpError> {
        let accepted = self.ocp.set_y_ref_terminal(y);
        self.changed(accepted)
    }

    /// The stage weight `W_k` of stage `k` (symmetric positive semidefinite).
    pub fn set_weight(&mut self, k: usize, w: &SMatrix<f64, NY, NY>) -> Result<(), SqpError> {
        let accepted = self.ocp.set_weight(Some(k), w);
        self.changed(accepted)
    }

    /// The same stage weight at every stage.
    pub fn set_weight_all(&mut self, w: &SMatrix<f64, NY, NY>) -> Result<(), SqpError> {
        let accepted = self.ocp.set_weight(None, w);
        self.changed(accepted)
    }

    /// The terminal weight `W_N`.
    pub fn set_terminal_weight(&mut self, w: &SMatrix<f64, NYN, NYN>) -> Result<(), SqpError> {
        let accepted = self.ocp.set_weight_terminal(w);
        self.changed(accepted)
    }

    /// Control bounds of stage `k` (±inf for none).
    pub fn set_control_bounds(
        &mut self,
        k: usize,
        lb: &SVector<f64, NU>,
        ub: &SVector<f64, NU>,
    ) -> Result<(), SqpError> {
        let accepted = self.ocp.set_u_bounds(Some(k), lb, ub);
        self.changed(accepted)
    }

    /// The same control bounds at every stage.
    pub fn set_control_bounds_all(
        &mut self,
        lb: &SVector<f64, NU>,
        ub: &SVector<f64, NU>,
    ) -> Result<(), SqpError> {
        let accepted = self.ocp.set_u_bounds(None, lb, ub);
        self.changed(accepted)
    }

    /// State bounds of stage `k` (1..=N; stage 0 is the fixed initial state).
    pub fn set_state_bounds(
        &mut self,
        k: usize,
        lb: &SVector<f64, NX>,
        ub: &SVector<f64, NX>,
    ) -> Result<(), SqpError> {
        let accepted = self.ocp.set_x_bounds(Some(k), lb, ub);
        self.changed(accepted)
    }

    /// The same state bounds at every stage 1..=N.
    pub fn set_state_bounds_all(
        &mut self,
        lb: &SVector<f64, NX>,
        ub: &SVector<f64, NX>,
    ) -> Result<(), SqpError> {
        let accepted = self.ocp.set_x_bounds(None, lb, ub);
        self.changed(accepted)
    }

    /// Parameter slots of stage `k` (0..=N).
    pub fn set_params(&mut self, k: usize, p: &SVector<f64, NP>) -> Result<(), SqpError> {
        let accepted = self.ocp.set_params(Some(k), p);
        self.changed(accepted)
    }

    /// The same parameter slots at every stage (Algorithm 1, line 12).
    pub fn set_params_all(&mut self, p: &SVector<f64, NP>) -> Result<(), SqpError> {
        let accepted = self.ocp.set_params(None, p);
        self.changed(accepted)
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

    /// The SQP options.
    pub fn settings(&self) -> &SqpSettings {
        &self.settings
    }

    /// SQP options (tolerances, iteration limit, Hessian, line search, time budget) for the
    /// next calls; rejected (and nothing changed) if [`SqpSettings::validate`] fails.
    pub fn set_settings(&mut self, settings: SqpSettings) -> Result<(), SqpError> {
        settings.validate()?;
        if settings.rti_hessian != self.settings.rti_hessian {
            self.invalidate();
        }
        self.settings = settings;
        self.sync_qp_settings();
        Ok(())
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
        self.inertia.reset();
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
        self.lin.cache.shift();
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

    pub(super) fn invalidate(&mut self) {
        self.prepared = false;
    }

    /// A setter's result: if the problem data was accepted, the RTI preparation is stale; if it
    /// was rejected, nothing changed, the preparation included.
    fn changed(&mut self, accepted: Result<(), SqpError>) -> Result<(), SqpError> {
        if accepted.is_ok() {
            self.invalidate();
        }
        accepted
    }

    /// Whether the RTI preparation ([`Solver::prepare`]) is current: nothing it depends on
    /// changed since, so [`Solver::feedback`] only solves the prepared QP (else it prepares
    /// first, inside the feedback's latency).
    pub fn is_prepared(&self) -> bool {
        self.prepared
    }

    // ----- shared by the SQP and the RTI --------------------------------------------------------

    /// Builds the QP at the current iterate with `hessian` (and the initial-state embedding);
    /// returns the cost there.
    pub(super) fn build(&mut self, hessian: Hessian) -> f64 {
        let cost = build_qp::<M, NX, NU, NP, NY, NYN>(
            &self.ocp,
            &self.xs,
            &self.us,
            &self.mult.pi,
            hessian,
            self.dt,
            self.substeps,
            &mut self.lin,
            &mut self.qp,
        );
        self.qp.x0 = self.x0 - self.xs[0];
        cost
    }

    /// KKT residuals at the current iterate (the QP must be built there).
    pub(super) fn residuals(&self) -> Residuals {
        kkt_residuals(&self.qp, &self.mult)
    }

    /// Solves the built QP into `out`; on failure the iterate is untouched. With `prepared`,
    /// the QP back end's RTI preparation of this QP (all but `x0`) is used.
    pub(super) fn qp_solve(
        &mut self,
        stats: &mut SolveStats,
        prepared: bool,
        soc: bool,
    ) -> Result<(), SqpStatus> {
        let t = Instant::now();
        let out = if soc {
            &mut self.soc_sol
        } else {
            &mut self.qp_sol
        };
        let result = if prepared {
            self.qp_solver.solve_prepared(&self.qp, out)
        } else {
            self.qp_solver.solve(&self.qp, out)
        };
        stats.time_qp += t.elapsed().as_secs_f64();
        match result {
            Ok(info) => {
                stats.qp_iterations += info.iterations;
                stats.qp_active_set_hits += usize::from(info.active_set_guess);
                if info.status != QpStatus::Solved {
                    return Err(SqpStatus::QpFailure(info.status));
                }
                if !out.is_finite() {
                    return Err(SqpStatus::NonFiniteIterate);
                }
                Ok(())
            }
            // The QP data was rejected: it is built from the iterate, so the iterate is bad.
            Err(_) => Err(SqpStatus::NonFiniteIterate),
        }
    }

    /// The QP back end's warm-start options and tolerances from the SQP settings: the QP's
    /// tolerances are at most [`QP_TOL_FRACTION`] of the SQP's, since the SQP iterate inherits
    /// the QP solution's residuals (an interior-point QP stopped at complementarity 5e-10 leaves
    /// the SQP at 5e-10, whatever its own tolerance).
    pub(super) fn sync_qp_settings(&mut self) {
        self.qp_solver
            .set_tolerances(self.qp_tol.min(self.settings.tol.scaled(QP_TOL_FRACTION)));
        self.qp_solver.set_warm_start(
            self.settings.qp_warm_start,
            self.settings.qp_active_set_guess,
        );
    }

    /// `z += α d`, multipliers `m += α (m_qp − m)`.
    /// Remembers the iterate, the step and its length before [`Solver::take_step`].
    pub(super) fn remember(&mut self, alpha: f64) {
        self.back_xs.copy_from_slice(&self.xs);
        self.back_us.copy_from_slice(&self.us);
        self.back_mult.copy_from(&self.mult);
        self.back_step.copy_from(&self.qp_sol);
        self.back_alpha = alpha;
    }

    /// Replaces the last step by a quarter of it, from the iterate before it; `false` (nothing
    /// changed) if there is no last step or a quarter of it is below the minimum step.
    pub(super) fn step_back(&mut self) -> bool {
        let alpha = 0.25 * self.back_alpha;
        if alpha < self.settings.min_step {
            return false;
        }
        self.xs.copy_from_slice(&self.back_xs);
        self.us.copy_from_slice(&self.back_us);
        self.mult.copy_from(&self.back_mult);
        self.qp_sol.copy_from(&self.back_step);
        self.take_step(alpha);
        self.back_alpha = alpha;
        true
    }

    pub(super) fn take_step(&mut self, alpha: f64) {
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

    /// Inertia correction of the exact-Hessian QP for the back end in use
    /// ([`super::regularise`]): the shift applied, or `None` if none made it convex.
    pub(super) fn convexify(&mut self, max_global: f64) -> Option<f64> {
        self.convexify_pinning(max_global, super::regularise::Pins::AtBound)
    }

    /// [`Solver::convexify`] with the first shift at the inputs `pins` selects (`convexify`
    /// shifts those at their bounds).
    pub(super) fn convexify_pinning(
        &mut self,
        max_global: f64,
        pins: super::regularise::Pins,
    ) -> Option<f64> {
        let convexity = self.qp_solver.convexity();
        self.inertia
            .apply(&mut self.qp, &self.mult, convexity, max_global, pins)
    }

    /// The objective at the current iterate.
    pub fn cost(&self) -> f64 {
        cost_and_defects::<M, NX, NU, NP, NY, NYN>(
            &self.ocp,
            &self.x0,
            &self.xs,
            &self.us,
            self.dt,
            self.substeps,
            None,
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
