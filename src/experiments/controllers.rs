//! The MPC variants of the experiments behind the simulator's [`Controller`] interface, built on
//! `oc_bluerov2::bluerov2`:
//!
//! | name | prediction model | slots |
//! |---|---|---|
//! | `mpc` | the controller model with its prior (Wu 2018) | fixed |
//! | `ampc` | the same, adapted (Algorithm 1: EAOB + RLS-VFF per DOF) | identified, clamped |
//! | `mpc_eaob` | the prior, plus the EAOB's lumped disturbance (the authors' earlier method) | disturbance only |
//! | `oracle` | the plant's truth mapped into the slots ([`super::truth`]) | exact, every period |
//!
//! All share Table II's cost, horizon and interval ([`super::cost`]: `Q = diag(300, 300, 150,
//! 10, 10, 150, 10, …)`, `R = diag(1, 1, 1, 0.5)` on the paper's inputs, `Q_N = Q`, `N = 60`,
//! `dt = 0.05 s`); stage `k`'s reference is the trajectory's state at `t + k dt` (pose and velocity feed-forward) and zero
//! wrench. The first period runs a full SQP from rest (every controller starts from a converged
//! plan); after that either one real-time iteration per period (default: feedback, shift, set the
//! next period's references and slots, prepare) or a full SQP warm started by the shift.
//!
//! The controller itself is the vehicle's, [`oc_bluerov2::mpc`]: a failed solve does not end the
//! run (the shifted previous plan, then the safe input, counted; the next period starts its
//! solver from a cold start at the current state); without a measurement (a dropout) an MPC
//! starts from its own prediction; a failed estimator degrades the adaptive MPC and MPC + EAOB
//! to what is left, recorded with its time. What this module adds: the variants' settings, the
//! observer's and the estimators' tuning, the oracle's truth in the slots, the forced solver
//! outage, and the records of a run.

use std::collections::BTreeMap;

use nalgebra::{SMatrix, SVector};
use oc_bluerov2::bluerov2::{Model, Solver, NP, NU, NX};
use oc_bluerov2::constraints::Obstacles;
use oc_bluerov2::identification_groups;
use oc_bluerov2::mpc::{Ampc, DegradationEvent, Observer, PeriodOptions};
use oc_bluerov2::{
    ControlOutput, Controller, Disturbance, DisturbanceConfig, FallbackStats, SimError, Trajectory,
};
#[cfg(test)]
use oc_runtime::adaptive::Degradation;
use oc_runtime::adaptive::{Injection, SlotLimits, SolveMode};
use oc_runtime::estimation::{
    observer_config_for_groups, AccelerationSource, EaobConfig, Identifier, Rls, RlsSettings,
    VffSettings,
};
use oc_runtime::model::Dynamics;
use oc_runtime::qp::QpBackend;
use oc_runtime::sqp::SolverConfig;
use serde::Serialize;

use super::cost::{table_ii_cost, InputUnits, MpcCost, TABLE_II_DT, TABLE_II_HORIZON};
use super::truth;

/// The controllers of the experiments, by the names used in options and JSON.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, clap::ValueEnum)]
#[value(rename_all = "snake_case")]
pub enum Kind {
    /// The paper's PID: Table III's gains as printed (SI units), with anti-windup.
    Pid,
    /// The same PID structure with gains from pole placement on the prior model (all poles at
    /// −2 rad/s).
    PidTuned,
    /// Standard MPC: the prior model, no estimate.
    Mpc,
    /// Adaptive MPC: EAOB + RLS-VFF → the slots (Algorithm 1), trained first (--ampc-start).
    Ampc,
    /// MPC + EAOB: only the observer's disturbance in the slots.
    MpcEaob,
    /// Oracle MPC: the plant's true parameters and disturbance in the slots.
    Oracle,
}

impl Kind {
    /// Every controller, in the order of tables.
    pub const ALL: [Kind; 6] = [
        Kind::Pid,
        Kind::PidTuned,
        Kind::Mpc,
        Kind::Ampc,
        Kind::MpcEaob,
        Kind::Oracle,
    ];

    /// One of the PIDs.
    pub fn is_pid(self) -> bool {
        matches!(self, Kind::Pid | Kind::PidTuned)
    }

