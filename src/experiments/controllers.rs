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
//! A failed solve does not end the run: the controller applies the shifted previous plan, then
//! the safe input ([`super::fallback`]), and counts it; the next period starts its solver from a
//! cold start at the current state. Without a measurement (a dropout) an
//! MPC starts from its own prediction. A failed estimator degrades the adaptive
//! MPC and MPC + EAOB to what is left (`oc_runtime::adaptive`, "Degraded operation"), recorded
//! with its time ([`DegradationEvent`]).

use std::collections::BTreeMap;
use std::time::Instant;

use nalgebra::{SMatrix, SVector};
use oc_bluerov2::bluerov2::{Model, Solver, NP, NU, NX, NY, NYN};
use oc_bluerov2::identification_groups;
use oc_bluerov2::{
    ControlOutput, Controller, Disturbance, DisturbanceConfig, SimError, Trajectory,
};
use oc_runtime::adaptive::{AdaptiveMpc, Degradation, Injection, SlotLimits, SolveMode};
use oc_runtime::estimation::{
    observer_config_for_groups, AccelerationSource, Eaob, EaobConfig, Identifier, Rls, RlsSettings,
    VffSettings,
};
use oc_runtime::integrator::rk4_step;
use oc_runtime::model::Dynamics;
use oc_runtime::qp::QpBackend;
use oc_runtime::sqp::{SolveStats, SolverConfig, SqpStatus};
use serde::Serialize;

use super::cost::{table_ii_cost, InputUnits, MpcCost, TABLE_II_DT, TABLE_II_HORIZON};
use super::fallback::{Fallback, FallbackStats};
use super::truth;

/// The adaptive controller's type: observer on `[x; w]` (4 disturbance states, all 12 states
/// measured), four groups of four slots.
pub type Ampc = AdaptiveMpc<Model, NX, NU, NP, NY, NYN, 4, 16, NX, 4>;
/// The observer of the adaptive controller and of the training run.
pub type Observer = Eaob<Model, NX, NU, NP, 4, 16, NX>;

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
        }
    }
}

/// The solver of `settings`: its horizon, interval, QP back end and cost.
pub fn solver(settings: &MpcSettings) -> Result<Solver, SimError> {
    let config = SolverConfig::new(settings.horizon, settings.dt).with_qp(settings.qp);
    let mut s = Solver::new(config).map_err(config_error)?;
    settings.cost.apply(&mut s).map_err(config_error)?;
    Ok(s)
}

fn config_error(e: impl std::fmt::Display) -> SimError {
    SimError::Config(e.to_string())
}

/// A failure of controller `name` at time `t` of a run (a solver's or an estimator's error):
/// [`SimError::Controller`], never a configuration error.
fn runtime_error(name: &str, t: f64, e: impl std::fmt::Display) -> SimError {
    SimError::Controller {
        name: name.to_string(),
        t,
        message: e.to_string(),
    }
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
    SlotLimits { lower, upper }
}

/// The prior: the controller model's defaults.
pub fn prior() -> SVector<f64, NP> {
    SVector::from_column_slice(&Model::PARAM_DEFAULTS)
}

/// What the thrusters deliver, as the estimators see it: the thrusters follow their commands
/// with a first-order lag `T` (the T200's 0.2 s, a data-sheet value every user knows), which
/// acts on the wrench as on each thrust because `τ = B t` is linear. Over one period with the
/// command `c` held, the delivered wrench is `c + (τ₀ − c) e^{−s/T}`; its mean,
/// `c + (τ₀ − c) (T/dt)(1 − e^{−dt/T})`, is the input the observer and the regressions use —
/// the command itself would put the lag into the disturbance, correlated with the acceleration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeliveredWrench {
    decay: f64,
    mean_factor: f64,
    tau: [f64; 4],
}

impl DeliveredWrench {
    /// For lag `time_constant` (s; 0: none) and period `dt` (s), thrusters at rest.
    pub fn new(time_constant: f64, dt: f64) -> Self {
        let (decay, mean_factor) = if time_constant > 0.0 {
            let d = (-dt / time_constant).exp();
            (d, time_constant / dt * (1.0 - d))
        } else {
            (0.0, 0.0)
        };
        Self {
            decay,
            mean_factor,
            tau: [0.0; 4],
        }
    }

    /// The mean wrench over the period that starts now with command `cmd`; advances the lag.
    pub fn apply(&mut self, cmd: &[f64; 4]) -> [f64; 4] {
        let mean = core::array::from_fn(|i| cmd[i] + (self.tau[i] - cmd[i]) * self.mean_factor);
        self.tau = core::array::from_fn(|i| cmd[i] + (self.tau[i] - cmd[i]) * self.decay);
        mean
    }
}

