//! The solver a user embeds: `generated::<model>::Solver` is this type for that model. It holds
//! the shared core (`core.rs`: the OCP, the iterate, the QP and its back end) and the two
//! drivers, the full SQP (`full/`) and the real-time iteration (`rti.rs`), each with its own
//! settings and state (as acados keeps `ocp_nlp_sqp` and `ocp_nlp_sqp_rti` apart). This file has
//! the setters, the warm start and the getters.

use nalgebra::{SMatrix, SVector};

use super::core::Core;
use super::full::FullSqp;
use super::ocp::Ocp;
use super::rti::Rti;
use super::settings::{RtiSettings, SolverConfig, SqpSettings};
use super::statistics::{SolveStats, SqpStatus};
use super::SqpError;
use crate::model::LeastSquares;
use crate::qp::QpBackend;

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
    core: Core<M, NX, NU, NP, NY, NYN>,
    sqp: FullSqp<NX, NU>,
    rti: Rti<NX, NU>,
    stats: SolveStats,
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
        let core = Core::new(&config)?;
        let mut sqp = FullSqp::new(n, config.sqp);
        sqp.fit_rows(&core.qp);
        Ok(Solver {
            core,
            sqp,
            rti: Rti::new(n, config.rti),
            stats: SolveStats::default(),
        })
    }

    /// Full SQP from the current guess to the KKT tolerances, starting from `x̂_0` as set by
    /// [`Solver::set_x0`]. Ends with a status that says what the iterate is
    /// ([`super::SqpStatus`]); the iterate is always the last accepted one, and finite.
    pub fn solve(&mut self) -> SolveStats {
        self.rti.invalidate();
        self.stats = self.sqp.solve(&mut self.core);
        self.report_constraints();
        self.stats
    }

    /// The constraints' report in the statistics of the last call: the worst soft violation,
    /// and after a QP failure the constraint the QP cannot meet ([`SqpStatus::Infeasible`]) if
    /// the elastic QP finds one.
    fn report_constraints(&mut self) {
        if self.core.ocp.has_constraints() && self.core.ocp.rows_bounded() {
            let c = &self.core;
            self.stats.soft_violation = c.ocp.worst_soft_violation::<M>(&c.xs, &c.us);
        }
        // Any QP failure: an interior point on an infeasible QP ends as often in a numerical
        // failure or its iteration limit as with a certificate, and the elastic QP tells.
        if matches!(self.stats.status, SqpStatus::QpFailure(_)) {
            if let Some(inf) = self.core.diagnose_infeasibility() {
                self.stats.status = SqpStatus::Infeasible;
                self.stats.infeasibility = Some(inf);
            }
        }
    }

    /// The name of the constraint a report refers to: a general constraint's name, or
    /// `x_lb[i]` / `x_ub[i]` for a state bound.
    pub fn constraint_label(&self, c: super::ConstraintRef) -> String {
        match c {
            super::ConstraintRef::Row { set, index } => {
                self.constraint_name(set, index).unwrap_or("?").to_string()
            }
            super::ConstraintRef::StateLower { index } => format!("x_lb[{index}]"),
            super::ConstraintRef::StateUpper { index } => format!("x_ub[{index}]"),
        }
    }

    /// RTI preparation: linearise and build the QP at the current (shifted) guess with
    /// [`RtiSettings::hessian`], and let the QP back end prepare it (the `riccati` back end
    /// with the active-set guess factorises it on the guessed active set). Everything that does
    /// not need the new measurement. A failed preparation is reported by the feedback.
    pub fn prepare(&mut self) {
        self.rti.prepare(&mut self.core);
    }

    /// RTI feedback: embed the measured state `x0`, solve the prepared QP and take the full step.
    /// Calls [`Solver::prepare`] first if the problem changed since the last preparation.
    /// On a rejected `x0` nothing changes.
    pub fn feedback(&mut self, x0: &SVector<f64, NX>) -> Result<SolveStats, SqpError> {
        let stats = self.rti.feedback(&mut self.core, x0)?;
        self.stats = stats;
        self.report_constraints();
        Ok(self.stats)
    }

    // ----- general constraints ---------------------------------------------------------------

    /// Replaces the general linear constraints of `set` (`lb ≤ c'x_k + d'u_k ≤ ub`, named,
    /// hard or soft; see [`super::LinearConstraint`] and docs/constraints.md): the path set
    /// applies at stages 0..N-1, the terminal set (no input coefficients) at N. Each row's
    /// bounds and softness are the default of every stage of its set. A configuration call: it
    /// allocates (where a stage has more rows than before); the multipliers of the rows that
    /// remain are kept as a warm start, new ones are zero. On `Err` nothing changes.
    pub fn set_constraints(
        &mut self,
        set: super::ConstraintSet,
        constraints: &[super::LinearConstraint<NX, NU>],
    ) -> Result<(), SqpError> {
        let accepted = self.core.ocp.set_constraints(set, constraints);
        if accepted.is_ok() {
            self.core.shape_constraints();
            self.sqp.fit_rows(&self.core.qp);
        }
        self.changed(accepted)
    }

    /// The bounds of constraint `index` of `set` at `stage` (`None`: at every stage of the set;
    /// ±inf, or a magnitude of at least 1e19, for none; `lb = ub` for an equality).
    pub fn set_constraint_bounds(
        &mut self,
        set: super::ConstraintSet,
        stage: Option<usize>,
        index: usize,
        lb: f64,
        ub: f64,
    ) -> Result<(), SqpError> {
        let accepted = self
            .core
            .ocp
            .set_constraint_bounds(set, stage, index, lb, ub);
        self.changed(accepted)
    }

    /// Which sides of constraint `index` of `set` are soft at `stage` (`None`: at every stage
    /// of the set), with their slack penalties; `None` makes a side hard.
    pub fn set_constraint_softness(
        &mut self,
        set: super::ConstraintSet,
        stage: Option<usize>,
        index: usize,
        soft_lb: Option<crate::qp::SlackPenalty>,
        soft_ub: Option<crate::qp::SlackPenalty>,
    ) -> Result<(), SqpError> {
        let accepted = self
            .core
            .ocp
            .set_constraint_softness(set, stage, index, soft_lb, soft_ub);
        self.changed(accepted)
    }

    /// The iterations of the last full SQP, if [`SqpSettings::log_iterations`] was set (empty
    /// otherwise).
    pub fn iteration_log(&self) -> &[super::IterationRecord] {
        self.sqp.log.records()
    }

    /// The name of constraint `index` of `set`.
    pub fn constraint_name(&self, set: super::ConstraintSet, index: usize) -> Option<&str> {
        self.core.ocp.constraint_name(set, index)
    }

    /// The multipliers and slacks of the general constraints at the iterate (stages 0..=N,
    /// one entry per row of the stage; the slack of a soft side is its violation).
    pub fn constraint_multipliers(&self) -> &[Vec<crate::qp::RowSolution>] {
        &self.core.mult.rows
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
        self.core.x0 = *x0;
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
        let accepted = self.core.ocp.set_y_ref(k, y);
        self.changed(accepted)
    }

    /// The same stage reference at every stage.
    pub fn set_reference_all(&mut self, y: &SVector<f64, NY>) -> Result<(), SqpError> {
        let accepted = self.core.ocp.set_y_ref_all(y);
        self.changed(accepted)
    }

    /// The terminal reference `y_ref,N`.
    pub fn set_terminal_reference(&mut self, y: &SVector<f64, NYN>) -> Result<(), SqpError> {
        let accepted = self.core.ocp.set_y_ref_terminal(y);
        self.changed(accepted)
    }

    /// The stage weight `W_k` of stage `k` (symmetric positive semidefinite).
    pub fn set_weight(&mut self, k: usize, w: &SMatrix<f64, NY, NY>) -> Result<(), SqpError> {
        let accepted = self.core.ocp.set_weight(Some(k), w);
        self.changed(accepted)
    }

    /// The same stage weight at every stage.
    pub fn set_weight_all(&mut self, w: &SMatrix<f64, NY, NY>) -> Result<(), SqpError> {
        let accepted = self.core.ocp.set_weight(None, w);
        self.changed(accepted)
    }

    /// The terminal weight `W_N`.
    pub fn set_terminal_weight(&mut self, w: &SMatrix<f64, NYN, NYN>) -> Result<(), SqpError> {
        let accepted = self.core.ocp.set_weight_terminal(w);
        self.changed(accepted)
    }

    /// Control bounds of stage `k` (±inf for none; a magnitude of at least 1e19 counts as none).
    pub fn set_control_bounds(
        &mut self,
        k: usize,
        lb: &SVector<f64, NU>,
        ub: &SVector<f64, NU>,
    ) -> Result<(), SqpError> {
        let accepted = self.core.ocp.set_u_bounds(Some(k), lb, ub);
        self.changed(accepted)
    }

    /// The same control bounds at every stage.
    pub fn set_control_bounds_all(
        &mut self,
        lb: &SVector<f64, NU>,
        ub: &SVector<f64, NU>,
    ) -> Result<(), SqpError> {
        let accepted = self.core.ocp.set_u_bounds(None, lb, ub);
        self.changed(accepted)
    }

    /// State bounds of stage `k` (1..=N; stage 0 is the fixed initial state; ±inf, or a
    /// magnitude of at least 1e19, for none).
    pub fn set_state_bounds(
        &mut self,
        k: usize,
        lb: &SVector<f64, NX>,
        ub: &SVector<f64, NX>,
    ) -> Result<(), SqpError> {
        let accepted = self.core.ocp.set_x_bounds(Some(k), lb, ub);
        self.changed(accepted)
    }

    /// The same state bounds at every stage 1..=N.
    pub fn set_state_bounds_all(
        &mut self,
        lb: &SVector<f64, NX>,
        ub: &SVector<f64, NX>,
    ) -> Result<(), SqpError> {
        let accepted = self.core.ocp.set_x_bounds(None, lb, ub);
        self.changed(accepted)
    }

    /// Parameter slots of stage `k` (0..=N).
    pub fn set_params(&mut self, k: usize, p: &SVector<f64, NP>) -> Result<(), SqpError> {
        let accepted = self.core.ocp.set_params(Some(k), p);
        self.changed(accepted)
    }

    /// The same parameter slots at every stage (Algorithm 1, line 12).
    pub fn set_params_all(&mut self, p: &SVector<f64, NP>) -> Result<(), SqpError> {
        let accepted = self.core.ocp.set_params(None, p);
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
        self.rti.invalidate();
        self.core.xs[k] = *x;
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
        self.rti.invalidate();
        self.core.us[k] = *u;
        Ok(())
    }

    /// The full SQP's options.
    pub fn settings(&self) -> &SqpSettings {
        &self.sqp.settings
    }

    /// The full SQP's options for the next solves; rejected (and nothing changed) if
    /// [`SqpSettings::validate`] fails.
    pub fn set_settings(&mut self, settings: SqpSettings) -> Result<(), SqpError> {
        settings.validate()?;
        self.sqp.set_settings(settings);
        Ok(())
    }

    /// The real-time iteration's options.
    pub fn rti_settings(&self) -> &RtiSettings {
        &self.rti.settings
    }

    /// The real-time iteration's options for the next preparations; rejected (and nothing
    /// changed) if [`RtiSettings::validate`] fails. A new Hessian makes the preparation stale.
    pub fn set_rti_settings(&mut self, settings: RtiSettings) -> Result<(), SqpError> {
        settings.validate()?;
        if settings != self.rti.settings {
            self.rti.invalidate();
        }
        self.rti.settings = settings;
        Ok(())
    }

    // ----- warm start -------------------------------------------------------------------------

    /// Forgets the solution: states at `x̂_0`, controls at the point of the bounds nearest zero,
    /// multipliers zero.
    pub fn cold_start(&mut self) {
        self.core.cold_start();
        self.sqp.reset();
        self.rti.reset();
    }

    /// Moves the solution one stage forward for the next control step (warm start): stage k takes
    /// stage k+1's values; the last control is repeated and the last state is simulated with it.
    pub fn shift(&mut self) {
        self.core.shift();
        self.rti.invalidate();
    }

    /// A setter's result: if the problem data was accepted, the RTI preparation is stale; if it
    /// was rejected, nothing changed, the preparation included.
    fn changed(&mut self, accepted: Result<(), SqpError>) -> Result<(), SqpError> {
        if accepted.is_ok() {
            self.rti.invalidate();
        }
        accepted
    }

    /// Whether the RTI preparation ([`Solver::prepare`]) is current: nothing it depends on
    /// changed since, so [`Solver::feedback`] only solves the prepared QP (else it prepares
    /// first, inside the feedback's latency).
    pub fn is_prepared(&self) -> bool {
        self.rti.is_prepared()
    }

    // ----- getters ------------------------------------------------------------------------------

    /// Horizon N.
    pub fn horizon(&self) -> usize {
        self.core.horizon()
    }

    /// Shooting interval (s).
    pub fn dt(&self) -> f64 {
        self.core.dt
    }

    /// The first control of the solution: the input to apply.
    pub fn first_control(&self) -> &SVector<f64, NU> {
        &self.core.us[0]
    }

    /// Predicted states `x_0..x_N`.
    pub fn states(&self) -> &[SVector<f64, NX>] {
        &self.core.xs
    }

    /// Planned controls `u_0..u_{N-1}`.
    pub fn controls(&self) -> &[SVector<f64, NU>] {
        &self.core.us
    }

    /// Multipliers of the dynamics, `π_0..π_{N-1}`.
    pub fn dynamics_multipliers(&self) -> &[SVector<f64, NX>] {
        &self.core.mult.pi
    }

    /// The OCP data (references, weights, bounds, parameters).
    pub fn ocp(&self) -> &Ocp<NX, NU, NP, NY, NYN> {
        &self.core.ocp
    }

    /// The current initial state.
    pub fn x0(&self) -> &SVector<f64, NX> {
        &self.core.x0
    }

    /// Statistics of the last call.
    pub fn stats(&self) -> &SolveStats {
        &self.stats
    }

    /// The QP back end in use.
    pub fn qp_backend(&self) -> QpBackend {
        self.core.backend.backend()
    }

    /// The objective at the current iterate.
    pub fn cost(&self) -> f64 {
        self.core.cost()
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::SVector;

    use super::super::test_problem::config;
    use super::*;
    use crate::test_model::{Unicycle, NP, NU, NX};

    #[test]
    fn state_bounds_at_stage_0_are_rejected_and_change_nothing() {
        let mut s = Solver::<Unicycle, NX, NU, NP, 6, 4>::new(config()).unwrap();
        let (lb, ub) = (SVector::from([-1.0; NX]), SVector::from([1.0; NX]));
        let before = (s.core.ocp.x_lb.clone(), s.core.ocp.x_ub.clone());
        assert!(matches!(
            s.set_state_bounds(0, &lb, &ub),
            Err(SqpError::InitialStateBounds)
        ));
        assert_eq!((s.core.ocp.x_lb.clone(), s.core.ocp.x_ub.clone()), before);
        s.set_state_bounds(1, &lb, &ub).unwrap();
        assert_eq!((s.core.ocp.x_lb[1], s.core.ocp.x_ub[1]), (lb, ub));
    }

    #[test]
    fn bounds_of_1e19_or_more_are_no_bounds() {
        let mut s = Solver::<Unicycle, NX, NU, NP, 6, 4>::new(config()).unwrap();
        let (lb, ub) = (SVector::from([-1e20; NX]), SVector::from([1e19; NX]));
        s.set_state_bounds_all(&lb, &ub).unwrap();
        assert!(s.core.ocp.x_lb[3].iter().all(|&b| b == f64::NEG_INFINITY));
        assert!(s.core.ocp.x_ub[3].iter().all(|&b| b == f64::INFINITY));
        s.set_control_bounds(
            0,
            &SVector::from([-1e30, -1.0]),
            &SVector::from([2.0, 1e300]),
        )
        .unwrap();
        assert_eq!(s.core.ocp.u_lb[0], SVector::from([f64::NEG_INFINITY, -1.0]));
        assert_eq!(s.core.ocp.u_ub[0], SVector::from([2.0, f64::INFINITY]));
        // Finite bounds below it stay.
        s.set_control_bounds(1, &SVector::from([-1e18, -1.0]), &SVector::from([1.0, 1.0]))
            .unwrap();
        assert_eq!(s.core.ocp.u_lb[1][0], -1e18);
    }
}