    /// The name used in options, files and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Pid => "pid",
            Kind::PidTuned => "pid_tuned",
            Kind::Mpc => "mpc",
            Kind::Ampc => "ampc",
            Kind::MpcEaob => "mpc_eaob",
            Kind::Oracle => "oracle",
        }
    }
}

/// How the MPC variants are run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcSettings {
    /// Horizon (stages).
    pub horizon: usize,
    /// Shooting interval = control period (s).
    pub dt: f64,
    /// RTI or full SQP per period.
    pub mode: SolveMode,
    /// QP back end.
    pub qp: QpBackend,
    /// Where the regressions of the adaptive controller take the acceleration from.
    pub acceleration: Acceleration,
    /// The cost on the controller model's states and inputs.
    pub cost: MpcCost,
    /// The adaptive MPC's estimator.
    pub estimator: Estimator,
    /// Whether the adaptive MPC starts from a training run's identification.
    pub ampc_start: AmpcStart,
    /// The vehicle's real limits as constraints of every MPC (`--constraints`): one row per
    /// thruster (its thrust within −39.9…51.5 N) and a soft depth band 0.5–1.5 m around the
    /// figure's 1 m (docs/constraints.md); the ±40 N box stays.
    pub constraints: bool,
    /// Cylinders every MPC keeps clear of through the model's clearance rows (`--obstacles`).
    pub obstacles: Option<Obstacles>,
}

/// How the adaptive MPC's identification starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AmpcStart {
    /// From what the paper's 40 s training run identified in the same scenario (the paper
    /// trains "before executing other trajectory tracking tasks", Section IV).
    Trained,
    /// From `Θ₀ = 0` at the start of the run.
    Cold,
}

/// The acceleration regressor of eq. 21.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Acceleration {
    /// The model's acceleration at the observer's estimate (`AccelerationSource::Model`): exact
    /// with ground truth; with noisy sensors the noise of ŵ enters both sides of the regression
    /// and biases the added mass towards +m.
    Model,
    /// A filtered difference of the estimated velocity (0.3 s first-order filter,
    /// `AccelerationSource::FilteredDifference`): independent of ŵ, robust to sensor noise.
    Filtered,
}

impl Acceleration {
    /// Time constant of the filtered difference (s).
    pub const FILTER_TIME_CONSTANT: f64 = 0.3;

    /// The identifier's source for the period `dt`.
    pub fn source(self, dt: f64) -> AccelerationSource {
        match self {
            Acceleration::Model => AccelerationSource::Model,
            Acceleration::Filtered => AccelerationSource::FilteredDifference {
                dt,
                time_constant: Self::FILTER_TIME_CONSTANT,
            },
        }
    }
}

impl Default for MpcSettings {
    /// Table II: its cost (`R` on the paper's inputs), N = 60 and dt = 0.05 s; RTI, Riccati,
    /// the model's acceleration.
    fn default() -> Self {
        Self {
            horizon: TABLE_II_HORIZON,
            dt: TABLE_II_DT,
            mode: SolveMode::Rti,
            qp: QpBackend::Riccati,
            acceleration: Acceleration::Model,
            cost: table_ii_cost(InputUnits::Paper),
            estimator: Estimator::RlsVff,
            ampc_start: AmpcStart::Trained,
            constraints: false,
            obstacles: None,
        }
    }
}

/// The solver of `settings`: its horizon, interval, QP back end and cost.
pub fn solver(settings: &MpcSettings) -> Result<Solver, SimError> {
    let config = SolverConfig::new(settings.horizon, settings.dt).with_qp(settings.qp);
    let mut s = Solver::new(config).map_err(config_error)?;
    settings.cost.apply(&mut s).map_err(config_error)?;
    if settings.constraints {
        let mut rows =
            oc_bluerov2::constraints::thruster_limits(&oc_bluerov2::Allocator::bluerov2(), None);
        let depth = oc_runtime::qp::SlackPenalty::new(100.0, 1000.0);
        rows.push(oc_bluerov2::constraints::depth_band(0.5, 1.5, depth));
        s.set_constraints(oc_runtime::sqp::ConstraintSet::Path, &rows)
            .map_err(config_error)?;
    }
    if let Some(o) = &settings.obstacles {
        o.apply(&mut s, &prior(settings)).map_err(config_error)?;
    }
    Ok(s)
}

fn config_error(e: impl std::fmt::Display) -> SimError {
    SimError::Config(e.to_string())
}

