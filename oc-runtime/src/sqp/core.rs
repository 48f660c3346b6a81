//! What the full SQP and the RTI share: the OCP data, the iterate and its multipliers, the QP
//! built at the iterate with its back end, and the linearisation memory. The drivers
//! (`full/`, `rti.rs`) own only their own state and call these operations.

use std::marker::PhantomData;
use std::time::Instant;

use nalgebra::SVector;

use super::constraints::{fill_qp_rows, qp_constraint_terms};
use super::diagnosis::{Elastic, Infeasibility};
use super::linearise::{build_qp_until, cost_and_defects, LinearisationMemory};
use super::ocp::Ocp;
use super::settings::{Hessian, SolverConfig};
use super::statistics::{SolveStats, SqpStatus};
use super::termination::{kkt_residuals, Residuals};
use super::SqpError;
use crate::constraint_derivatives::{
    declares_constraints, path_constraints_hessian, terminal_constraints_hessian,
};
use crate::integrator::{rk4_step, Curvature};
use crate::model::LeastSquares;
use crate::qp::{AnyQpSolver, KktTolerances, OcpQp, QpError, QpInfo, QpSolution, QpSolver};

/// The shared state of one solver (sizes fixed by the model and the horizon).
pub(crate) struct Core<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NYN: usize,
> where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    /// References, weights, bounds and parameters.
    pub ocp: Ocp<NX, NU, NP, NY, NYN>,
    /// Shooting interval (s).
    pub dt: f64,
    /// RK4 substeps per interval.
    pub substeps: usize,
    /// The measured initial state `x̂_0`.
    pub x0: SVector<f64, NX>,
    /// The iterate: states `x_0..x_N` and controls `u_0..u_{N-1}`.
    pub xs: Vec<SVector<f64, NX>>,
    pub us: Vec<SVector<f64, NU>>,
    /// The NLP multipliers (π, λ) at the iterate.
    pub mult: QpSolution<NX, NU>,
    /// The QP built at the iterate.
    pub qp: OcpQp<NX, NU>,
    /// The QP's solution: the step and the multipliers it proposes (also the QP's warm start).
    pub qp_sol: QpSolution<NX, NU>,
    /// The QP back end.
    pub backend: AnyQpSolver<NX, NU>,
    /// The configured QP tolerances, before a driver tightens them.
    pub qp_tol: KktTolerances,
    /// The intervals' last linearisations (reused where the iterate recurs exactly) and the
    /// second-order tape.
    pub lin: LinearisationMemory<NX, NU, NP>,
    /// The elastic QP of an infeasibility diagnosis.
    elastic: Elastic<NX, NU>,
    /// The weights `λ_ub − λ_lb` of the model's rows at one stage (the curvature's `μ`).
    mu: Vec<f64>,
    _model: PhantomData<M>,
}

fn finite<const D: usize>(v: &SVector<f64, D>) -> bool {
    crate::finite::all_finite(v.as_slice())
}

impl<M, const NX: usize, const NU: usize, const NP: usize, const NY: usize, const NYN: usize>
    Core<M, NX, NU, NP, NY, NYN>
