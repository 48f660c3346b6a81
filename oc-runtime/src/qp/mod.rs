//! The optimal-control-structured QP and its two back ends.
//!
//! # The QP
//!
//! Stages `k = 0..N-1` with decision `(x_k, u_k)` and a terminal stage `N` with `x_N`:
//!
//! ```text
//! minimise   Σ_k ½ [x;u]' [Q_k S_k'; S_k R_k] [x;u] + [q_k; r_k]' [x;u]  +  ½ x_N' Q_N x_N + q_N' x_N
//! subject to x_{k+1} = A_k x_k + B_k u_k + c_k,   x_0 = x0 (fixed),
//!            u_lb_k <= u_k <= u_ub_k                (k = 0..N-1),
//!            x_lb_k <= x_k <= x_ub_k                (k = 1..N; the bounds of stage 0 are ignored),
//!            lb_ki − σ_lb,ki <= c_ki'x_k + d_ki'u_k <= ub_ki + σ_ub,ki   (k = 0..N, rows i),
//! ```
//!
//! with `±INFINITY` meaning "no bound" for a component. The general constraints ([`QpRow`], the
//! rows of `C_k x_k + D_k u_k`; `d = 0` at `k = N`) are hard (`σ = 0`) or soft on each side: a
//! soft side's violation `σ ≥ 0` costs `l1 σ + ½ l2 σ²` ([`SlackPenalty`]) in the objective. The
//! data are [`OcpQp`], [`QpStage`], [`QpTerminal`] and [`QpRow`]; the solution and the
//! multipliers are a [`QpSolution`].
//!
//! # Sign convention of the multipliers
//!
//! With the Lagrangian
//!
//! ```text
//! L = f + Σ_k pi_k'(A_k x_k + B_k u_k + c_k − x_{k+1}) + Σ lam_ub'(z − ub) + Σ lam_lb'(lb − z)
//!       + Σ lam_g_ub (g − ub − σ_ub) + Σ lam_g_lb (lb − σ_lb − g),     g = c'x_k + d'u_k,
//! ```
//!
//! where `z` runs over the bounded components and every `lam >= 0`, stationarity reads
//!
//! ```text
//! x_k, k = 1..N-1:  Q_k x_k + S_k' u_k + q_k + A_k' pi_k − pi_{k−1} + lam_x_ub_k − lam_x_lb_k
//!                   + Σ_i (lam_g_ub − lam_g_lb)_ki c_ki = 0
//! u_k, k = 0..N-1:  R_k u_k + S_k x_k + r_k + B_k' pi_k + lam_u_ub_k − lam_u_lb_k
//!                   + Σ_i (lam_g_ub − lam_g_lb)_ki d_ki = 0
//! x_N:              Q_N x_N + q_N − pi_{N−1} + lam_x_ub_N − lam_x_lb_N + Σ_i (…)_Ni c_Ni = 0
//! σ (soft side):    l1 + l2 σ − lam_g ≥ 0,  σ (l1 + l2 σ − lam_g) = 0
//! ```
//!
//! The multipliers of infinite bounds are zero, and so are those of stage 0's state bounds; a
//! soft side's multiplier never exceeds `l1 + l2 σ`.
//!
//! # Back ends
//!
//! - [`RiccatiSolver`]: a primal–dual interior-point method (Mehrotra predictor–corrector) whose
//!   Newton step is a backward Riccati recursion and a forward rollout, `O(N (nx+nu)^3)`, with
//!   fixed-size matrices and no heap allocation in [`QpSolver::solve`].
//! - [`ClarabelQpSolver`]: the same QP assembled as a sparse conic problem for clarabel; the
//!   generic back end, the cross-check and the baseline.
//!
//! [`QpSolver`] is the trait the SQP driver is generic over; [`AnyQpSolver`] picks a back end at
//! run time from a [`QpBackend`].

#[cfg(feature = "clarabel")]
mod clarabel;
mod clarabel_settings;
pub(crate) mod problem;
pub mod riccati;

#[cfg(feature = "clarabel")]
pub use self::clarabel::ClarabelQpSolver;
pub use self::clarabel_settings::ClarabelQpSettings;
pub use crate::kkt::{KktResiduals, KktTolerances};
pub use problem::{OcpQp, QpRow, QpSolution, QpStage, QpTerminal, RowSolution, SlackPenalty};
pub use riccati::{ReducedHessianCheck, RiccatiSettings, RiccatiSolver};

use std::str::FromStr;

/// How a QP solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
#[non_exhaustive]
pub enum QpStatus {
    /// All residuals are below the tolerances.
    Solved,
    /// The iteration limit was reached first; the solution holds the last iterate.
    MaxIterations,
    /// The constraints appear to be inconsistent (no feasible point).
    PrimalInfeasible,
    /// The objective appears to be unbounded below on the feasible set.
    DualInfeasible,
    /// The Newton system could not be solved (e.g. a reduced Hessian that is not positive
    /// definite even after regularisation) or the iteration stalled.
    NumericalFailure,
}

