//! Construction-time configuration ([`SolverConfig`]) and the options of the two drivers: the
//! full SQP ([`SqpSettings`], with one settings struct per policy) and the real-time iteration
//! ([`RtiSettings`]). Every struct validates itself; a setter that receives one that does not
//! validate changes nothing.
//!
//! Defaults marked "fitted on the BlueROV2" were chosen on the random BlueROV2 problems of
//! `oc bench robustness` and checked on a second model (docs/solver.md, "Settings").

use super::SqpError;
use crate::kkt::KktTolerances;
use crate::qp::{ClarabelQpSettings, QpBackend, RiccatiSettings};

/// The Hessian of the Lagrangian in the QP.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
#[non_exhaustive]
pub enum Hessian {
    /// Gauss–Newton `dt·J'WJ`: the cost's curvature only, positive semidefinite by construction,
    /// no second derivatives. Converges linearly on problems with large residuals: for the RTI
    /// and warm-started MPC solves; a full solve from far away takes `Auto` or `Exact`.
    GaussNewton,
    /// The exact Hessian `∇²f + Σ_k π_k'∇²F_k`, second derivatives by forward-over-reverse
    /// automatic differentiation, convexified by [`SqpSettings::convexification`].
    Exact,
    /// Gauss–Newton while it converges fast (the scaled stationarity falls by at least
    /// [`HessianSettings::auto_contraction`] per iteration), the exact Hessian for the rest of the
    /// solve from the first iteration that does not. The RTI takes it as Gauss–Newton.
    Auto,
}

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

/// How the full SQP chooses and reuses the exact Hessian ([`Hessian::Auto`], [`Hessian::Exact`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct HessianSettings {
    /// [`Hessian::Auto`] switches to the exact Hessian at the first Gauss–Newton iteration whose
    /// scaled stationarity is above this fraction of the previous one's. In `(0, 1]`.
    pub auto_contraction: f64,
    /// After a full step from an iterate whose scaled stationarity and dynamics residual were
    /// both within this, the next iteration may keep the curvature of the previous one (with new
    /// Jacobians): a Newton step with a Hessian one iteration old, taken only if it is predicted
    /// to end the solve. 0 never reuses. Fitted on the BlueROV2.
    pub reuse_tol: f64,
    /// After a full step from within the square roots of the tolerances, build the Jacobians
    /// first and the curvature only if the termination test fails (the iterate likely
    /// converges, and its curvature is never used).
    pub lazy_curvature: bool,
}

impl Default for HessianSettings {
    fn default() -> Self {
        Self {
            auto_contraction: 0.5,
            reuse_tol: 0.1,
            lazy_curvature: true,
        }
    }
}

impl HessianSettings {
    fn validate(&self) -> Result<(), SqpError> {
        if !(self.auto_contraction > 0.0 && self.auto_contraction <= 1.0) {
            return Err(SqpError::Setting("auto_contraction must lie in (0, 1]"));
        }
        if !(self.reuse_tol >= 0.0 && self.reuse_tol.is_finite()) {
            return Err(SqpError::Setting(
                "reuse_tol must be finite and non-negative",
            ));
        }
        Ok(())
    }
}

/// How the exact Hessian is made convex enough for the QP.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Convexification {
    /// Inertia correction on the reduced Hessian ([`InertiaSettings`], docs/solver.md): shift the
    /// inputs held at their bounds, else (full SQP) take Gauss–Newton plus the largest fraction
    /// of the dynamics' curvature that is convex, or (RTI) shift the whole Hessian.
    InertiaCorrection,
    /// None: the exact Hessian goes to the QP as it is (a QP that is not convex fails).
    None,
}