/// What the observer's process model keeps of the hydrodynamics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObserverModel {
    /// The rigid body only (hydrodynamic slots zeroed): `ŵ` is the whole hydrodynamic force
    /// plus the disturbance, the observation eq. 21 regresses (adaptive MPC, identification).
    RigidBody,
    /// The prior hydrodynamics kept: `ŵ` is what the prior model misses, the quantity the MPC +
    /// EAOB adds to that same prior (zeroing them there would count the damping twice).
    Prior,
}

/// Innovation gate of the experiments' observer (`d²`, see [`observer`]).
pub const OBSERVER_GATE: f64 = 1e5;

/// The observer: every state measured, the groups' external-force slots as disturbance states.
pub fn observer(dt: f64, model: ObserverModel) -> Result<Observer, SimError> {
    let groups = identification_groups::<Model, NX, NU, NP>().map_err(config_error)?;
    let mut cfg: EaobConfig<NX, NP, 4, NX> =
        observer_config_for_groups::<Model, NX, NU, NP, 4, 4>(dt, &groups).map_err(config_error)?;
    if model == ObserverModel::Prior {
        cfg.zeroed = [false; NP];
    }
    cfg.r = SMatrix::identity() * 1e-6;
    cfg.q_state = [1e-4; NX];
    cfg.q_disturbance = [50.0, 50.0, 50.0, 1.0];
    // R and Q above are a tuning, not the sensors' statistics: the normalised innovation of
    // this observer is far above χ²(12) in ordinary runs (measured on the lemniscate: median 24,
    // max 164 without sensor noise; median 506, max 3000 with `--noise`; max 4000 with
    // `--noise --current --periodic 5`; ≈ 2e4 throughout with `--disturbance 1000`, where a
    // gate of 1e4 rejected the transient and the training observer then diverged at 2.4 s),
    // so the χ² gate of 33 would reject most measurements. The gate sits five times above all
    // of those, where it rejects absurd samples (a DVL glitch of 1e10 m/s has d² ≈ 1e23, one of
    // 1000 m/s ≈ 3e11) and most angle glitches, which wrap into (−π, π]: a glitch of 1000 rad
    // is one of 0.97 rad, d² ≈ 1e5. An earlier gate of 1e8 let those through: `oc sim faults`,
    // scenario `outliers`, measured 5 of 20 glitches accepted and the adaptive MPC at 0.898 m
    // against 0.0358 m with 1e5 (2 accepted); the other runs above are unchanged by it.
    cfg.gate = OBSERVER_GATE;
    Observer::new(cfg).map_err(config_error)
}

/// One identifier per DOF group with RLS `settings`, `Θ₀ = 0` and `P₀ = p0 I`, the acceleration
/// from `source`.
pub fn identifiers(
    settings: RlsSettings,
    p0: f64,
    source: AccelerationSource,
) -> Result<[Identifier<4>; 4], SimError> {
    let groups = identification_groups::<Model, NX, NU, NP>().map_err(config_error)?;
    let mut out = Vec::with_capacity(4);
    for g in groups {
        let rls = Rls::<4>::with_initial(settings, SVector::zeros(), SMatrix::identity() * p0)
            .map_err(config_error)?;
        out.push(Identifier::new(g, rls, source).map_err(config_error)?);
    }
    out.try_into()
        .map_err(|_| SimError::Config("four identification groups".into()))
}

/// The estimators of the experiments.
// The variants are the CLI's and the logs' names (`rls_ff`, `rls_vff`, …).
#[allow(clippy::enum_variant_names)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[value(rename_all = "snake_case")]
#[serde(rename_all = "snake_case")]
pub enum Estimator {
    /// RLS-FF, the paper's baseline: constant `λ = 0.98`, `Θ₀ = 0`, `P₀ = I/λ` (eq. 28).
    RlsFf,
    /// RLS-VFF with the paper's settings (`VffSettings::default`): `n = 10`, `d = 50`,
    /// `γ = 0.8`, `Δλ = 0.01` both ways, `λ ∈ [0.5, 1]`, `λ₀ = 0.98`, `Θ₀ = 0`, `P₀ = I/λ₀`.
    RlsVff,
    /// RLS-VFF made robust to noisy prediction errors: the paper's windows with `γ = 3`,
    /// `Δλ` up 0.01 / down 0.1, `λ ≤ 0.999` (`VffSettings::noise_robust`), a variance floor of
    /// [`VFF_VARIANCE_FLOOR`], and `P₀ = 10³ I`.
    RlsVffRobust,
}

