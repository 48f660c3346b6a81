//! What every call reports.

use crate::kkt::KktResiduals;
use crate::qp::{QpError, QpStatus};

/// Outcome of a solve / feedback.
///
/// Only [`SqpStatus::Converged`], [`SqpStatus::Acceptable`] and [`SqpStatus::RtiStep`] are
/// usable ([`SqpStatus::is_usable`]); every other status says why the solve stopped, with the
/// last accepted iterate kept (never a rejected trial point).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
#[non_exhaustive]
pub enum SqpStatus {
    /// Nothing has been solved yet (the statistics of a new solver).
    Unsolved,
    /// Every scaled KKT residual is finite and below [`super::SqpSettings::tol`].
    Converged,
    /// The iteration limit was reached with every scaled KKT residual below
    /// [`super::SqpSettings::acceptable_tol`] (as IPOPT's "solved to acceptable level").
    Acceptable,
    /// One real-time iteration was taken (RTI does not test convergence).
    RtiStep,
    /// The iteration limit was reached with residuals above the acceptable level.
    MaxIterations,
    /// The wall-clock budget [`super::SqpSettings::max_time`] ran out; the iterate is the last
    /// accepted one.
    TimeLimit,
    /// The QP back end did not solve the subproblem (including its own iteration limit); the
    /// iterate is unchanged by that iteration.
    QpFailure(QpStatus),
    /// The QP back end refused the subproblem before solving it (for clarabel: its setup
    /// failed); the iterate is unchanged.
    QpRejected(QpRejection),
    /// The exact Hessian of the RTI preparation is not convex within the inertia correction's
    /// largest shift ([`super::InertiaSettings::max_shift`]); no step was taken.
    HessianNotConvex,
    /// The QP at the iterate failed and the elastic QP (`sqp::diagnosis`) finds that its
    /// constraints have no feasible point, naming the constraint missed most
    /// ([`SolveStats::infeasibility`]): a QP failure whose cause is known.
    Infeasible,
    /// No step length gave sufficient progress; the step was not taken.
    LineSearchFailed,
    /// A model evaluation, a residual or an iterate was not finite; the last finite iterate is
    /// kept.
    NonFiniteIterate,
}

/// Why a QP back end refused a subproblem ([`SqpStatus::QpRejected`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
#[non_exhaustive]
pub enum QpRejection {
    /// Bounds with a lower bound above the upper one.
    InvalidBounds,
    /// The data or the warm start has another horizon than the back end.
    HorizonMismatch,
    /// A general constraint that cannot be meant (bounds, coefficients or slack penalties).
    InvalidConstraint,
    /// The back end's own setup failed (clarabel).
    Backend,
}

impl SqpStatus {
    /// The status for a QP back end's error: non-finite data comes from a non-finite model
    /// evaluation at the iterate.
    pub(crate) fn from_qp_error(e: &QpError) -> Self {
        match e {
            QpError::NonFinite { .. } => SqpStatus::NonFiniteIterate,
            QpError::InvalidBounds { .. } => SqpStatus::QpRejected(QpRejection::InvalidBounds),
            QpError::HorizonMismatch { .. } => SqpStatus::QpRejected(QpRejection::HorizonMismatch),
            QpError::InvalidRow { .. } => SqpStatus::QpRejected(QpRejection::InvalidConstraint),
            QpError::Backend(_) => SqpStatus::QpRejected(QpRejection::Backend),
        }
    }
}

impl SqpStatus {
    /// Whether the solution can be used: converged, acceptable, or an RTI step.
    pub fn is_usable(self) -> bool {
        matches!(
            self,
            SqpStatus::Converged | SqpStatus::Acceptable | SqpStatus::RtiStep
        )
    }

    /// The status as its snake-case name (`"converged"`, `"qp_failure"`, …), as in JSON.
    pub fn name(self) -> &'static str {
        match self {
            SqpStatus::Unsolved => "unsolved",
            SqpStatus::Converged => "converged",
            SqpStatus::Acceptable => "acceptable",
            SqpStatus::RtiStep => "rti_step",
            SqpStatus::MaxIterations => "max_iterations",
            SqpStatus::TimeLimit => "time_limit",
            SqpStatus::QpFailure(_) => "qp_failure",
            SqpStatus::QpRejected(_) => "qp_rejected",
            SqpStatus::HessianNotConvex => "hessian_not_convex",
            SqpStatus::Infeasible => "infeasible",
            SqpStatus::LineSearchFailed => "line_search_failed",
            SqpStatus::NonFiniteIterate => "non_finite_iterate",
        }
    }
}