/// The inertia correction (`sqp::regularise`): shifts relative to the Hessian's size
/// `1 + max |diag|`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct InertiaSettings {
    /// The first shift tried (and the grid's step from it, ×100).
    pub first_shift: f64,
    /// The smallest shift of a whole-Hessian search that starts from the last one.
    pub min_shift: f64,
    /// The largest shift tried at the held inputs, and of the whole Hessian where that is allowed.
    pub max_shift: f64,
    /// Where the search for the shift at the held inputs starts in its grid (`first_shift ·
    /// 100^j`); the smallest shift that works is the same from anywhere, only the number of tests
    /// depends on it. Fitted on the BlueROV2.
    pub held_search_start: usize,
    /// An input within this fraction of its bound's width (at least 1) from a bound is at it.
    pub active_tol: f64,
    /// ... and held there when the bound's multiplier exceeds this (an interior-point QP leaves
    /// about `μ/s` on a bound that is not active). Fitted on the BlueROV2.
    pub held_multiplier: f64,
    /// The convexity test passes a pivot of the Riccati recursion that needs at most this
    /// regularisation relative to its size (rounding, not curvature).
    pub pivot_tol: f64,
}

impl Default for InertiaSettings {
    fn default() -> Self {
        Self {
            first_shift: 1e-8,
            min_shift: 1e-12,
            max_shift: 1e6,
            held_search_start: 3,
            active_tol: 1e-6,
            held_multiplier: 1e-8,
            pivot_tol: 1e-12,
        }
    }
}

impl InertiaSettings {
    fn validate(&self) -> Result<(), SqpError> {
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !(positive(self.first_shift) && positive(self.min_shift) && positive(self.max_shift)) {
            return Err(SqpError::Setting(
                "the inertia correction's shifts must be finite and positive",
            ));
        }
        if !(self.min_shift <= self.first_shift && self.first_shift <= self.max_shift) {
            return Err(SqpError::Setting(
                "the inertia correction's shifts must satisfy min_shift <= first_shift <= max_shift",
            ));
        }
        if self.held_search_start > 8 {
            return Err(SqpError::Setting("held_search_start must be at most 8"));
        }
        if !(self.active_tol >= 0.0 && self.active_tol.is_finite()) {
            return Err(SqpError::Setting(
                "active_tol must be finite and non-negative",
            ));
        }
        if !(self.held_multiplier >= 0.0 && self.held_multiplier.is_finite()) {
            return Err(SqpError::Setting(
                "held_multiplier must be finite and non-negative",
            ));
        }
        if !(self.pivot_tol >= 0.0 && self.pivot_tol < 1.0) {
            return Err(SqpError::Setting("pivot_tol must lie in [0, 1)"));
        }
        Ok(())
    }
}

/// How the full SQP falls back when the exact Hessian is not convex with the held inputs shifted.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct ConvexFallbackSettings {
    /// After this many iterations in a row whose exact Hessian was not convex, the next one first
    /// tries the shift at every input the last QP held at a bound, wherever the iterate is.
    /// Fitted on the BlueROV2 (long horizons spend many iterations in that phase).
    pub held_pins_after: usize,
    /// The smallest fraction of the dynamics' curvature added to Gauss–Newton (the fractions
    /// tried are 1/2, 1/4, … down to this); 1 or more tries none (plain Gauss–Newton). Fitted
    /// on the BlueROV2.
    pub min_curvature_fraction: f64,
}

impl Default for ConvexFallbackSettings {
    fn default() -> Self {
        Self {
            held_pins_after: 2,
            min_curvature_fraction: 1.0 / 32.0,
        }
    }
}

/// How the full SQP accepts steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Globalisation {
    /// Filter line search with a second-order correction ([`FilterSettings`]).
    FilterLineSearch,
    /// Full steps, always (no line search).
    FullSteps,
}

