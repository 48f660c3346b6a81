//! What every call reports.

use crate::qp::QpStatus;

/// Outcome of a solve / feedback.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SqpStatus {
    /// KKT residuals below the tolerances.
    Converged,
    /// One real-time iteration was taken (RTI does not test convergence).
    RtiStep,
    /// Iteration limit reached; the iterate is the last accepted one.
    MaxIterations,
    /// The QP back end did not solve the subproblem; the iterate is unchanged by that iteration.
    QpFailure(QpStatus),
    /// The line search reached its minimum step without sufficient decrease; the step was taken.
    LineSearchFailed,
    /// A trial iterate was not finite; it was rejected and the last finite iterate kept.
    NonFiniteIterate,
}

impl SqpStatus {
    /// Whether the solution can be used (converged, an RTI step, or the iteration limit).
    pub fn is_usable(self) -> bool {
        matches!(
            self,
            SqpStatus::Converged | SqpStatus::RtiStep | SqpStatus::MaxIterations
        )
    }
}

/// ∞-norms of the KKT conditions of the NLP at the current iterate and multipliers.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct KktResiduals {
    /// Stationarity of the Lagrangian.
    pub stat: f64,
    /// Dynamics (continuity) residual.
    pub eq: f64,
    /// Bound violation.
    pub ineq: f64,
    /// Complementarity.
    pub comp: f64,
}

/// Statistics of one call.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SolveStats {
    /// Outcome.
    pub status: SqpStatus,
    /// SQP iterations (QP solves).
    pub iterations: usize,
    /// QP iterations, summed (a QP solved on its guessed active set counts its Riccati solves).
    pub qp_iterations: usize,
    /// QPs solved on the active set of their warm start
    /// ([`super::SqpSettings::qp_active_set_guess`]).
    pub qp_active_set_hits: usize,
    /// KKT residuals at the returned iterate (for RTI: before the step).
    pub kkt: KktResiduals,
    /// Objective at the returned iterate.
    pub cost: f64,
    /// Last accepted step length.
    pub step: f64,
    /// Time spent linearising and building QPs (s).
    pub time_linearise: f64,
    /// Time spent in the QP back end (s).
    pub time_qp: f64,
    /// Total time of the call (s).
    pub time_total: f64,
}

impl SolveStats {
    pub(crate) fn new() -> Self {
        SolveStats {
            status: SqpStatus::MaxIterations,
            iterations: 0,
            qp_iterations: 0,
            qp_active_set_hits: 0,
            kkt: KktResiduals::default(),
            cost: 0.0,
            step: 0.0,
            time_linearise: 0.0,
            time_qp: 0.0,
            time_total: 0.0,
        }
    }
}
