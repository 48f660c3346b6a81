//! Construction-time configuration and per-solve options, validated when they are set.

use super::SqpError;
use crate::kkt::KktTolerances;
use crate::qp::QpBackend;

/// The Hessian of the Lagrangian in the QP.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Hessian {
    /// Gauss–Newton `dt·J'WJ`: the cost's curvature only, positive semidefinite by construction,
    /// no second derivatives. Converges linearly on problems with large residuals, and on some
    /// not at all (three of five large-residual surface-vessel problems, docs/solver.md): for
    /// the RTI and warm-started MPC solves; a full solve from far away takes `Auto` or `Exact`.
    GaussNewton,
    /// The exact Hessian `∇²f + Σ_k π_k'∇²F_k`, second derivatives by forward-over-reverse
    /// automatic differentiation ([`crate::adjoint`]), convexified only when the Riccati
    /// recursion finds the reduced Hessian not positive definite (see `sqp::regularise`, docs/solver.md).
    Exact,
    /// Gauss–Newton while it converges fast (the scaled stationarity falls by at least
    /// [`AUTO_CONTRACTION`] per iteration, as on warm-started MPC problems), the exact Hessian
    /// for the rest of the solve from the first iteration that does not (large residuals, far
    /// starts). The RTI takes it as Gauss–Newton.
    Auto,
}

/// The contraction of the scaled stationarity per Gauss–Newton iteration below which
/// [`Hessian::Auto`] keeps Gauss–Newton.
pub const AUTO_CONTRACTION: f64 = 0.5;

impl std::str::FromStr for Hessian {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().replace('_', "-").as_str() {
            "gauss-newton" | "gn" => Ok(Hessian::GaussNewton),
            "exact" => Ok(Hessian::Exact),
            "auto" => Ok(Hessian::Auto),
            other => Err(format!(
                "unknown Hessian `{other}` (expected `auto`, `gauss-newton` or `exact`)"
            )),
        }
    }
}

impl std::fmt::Display for Hessian {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Hessian::GaussNewton => "gauss-newton",
            Hessian::Exact => "exact",
            Hessian::Auto => "auto",
        })
    }
}

/// Options of the SQP iteration. Set them with [`super::Solver::set_settings`], which validates
/// them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SqpSettings {
    /// Maximum SQP iterations of [`super::Solver::solve`] (at least 1).
    pub max_iter: usize,
    /// Tolerances of the scaled KKT residuals for [`super::SqpStatus::Converged`]
    /// (`sqp::termination` (docs/solver.md) gives the scaling).
    pub tol: KktTolerances,
    /// Tolerances below which a solve that reaches the iteration limit is still usable
    /// ([`super::SqpStatus::Acceptable`]). At least `tol`.
    pub acceptable_tol: KktTolerances,
    /// The Hessian of the full SQP ([`super::Solver::solve`]).
    pub hessian: Hessian,
    /// The Hessian of the real-time iteration ([`super::Solver::prepare`]).
    pub rti_hessian: Hessian,
    /// Line search in `solve` (RTI always takes full steps). Without it, full steps are taken.
    pub line_search: bool,
    /// Armijo sufficient-decrease constant of the merit function.
    pub armijo: f64,
    /// Smallest step length the line search tries; below it, `solve` stops with
    /// [`super::SqpStatus::LineSearchFailed`] and the step is not taken.
    pub min_step: f64,
    /// Wall-clock budget of one [`super::Solver::solve`] (s), checked before every QP and
    /// every trial point; `f64::INFINITY` for none.
    pub max_time: f64,
    /// Warm start the QP from its previous solution (multipliers and primal guess, pushed into
    /// the interior; with [`SqpSettings::qp_active_set_guess`] its active set instead). On by
    /// default: in the closed loop of `oc bench` it takes fewer interior-point iterations than a
    /// cold start (`oc bench --qp-cold-start`), with the same tracking.
    pub qp_warm_start: bool,
    /// With the warm start, first try the QP's previous active set (`riccati` back end,
    /// [`crate::qp::RiccatiSettings::active_set_guess`]): when it still holds, one Riccati
    /// solve replaces the interior-point iterations; the result is checked against the QP's
    /// KKT conditions either way. On by default.
    pub qp_active_set_guess: bool,
}

impl Default for SqpSettings {
    fn default() -> Self {
        let tol = KktTolerances {
            stat: 1e-6,
            eq: 1e-8,
            ineq: 1e-8,
            comp: 1e-6,
        };
        SqpSettings {
            max_iter: 50,
            tol,
            acceptable_tol: tol.scaled(100.0),
            hessian: Hessian::Auto,
            rti_hessian: Hessian::GaussNewton,
            line_search: true,
            armijo: 1e-4,
            min_step: 1e-6,
            max_time: f64::INFINITY,
            qp_warm_start: true,
            qp_active_set_guess: true,
        }
    }
}

