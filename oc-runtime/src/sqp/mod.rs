//! Multiple-shooting SQP and SQP-RTI for any generated model.
//!
//! The OCP (the integral form of the paper's eq. 30, rectangle rule):
//!
//! ```text
//! min  Σ_{k<N} dt · ½‖y(x_k, u_k, p_k) − y_ref,k‖²_{W_k}  +  ½‖y_N(x_N, p_N) − y_ref,N‖²_{W_N}
//! s.t. x_{k+1} = F(x_k, u_k, p_k)      (RK4 over dt, `integrator`)
//!      x_0 = x̂_0,  u_lb,k ≤ u_k ≤ u_ub,k,  x_lb,k ≤ x_k ≤ x_ub,k (k ≥ 1)
//!      lb_i − σ ≤ c_i'x_k + d_i'u_k ≤ ub_i + σ   (general rows; σ ≥ 0 only on soft sides,
//!                                               + l1 σ + ½ l2 σ² in the objective)
//! ```
//!
//! The parts, one concept per module:
//!
//! - `core`: what both drivers share — the OCP data (`ocp`), the iterate and its multipliers,
//!   the QP built at the iterate (`linearise`: RK4 map and exact Jacobians by dual numbers, the
//!   Gauss–Newton or exact Hessian) and its back end ([`crate::qp`]), the KKT residuals
//!   (`termination`);
//! - `full`: the full SQP driver ([`Solver::solve`], as acados' `ocp_nlp_sqp`) and its
//!   policies: the Hessian, the convexification (`regularise`, the inertia correction), the
//!   globalisation (filter line search with a second-order correction), the recovery (step back,
//!   restoration by rollout);
//! - `rti`: the real-time iteration ([`Solver::prepare`] without the measurement,
//!   [`Solver::feedback`] with it, as acados' `ocp_nlp_sqp_rti`);
//! - `constraints`: the general linear constraints (path and terminal rows, hard or soft) and
//!   their place in the QP, the cost and the infeasibility measure; `diagnosis`: the elastic
//!   QP that names the constraint an infeasible problem cannot meet;
//! - `settings`, `statistics`, `log`: what a user sets and reads (the iteration log opt-in).
//!
//! The algorithm, its settings and statuses are in `docs/solver.md`. [`Solver`] owns all memory,
//! sized at construction; solve, prepare, feedback, shift and the setters do not allocate.

mod constraints;
pub(crate) use constraints::row_bounds;
mod core;
mod diagnosis;
mod full;
mod linearise;
mod log;
mod ocp;
pub(crate) mod regularise;
mod rti;
mod settings;
mod solver;
mod statistics;
pub(crate) mod termination;
#[cfg(test)]
mod test_problem;

pub use crate::kkt::{KktResiduals, KktTolerances};
pub use constraints::{ConstraintSet, LinearConstraint, SoftViolation};
pub use diagnosis::{ConstraintRef, Infeasibility};
pub use log::{IterationRecord, Policy};
pub use ocp::Ocp;
pub use settings::{
    ConvexFallbackSettings, Convexification, FilterSettings, Globalisation, Hessian,
    HessianSettings, InertiaSettings, RecoverySettings, RtiSettings, SolverConfig, SqpSettings,
};
pub use solver::Solver;
pub use statistics::{QpRejection, SolveStats, SqpStatus};

use crate::qp::QpError;

/// Rejected input. The solver's state is unchanged when a call returns one of these.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SqpError {
    /// NaN or infinity where a finite number is needed (bounds may be ±inf, never NaN).
    #[error("{what} at stage {stage} is not finite")]
    NonFinite {
        /// What was rejected (`"x0"`, `"y_ref"`, `"params"`, …).
        what: &'static str,
        /// The stage it was given for.
        stage: usize,
    },
    /// A stage index beyond the horizon.
    #[error("stage {stage} out of range: {what} has stages 0..={last}")]
    StageOutOfRange {
        /// What was addressed.
        what: &'static str,
        /// The index given.
        stage: usize,
        /// The last valid index.
        last: usize,
    },
    /// State bounds at stage 0, where the state is the fixed initial state `x̂_0`.
    #[error(
        "state bounds at stage 0: x_0 is the fixed initial state (set_x0); state bounds apply \
         from stage 1"
    )]
    InitialStateBounds,
    /// A lower bound above its upper bound.
    #[error("bound {index} at stage {stage}: lower {lower} > upper {upper}")]
    InvalidBounds {
        /// Stage.
        stage: usize,
        /// Component.
        index: usize,
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
    /// A weight matrix that is not symmetric positive semidefinite.
    #[error("weight at stage {stage} is not symmetric positive semidefinite")]
    InvalidWeight {
        /// Stage (`N` for the terminal weight).
        stage: usize,
    },
    /// A slice of the wrong length.
    #[error("{what}: expected {expected} values, got {got}")]
    Length {
        /// What was given.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// An impossible configuration (horizon 0, non-positive dt, …).
    #[error("invalid configuration: {0}")]
    Config(&'static str),
    /// An SQP setting that cannot work (tolerance not positive, no iterations, …).
    #[error("invalid setting: {0}")]
    Setting(&'static str),
    /// A general constraint that cannot be meant: non-finite coefficients, NaN or inconsistent
    /// bounds, a negative slack penalty, input coefficients in a terminal constraint, an empty
    /// or repeated name.
    #[error("{set} constraint {index}: {reason}")]
    InvalidConstraint {
        /// `"path"` or `"terminal"`.
        set: &'static str,
        /// The constraint's index in its set.
        index: usize,
        /// What is wrong.
        reason: &'static str,
    },
    /// A constraint index beyond its set.
    #[error("{set} constraint {index} does not exist: the set has {count}")]
    UnknownConstraint {
        /// `"path"` or `"terminal"`.
        set: &'static str,
        /// The index given.
        index: usize,
        /// The number of constraints in the set.
        count: usize,
    },
    /// The QP back end rejected its data.
    #[error("QP: {0}")]
    Qp(#[from] QpError),
}