enum Engine {
    Plain(Box<Solver>),
    Adaptive(Box<Ampc>),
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

/// An estimator's failure that degraded a controller (`oc_runtime::adaptive::Degradation`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DegradationEvent {
    /// What the controller runs without from then on (`identification`: MPC + EAOB;
    /// `observer`: standard MPC).
    pub lost: &'static str,
    /// When (s).
    pub t: f64,
    /// The estimator's error.
    pub error: String,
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
}

/// The status names counted (`SqpStatus::name`), and `error` for a solver call that returned
/// an error: a fixed table, so that counting never allocates.
const STATUS_NAMES: [&str; 9] = [
    "converged",
    "acceptable",
    "rti_step",
    "max_iterations",
    "time_limit",
    "qp_failure",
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

/// An MPC variant in the closed loop.
pub struct MpcController {
    kind: Kind,
    settings: MpcSettings,
    engine: Engine,
    /// The force disturbance the oracle is told about.
    oracle: Option<Disturbance>,
    /// The payload the oracle is told about.
    oracle_payload: Option<oc_bluerov2::Payload>,
    started: bool,
    delivered: DeliveredWrench,
    status_counts: [usize; STATUS_NAMES.len()],
    estimates: EstimateLog,
    y_ref: SVector<f64, NY>,
    fallback: Fallback<NU>,
    outage: Option<SolverOutage>,
    degradation: Degradation,
    degradations: Vec<DegradationEvent>,
    /// Periods run.
    periods: usize,
    /// The last period's solve failed: start this one from scratch (module docs).
    restart: bool,
    /// The initial state of the last period and the wrench delivered in it (the standard
    /// MPC's prediction without a measurement starts from them).
    x_last: SVector<f64, NX>,
    u_applied: SVector<f64, NU>,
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
        let engine = match kind {
            k if k.is_pid() => return Err(SimError::Config("a PID is not an MPC".into())),
            Kind::Mpc | Kind::Oracle => Engine::Plain(Box::new(solver)),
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
                    prior(),
                    limits,
                    injection,
                    settings.mode,
                )
                .map_err(config_error)?;
                Engine::Adaptive(Box::new(a))
            }
        };
        // Reserved for the run's periods up to an hour; longer runs grow the log as they go.
        let periods = ((duration / settings.dt).ceil() as usize + 1)
            .min(oc_bluerov2::SimLog::INITIAL_CAPACITY);
        let estimates = if matches!(engine, Engine::Adaptive(_)) {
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
            engine,
            oracle: match kind {
                Kind::Oracle => Some(Disturbance::new(*disturbance)?),
                _ => None,
            },
            oracle_payload: None,
            started: false,
            delivered: DeliveredWrench::new(
                oc_bluerov2::ThrusterConfig::bluerov2().time_constant,
                settings.dt,
            ),
            status_counts: [0; STATUS_NAMES.len()],
            estimates,
            y_ref: SVector::zeros(),
            fallback: Fallback::new(settings.horizon),
            outage: None,
            degradation: Degradation::None,
            degradations: Vec::with_capacity(2),
            periods: 0,
            restart: false,
            x_last: SVector::zeros(),
            u_applied: SVector::zeros(),
        })
    }

    /// The controller's solver gets no time in `outage` (a forced failure).
    pub fn with_solver_outage(mut self, outage: Option<SolverOutage>) -> Self {
        self.outage = outage;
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
        if let Engine::Adaptive(a) = &mut self.engine {
            a.fail_estimator_once(which);
        }
    }

    /// The solver's controls for the coming periods (its plan, shifted to the next period).
    #[cfg(test)]
    pub fn planned(&self) -> Vec<[f64; 4]> {
        let s = match &self.engine {
            Engine::Plain(s) => s.as_ref(),
            Engine::Adaptive(a) => a.solver(),
        };
        s.controls()
            .iter()
            .map(|u| [u[0], u[1], u[2], u[3]])
            .collect()
    }

    /// The fallbacks so far.
    #[cfg(test)]
    pub fn fallbacks(&self) -> &FallbackStats {
        self.fallback.stats()
    }

    /// The degradations so far.
    #[cfg(test)]
    pub fn degradations(&self) -> &[DegradationEvent] {
        &self.degradations
    }

    fn set_references(
        name: &'static str,
        solver: &mut Solver,
        y_ref: &mut SVector<f64, NY>,
        t: f64,
        reference: &dyn Trajectory,
    ) -> Result<(), SimError> {
        let n = solver.horizon();
        let dt = solver.dt();
        for k in 0..=n {
            let x = reference.sample(t + k as f64 * dt).state();
            y_ref.fixed_rows_mut::<12>(0).copy_from_slice(&x);
            let r = if k < n {
                solver.set_reference(k, y_ref)
            } else {
                solver.set_terminal_reference(&y_ref.fixed_rows::<12>(0).into_owned())
            };
            r.map_err(|e| runtime_error(name, t, e))?;
        }
        Ok(())
    }

    fn count(&mut self, name: &str) {
        if let Some(i) = STATUS_NAMES.iter().position(|n| *n == name) {
            self.status_counts[i] += 1;
        }
    }

    /// One period: the solve (or the fallback) from the measurement `z`, or with none (a
    /// dropout) from the held sample `x_held`.
    fn period(
        &mut self,
        t: f64,
        z: Option<&[f64; 12]>,
        x_held: &[f64; 12],
        reference: &dyn Trajectory,
    ) -> Result<ControlOutput, SimError> {
        let start = Instant::now();
        let skip = self.outage.is_some_and(|o| o.contains(t));
        let solved = self.solve(t, z, x_held, reference, skip);
        self.started = true;
        self.periods += 1;
        self.restart = !matches!(solved, Ok((_, Some(_))));
        // A period whose solver call failed logged no estimate: the last one holds (one row per
        // period, as the closed loop's log).
        if matches!(self.engine, Engine::Adaptive(_)) && self.estimates.params.len() < self.periods
        {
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
        let (status, u) = match solved {
            Ok((stats, u)) => (stats.status.name(), u),
            Err(_) => ("error", None),
        };
        self.count(status);
        let wrench = match u {
            Some(u) => u,
            None => self.fallback.fall_back(),
        };
        Ok(ControlOutput {
            wrench,
            solve_ms: Some(start.elapsed().as_secs_f64() * 1e3),
            solver_failed: u.is_none(),
        })
    }

    /// The solve of one period: its statistics and, if it is usable (a usable status and a
    /// finite control), its first control; the plan of a usable solve is kept for the fallback.
    /// `skip`: the solve gets no time.
    fn solve(
        &mut self,
        t: f64,
        z: Option<&[f64; 12]>,
        x_held: &[f64; 12],
        reference: &dyn Trajectory,
        skip: bool,
    ) -> Result<(SolveStats, Option<[f64; 4]>), SimError> {
        let dt = self.settings.dt;
        // After a failed solve the solver's guess may be what made it fail (a plan from an
        // absurd sample, with velocities whose damping overflows): the next solve starts from a
        // cold start at the current state — in RTI one iteration from there, as cheap as any
        // other period (a full SQP each time would take seconds per period when the solves
        // keep failing, e.g. under a force the thrusters cannot hold).
        let restart = self.restart && !skip && self.started;
        let first = !self.started;
        let rti = self.settings.mode == SolveMode::Rti;
        let mut y_ref = self.y_ref;
        let name = self.kind.name();
        // Failures from here on happen while running: reported with the time and the
        // controller, not as configuration.
        let fail = |e: &dyn std::fmt::Display| runtime_error(name, t, e);
        let payload = self.oracle_payload;
        let (stats, usable) = match &mut self.engine {
            Engine::Plain(s) => {
                // Without a measurement the MPC starts from its own prediction (its model with
                // the slots of the last period, from the last initial state with the delivered
                // wrench), not from the held, outdated sample.
                let x = match z {
                    Some(z) => SVector::<f64, NX>::from_column_slice(z),
                    None if self.started => {
                        let p = *s.ocp().params(0);
                        let x = rk4_step::<Model, NX, NU, NP>(
                            &self.x_last,
                            &self.u_applied,
                            &p,
                            dt,
                            Model::SUBSTEPS.max(1),
                        );
                        if x.iter().all(|v| v.is_finite()) {
                            x
                        } else {
                            self.x_last
                        }
                    }
                    None => SVector::<f64, NX>::from_column_slice(x_held),
                };
                self.x_last = x;
                // The oracle's slots: the truth now before a solve from scratch; in RTI, the truth
                // of the next period (at the current attitude) goes into the preparation below.
                let truth_at = |d: &Disturbance, t: f64| {
                    let on = payload.filter(|p| p.active(t));
                    truth::slots_with_payload(x_held, &d.force_ned(t), on.as_ref())
                };
                if first || !rti {
                    if let Some(d) = &self.oracle {
                        s.set_params_all(&truth_at(d, t)).map_err(|e| fail(&e))?;
                    }
                    Self::set_references(name, s, &mut y_ref, t, reference)?;
                }
                if restart {
                    s.set_x0(&x).map_err(|e| fail(&e))?;
                    s.cold_start();
                }
                let stats = if skip {
                    let mut st = *s.stats();
                    st.status = SqpStatus::TimeLimit;
                    st
                } else if first || !rti {
                    s.set_x0(&x).map_err(|e| fail(&e))?;
                    s.solve()
                } else {
                    s.feedback(&x).map_err(|e| fail(&e))?
                };
                let usable = usable(&stats, s.first_control());
                if usable.is_some() {
                    self.fallback.accept(&s.controls()[1..]);
                }
                s.shift();
                if rti {
                    if let Some(d) = &self.oracle {
                        s.set_params_all(&truth_at(d, t + dt))
                            .map_err(|e| fail(&e))?;
                    }
                    Self::set_references(name, s, &mut y_ref, t + dt, reference)?;
                    s.prepare();
                }
                (stats, usable)
            }
            Engine::Adaptive(a) => {
                let x = SVector::<f64, NX>::from_column_slice(x_held);
                if first || !rti {
                    Self::set_references(name, a.solver_mut(), &mut y_ref, t, reference)?;
                }
                if restart {
                    // From the estimate of the last period (the measurement may be absurd).
                    let seed = if a.degradation() < Degradation::Observer {
                        a.observer().state()
                    } else {
                        x
                    };
                    let s = a.solver_mut();
                    s.set_x0(&seed).map_err(|e| fail(&e))?;
                    s.cold_start();
                } else if first {
                    // A converged plan to start from, as for the other MPCs.
                    a.initialise(&x).map_err(|e| fail(&e))?;
                    a.solver_mut().solve();
                }
                if skip {
                    a.skip_next_solve();
                }
                let zv = z.map(|z| SVector::<f64, NX>::from_column_slice(z));
                let step = match a.step(zv.as_ref()) {
                    // A non-finite sample is rejected unchanged: the period goes on as a
                    // dropout (prediction only).
                    Err(oc_runtime::adaptive::AdaptiveError::Estimation(_)) => a.step(None),
                    r => r,
                }
                .map_err(|e| fail(&e))?;
                if step.degradation > self.degradation {
                    self.degradation = step.degradation;
                    self.degradations.push(DegradationEvent {
                        lost: step.degradation.name(),
                        t,
                        error: a.failure().map(|e| e.to_string()).unwrap_or_default(),
                    });
                }
                let usable = usable(&step.stats, &step.u);
                if usable.is_some() {
                    // The step has shifted the solver: its stages are the coming periods'.
                    let n = a.solver().horizon();
                    self.fallback.accept(&a.solver().controls()[..n - 1]);
                }
                if rti {
                    Self::set_references(name, a.solver_mut(), &mut y_ref, t + dt, reference)?;
                    a.prepare();
                }
                self.estimates.params.push(step.params.into());
                self.estimates
                    .lambda
                    .push(core::array::from_fn(|g| a.identifiers()[g].rls().lambda()));
                self.estimates.observer = Some(*a.observer().stats());
                self.estimates.rls =
                    Some(core::array::from_fn(|g| *a.identifiers()[g].rls().stats()));
                (step.stats, usable)
            }
        };
        self.y_ref = y_ref;
        Ok((stats, usable))
    }
}

/// The first control of a solve if the solve can be used: a usable status and finite numbers.
fn usable(stats: &SolveStats, u: &SVector<f64, NU>) -> Option<[f64; 4]> {
    (stats.status.is_usable() && u.iter().all(|v| v.is_finite())).then(|| [u[0], u[1], u[2], u[3]])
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
            fallbacks: Some(*self.fallback.stats()),
            degradations: std::mem::take(&mut self.degradations),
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

    /// No new measurement: the observer only predicts; the MPCs without one start from the
    /// held sample.
    fn control_without_measurement(
        &mut self,
        t: f64,
        x_held: &[f64; 12],
        reference: &dyn Trajectory,
    ) -> Result<ControlOutput, SimError> {
        self.period(t, None, x_held, reference)
    }

    fn applied(&mut self, wrench: &[f64; 4]) {
        let mean = SVector::from_column_slice(&self.delivered.apply(wrench));
        self.u_applied = mean;
        if let Engine::Adaptive(a) = &mut self.engine {
            // The allocator's wrench is finite (it checked the command).
            let _ = a.set_applied(&mean);
        }
    }
}