/// Forgetting factor of RLS-FF (the paper's).
pub const FF_LAMBDA: f64 = 0.98;

/// Prediction-error variance (N², N² m²) below which the robust F test sees nothing: errors of
/// 0.1 N RMS are the level of the model's own mismatch, not a change of the parameters.
pub const VFF_VARIANCE_FLOOR: f64 = 1e-2;

impl Estimator {
    /// Every estimator, in the order of tables.
    pub const ALL: [Estimator; 3] = [Estimator::RlsFf, Estimator::RlsVff, Estimator::RlsVffRobust];

    /// The name used in options, files and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Estimator::RlsFf => "rls_ff",
            Estimator::RlsVff => "rls_vff",
            Estimator::RlsVffRobust => "rls_vff_robust",
        }
    }

    /// A label for figures.
    pub fn label(self) -> &'static str {
        match self {
            Estimator::RlsFf => "RLS-FF (λ = 0.98)",
            Estimator::RlsVff => "RLS-VFF (paper)",
            Estimator::RlsVffRobust => "RLS-VFF (robust)",
        }
    }

    /// The RLS settings and the initial covariance scale `P₀ = p0 I`.
    pub fn settings(self) -> (RlsSettings, f64) {
        match self {
            Estimator::RlsFf => (RlsSettings::constant(FF_LAMBDA), 1.0 / FF_LAMBDA),
            Estimator::RlsVff => {
                let vff = VffSettings::default();
                (RlsSettings::variable(vff), 1.0 / vff.lambda_initial)
            }
            Estimator::RlsVffRobust => (
                RlsSettings::variable(VffSettings {
                    variance_floor: VFF_VARIANCE_FLOOR,
                    ..VffSettings::noise_robust()
                }),
                1e3,
            ),
        }
    }

    /// One identifier per DOF group with these settings.
    pub fn identifiers(self, source: AccelerationSource) -> Result<[Identifier<4>; 4], SimError> {
        let (settings, p0) = self.settings();
        identifiers(settings, p0, source)
    }
}

/// Total inertia the identification may give a DOF, `(lowest, highest)` as multiples of the
/// controller model's rigid-body mass (yaw: inertia): an added mass of the wrong sign only as large
/// as an error of the model's weighed mass (10 %), and at most ten times the rigid body's.
pub const INERTIA_RANGE: (f64, f64) = (0.9, 10.0);

/// Speed (m/s, rad/s) that every DOF must reach with its input bound: no damping term alone may
/// take more than the whole input there.
pub const REACHABLE_SPEED: f64 = 0.5;

/// Physically possible range of each slot, from the controller model and physics alone (not from
/// the plant's truth). Per DOF with rigid-body inertia `m` (the model's mass, or its yaw inertia)
/// and input bound `τ_max` (40 N, 10 N m):
///
/// - added mass `X_u̇`: the modelled inertia `m − X_u̇` lies in [`INERTIA_RANGE`] `× m`, so
///   `X_u̇ ∈ [−9 m, 0.1 m]`; the slot also absorbs the error of the model's own mass, hence the
///   small positive margin (the plant's effective sway value is +0.24 kg: it has no sway added
///   mass and is 0.24 kg lighter than the model);
/// - damping `X_u`, `X_u|u|`: never of the wrong sign (`≤ 0`), and no term alone larger than
///   the input bound at [`REACHABLE_SPEED`]: `X_u ≥ −τ_max / 0.5`, `X_u|u| ≥ −τ_max / 0.25`;
/// - external force or moment: within the input bound (a larger one could not be held anyway).
pub fn slot_limits() -> SlotLimits<NP> {
    let bound = Model::CONTROL_UPPER;
    let rigid = [
        oc_bluerov2::bluerov2::M,
        oc_bluerov2::bluerov2::M,
        oc_bluerov2::bluerov2::M,
        oc_bluerov2::bluerov2::IZ,
    ];
    let (lo, hi) = INERTIA_RANGE;
    let mut lower = [0.0; NP];
    let mut upper = [0.0; NP];
    for g in 0..4 {
        let (m, t) = (rigid[g], bound[g]);
        let v = REACHABLE_SPEED;
        let slots = [
            (m - hi * m, m - lo * m),
            (-t / v, 0.0),
            (-t / (v * v), 0.0),
            (-t, t),
        ];
        for (j, (l, u)) in slots.into_iter().enumerate() {
            (lower[4 * g + j], upper[4 * g + j]) = (l, u);
        }
    }
    // The obstacle slots describe the scene: not identified, not limited.
    lower[oc_bluerov2::IDENTIFIED_SLOTS..].fill(f64::NEG_INFINITY);
    upper[oc_bluerov2::IDENTIFIED_SLOTS..].fill(f64::INFINITY);
    SlotLimits { lower, upper }
}