impl SqpSettings {
    /// All four KKT tolerances set to `tol`, the acceptable ones to `100·tol` (the `oc solve
    /// --tol` option).
    pub fn with_tol(mut self, tol: f64) -> Self {
        self.tol = KktTolerances::uniform(tol);
        self.acceptable_tol = self.tol.scaled(100.0);
        self
    }

    /// Rejects settings that cannot work: tolerances that are not finite and positive, an
    /// acceptable level below the tolerance, no iterations, a step constant outside `(0, 1)`,
    /// a time budget that is NaN or not positive.
    pub fn validate(&self) -> Result<(), SqpError> {
        if self.max_iter == 0 {
            return Err(SqpError::Setting("max_iter must be at least 1"));
        }
        if !self.tol.is_valid() {
            return Err(SqpError::Setting("tolerances must be finite and positive"));
        }
        if !self.acceptable_tol.is_valid() {
            return Err(SqpError::Setting(
                "acceptable tolerances must be finite and positive",
            ));
        }
        let (t, a) = (&self.tol, &self.acceptable_tol);
        if a.stat < t.stat || a.eq < t.eq || a.ineq < t.ineq || a.comp < t.comp {
            return Err(SqpError::Setting(
                "acceptable tolerances must be at least the tolerances",
            ));
        }
        if !(self.armijo > 0.0 && self.armijo < 1.0) {
            return Err(SqpError::Setting("armijo must lie in (0, 1)"));
        }
        if !(self.min_step > 0.0 && self.min_step <= 1.0) {
            return Err(SqpError::Setting("min_step must lie in (0, 1]"));
        }
        if self.max_time.is_nan() || self.max_time <= 0.0 {
            return Err(SqpError::Setting(
                "max_time must be positive (f64::INFINITY for none)",
            ));
        }
        Ok(())
    }
}

/// The QP back end solves to at most this fraction of the SQP's tolerances
/// ([`SolverConfig::qp_tol`]). Measured (2026-12-21) on a large-residual plant problem
/// (`generated/tests/sqp_robust.rs`): with SQP tolerance 1e-10 and the QP's default 1e-9 the
/// complementarity stalled at 5.6e-10 for 100 iterations; with 1e-11 it converged. With the
/// default tolerances (SQP 1e-6 / 1e-8, QP 1e-9) nothing changes.
pub const QP_TOL_FRACTION: f64 = 0.1;

/// What a [`super::Solver`] is built from: everything that fixes its memory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverConfig {
    /// Horizon N (number of shooting intervals).
    pub horizon: usize,
    /// Shooting interval (s).
    pub dt: f64,
    /// RK4 substeps per interval; `None` takes the model's `#[oc::model(substeps = …)]`.
    pub substeps: Option<usize>,
    /// QP back end.
    pub qp: QpBackend,
    /// Tolerances of the QP back end (the same four residuals as the SQP's, of the QP). The
    /// solver uses the tighter of these and [`QP_TOL_FRACTION`] × the SQP's (`sqp.tol`), so a
    /// tight SQP tolerance is reachable without setting both.
    pub qp_tol: KktTolerances,
    /// QP iteration limit (at least 1).
    pub qp_max_iter: usize,
    /// SQP options.
    pub sqp: SqpSettings,
}

impl SolverConfig {
    /// A configuration with horizon `n` and interval `dt`, defaults elsewhere.
    pub fn new(horizon: usize, dt: f64) -> Self {
        SolverConfig {
            horizon,
            dt,
            substeps: None,
            qp: QpBackend::Riccati,
            qp_tol: KktTolerances::uniform(1e-9),
            qp_max_iter: 100,
            sqp: SqpSettings::default(),
        }
    }

    /// Selects the QP back end.
    pub fn with_qp(mut self, qp: QpBackend) -> Self {
        self.qp = qp;
        self
    }

    /// Rejects a configuration that cannot work (see [`SqpSettings::validate`] for the SQP
    /// options).
    pub fn validate(&self) -> Result<(), SqpError> {
        if self.horizon == 0 {
            return Err(SqpError::Config("the horizon must be at least 1"));
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(SqpError::Config("dt must be positive and finite"));
        }
        if self.substeps == Some(0) {
            return Err(SqpError::Config("substeps must be at least 1"));
        }
        if !self.qp_tol.is_valid() {
            return Err(SqpError::Config(
                "the QP tolerances must be finite and positive",
            ));
        }
        if self.qp_max_iter == 0 {
            return Err(SqpError::Config(
                "the QP iteration limit must be at least 1",
            ));
        }
        self.sqp.validate()
    }
}