/// The filter line search (IPOPT's rules, Wächter & Biegler 2006, without the barrier).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct FilterSettings {
    /// Armijo sufficient-decrease constant `η` of the f-steps. In `(0, 1)`.
    pub armijo: f64,
    /// `θ_max = theta_max_factor · max(1, θ_0)`: no accepted point more infeasible (IPOPT 1e4).
    /// Fitted on the BlueROV2: larger values let iterates wander into the region where RK4 is
    /// unstable.
    pub theta_max_factor: f64,
    /// A trial point more than this many times as infeasible as the current one is rejected
    /// (unless its `θ ≤ 1`). Fitted on the BlueROV2 (cycles between cheap infeasible and costly
    /// feasible points).
    pub theta_growth: f64,
    /// `θ_min = theta_min_factor · max(1, θ_0)`: below it, steps with a descent slope are
    /// f-steps (IPOPT 1e-4).
    pub theta_min_factor: f64,
    /// `γ_θ`: the sufficient decrease of the infeasibility (IPOPT 1e-5).
    pub gamma_theta: f64,
    /// `γ_f`: the sufficient decrease of the cost (IPOPT 1e-8).
    pub gamma_f: f64,
    /// `δ` of the switching condition (IPOPT 1).
    pub delta: f64,
    /// `s_θ` of the switching condition (IPOPT 1.1).
    pub s_theta: f64,
    /// `s_f` of the switching condition (IPOPT 2.3).
    pub s_f: f64,
    /// Try one second-order correction when the full step raises the infeasibility.
    pub second_order_correction: bool,
}

impl Default for FilterSettings {
    fn default() -> Self {
        Self {
            armijo: 1e-4,
            theta_max_factor: 1.0,
            theta_growth: 3.0,
            theta_min_factor: 1e-4,
            gamma_theta: 1e-5,
            gamma_f: 1e-8,
            delta: 1.0,
            s_theta: 1.1,
            s_f: 2.3,
            second_order_correction: true,
        }
    }
}

impl FilterSettings {
    fn validate(&self) -> Result<(), SqpError> {
        if !(self.armijo > 0.0 && self.armijo < 1.0) {
            return Err(SqpError::Setting("armijo must lie in (0, 1)"));
        }
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !(positive(self.theta_max_factor) && positive(self.theta_min_factor)) {
            return Err(SqpError::Setting(
                "theta_max_factor and theta_min_factor must be finite and positive",
            ));
        }
        if !(self.theta_growth >= 1.0) {
            return Err(SqpError::Setting("theta_growth must be at least 1"));
        }
        if !(self.gamma_theta > 0.0 && self.gamma_theta < 1.0) {
            return Err(SqpError::Setting("gamma_theta must lie in (0, 1)"));
        }
        if !(self.gamma_f > 0.0 && self.gamma_f < 1.0) {
            return Err(SqpError::Setting("gamma_f must lie in (0, 1)"));
        }
        if !(positive(self.delta) && self.s_theta > 1.0 && self.s_f >= 1.0) {
            return Err(SqpError::Setting(
                "the switching condition needs delta > 0, s_theta > 1 and s_f >= 1",
            ));
        }
        if !(self.s_theta.is_finite() && self.s_f.is_finite()) {
            return Err(SqpError::Setting("s_theta and s_f must be finite"));
        }
        Ok(())
    }
}

/// What the full SQP does when a QP fails or no step is acceptable.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct RecoverySettings {
    /// After a failed QP or line search, replace the last accepted step by this fraction of it
    /// (repeatedly, down to [`SqpSettings::min_step`]); 0 never steps back. In `[0, 1)`.
    pub step_back: f64,
    /// Restore by the rollout of the controls (states replaced by the single-shooting trajectory
    /// from `x̂_0`), at most once between two accepted steps of at least `short_step`.
    pub restoration: bool,
    /// Accepted steps shorter than this count as short ...
    pub short_step: f64,
    /// ... and this many in a row trigger a restoration (0: never). Fitted on the BlueROV2.
    pub short_steps: usize,
}

impl Default for RecoverySettings {
    fn default() -> Self {
        Self {
            step_back: 0.25,
            restoration: true,
            short_step: 1e-2,
            short_steps: 3,
        }
    }
}