/// The prior: the controller model's defaults, with the scene's obstacles in their slots.
pub fn prior(settings: &MpcSettings) -> SVector<f64, NP> {
    let mut p = SVector::from_column_slice(&Model::PARAM_DEFAULTS);
    if let Some(o) = &settings.obstacles {
        o.write_slots(&mut p);
    }
    p
}

/// What an adaptive controller wrote into the slots, per period.
#[derive(Debug, Clone, Default)]
pub struct EstimateLog {
    /// Slots written into the solver.
    pub params: Vec<[f64; NP]>,
    /// Forgetting factor of each group (surge, sway, heave, yaw).
    pub lambda: Vec<[f64; 4]>,
    /// Measurements the observer accepted and rejected (its innovation gate), at the end.
    pub observer: Option<oc_runtime::estimation::EaobStats>,
    /// Samples each group's RLS accepted and rejected (its sample gate), at the end.
    pub rls: Option<[oc_runtime::estimation::RlsStats; 4]>,
}

/// What the report reads from a controller after its run.
#[derive(Debug, Clone, Default)]
pub struct Records {
    /// How often each solver status occurred (MPC variants).
    pub status_counts: BTreeMap<String, usize>,
    /// Slots and λ (adaptive variants).
    pub estimates: EstimateLog,
    /// Failed solves and what was applied instead (MPC variants).
    pub fallbacks: Option<FallbackStats>,
    /// Estimator failures and what the controller lost (adaptive variants).
    pub degradations: Vec<DegradationEvent>,
    /// The largest soft violation a solve planned (`SolveStats::soft_violation`; 0: none).
    pub max_soft_violation: f64,
}

/// The status names counted (`SqpStatus::name`), and `error` for a solver call that returned
/// an error: a fixed table, so that counting never allocates.
const STATUS_NAMES: [&str; 13] = [
    "unsolved",
    "converged",
    "acceptable",
    "rti_step",
    "max_iterations",
    "time_limit",
    "qp_failure",
    "qp_rejected",
    "hessian_not_convex",
    "infeasible",
    "line_search_failed",
    "non_finite_iterate",
    "error",
];

/// A window of time `[start, start + duration)` in which the controller's solver gets no time:
/// every solve ends before it starts, with `SqpStatus::TimeLimit` (a stalled computer; the
/// forced failure of the fallback's tests and of `--solver-outage`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SolverOutage {
    /// Start (s).
    pub start: f64,
    /// Length (s).
    pub duration: f64,
}

impl SolverOutage {
    fn contains(&self, t: f64) -> bool {
        t + 1e-9 >= self.start && t + 1e-9 < self.start + self.duration
    }
}

/// An MPC variant of the experiments in the closed loop: the BlueROV2's MPC
/// ([`oc_bluerov2::MpcController`]) with what the experiments add to it (module docs).
pub struct MpcController {
    kind: Kind,
    settings: MpcSettings,
    mpc: oc_bluerov2::MpcController,
    /// The force disturbance the oracle is told about.
    oracle: Option<Disturbance>,
    /// The payload the oracle is told about.
    oracle_payload: Option<oc_bluerov2::Payload>,
    status_counts: [usize; STATUS_NAMES.len()],
    /// The largest soft violation a solve planned so far.
    max_soft_violation: f64,
    estimates: EstimateLog,
    outage: Option<SolverOutage>,
    /// Periods run.
    periods: usize,
}

impl MpcController {
    /// The controller `kind` (not `Pid`); `disturbance` is what the oracle knows (its constant
    /// and periodic force; a Gauss–Markov current stays unknown to it).
    pub fn new(
        kind: Kind,
        settings: MpcSettings,
        disturbance: &DisturbanceConfig,
        duration: f64,
    ) -> Result<Self, SimError> {
        Self::with_identifiers(kind, settings, disturbance, duration, None)
    }