/// Statistics of one QP solve.
#[derive(Debug, Clone, Copy)]
#[non_exhaustive]
pub struct QpInfo {
    /// How the solve ended.
    pub status: QpStatus,
    /// Interior-point iterations taken.
    pub iterations: usize,
    /// The QP's KKT residuals at the returned solution (∞-norms: stationarity, dynamics and
    /// initial state, bound violation, largest complementarity product).
    pub kkt: KktResiduals,
    /// Objective value at the returned solution.
    pub objective: f64,
    /// Whether the solution came from the active set of the warm start (see
    /// [`RiccatiSettings::active_set_guess`]).
    pub active_set_guess: bool,
}

/// Errors of the QP back ends: bad input, detected before the solve touches anything.
#[derive(Debug, thiserror::Error)]
pub enum QpError {
    /// A NaN or infinity in the data (bounds may be infinite, but not NaN).
    #[error("non-finite value in {what} at stage {stage}")]
    NonFinite {
        /// Which field (e.g. `"a"`, `"q"`, `"x_lb"`, `"x0"`).
        what: &'static str,
        /// Stage index (`N` for the terminal stage, 0 for `x0`).
        stage: usize,
    },
    /// The QP or the solution has a different horizon than the solver was built for.
    #[error("horizon mismatch: expected {expected}, got {got}")]
    HorizonMismatch {
        /// The solver's horizon.
        expected: usize,
        /// The horizon of the argument.
        got: usize,
    },
    /// A lower bound above its upper bound.
    #[error("invalid bounds at stage {stage}, index {index}: lower {lower} > upper {upper}")]
    InvalidBounds {
        /// Stage index (`N` for the terminal stage).
        stage: usize,
        /// Component index; inputs are numbered after the states (`nx + j` for input `j`).
        index: usize,
        /// The lower bound.
        lower: f64,
        /// The upper bound.
        upper: f64,
    },
    /// A general constraint that cannot be meant (see [`QpRow`]).
    #[error("invalid general constraint {index} at stage {stage}: {reason}")]
    InvalidRow {
        /// Stage index (`N` for the terminal stage).
        stage: usize,
        /// The row's index within the stage.
        index: usize,
        /// What is wrong.
        reason: &'static str,
    },
    /// The back end refused the problem (clarabel setup failure).
    #[error("QP back end error: {0}")]
    Backend(String),
}

/// The convexity a back end needs of the QP's Hessian to solve it (the SQP's inertia correction,
/// `sqp::regularise`, makes the exact Hessian so).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Convexity {
    /// Positive definite on the null space of the dynamics, with `x_0` fixed: what a Riccati
    /// recursion over the stages needs (its pivots are the reduced Hessian's).
    Reduced,
    /// Every stage block `[Q S'; S R]` and `Q_N` positive definite: what a generic conic solver
    /// needs, which sees the whole Hessian.
    Stagewise,
}

/// A QP back end for the optimal-control QP with `NX` states and `NU` inputs.
pub trait QpSolver<const NX: usize, const NU: usize>: Send {
    /// Solves `qp`; `sol` holds the warm start on entry (used if the solver's settings ask for a
    /// warm start) and the solution on exit.
    ///
    /// On `Err` (bad input) `sol` and the solver's internal state are left untouched.
    fn solve(
        &mut self,
        qp: &OcpQp<NX, NU>,
        sol: &mut QpSolution<NX, NU>,
    ) -> Result<QpInfo, QpError>;

    /// The part of the next solve of `qp` that does not depend on its initial state `qp.x0`
    /// (the RTI preparation), with the warm start in `sol`. A back end without such a split
    /// prepares nothing. On `Err` (bad input) nothing is prepared.
    fn prepare(&mut self, qp: &OcpQp<NX, NU>, sol: &QpSolution<NX, NU>) -> Result<(), QpError> {
        let _ = (qp, sol);
        Ok(())
    }

    /// Solves the QP [`QpSolver::prepare`] was called with, in which only `qp.x0` may have
    /// changed since; without a preparation it is [`QpSolver::solve`].
    fn solve_prepared(
        &mut self,
        qp: &OcpQp<NX, NU>,
        sol: &mut QpSolution<NX, NU>,
    ) -> Result<QpInfo, QpError> {
        self.solve(qp, sol)
    }

    /// Whether the next solves start from the guess in the solution (`warm_start`) and first
    /// try its active set (`active_set_guess`); back ends without a warm start ignore it.
    fn set_warm_start(&mut self, warm_start: bool, active_set_guess: bool) {
        let _ = (warm_start, active_set_guess);
    }

    /// The tolerances of the next solves (the SQP tightens them to its own, see
    /// [`crate::sqp::SolverConfig::qp_tol`]).
    fn set_tolerances(&mut self, tol: KktTolerances);

    /// The horizon `N` the solver was built for.
    fn horizon(&self) -> usize;

