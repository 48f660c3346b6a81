//! Multiple-shooting SQP and SQP-RTI for any generated model.
//!
//! The OCP (the integral form of the paper's eq. 30, rectangle rule):
//!
//! ```text
//! min  Σ_{k<N} dt · ½‖y(x_k, u_k, p_k) − y_ref,k‖²_{W_k}  +  ½‖y_N(x_N, p_N) − y_ref,N‖²_{W_N}
//! s.t. x_{k+1} = F(x_k, u_k, p_k)      (RK4 over dt, `integrator`)
//!      x_0 = x̂_0,  u_lb,k ≤ u_k ≤ u_ub,k,  x_lb,k ≤ x_k ≤ x_ub,k (k ≥ 1)
//! ```
//!
//! Each SQP iteration linearises every interval (RK4 map and exact Jacobians by dual numbers,
//! `linearise`), builds the stage-wise QP with the Gauss–Newton Hessian `dt·J'WJ` or the exact
//! Hessian of the Lagrangian ([`Hessian`]), convexifies the exact one where the Riccati
//! recursion finds it indefinite (`regularise`), solves the QP with the configured back end
//! ([`crate::qp`]), and takes a step: full in RTI; in the SQP after a filter line search with a
//! second-order correction and, where it fails, a restoration by the rollout of the controls
//! (`globalisation`, `solve`). It stops on scaled KKT residuals (`termination`). The
//! algorithm, its settings and statuses, and the measurements behind its choices are in
//! `docs/solver.md`. The real-time iteration splits one iteration into [`Solver::prepare`]
//! (linearise and build the QP at the current guess) and [`Solver::feedback`] (embed the measured
//! state, solve the QP, step), as in acados.
//!
//! [`Solver`] owns all memory, sized at construction; solve, prepare, feedback, shift and the
//! setters do not allocate.

pub(crate) mod globalisation;
mod linearise;
mod ocp;
pub(crate) mod regularise;
mod rti;
mod settings;
mod solve;
mod solver;
mod statistics;
pub(crate) mod termination;

pub use crate::kkt::{KktResiduals, KktTolerances};
pub use ocp::Ocp;
pub use settings::{Hessian, SolverConfig, SqpSettings, AUTO_CONTRACTION, QP_TOL_FRACTION};
pub use solver::Solver;
pub use statistics::{SolveStats, SqpStatus};

use crate::qp::QpError;

/// Rejected input. The solver's state is unchanged when a call returns one of these.
#[derive(Debug, thiserror::Error)]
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
    /// The QP back end rejected its data.
    #[error("QP: {0}")]
    Qp(#[from] QpError),
}