    /// As [`MpcController::new`]; the adaptive MPC starts from `trained` identifiers (what a
    /// training run identified, [`super::training::train`]) instead of fresh ones.
    pub fn with_identifiers(
        kind: Kind,
        settings: MpcSettings,
        disturbance: &DisturbanceConfig,
        duration: f64,
        trained: Option<[Identifier<4>; 4]>,
    ) -> Result<Self, SimError> {
        let solver = solver(&settings)?;
        let mpc = match kind {
            k if k.is_pid() => return Err(SimError::Config("a PID is not an MPC".into())),
            Kind::Mpc | Kind::Oracle => {
                oc_bluerov2::MpcController::standard(kind.name(), solver, settings.mode)
            }
            _ => {
                let injection = if kind == Kind::Ampc {
                    Injection::Identified
                } else {
                    Injection::DisturbanceOnly
                };
                let limits = slot_limits();
                let model = if kind == Kind::Ampc {
                    ObserverModel::RigidBody
                } else {
                    ObserverModel::Prior
                };
                let ids = match trained {
                    Some(mut ids) if kind == Kind::Ampc => {
                        ids.iter_mut().for_each(Identifier::restart);
                        ids
                    }
                    _ => settings
                        .estimator
                        .identifiers(settings.acceleration.source(settings.dt))?,
                };
                let a = Ampc::new(
                    observer(settings.dt, model)?,
                    ids,
                    solver,
                    prior(&settings),
                    limits,
                    injection,
                    settings.mode,
                )
                .map_err(config_error)?;
                oc_bluerov2::MpcController::adaptive(kind.name(), a)
            }
        };
        // Reserved for the run's periods up to an hour; longer runs grow the log as they go.
        let periods = ((duration / settings.dt).ceil() as usize + 1)
            .min(oc_bluerov2::SimLog::INITIAL_CAPACITY);
        let estimates = if mpc.adaptive_mpc().is_some() {
            EstimateLog {
                params: Vec::with_capacity(periods),
                lambda: Vec::with_capacity(periods),
                observer: None,
                rls: None,
            }
        } else {
            EstimateLog::default()
        };
        Ok(Self {
            kind,
            settings,
            mpc,
            oracle: match kind {
                Kind::Oracle => Some(Disturbance::new(*disturbance)?),
                _ => None,
            },
            oracle_payload: None,
            status_counts: [0; STATUS_NAMES.len()],
            max_soft_violation: 0.0,
            estimates,
            outage: None,
            periods: 0,
        })
    }

    /// The controller's solver gets no time in `outage` (a forced failure).
    pub fn with_solver_outage(mut self, outage: Option<SolverOutage>) -> Self {
        self.outage = outage;
        self
    }

    /// The adaptive MPC's training run failed with `error` (`None`: it did not): the controller
    /// starts untrained, as `--ampc-start cold` does, and reports that as a degradation
    /// (`training`) rather than ending the experiment.
    pub fn with_training_failure(mut self, error: Option<String>) -> Self {
        if let (Kind::Ampc, Some(e)) = (self.kind, error) {
            self.mpc
                .note_start_without("training", format!("training run: {e}"));
        }
        self
    }

    /// The oracle is also told about `payload` (the plant's truth includes it from its time).
    pub fn with_payload(mut self, payload: Option<oc_bluerov2::Payload>) -> Self {
        self.oracle_payload = payload;
        self
    }

    /// Fault injection for tests: at the next period the adaptive controller's observer
    /// (`Degradation::Observer`) or an identifier (`Degradation::Identification`) fails.
    #[cfg(test)]
    pub fn fail_estimator_once(&mut self, which: Degradation) {
        if let Some(a) = self.mpc.adaptive_mpc_mut() {
            a.fail_estimator_once(which);
        }
    }

    /// The solver's controls for the coming periods (its plan, shifted to the next period).
    #[cfg(test)]
    pub fn planned(&self) -> Vec<[f64; 4]> {
        self.mpc
            .solver()
            .controls()
            .iter()
            .map(|u| [u[0], u[1], u[2], u[3]])
            .collect()
    }

    /// The fallbacks so far.
    #[cfg(test)]
    pub fn fallbacks(&self) -> &FallbackStats {
        self.mpc.fallbacks()
    }

    /// The degradations so far.
    #[cfg(test)]
    pub fn degradations(&self) -> &[DegradationEvent] {
        self.mpc.degradations()
    }