    /// The convexity this back end needs of the Hessian; a generic solver needs it stagewise.
    fn convexity(&self) -> Convexity {
        Convexity::Stagewise
    }
}

/// The choice of QP back end (a configuration option).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum QpBackend {
    /// [`RiccatiSolver`]: structure-exploiting interior point, allocation free.
    #[default]
    Riccati,
    /// `ClarabelQpSolver`: generic sparse conic solver (the feature `clarabel`).
    #[cfg(feature = "clarabel")]
    Clarabel,
}

impl FromStr for QpBackend {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "riccati" => Ok(Self::Riccati),
            #[cfg(feature = "clarabel")]
            "clarabel" => Ok(Self::Clarabel),
            #[cfg(not(feature = "clarabel"))]
            "clarabel" => Err(
                "the clarabel QP back end is not compiled in (the feature `clarabel` of oc)".into(),
            ),
            other => Err(format!(
                "unknown QP back end `{other}` (expected `riccati` or `clarabel`)"
            )),
        }
    }
}

impl std::fmt::Display for QpBackend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Riccati => "riccati",
            #[cfg(feature = "clarabel")]
            Self::Clarabel => "clarabel",
        })
    }
}

/// Either back end, chosen at run time.
#[allow(clippy::large_enum_variant)]
pub enum AnyQpSolver<const NX: usize, const NU: usize> {
    /// The Riccati interior-point back end.
    Riccati(RiccatiSolver<NX, NU>),
    /// The clarabel back end.
    #[cfg(feature = "clarabel")]
    Clarabel(ClarabelQpSolver<NX, NU>),
}

impl<const NX: usize, const NU: usize> AnyQpSolver<NX, NU> {
    /// A solver of `backend` for horizon `n` with that back end's settings.
    pub fn new(
        backend: QpBackend,
        n: usize,
        riccati: RiccatiSettings,
        clarabel: ClarabelQpSettings,
    ) -> Self {
        #[cfg(not(feature = "clarabel"))]
        let _ = clarabel;
        match backend {
            QpBackend::Riccati => Self::Riccati(RiccatiSolver::new(n, riccati)),
            #[cfg(feature = "clarabel")]
            QpBackend::Clarabel => Self::Clarabel(ClarabelQpSolver::new(n, clarabel)),
        }
    }

    /// Which back end this is.
    pub fn backend(&self) -> QpBackend {
        match self {
            Self::Riccati(_) => QpBackend::Riccati,
            #[cfg(feature = "clarabel")]
            Self::Clarabel(_) => QpBackend::Clarabel,
        }
    }
}

impl<const NX: usize, const NU: usize> QpSolver<NX, NU> for AnyQpSolver<NX, NU> {
    fn solve(
        &mut self,
        qp: &OcpQp<NX, NU>,
        sol: &mut QpSolution<NX, NU>,
    ) -> Result<QpInfo, QpError> {
        match self {
            Self::Riccati(s) => s.solve(qp, sol),
            #[cfg(feature = "clarabel")]
            Self::Clarabel(s) => s.solve(qp, sol),
        }
    }

    fn prepare(&mut self, qp: &OcpQp<NX, NU>, sol: &QpSolution<NX, NU>) -> Result<(), QpError> {
        match self {
            Self::Riccati(s) => s.prepare(qp, sol),
            #[cfg(feature = "clarabel")]
            Self::Clarabel(s) => s.prepare(qp, sol),
        }
    }

    fn solve_prepared(
        &mut self,
        qp: &OcpQp<NX, NU>,
        sol: &mut QpSolution<NX, NU>,
    ) -> Result<QpInfo, QpError> {
        match self {
            Self::Riccati(s) => s.solve_prepared(qp, sol),
            #[cfg(feature = "clarabel")]
            Self::Clarabel(s) => s.solve_prepared(qp, sol),
        }
    }

    fn set_warm_start(&mut self, warm_start: bool, active_set_guess: bool) {
        match self {
            Self::Riccati(s) => s.set_warm_start(warm_start, active_set_guess),
            #[cfg(feature = "clarabel")]
            Self::Clarabel(s) => s.set_warm_start(warm_start, active_set_guess),
        }
    }

    fn set_tolerances(&mut self, tol: KktTolerances) {
        match self {
            Self::Riccati(s) => s.set_tolerances(tol),
            #[cfg(feature = "clarabel")]
            Self::Clarabel(s) => s.set_tolerances(tol),
        }
    }

    fn horizon(&self) -> usize {
        match self {
            Self::Riccati(s) => QpSolver::horizon(s),
            #[cfg(feature = "clarabel")]
            Self::Clarabel(s) => QpSolver::horizon(s),
        }
    }

    fn convexity(&self) -> Convexity {
        match self {
            Self::Riccati(s) => s.convexity(),
            #[cfg(feature = "clarabel")]
            Self::Clarabel(s) => s.convexity(),
        }
    }
}