impl RecoverySettings {
    fn validate(&self) -> Result<(), SqpError> {
        if !(self.step_back >= 0.0 && self.step_back < 1.0) {
            return Err(SqpError::Setting("step_back must lie in [0, 1)"));
        }
        if !(self.short_step >= 0.0 && self.short_step <= 1.0) {
            return Err(SqpError::Setting("short_step must lie in [0, 1]"));
        }
        Ok(())
    }
}

/// Options of the full SQP ([`super::Solver::solve`]). Set them with
/// [`super::Solver::set_settings`], which validates them.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct SqpSettings {
    /// Maximum SQP iterations (at least 1).
    pub max_iter: usize,
    /// Tolerances of the scaled KKT residuals for [`super::SqpStatus::Converged`]
    /// (docs/solver.md, "Termination", gives the scaling).
    pub tol: KktTolerances,
    /// Tolerances below which a solve that reaches the iteration limit is still usable
    /// ([`super::SqpStatus::Acceptable`]). At least `tol`.
    pub acceptable_tol: KktTolerances,
    /// Wall-clock budget of one solve (s), checked before every iteration and every trial
    /// point, and every few stages of the first linearisation; `f64::INFINITY` for none.
    pub max_time: f64,
    /// Smallest step length: of the line search, below which it fails, and of a step back.
    /// In `(0, 1]`.
    pub min_step: f64,
    /// The Hessian.
    pub hessian: Hessian,
    /// When the exact Hessian is built and reused.
    pub hessian_policy: HessianSettings,
    /// How the exact Hessian is made convex.
    pub convexification: Convexification,
    /// The inertia correction's parameters.
    pub inertia: InertiaSettings,
    /// What the inertia correction of the full SQP falls back to.
    pub convex_fallback: ConvexFallbackSettings,
    /// How steps are accepted.
    pub globalisation: Globalisation,
    /// The filter line search's parameters.
    pub filter: FilterSettings,
    /// Step-back and restoration.
    pub recovery: RecoverySettings,
    /// Warm start each QP from the previous QP solution (pushed into the interior; with
    /// `qp_active_set_guess` its active set instead).
    pub qp_warm_start: bool,
    /// With the warm start, first try the previous QP's active set (Riccati back end).
    pub qp_active_set_guess: bool,
    /// The QP back end solves to at most this fraction of `tol` (the SQP iterate inherits the
    /// QP solution's residuals, so a QP tolerance above the SQP's is out of reach). In `(0, 1]`.
    pub qp_tol_fraction: f64,
    /// Keep a record of every iteration of the next solves ([`super::Solver::iteration_log`],
    /// `oc solve --verbose`); its memory is taken when this is set.
    pub log_iterations: bool,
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
            max_time: f64::INFINITY,
            min_step: 1e-6,
            hessian: Hessian::Auto,
            hessian_policy: HessianSettings::default(),
            convexification: Convexification::InertiaCorrection,
            inertia: InertiaSettings::default(),
            convex_fallback: ConvexFallbackSettings::default(),
            globalisation: Globalisation::FilterLineSearch,
            filter: FilterSettings::default(),
            recovery: RecoverySettings::default(),
            qp_warm_start: true,
            qp_active_set_guess: true,
            qp_tol_fraction: 0.1,
            log_iterations: false,
        }
    }
}

impl SqpSettings {
    /// All four KKT tolerances set to `tol`, the acceptable ones to `100·tol` (the `oc solve
    /// --tol` option).
    pub fn with_tol(mut self, tol: f64) -> Self {
        self.tol = KktTolerances::uniform(tol);
        // 100·tol, or the largest finite level: a huge tolerance is the user's to reject, not
        // an overflow of the acceptable level they never set.
        self.acceptable_tol = KktTolerances::uniform((tol * 100.0).min(f64::MAX));
        self
    }