impl std::fmt::Display for SqpStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SqpStatus::QpFailure(q) => write!(f, "qp_failure ({})", qp_status_name(*q)),
            SqpStatus::QpRejected(r) => write!(f, "qp_rejected ({r:?})"),
            s => f.write_str(s.name()),
        }
    }
}

/// The snake-case name of a QP status, as in JSON.
fn qp_status_name(s: QpStatus) -> &'static str {
    match s {
        QpStatus::Solved => "solved",
        QpStatus::MaxIterations => "max_iterations",
        QpStatus::PrimalInfeasible => "primal_infeasible",
        QpStatus::DualInfeasible => "dual_infeasible",
        QpStatus::NumericalFailure => "numerical_failure",
    }
}

/// Statistics of one call.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[non_exhaustive]
pub struct SolveStats {
    /// Outcome.
    pub status: SqpStatus,
    /// SQP iterations (QP solves of accepted or rejected steps).
    pub iterations: usize,
    /// QP iterations, summed (a QP solved on its guessed active set counts its Riccati solves).
    pub qp_iterations: usize,
    /// QPs solved on the active set of their warm start
    /// ([`super::SqpSettings::qp_active_set_guess`]).
    pub qp_active_set_hits: usize,
    /// Second-order corrections tried by the line search.
    pub soc_steps: usize,
    /// Iterations of an exact-Hessian solve that took the Gauss–Newton Hessian because the
    /// exact one was not convex enough (`sqp::regularise`, docs/solver.md).
    pub gauss_newton_steps: usize,
    /// Exact-Hessian iterations that kept the previous iteration's curvature (with new
    /// Jacobians) instead of building it again (docs/solver.md, "One SQP iteration").
    pub curvature_reuses: usize,
    /// Steps replaced by a quarter of themselves because the QP at their end failed.
    pub step_backs: usize,
    /// Feasibility restorations: after a failed line search, the states replaced by the
    /// rollout of the current controls from `x̂_0` (no dynamics defects).
    pub restorations: usize,
    /// KKT residuals at the returned iterate (for RTI: before the step), unscaled.
    pub kkt: KktResiduals,
    /// The same residuals scaled as the termination test sees them (stationarity and
    /// complementarity divided by the size of the multipliers and gradients, see
    /// `sqp::termination` (docs/solver.md)).
    pub kkt_scaled: KktResiduals,
    /// Objective at the returned iterate.
    pub cost: f64,
    /// Last accepted step length.
    pub step: f64,
    /// Largest Hessian regularisation added in the call (0 if none).
    pub regularisation: f64,
    /// Time spent linearising and building QPs (s).
    pub time_linearise: f64,
    /// Time spent in the QP back end (s).
    pub time_qp: f64,
    /// Total time of the call (s).
    pub time_total: f64,
    /// The soft constraint violated most at the returned iterate (`None`: none violated, or
    /// no soft constraint).
    pub soft_violation: Option<super::SoftViolation>,
    /// With [`SqpStatus::Infeasible`]: the constraint the linearised problem cannot meet, its
    /// stage and the least violation.
    pub infeasibility: Option<super::Infeasibility>,
}

impl Default for SolveStats {
    /// The statistics before any call: [`SqpStatus::Unsolved`], everything zero.
    fn default() -> Self {
        SolveStats {
            status: SqpStatus::Unsolved,
            iterations: 0,
            qp_iterations: 0,
            qp_active_set_hits: 0,
            soc_steps: 0,
            gauss_newton_steps: 0,
            curvature_reuses: 0,
            step_backs: 0,
            restorations: 0,
            kkt: KktResiduals::default(),
            kkt_scaled: KktResiduals::default(),
            cost: 0.0,
            step: 0.0,
            regularisation: 0.0,
            time_linearise: 0.0,
            time_qp: 0.0,
            time_total: 0.0,
            soft_violation: None,
            infeasibility: None,
        }
    }
}