    fn count(&mut self, name: &str) {
        if let Some(i) = STATUS_NAMES.iter().position(|n| *n == name) {
            self.status_counts[i] += 1;
        }
    }

    /// One period: the vehicle's MPC from the measurement `z`, or with none (a dropout) from
    /// its prediction (`x_held`: the held sample), with the oracle's truth in the slots and the
    /// solver outage; its status and estimates recorded.
    fn period(
        &mut self,
        t: f64,
        z: Option<&[f64; 12]>,
        x_held: &[f64; 12],
        reference: &dyn Trajectory,
    ) -> Result<ControlOutput, SimError> {
        // The oracle's slots: the plant's truth at the current attitude, at the time asked for.
        let (payload, obstacles) = (self.oracle_payload, self.settings.obstacles);
        let truth = self.oracle.as_ref().map(|d| {
            move |t: f64| {
                let on = payload.filter(|p| p.active(t));
                let mut p = truth::slots_with_payload(x_held, &d.force_ned(t), on.as_ref());
                if let Some(o) = &obstacles {
                    o.write_slots(&mut p);
                }
                p
            }
        });
        let options = PeriodOptions {
            skip_solve: self.outage.is_some_and(|o| o.contains(t)),
            known_slots: truth
                .as_ref()
                .map(|f| f as &dyn Fn(f64) -> SVector<f64, NP>),
        };
        let period = self.mpc.period(t, z, x_held, reference, options);
        self.periods += 1;
        if let Some(a) = self.mpc.adaptive_mpc() {
            if let Some(step) = &period.adaptive {
                self.estimates.params.push(step.params.into());
                self.estimates
                    .lambda
                    .push(core::array::from_fn(|g| a.identifiers()[g].rls().lambda()));
                self.estimates.observer = Some(*a.observer().stats());
                self.estimates.rls =
                    Some(core::array::from_fn(|g| *a.identifiers()[g].rls().stats()));
            }
            // A period whose solver call failed logged no estimate: the last one holds (one
            // row per period, as the closed loop's log).
            if self.estimates.params.len() < self.periods {
                let p = self
                    .estimates
                    .params
                    .last()
                    .copied()
                    .unwrap_or(Model::PARAM_DEFAULTS);
                let l = self.estimates.lambda.last().copied().unwrap_or([1.0; 4]);
                self.estimates.params.push(p);
                self.estimates.lambda.push(l);
            }
        }
        let status = match &period.solve {
            Ok(stats) => {
                if let Some(v) = stats.soft_violation {
                    self.max_soft_violation = self.max_soft_violation.max(v.amount);
                }
                stats.status.name()
            }
            Err(_) => "error",
        };
        self.count(status);
        Ok(period.output)
    }
}

impl super::ControllerBox for MpcController {
    /// The status counts, the estimate log, the fallbacks and the degradations, handed over
    /// (the counts are left as they are, the logs empty).
    fn take_records(&mut self) -> Records {
        Records {
            status_counts: STATUS_NAMES
                .iter()
                .zip(self.status_counts)
                .filter(|(_, c)| *c > 0)
                .map(|(n, c)| (n.to_string(), c))
                .collect(),
            estimates: std::mem::take(&mut self.estimates),
            fallbacks: Some(*self.mpc.fallbacks()),
            degradations: self.mpc.take_degradations(),
            max_soft_violation: self.max_soft_violation,
        }
    }

    fn mpc_settings(&self) -> Option<&MpcSettings> {
        Some(&self.settings)
    }
}

impl Controller for MpcController {
    fn name(&self) -> &str {
        self.kind.name()
    }

    fn control(
        &mut self,
        t: f64,
        x_meas: &[f64; 12],
        reference: &dyn Trajectory,
    ) -> Result<ControlOutput, SimError> {
        self.period(t, Some(x_meas), x_meas, reference)
    }

    /// No new measurement: the observer only predicts; the MPCs without one start from their
    /// own prediction.
    fn control_without_measurement(
        &mut self,
        t: f64,
        x_held: &[f64; 12],
        reference: &dyn Trajectory,
    ) -> Result<ControlOutput, SimError> {
        self.period(t, None, x_held, reference)
    }

    fn applied(&mut self, wrench: &[f64; 4]) {
        self.mpc.applied(wrench);
    }
}
