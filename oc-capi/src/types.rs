//! The `#[repr(C)]` types of the C ABI and their conversions to and from the Rust settings and
//! statistics. The header ([`mod@super::header`]) declares the same structs, field for field.

use oc_runtime::kkt::{KktResiduals, KktTolerances};
use oc_runtime::qp::{QpBackend, QpStatus};
use oc_runtime::sqp::{
    Globalisation, Hessian, RtiSettings, SolveStats, SolverConfig, SqpSettings, SqpStatus,
};

/// The call was carried out.
pub const OC_OK: i32 = 0;
/// A pointer argument was null.
pub const OC_ERROR_NULL: i32 = -1;
/// An array argument has the wrong length.
pub const OC_ERROR_LENGTH: i32 = -2;
/// An input value is NaN or infinite where a finite number is needed.
pub const OC_ERROR_NON_FINITE: i32 = -3;
/// A value out of its range: a stage index, impossible bounds, a weight that is not positive
/// semidefinite, a setting or configuration that cannot work, an unknown enum value.
pub const OC_ERROR_INVALID: i32 = -4;
/// The solver panicked (a bug): the handle is unusable afterwards and only `free` accepts it.
pub const OC_ERROR_PANIC: i32 = -5;

/// The SQP status codes (`oc_status`): what `solve` and `feedback` return when they ran.
pub fn status_code(s: SqpStatus) -> i32 {
    match s {
        SqpStatus::Converged => 0,
        SqpStatus::Acceptable => 1,
        SqpStatus::RtiStep => 2,
        SqpStatus::MaxIterations => 3,
        SqpStatus::TimeLimit => 4,
        SqpStatus::QpFailure(_) => 5,
        SqpStatus::LineSearchFailed => 6,
        SqpStatus::NonFiniteIterate => 7,
        SqpStatus::Unsolved => 8,
        SqpStatus::QpRejected(_) => 9,
        SqpStatus::HessianNotConvex => 10,
        SqpStatus::Infeasible => 12,
        // `OC_STATUS_OTHER`: a status of a newer runtime that this crate does not name yet.
        _ => 11,
    }
}

/// The QP status codes (`oc_qp_status`; 0 when no QP failed).
pub fn qp_status_code(s: QpStatus) -> i32 {
    match s {
        QpStatus::Solved => 0,
        QpStatus::MaxIterations => 1,
        QpStatus::PrimalInfeasible => 2,
        QpStatus::DualInfeasible => 3,
        QpStatus::NumericalFailure => 4,
        // `OC_QP_OTHER`: a QP status of a newer runtime that this crate does not name yet.
        _ => 5,
    }
}

/// The four KKT residuals (or their tolerances): stationarity, equality, inequality,
/// complementarity.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OcKkt {
    /// Stationarity.
    pub stat: f64,
    /// Equality constraints (dynamics, initial state).
    pub eq: f64,
    /// Inequality constraints (bounds).
    pub ineq: f64,
    /// Complementarity.
    pub comp: f64,
}

impl From<KktResiduals> for OcKkt {
    fn from(r: KktResiduals) -> Self {
        OcKkt {
            stat: r.stat,
            eq: r.eq,
            ineq: r.ineq,
            comp: r.comp,
        }
    }
}

impl From<KktTolerances> for OcKkt {
    fn from(t: KktTolerances) -> Self {
        OcKkt {
            stat: t.stat,
            eq: t.eq,
            ineq: t.ineq,
            comp: t.comp,
        }
    }
}

impl From<OcKkt> for KktTolerances {
    fn from(t: OcKkt) -> Self {
        KktTolerances {
            stat: t.stat,
            eq: t.eq,
            ineq: t.ineq,
            comp: t.comp,
        }
    }
}