    /// Rejects settings that cannot work: tolerances that are not finite and positive, an
    /// acceptable level below the tolerance, no iterations, step constants outside their
    /// ranges, a time budget that is NaN or not positive, and policy parameters out of range.
    pub fn validate(&self) -> Result<(), SqpError> {
        if self.max_iter == 0 {
            return Err(SqpError::Setting("max_iter must be at least 1"));
        }
        if !self.tol.is_valid() {
            return Err(SqpError::Setting("tolerances must be finite and positive"));
        }
        let t = &self.tol;
        if [t.stat, t.eq, t.ineq, t.comp].iter().any(|&t| t < MIN_TOL) {
            return Err(SqpError::Setting(
                "tolerances must be at least 1e-13: below, the rounding of the residuals and of \
                 the QP's solution (about 1e-14) makes them unreachable",
            ));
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
        if !(self.min_step > 0.0 && self.min_step <= 1.0) {
            return Err(SqpError::Setting("min_step must lie in (0, 1]"));
        }
        if self.max_time.is_nan() || self.max_time <= 0.0 {
            return Err(SqpError::Setting(
                "max_time must be positive (f64::INFINITY for none)",
            ));
        }
        if !(self.qp_tol_fraction > 0.0 && self.qp_tol_fraction <= 1.0) {
            return Err(SqpError::Setting("qp_tol_fraction must lie in (0, 1]"));
        }
        self.hessian_policy.validate()?;
        self.inertia.validate()?;
        if !(self.convex_fallback.min_curvature_fraction > 0.0) {
            return Err(SqpError::Setting("min_curvature_fraction must be positive"));
        }
        self.filter.validate()?;
        self.recovery.validate()
    }
}

/// Options of the real-time iteration ([`super::Solver::prepare`] and
/// [`super::Solver::feedback`]): one full step per sample, no line search.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct RtiSettings {
    /// The Hessian of the preparation ([`Hessian::Auto`] counts as Gauss–Newton).
    pub hessian: Hessian,
    /// How an exact Hessian is made convex: the inertia correction shifts the held inputs,
    /// then the whole Hessian up to [`InertiaSettings::max_shift`].
    pub convexification: Convexification,
    /// The inertia correction's parameters.
    pub inertia: InertiaSettings,
    /// Warm start each QP from the previous one (the shifted plan's).
    pub qp_warm_start: bool,
    /// With the warm start, first try the previous QP's active set (Riccati back end): when it
    /// still holds, one Riccati solve replaces the interior-point iterations.
    pub qp_active_set_guess: bool,
}

impl Default for RtiSettings {
    fn default() -> Self {
        Self {
            hessian: Hessian::GaussNewton,
            convexification: Convexification::InertiaCorrection,
            inertia: InertiaSettings::default(),
            qp_warm_start: true,
            qp_active_set_guess: true,
        }
    }
}

impl RtiSettings {
    /// Rejects inertia-correction parameters out of range.
    pub fn validate(&self) -> Result<(), SqpError> {
        self.inertia.validate()
    }
}

/// What a [`super::Solver`] is built from: everything that fixes its memory, the QP back end
/// with its settings, and the drivers' initial options.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct SolverConfig {
    /// Horizon N (number of shooting intervals).
    pub horizon: usize,
    /// Shooting interval (s).
    pub dt: f64,
    /// RK4 substeps per interval; `None` takes the model's `#[oc::model(substeps = …)]`.
    pub substeps: Option<usize>,
    /// QP back end.
    pub qp: QpBackend,
    /// The Riccati back end's settings (its tolerances and iteration limit as configured; the
    /// warm start and the active-set guess are set by the drivers' settings, and the full SQP
    /// tightens the tolerances to [`SqpSettings::qp_tol_fraction`] of its own).
    pub riccati: RiccatiSettings,
    /// The clarabel back end's settings (the same rules).
    pub clarabel: ClarabelQpSettings,
    /// The full SQP's options.
    pub sqp: SqpSettings,
    /// The real-time iteration's options.
    pub rti: RtiSettings,
}

/// The QP tolerance and iteration limit a solver's back end starts with.
const QP_TOL: f64 = 1e-9;

/// The longest horizon a solver is built for: a horizon the machine cannot hold is an error, not
/// an aborted allocation (real-time horizons are tens to hundreds of stages).
const MAX_HORIZON: usize = 100_000;

