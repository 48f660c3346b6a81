//! The MPC variants of the experiments behind the simulator's [`Controller`] interface, built on
//! `generated::bluerov2`:
//!
//! | name | prediction model | slots |
//! |---|---|---|
//! | `mpc` | the controller model with its prior (Wu 2018) | fixed |
//! | `ampc` | the same, adapted (Algorithm 1: EAOB + RLS-VFF per DOF) | identified, clamped |
//! | `mpc_eaob` | the prior, plus the EAOB's lumped disturbance (the authors' earlier method) | disturbance only |
//! | `oracle` | the plant's truth mapped into the slots ([`super::truth`]) | exact, every period |
//!
//! All share Table II's cost: `Q = diag(300, 300, 150, 10, 10, 150, 10, …)`,
//! `R = diag(0.01, 0.01, 0.01, 0.005)`, terminal weight `Q`, `dt = 0.05 s`; stage `k`'s
//! reference is the trajectory's state at `t + k dt` (pose and velocity feed-forward) and zero
//! wrench. The first period runs a full SQP from rest (every controller starts from a converged
//! plan); after that either one real-time iteration per period (default: feedback, shift, set the
//! next period's references and slots, prepare) or a full SQP warm started by the shift.

use std::collections::BTreeMap;
use std::time::Instant;

use generated::bluerov2::{Model, Solver, NP, NU, NX, NY, NYN};
use nalgebra::{SMatrix, SVector};
use oc_runtime::adaptive::{AdaptiveMpc, Injection, SlotLimits, SolveMode};
use oc_runtime::estimation::{
    bluerov2_groups, observer_config_for_groups, AccelerationSource, Eaob, EaobConfig, Identifier,
    Rls, RlsSettings, VffSettings,
};
use oc_runtime::model::Dynamics;
use oc_runtime::qp::QpBackend;
use oc_runtime::sim::{
    ControlOutput, Controller, Disturbance, DisturbanceConfig, SimError, Trajectory,
};
use oc_runtime::sqp::{SolveStats, SolverConfig, SqpError, SqpStatus};

use super::truth;

/// The adaptive controller's type: observer on `[x; w]` (4 disturbance states, all 12 states
/// measured), four groups of four slots.
pub type Ampc = AdaptiveMpc<Model, NX, NU, NP, NY, NYN, 4, 16, NX, 4>;
/// The observer of the adaptive controller and of the training run.
pub type Observer = Eaob<Model, NX, NU, NP, 4, 16, NX>;

/// State weights `Q` (Table II).
pub const Q: [f64; 12] = [
    300.0, 300.0, 150.0, 10.0, 10.0, 150.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0,
];
/// Input weights `R` (Table II).
pub const R: [f64; 4] = [0.01, 0.01, 0.01, 0.005];

/// The controllers of the experiments, by the names used in options and JSON.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, clap::ValueEnum)]
#[value(rename_all = "snake_case")]
pub enum Kind {
    /// The paper's PID (Table III), with anti-windup.
    Pid,
    /// Standard MPC: the prior model, no estimate.
    Mpc,
    /// Adaptive MPC: EAOB + RLS-VFF → the slots (Algorithm 1).
    Ampc,
    /// MPC + EAOB: only the observer's disturbance in the slots.
    MpcEaob,
    /// Oracle MPC: the plant's true parameters and disturbance in the slots.
    Oracle,
}

impl Kind {
    /// Every controller, in the order of tables.
    pub const ALL: [Kind; 5] = [
        Kind::Pid,
        Kind::Mpc,
        Kind::Ampc,
        Kind::MpcEaob,
        Kind::Oracle,
    ];

    /// The name used in options, files and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Pid => "pid",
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
    /// N = 20, dt = 0.05 s, RTI, Riccati, the model's acceleration.
    fn default() -> Self {
        Self {
            horizon: 20,
            dt: 0.05,
            mode: SolveMode::Rti,
            qp: QpBackend::Riccati,
            acceleration: Acceleration::Model,
        }
    }
}