/// `SqpSettings` in C: the options of the SQP and the RTI, settable at any time.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OcSettings {
    /// SQP iteration limit of `solve` (at least 1).
    pub max_iter: u32,
    /// Hessian of `solve`: `OC_HESSIAN_GAUSS_NEWTON` (0), `OC_HESSIAN_EXACT` (1),
    /// `OC_HESSIAN_AUTO` (2).
    pub hessian: i32,
    /// Hessian of the RTI (`prepare`), same codes.
    pub rti_hessian: i32,
    /// Line search in `solve` (0 or 1).
    pub line_search: i32,
    /// Warm start each QP from the previous one (0 or 1).
    pub qp_warm_start: i32,
    /// With the warm start, try the previous active set first (0 or 1).
    pub qp_active_set_guess: i32,
    /// Tolerances of the scaled KKT residuals for `OC_STATUS_CONVERGED`.
    pub tol: OcKkt,
    /// Tolerances below which an iteration limit still gives `OC_STATUS_ACCEPTABLE`.
    pub acceptable_tol: OcKkt,
    /// Armijo constant of the line search, in (0, 1).
    pub armijo: f64,
    /// Smallest step length the line search tries, in (0, 1].
    pub min_step: f64,
    /// Wall-clock budget of one `solve` (s); `INFINITY` for none.
    pub max_time: f64,
    /// Keep the iteration log of the next solves (0 or 1; `get_iteration_log`).
    pub log_iterations: i32,
}

fn hessian_code(h: Hessian) -> i32 {
    match h {
        Hessian::GaussNewton => 0,
        Hessian::Exact => 1,
        Hessian::Auto => 2,
        // A Hessian of a newer runtime without a C code: one that no setter accepts, so that
        // passing it back fails (`OC_ERROR_INVALID`) instead of choosing another Hessian.
        _ => -1,
    }
}

fn hessian_from(code: i32) -> Result<Hessian, &'static str> {
    match code {
        0 => Ok(Hessian::GaussNewton),
        1 => Ok(Hessian::Exact),
        2 => Ok(Hessian::Auto),
        _ => Err("unknown Hessian code (expected 0 Gauss-Newton, 1 exact, 2 auto)"),
    }
}

fn flag(v: i32, what: &'static str) -> Result<bool, &'static str> {
    match v {
        0 => Ok(false),
        1 => Ok(true),
        _ => Err(what),
    }
}

impl OcSettings {
    /// The C view of the full SQP's and the RTI's settings.
    pub fn from_settings(s: &SqpSettings, rti: &RtiSettings) -> Self {
        OcSettings {
            max_iter: u32::try_from(s.max_iter).unwrap_or(u32::MAX),
            hessian: hessian_code(s.hessian),
            rti_hessian: hessian_code(rti.hessian),
            line_search: i32::from(s.globalisation == Globalisation::FilterLineSearch),
            qp_warm_start: i32::from(s.qp_warm_start),
            qp_active_set_guess: i32::from(s.qp_active_set_guess),
            tol: s.tol.into(),
            acceptable_tol: s.acceptable_tol.into(),
            armijo: s.filter.armijo,
            min_step: s.min_step,
            max_time: s.max_time,
            log_iterations: i32::from(s.log_iterations),
        }
    }

    /// The Rust settings (the fields the C struct has set onto `sqp` and `rti`), or what is
    /// wrong with an enum or flag value (the numbers are validated by `SqpSettings::validate`
    /// afterwards). The QP warm-start flags apply to both drivers.
    pub fn to_settings(
        &self,
        sqp: &SqpSettings,
        rti: &RtiSettings,
    ) -> Result<(SqpSettings, RtiSettings), &'static str> {
        let (mut s, mut r) = (*sqp, *rti);
        s.max_iter = self.max_iter as usize;
        s.tol = self.tol.into();
        s.acceptable_tol = self.acceptable_tol.into();
        s.hessian = hessian_from(self.hessian)?;
        r.hessian = hessian_from(self.rti_hessian)?;
        s.globalisation = if flag(self.line_search, "line_search must be 0 or 1")? {
            Globalisation::FilterLineSearch
        } else {
            Globalisation::FullSteps
        };
        s.filter.armijo = self.armijo;
        s.min_step = self.min_step;
        s.max_time = self.max_time;
        s.qp_warm_start = flag(self.qp_warm_start, "qp_warm_start must be 0 or 1")?;
        s.qp_active_set_guess = flag(
            self.qp_active_set_guess,
            "qp_active_set_guess must be 0 or 1",
        )?;
        s.log_iterations = flag(self.log_iterations, "log_iterations must be 0 or 1")?;
        r.qp_warm_start = s.qp_warm_start;
        r.qp_active_set_guess = s.qp_active_set_guess;
        Ok((s, r))
    }
}