/// The most RK4 substeps per interval (each costs a model evaluation per stage and iteration).
const MAX_SUBSTEPS: usize = 1000;

/// The smallest SQP tolerance: the KKT residuals of a converged BlueROV2 solve round to about
/// 1e-14 (scaled), and the QP solves to a tenth of the SQP's tolerance, so 1e-14 is out of reach.
const MIN_TOL: f64 = 1e-13;
const QP_MAX_ITER: usize = 100;

impl SolverConfig {
    /// A configuration with horizon `n` and interval `dt`, defaults elsewhere (the QP back ends
    /// at tolerance 1e-9 and 100 iterations).
    pub fn new(horizon: usize, dt: f64) -> Self {
        let riccati = RiccatiSettings {
            tol: KktTolerances::uniform(QP_TOL),
            max_iter: QP_MAX_ITER,
            ..RiccatiSettings::default()
        };
        let clarabel = ClarabelQpSettings {
            tol: KktTolerances::uniform(QP_TOL),
            max_iter: QP_MAX_ITER,
            ..ClarabelQpSettings::default()
        };
        SolverConfig {
            horizon,
            dt,
            substeps: None,
            qp: QpBackend::Riccati,
            riccati,
            clarabel,
            sqp: SqpSettings::default(),
            rti: RtiSettings::default(),
        }
    }

    /// Selects the QP back end.
    pub fn with_qp(mut self, qp: QpBackend) -> Self {
        self.qp = qp;
        self
    }

    /// The tolerances of both QP back ends.
    pub fn with_qp_tol(mut self, tol: KktTolerances) -> Self {
        self.riccati.tol = tol;
        self.clarabel.tol = tol;
        self
    }

    /// The iteration limit of both QP back ends.
    pub fn with_qp_max_iter(mut self, max_iter: usize) -> Self {
        self.riccati.max_iter = max_iter;
        self.clarabel.max_iter = max_iter;
        self
    }

    /// The tolerances of the configured back end.
    pub fn qp_tol(&self) -> KktTolerances {
        match self.qp {
            QpBackend::Riccati => self.riccati.tol,
            #[cfg(feature = "clarabel")]
            QpBackend::Clarabel => self.clarabel.tol,
        }
    }

    /// The iteration limit of the configured back end.
    pub fn qp_max_iter(&self) -> usize {
        match self.qp {
            QpBackend::Riccati => self.riccati.max_iter,
            #[cfg(feature = "clarabel")]
            QpBackend::Clarabel => self.clarabel.max_iter,
        }
    }

    /// Rejects a configuration that cannot work (see [`SqpSettings::validate`] for the SQP
    /// options).
    pub fn validate(&self) -> Result<(), SqpError> {
        if self.horizon == 0 {
            return Err(SqpError::Config("the horizon must be at least 1"));
        }
        if self.horizon > MAX_HORIZON {
            return Err(SqpError::Config(
                "the horizon must be at most 100000 stages (the solver's memory grows with it)",
            ));
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(SqpError::Config("dt must be positive and finite"));
        }
        if self.substeps == Some(0) {
            return Err(SqpError::Config("substeps must be at least 1"));
        }
        if self.substeps.is_some_and(|m| m > MAX_SUBSTEPS) {
            return Err(SqpError::Config("substeps must be at most 1000"));
        }
        if !self.qp_tol().is_valid() {
            return Err(SqpError::Config(
                "the QP tolerances must be finite and positive",
            ));
        }
        if self.qp_max_iter() == 0 {
            return Err(SqpError::Config(
                "the QP iteration limit must be at least 1",
            ));
        }
        match self.qp {
            QpBackend::Riccati => self.riccati.validate().map_err(SqpError::Config)?,
            #[cfg(feature = "clarabel")]
            QpBackend::Clarabel => {}
        }
        self.sqp.validate()?;
        self.rti.validate()
    }
}