/// Sets Table II's weights on `s`: `W = diag(Q, R)` on every stage, `W_N = Q`.
pub fn set_table2_weights(s: &mut Solver) -> Result<(), SqpError> {
    let mut w = SVector::<f64, NY>::zeros();
    w.fixed_rows_mut::<12>(0).copy_from_slice(&Q);
    w.fixed_rows_mut::<4>(12).copy_from_slice(&R);
    s.set_weight_all(&SMatrix::from_diagonal(&w))?;
    s.set_terminal_weight(&SMatrix::<f64, NYN, NYN>::from_diagonal(
        &SVector::from_column_slice(&Q),
    ))
}

/// The solver with Table II's weights.
pub fn solver(settings: &MpcSettings) -> Result<Solver, SimError> {
    let config = SolverConfig::new(settings.horizon, settings.dt).with_qp(settings.qp);
    let mut s = Solver::new(config).map_err(config_error)?;
    set_table2_weights(&mut s).map_err(config_error)?;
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

/// The observer: every state measured, the groups' external-force slots as disturbance states.
pub fn observer(dt: f64, model: ObserverModel) -> Result<Observer, SimError> {
    let groups = bluerov2_groups::<Model, NX, NU, NP>().map_err(config_error)?;
    let mut cfg: EaobConfig<NX, NP, 4, NX> =
        observer_config_for_groups::<Model, NX, NU, NP, 4, 4>(dt, &groups).map_err(config_error)?;
    if model == ObserverModel::Prior {
        cfg.zeroed = [false; NP];
    }
    cfg.r = SMatrix::identity() * 1e-6;
    cfg.q_state = [1e-4; NX];
    cfg.q_disturbance = [50.0, 50.0, 50.0, 1.0];
    Observer::new(cfg).map_err(config_error)
}

/// One identifier per DOF group with RLS `settings`, `Θ₀ = 0`, `P₀ = 10³ I`, the acceleration
/// from `source`.
pub fn identifiers(
    settings: RlsSettings,
    source: AccelerationSource,
) -> Result<[Identifier<4>; 4], SimError> {
    let groups = bluerov2_groups::<Model, NX, NU, NP>().map_err(config_error)?;
    let mut out = Vec::with_capacity(4);
    for g in groups {
        let rls = Rls::<4>::with_initial(settings, SVector::zeros(), SMatrix::identity() * 1e3)
            .map_err(config_error)?;
        out.push(Identifier::new(g, rls, source).map_err(config_error)?);
    }
    out.try_into()
        .map_err(|_| SimError::Config("four identification groups".into()))
}

/// Prediction-error variance (N², N² m²) below which the F test sees nothing: errors of
/// 0.1 N RMS are the level of the model's own mismatch, not a change of the parameters.
pub const VFF_VARIANCE_FLOOR: f64 = 1e-2;

/// The RLS-VFF settings of the adaptive controller and the training run: the paper's windows,
/// the noise-robust F test, and [`VFF_VARIANCE_FLOOR`].
pub fn vff_settings() -> RlsSettings {
    RlsSettings::variable(VffSettings {
        variance_floor: VFF_VARIANCE_FLOOR,
        ..VffSettings::noise_robust()
    })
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
}

/// An MPC variant in the closed loop.
pub struct MpcController {
    kind: Kind,
    settings: MpcSettings,
    engine: Engine,
    /// The force disturbance the oracle is told about.
    oracle: Option<Disturbance>,
    started: bool,
    delivered: DeliveredWrench,
    status_counts: BTreeMap<String, usize>,
    estimates: EstimateLog,
    y_ref: SVector<f64, NY>,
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
        let solver = solver(&settings)?;
        let engine = match kind {
            Kind::Pid => return Err(SimError::Config("the PID is not an MPC".into())),
            Kind::Mpc | Kind::Oracle => Engine::Plain(Box::new(solver)),
            Kind::Ampc | Kind::MpcEaob => {
                let injection = if kind == Kind::Ampc {
                    Injection::Identified
                } else {
                    Injection::DisturbanceOnly
                };
                let limits = SlotLimits::from_defaults(&Model::PARAM_DEFAULTS, 5.0, 50.0);
                let model = if kind == Kind::Ampc {
                    ObserverModel::RigidBody
                } else {
                    ObserverModel::Prior
                };
                let a = Ampc::new(
                    observer(settings.dt, model)?,
                    identifiers(vff_settings(), settings.acceleration.source(settings.dt))?,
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
        let periods = (duration / settings.dt).ceil() as usize + 1;
        let estimates = if matches!(engine, Engine::Adaptive(_)) {
            EstimateLog {
                params: Vec::with_capacity(periods),
                lambda: Vec::with_capacity(periods),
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
            started: false,
            delivered: DeliveredWrench::new(
                oc_runtime::sim::ThrusterConfig::bluerov2().time_constant,
                settings.dt,
            ),
            status_counts: BTreeMap::new(),
            estimates,
            y_ref: SVector::zeros(),
        })
    }

    fn set_references(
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
            r.map_err(config_error)?;
        }
        Ok(())
    }

    fn count(&mut self, stats: &SolveStats) {
        let name = status_name(stats.status);
        match self.status_counts.get_mut(name) {
            Some(c) => *c += 1,
            None => {
                self.status_counts.insert(name.to_string(), 1);
            }
        }
    }

    fn failure(&self, t: f64, e: impl std::fmt::Display) -> SimError {
        SimError::Controller {
            name: self.kind.name().to_string(),
            t,
            message: e.to_string(),
        }
    }
}

impl super::ControllerBox for MpcController {
    /// The status counts and the estimate log, handed over (they are left empty).
    fn take_records(&mut self) -> (BTreeMap<String, usize>, EstimateLog) {
        (
            std::mem::take(&mut self.status_counts),
            std::mem::take(&mut self.estimates),
        )
    }
}

/// A solver status as a snake-case name.
pub fn status_name(s: SqpStatus) -> &'static str {
    s.name()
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
        let start = Instant::now();
        let x = SVector::<f64, NX>::from_column_slice(x_meas);
        let dt = self.settings.dt;
        let first = !self.started;
        let rti = self.settings.mode == SolveMode::Rti;
        let mut y_ref = self.y_ref;
        let stats = match &mut self.engine {
            Engine::Plain(s) => {
                // The oracle's slots: the truth now before a solve from scratch; in RTI, the truth
                // of the next period (at the current attitude) goes into the preparation below.
                let truth_at = |d: &Disturbance, t: f64| truth::slots(x_meas, &d.force_ned(t));
                if first || !rti {
                    if let Some(d) = &self.oracle {
                        s.set_params_all(&truth_at(d, t)).map_err(config_error)?;
                    }
                    Self::set_references(s, &mut y_ref, t, reference)?;
                }
                let stats = if first || !rti {
                    s.set_x0(&x).map_err(config_error)?;
                    s.solve()
                } else {
                    s.feedback(&x).map_err(config_error)?
                };
                let u = *s.first_control();
                s.shift();
                if rti {
                    if let Some(d) = &self.oracle {
                        s.set_params_all(&truth_at(d, t + dt))
                            .map_err(config_error)?;
                    }
                    Self::set_references(s, &mut y_ref, t + dt, reference)?;
                    s.prepare();
                }
                (stats, u)
            }
            Engine::Adaptive(a) => {
                if first || !rti {
                    Self::set_references(a.solver_mut(), &mut y_ref, t, reference)?;
                }
                if first {
                    // A converged plan to start from, as for the other MPCs.
                    a.initialise(&x).map_err(config_error)?;
                    a.solver_mut().solve();
                }
                let step = a.step(Some(&x)).map_err(config_error)?;
                if rti {
                    Self::set_references(a.solver_mut(), &mut y_ref, t + dt, reference)?;
                    a.prepare();
                }
                self.estimates.params.push(step.params.into());
                self.estimates
                    .lambda
                    .push(core::array::from_fn(|g| a.identifiers()[g].rls().lambda()));
                (step.stats, step.u)
            }
        };
        self.y_ref = y_ref;
        self.started = true;
        let (stats, u) = stats;
        self.count(&stats);
        if u.iter().any(|v| !v.is_finite()) {
            return Err(self.failure(t, "the solver returned a non-finite control"));
        }
        Ok(ControlOutput {
            wrench: [u[0], u[1], u[2], u[3]],
            solve_ms: Some(start.elapsed().as_secs_f64() * 1e3),
            solver_failed: !stats.status.is_usable(),
        })
    }

    fn applied(&mut self, wrench: &[f64; 4]) {
        if let Engine::Adaptive(a) = &mut self.engine {
            let mean = self.delivered.apply(wrench);
            // The allocator's wrench is finite (it checked the command).
            let _ = a.set_applied(&SVector::from_column_slice(&mean));
        }
    }
}