where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    /// The memory of a validated configuration: the model's control bounds, declared
    /// constraints and default parameters, zero references, identity weights, a cold start at
    /// `x̂_0 = 0`. An error only for a model's invalid constraint declaration.
    pub fn new(config: &SolverConfig) -> Result<Self, SqpError> {
        let n = config.horizon;
        let substeps = config.substeps.unwrap_or(M::SUBSTEPS);
        let u_lb = SVector::from_column_slice(&M::CONTROL_LOWER);
        let u_ub = SVector::from_column_slice(&M::CONTROL_UPPER);
        let p = SVector::from_column_slice(&M::PARAM_DEFAULTS);
        let mut core = Core {
            ocp: Ocp::new(n, u_lb, u_ub, p),
            dt: config.dt,
            substeps,
            x0: SVector::zeros(),
            xs: vec![SVector::zeros(); n + 1],
            us: vec![SVector::zeros(); n],
            mult: QpSolution::new(n),
            qp: OcpQp::new(n),
            qp_sol: QpSolution::new(n),
            backend: AnyQpSolver::new(config.qp, n, config.riccati, config.clarabel),
            qp_tol: config.qp_tol(),
            lin: LinearisationMemory::new::<M>(n, config.dt, substeps),
            elastic: Elastic::new(n),
            mu: Vec::new(),
            _model: PhantomData,
        };
        core.ocp.install_model_constraints::<M>()?;
        core.mu = vec![0.0; M::PATH_CONSTRAINTS.len().max(M::TERMINAL_CONSTRAINTS.len())];
        if declares_constraints::<M, NX, NU, NP>() {
            core.warm_constraint_tape();
            core.shape_constraints();
        }
        core.cold_start();
        Ok(core)
    }

    /// Records the model's constraint curvature once, so that the tape holds it without
    /// growing in the loop.
    fn warm_constraint_tape(&mut self) {
        let (x, u, p) = (SVector::zeros(), SVector::zeros(), self.ocp.p[0]);
        self.mu.iter_mut().for_each(|m| *m = 1.0);
        let mut curv = Curvature::default();
        let tape = &mut self.lin.tape;
        path_constraints_hessian::<M, NX, NU, NP>(&x, &u, &p, &self.mu, tape, &mut curv);
        let _ = terminal_constraints_hessian::<M, NX, NU, NP>(&x, &p, &self.mu, tape);
    }

    /// Horizon N.
    pub fn horizon(&self) -> usize {
        self.us.len()
    }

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
    }

    /// Moves the solution one stage forward (warm start of the next sample): stage k takes
    /// stage k+1's values; the last control is repeated and the last state simulated with it.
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
        for s in [&mut self.mult, &mut self.qp_sol] {
            shift_left(&mut s.x);
            shift_left(&mut s.u);
            shift_left(&mut s.pi);
            shift_left(&mut s.lam_u_lb);
            shift_left(&mut s.lam_u_ub);
            shift_left(&mut s.lam_x_lb);
            shift_left(&mut s.lam_x_ub);
            s.lam_x_lb[0] = SVector::zeros();
            s.lam_x_ub[0] = SVector::zeros();
            // The path rows have the same shape at every stage 0..N-1.
            for k in 0..n.saturating_sub(1) {
                let (head, tail) = s.rows.split_at_mut(k + 1);
                if head[k].len() == tail[0].len() {
                    head[k].copy_from_slice(&tail[0]);
                }
            }
        }
    }

    /// Builds the QP at the iterate with `hessian` (and the initial-state embedding); returns
    /// the cost there.
    pub fn build(&mut self, hessian: Hessian) -> f64 {
        self.build_until(hessian, None).unwrap_or(f64::NAN)
    }

    /// [`Core::build`] that gives up (`None`, the QP only partly built) once the clock passes
    /// `deadline`.
    pub fn build_until(&mut self, hessian: Hessian, deadline: Option<Instant>) -> Option<f64> {
        let cost = build_qp_until::<M, NX, NU, NP, NY, NYN>(
            &self.ocp,
            &self.xs,
            &self.us,
            &self.mult.pi,
            hessian,
            self.dt,
            self.substeps,
            &mut self.lin,
            &mut self.qp,
            deadline,
        )?;
        self.qp.x0 = self.x0 - self.xs[0];
        // Rows that are all off, already in the QP as such (its shape kept), need no refill.
        if self.ocp.has_constraints() && (self.ocp.rows_bounded() || self.qp.has_rows()) {
            fill_qp_rows::<M, NX, NU, NP, NY, NYN>(&self.ocp, &self.xs, &self.us, &mut self.qp);
            if hessian == Hessian::Exact && self.ocp.model_rows_bounded() {
                self.add_constraint_curvature();
            }
            Some(cost + qp_constraint_terms(&self.qp, None).penalty)
        } else {
            Some(cost)
        }
    }

    /// The curvature `∇²((λ_ub − λ_lb)'h)` of the model's rows at the current multipliers into
    /// the QP's Hessians (the rows' part of the Lagrangian's Hessian).
    fn add_constraint_curvature(&mut self) {
        let n = self.horizon();
        let mut curv = Curvature::default();
        for k in 0..=n {
            let model = self.ocp.model_rows[usize::from(k == n)];
            let Some(lam) = self.mult.rows.get(k) else {
                continue;
            };
            let mut any = false;
            for (m, l) in self.mu.iter_mut().zip(lam.iter().take(model)) {
                *m = l.lam_ub - l.lam_lb;
                any |= *m != 0.0;
            }
            if !any {
                continue;
            }
            let mu = &self.mu[..model.min(lam.len())];
            let (x, p, tape) = (&self.xs[k], &self.ocp.p[k], &mut self.lin.tape);
            if k == n {
                self.qp.terminal.q += terminal_constraints_hessian::<M, NX, NU, NP>(x, p, mu, tape);
            } else {
                let u = &self.us[k];
                path_constraints_hessian::<M, NX, NU, NP>(x, u, p, mu, tape, &mut curv);
                let st = &mut self.qp.stages[k];
                st.q += curv.xx;
                st.s += curv.ux;
                st.r += curv.uu;
            }
        }
    }

    /// Shapes the QP, the multipliers and the step for the constraints of the OCP (after they
    /// were configured; allocates where a stage has more rows than before). The multipliers of
    /// the rows that remain are kept (a warm start across problems of the same rows), new
    /// rows' are zero.
    pub fn shape_constraints(&mut self) {
        fill_qp_rows::<M, NX, NU, NP, NY, NYN>(&self.ocp, &self.xs, &self.us, &mut self.qp);
        self.mult.fit_rows(&self.qp);
        self.qp_sol.fit_rows(&self.qp);
    }

    /// [`Core::build`], timed into `stats.time_linearise`.
    pub fn build_timed(&mut self, hessian: Hessian, stats: &mut SolveStats) -> f64 {
        self.build_timed_until(hessian, None, stats)
            .unwrap_or(f64::NAN)
    }

    /// [`Core::build_until`], timed into `stats.time_linearise`.
    pub fn build_timed_until(
        &mut self,
        hessian: Hessian,
        deadline: Option<Instant>,
        stats: &mut SolveStats,
    ) -> Option<f64> {
        let t = Instant::now();
        let cost = self.build_until(hessian, deadline);
        stats.time_linearise += t.elapsed().as_secs_f64();
        cost
    }

    /// The constraint the last built QP (found infeasible) misses most, if it has constraints
    /// and the elastic QP confirms the infeasibility (`diagnosis`). Allocates the elastic QP's
    /// rows the first time.
    pub fn diagnose_infeasibility(&mut self) -> Option<Infeasibility> {
        if !Elastic::applies(&self.qp) {
            return None;
        }
        self.elastic.diagnose(&self.qp, &mut self.backend)
    }

    /// KKT residuals at the iterate (the QP must be built there).
    pub fn residuals(&self) -> Residuals {
        kkt_residuals(&self.qp, &self.mult)
    }

    /// The QP back end's tolerances and warm start for the next solves.
    pub fn set_qp_policy(&mut self, tol: KktTolerances, warm_start: bool, active_set_guess: bool) {
        self.backend.set_tolerances(tol);
        self.backend.set_warm_start(warm_start, active_set_guess);
    }

    /// Solves the built QP into [`Core::qp_sol`]; on failure the iterate is untouched.
    pub fn solve_qp(&mut self, stats: &mut SolveStats) -> Result<(), SqpStatus> {
        let t = Instant::now();
        let result = self.backend.solve(&self.qp, &mut self.qp_sol);
        qp_outcome(result, &self.qp_sol, t, stats)
    }

    /// Solves the built QP into `out` (warm started from it), for a second QP of the same
    /// iteration (the second-order correction).
    pub fn solve_qp_into(
        &mut self,
        out: &mut QpSolution<NX, NU>,
        stats: &mut SolveStats,
    ) -> Result<(), SqpStatus> {
        let t = Instant::now();
        let result = self.backend.solve(&self.qp, out);
        qp_outcome(result, out, t, stats)
    }

    /// Solves the QP whose back-end preparation ([`QpSolver::prepare`]) is current, in which
    /// only `qp.x0` changed since (the RTI feedback).
    pub fn solve_prepared_qp(&mut self, stats: &mut SolveStats) -> Result<(), SqpStatus> {
        let t = Instant::now();
        let result = self.backend.solve_prepared(&self.qp, &mut self.qp_sol);
        qp_outcome(result, &self.qp_sol, t, stats)
    }

    /// `z += α d`, multipliers `m += α (m_qp − m)`, with `d` the step in [`Core::qp_sol`].
    pub fn take_step(&mut self, alpha: f64) {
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
        for (a, b) in m.rows.iter_mut().zip(&q.rows) {
            for (a, b) in a.iter_mut().zip(b) {
                a.lam_lb += (b.lam_lb - a.lam_lb) * alpha;
                a.lam_ub += (b.lam_ub - a.lam_ub) * alpha;
                a.slack_lb += (b.slack_lb - a.slack_lb) * alpha;
                a.slack_ub += (b.slack_ub - a.slack_ub) * alpha;
            }
        }
    }

    /// Moves every control into its box `[u_lb, u_ub]`. A QP back end meets the box only to its
    /// tolerance, which scales with the QP's data: a step from a measurement 1e6 m off left
    /// clarabel's controls 5e-4 outside. The RTI applies its controls after one QP, so it does
    /// this; the move is at most that tolerance.
    pub fn clamp_controls(&mut self) {
        for (u, (lb, ub)) in self
            .us
            .iter_mut()
            .zip(self.ocp.u_lb.iter().zip(&self.ocp.u_ub))
        {
            for i in 0..NU {
                u[i] = u[i].max(lb[i]).min(ub[i]);
            }
        }
    }

    /// The objective at the iterate.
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

/// A QP solve's outcome as the drivers see it, its time and iterations counted.
fn qp_outcome<const NX: usize, const NU: usize>(
    result: Result<QpInfo, QpError>,
    out: &QpSolution<NX, NU>,
    started: Instant,
    stats: &mut SolveStats,
) -> Result<(), SqpStatus> {
    stats.time_qp += started.elapsed().as_secs_f64();
    match result {
        Ok(info) => {
            stats.qp_iterations += info.iterations;
            stats.qp_active_set_hits += usize::from(info.active_set_guess);
            if info.status != crate::qp::QpStatus::Solved {
                return Err(SqpStatus::QpFailure(info.status));
            }
            if !out.is_finite() {
                return Err(SqpStatus::NonFiniteIterate);
            }
            Ok(())
        }
        // The QP data is built from the iterate: non-finite data is a non-finite iterate.
        Err(e) => Err(SqpStatus::from_qp_error(&e)),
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
    s.rows
        .iter_mut()
        .flatten()
        .for_each(|r| *r = Default::default());
}