/// `SolverConfig` in C: what fixes a solver's memory, given once at creation.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OcConfig {
    /// Horizon N (shooting intervals, at least 1).
    pub horizon: u32,
    /// RK4 substeps per interval; 0 takes the model's default.
    pub substeps: u32,
    /// QP back end: `OC_QP_RICCATI` (0) or `OC_QP_CLARABEL` (1, with the feature `clarabel`).
    pub qp: i32,
    /// QP iteration limit (at least 1).
    pub qp_max_iter: u32,
    /// Shooting interval (s).
    pub dt: f64,
    /// Tolerances of the QP back end.
    pub qp_tol: OcKkt,
    /// The SQP options.
    pub sqp: OcSettings,
}

impl From<&SolverConfig> for OcConfig {
    fn from(c: &SolverConfig) -> Self {
        OcConfig {
            horizon: u32::try_from(c.horizon).unwrap_or(u32::MAX),
            substeps: c
                .substeps
                .map_or(0, |s| u32::try_from(s).unwrap_or(u32::MAX)),
            qp: match c.qp {
                QpBackend::Riccati => 0,
                #[cfg(feature = "clarabel")]
                QpBackend::Clarabel => 1,
                // As for the Hessian: no C code, and `create` rejects it.
                _ => -1,
            },
            qp_max_iter: u32::try_from(c.qp_max_iter()).unwrap_or(u32::MAX),
            dt: c.dt,
            qp_tol: c.qp_tol().into(),
            sqp: OcSettings::from_settings(&c.sqp, &c.rti),
        }
    }
}

impl OcConfig {
    /// The Rust configuration, or what is wrong with an enum or flag value.
    pub fn to_config(&self) -> Result<SolverConfig, &'static str> {
        let qp = match self.qp {
            0 => QpBackend::Riccati,
            #[cfg(feature = "clarabel")]
            1 => QpBackend::Clarabel,
            #[cfg(not(feature = "clarabel"))]
            1 => {
                return Err(
                    "the clarabel QP back end is not compiled in (the feature `clarabel` \
                            of oc-capi, or of oc with `capi`)",
                )
            }
            _ => return Err("unknown QP back end code (expected 0 riccati, 1 clarabel)"),
        };
        let mut c = SolverConfig::new(self.horizon as usize, self.dt)
            .with_qp(qp)
            .with_qp_tol(self.qp_tol.into())
            .with_qp_max_iter(self.qp_max_iter as usize);
        c.substeps = (self.substeps > 0).then_some(self.substeps as usize);
        (c.sqp, c.rti) = self.sqp.to_settings(&c.sqp, &c.rti)?;
        Ok(c)
    }
}

/// `SolveStats` in C: what the last `solve`, `prepare` + `feedback` reported.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OcStats {
    /// `oc_status` code of the call.
    pub status: i32,
    /// `oc_qp_status` code when the status is `OC_STATUS_QP_FAILURE`, else 0.
    pub qp_status: i32,
    /// SQP iterations.
    pub iterations: u32,
    /// QP iterations, summed.
    pub qp_iterations: u32,
    /// QPs solved on the active set of their warm start.
    pub qp_active_set_hits: u32,
    /// Second-order corrections tried by the line search.
    pub soc_steps: u32,
    /// Iterations that took the Gauss–Newton Hessian in an exact-Hessian solve.
    pub gauss_newton_steps: u32,
    /// Steps replaced by a quarter of themselves after a failed QP.
    pub step_backs: u32,
    /// Feasibility restorations by rollout.
    pub restorations: u32,
    /// KKT residuals at the returned iterate, unscaled.
    pub kkt: OcKkt,
    /// The same, scaled as the termination test sees them.
    pub kkt_scaled: OcKkt,
    /// Objective at the returned iterate.
    pub cost: f64,
    /// Last accepted step length.
    pub step: f64,
    /// Largest Hessian regularisation added.
    pub regularisation: f64,
    /// Time linearising and building QPs (s).
    pub time_linearise: f64,
    /// Time in the QP back end (s).
    pub time_qp: f64,
    /// Total time of the call (s).
    pub time_total: f64,
    /// The soft constraint violated most: `OC_CONSTRAINTS_*`, −1 for none.
    pub soft_set: i32,
    /// Its index in the set.
    pub soft_index: u32,
    /// Its stage.
    pub soft_stage: u32,
    /// Its violation.
    pub soft_amount: f64,
    /// With `OC_STATUS_INFEASIBLE`: `OC_INFEASIBLE_*`, else −1.
    pub infeasible_kind: i32,
    /// The constraint's index (in its set, or the state component).
    pub infeasible_index: u32,
    /// Its stage.
    pub infeasible_stage: u32,
    /// Its least violation.
    pub infeasible_amount: f64,
}

impl From<&SolveStats> for OcStats {
    fn from(s: &SolveStats) -> Self {
        let count = |n: usize| u32::try_from(n).unwrap_or(u32::MAX);
        OcStats {
            status: status_code(s.status),
            qp_status: match s.status {
                SqpStatus::QpFailure(q) => qp_status_code(q),
                _ => 0,
            },
            iterations: count(s.iterations),
            qp_iterations: count(s.qp_iterations),
            qp_active_set_hits: count(s.qp_active_set_hits),
            soc_steps: count(s.soc_steps),
            gauss_newton_steps: count(s.gauss_newton_steps),
            step_backs: count(s.step_backs),
            restorations: count(s.restorations),
            kkt: s.kkt.into(),
            kkt_scaled: s.kkt_scaled.into(),
            cost: s.cost,
            step: s.step,
            regularisation: s.regularisation,
            time_linearise: s.time_linearise,
            time_qp: s.time_qp,
            time_total: s.time_total,
            soft_set: s.soft_violation.map_or(-1, |v| set_code(v.set)),
            soft_index: s.soft_violation.map_or(0, |v| count(v.index)),
            soft_stage: s.soft_violation.map_or(0, |v| count(v.stage)),
            soft_amount: s.soft_violation.map_or(0.0, |v| v.amount),
            infeasible_kind: s
                .infeasibility
                .map_or(-1, |i| infeasible_code(i.constraint).0),
            infeasible_index: s
                .infeasibility
                .map_or(0, |i| count(infeasible_code(i.constraint).1)),
            infeasible_stage: s.infeasibility.map_or(0, |i| count(i.stage)),
            infeasible_amount: s.infeasibility.map_or(0.0, |i| i.amount),
        }
    }
}

/// `OC_CONSTRAINTS_*` of a set.
fn set_code(set: oc_runtime::sqp::ConstraintSet) -> i32 {
    match set {
        oc_runtime::sqp::ConstraintSet::Path => 0,
        oc_runtime::sqp::ConstraintSet::Terminal => 1,
    }
}

/// `(OC_INFEASIBLE_*, index)` of the constraint an infeasibility names.
fn infeasible_code(c: oc_runtime::sqp::ConstraintRef) -> (i32, usize) {
    use oc_runtime::sqp::ConstraintRef;
    match c {
        ConstraintRef::Row { set, index } => (set_code(set), index),
        ConstraintRef::StateLower { index } => (2, index),
        ConstraintRef::StateUpper { index } => (3, index),
    }
}

/// One record of the full SQP's iteration log in C (`oc_iteration`, `IterationRecord`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OcIteration {
    /// The iteration counter at the iterate (0: the guess).
    pub iteration: u32,
    /// What acted: `OC_POLICY_*`.
    pub policy: i32,
    /// Whether the iteration built the exact Hessian (0 or 1).
    pub exact_hessian: i32,
    /// QP iterations spent in the iteration.
    pub qp_iterations: u32,
    /// The objective at the iterate.
    pub cost: f64,
    /// The KKT residuals at the iterate, unscaled.
    pub kkt: OcKkt,
    /// The same, scaled as the termination test sees them.
    pub kkt_scaled: OcKkt,
    /// The step length taken from the iterate (0 if none).
    pub step: f64,
    /// The largest Hessian regularisation of the solve so far.
    pub regularisation: f64,
}

impl From<&oc_runtime::sqp::IterationRecord> for OcIteration {
    fn from(r: &oc_runtime::sqp::IterationRecord) -> Self {
        use oc_runtime::sqp::Policy;
        OcIteration {
            iteration: u32::try_from(r.iteration).unwrap_or(u32::MAX),
            policy: match r.policy {
                Policy::Step => 0,
                Policy::CorrectedStep => 1,
                Policy::GaussNewton => 2,
                Policy::StepBack => 3,
                Policy::Restoration => 4,
                Policy::Stop => 5,
                _ => -1,
            },
            exact_hessian: i32::from(r.exact_hessian),
            qp_iterations: u32::try_from(r.qp_iterations).unwrap_or(u32::MAX),
            cost: r.cost,
            kkt: r.kkt.into(),
            kkt_scaled: r.kkt_scaled.into(),
            step: r.step,
            regularisation: r.regularisation,
        }
    }
}
