//! The paper's Section IV experiments on the simulated plant: the controllers of the comparison
//! ([`controllers`]) and their costs ([`cost`]: Table II, the bench problem), the plant's truth in the controller's slots ([`truth`]), the lemniscate
//! ([`lemniscate`]) and the identification run ([`training`]), their logs ([`logs`]) and
//! figures ([`figures`], drawn by [`plots`]).
//!
//! The plant is `oc_bluerov2::bluerov2_plant` (uuv_simulator's BlueROV2, six thrusters with lag and
//! limits, RK4 at 1 kHz); the controllers use `oc_bluerov2::bluerov2` with the Wu 2018 prior, so
//! standard MPC has a real model mismatch.

pub mod controllers;
pub mod cost;
pub mod faults;
pub mod figures;
pub mod lemniscate;
pub mod logs;
pub mod plots;
pub mod training;
pub mod truth;

#[cfg(test)]
mod fault_tests;
#[cfg(test)]
mod tests;

use std::collections::BTreeMap;
use std::time::Instant;

use oc_bluerov2::bluerov2_plant;
use oc_bluerov2::{
    run, ClosedLoopConfig, Controller, DisturbanceConfig, GaussMarkovCurrent, PeriodicForce, Pid,
    PidConfig, Plant, PlantConfig, SensorConfig, SimError, SimRun, ThrusterConfig, Trajectory,
};

use controllers::{EstimateLog, Kind, MpcController, MpcSettings, Records};
use oc_bluerov2::mpc::DegradationEvent;
use oc_bluerov2::FallbackStats;

/// The plant model.
pub type PlantModel = bluerov2_plant::Model;

/// What every experiment is run with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scenario {
    /// Constant force along each of NED x, y, z (N).
    pub disturbance: f64,
    /// Amplitude of a periodic force along each of NED x, y, z (N; 0 for none): period
    /// [`PERIODIC_PERIOD`], phases 0, 2π/3, 4π/3.
    pub periodic: f64,
    /// A Gauss–Markov ocean current (`GaussMarkovCurrent::default()`, seeded by `seed`).
    pub current: bool,
    /// Noisy sensors (`SensorConfig::realistic`) instead of ground truth.
    pub noise: bool,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// The MPC variants' settings.
    pub mpc: MpcSettings,
    /// Duration (s); `None`: the trajectory's.
    pub duration: Option<f64>,
    /// Faults during the run ([`faults`]; none in a training run).
    pub faults: faults::Faults,
}

/// Period of the periodic disturbance force (s).
pub const PERIODIC_PERIOD: f64 = 10.0;

impl Scenario {
    /// The disturbances of the plant.
    pub fn disturbance_config(&self) -> DisturbanceConfig {
        let third = 2.0 * core::f64::consts::PI / 3.0;
        DisturbanceConfig {
            periodic: (self.periodic != 0.0).then_some(PeriodicForce {
                amplitude: [self.periodic; 3],
                omega: 2.0 * core::f64::consts::PI / PERIODIC_PERIOD,
                phase: [0.0, third, 2.0 * third],
            }),
            current: self.current.then(GaussMarkovCurrent::default),
            step: self.faults.step,
            seed: self.seed,
            ..DisturbanceConfig::constant(self.disturbance)
        }
    }

    /// The plant's configuration: 20 Hz control, 1 kHz RK4, the standard BlueROV2 thrusters.
    pub fn plant_config(&self) -> PlantConfig {
        PlantConfig {
            control_dt: self.mpc.dt,
            disturbance: self.disturbance_config(),
            thrusters: ThrusterConfig::bluerov2(),
            thruster_failure: self.faults.thruster,
            payload: self.faults.payload,
            ..PlantConfig::default()
        }
    }

    /// The closed loop's configuration.
    pub fn loop_config(&self) -> ClosedLoopConfig {
        ClosedLoopConfig {
            duration: self.duration,
            sensors: if self.noise {
                SensorConfig::realistic(self.seed)
            } else {
                SensorConfig::ideal()
            },
            sensor_faults: self.faults.sensor_faults(self.seed),
            ..ClosedLoopConfig::default()
        }
    }

    /// What the summaries record of the scenario.
    pub fn setup(&self) -> Setup {
        Setup {
            disturbance_n: self.disturbance,
            periodic_n: self.periodic,
            current: self.current,
            noise: self.noise,
            seed: self.seed,
            acceleration: self.mpc.acceleration,
            faults: self.faults,
            obstacles: self.mpc.obstacles,
        }
    }

    /// The run's duration for `reference` (s).
    pub fn duration_for(&self, reference: &dyn Trajectory) -> f64 {
        self.duration.unwrap_or_else(|| reference.duration())
    }
}

/// What a summary records of the scenario (flattened into it).
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Setup {
    /// Constant force along each of NED x, y, z (N).
    pub disturbance_n: f64,
    /// Amplitude of the periodic force along each of NED x, y, z (N).
    pub periodic_n: f64,
    /// Gauss–Markov current on.
    pub current: bool,
    /// Sensor noise on.
    pub noise: bool,
    /// Seed of the noise and the current.
    pub seed: u64,
    /// The identification's acceleration regressor (`model`, `filtered`).
    pub acceleration: controllers::Acceleration,
    /// The faults of the run (absent: none).
    #[serde(skip_serializing_if = "faults_none")]
    pub faults: faults::Faults,
    /// The obstacles the MPCs keep clear of (absent: none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub obstacles: Option<oc_bluerov2::constraints::Obstacles>,
}

fn faults_none(f: &faults::Faults) -> bool {
    !f.any()
}

/// A number for a header or title: as written for ordinary magnitudes (`10`, `0.25`), in
/// exponent form outside `[1e-3, 1e6)` (`1e300`, not 301 digits).
pub fn short(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-3..1e6).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

impl Setup {
    /// One line for tables and progress: "10 N along NED x, y, z + 5 N periodic".
    pub fn describe(&self) -> String {
        let mut s = format!("{} N along NED x, y, z", short(self.disturbance_n));
        if self.periodic_n != 0.0 {
            s += &format!(" + {} N periodic", short(self.periodic_n));
        }
        if self.current {
            s += " + current";
        }
        if self.noise {
            s += &format!(", noisy sensors (seed {})", self.seed);
        }
        if self.faults.any() {
            s += &format!("; faults: {}", self.faults.describe());
        }
        if let Some(o) = &self.obstacles {
            let kind = if o.hard { "hard" } else { "soft" };
            s += &format!("; 2 obstacles ({kind} clearance {} m)", short(o.margin));
        }
        s
    }
}

/// One controller's run.
pub struct ControllerRun {
    /// Which controller.
    pub kind: Kind,
    /// Log and metrics.
    pub run: SimRun,
    /// Solver statuses (MPC variants).
    pub status_counts: BTreeMap<String, usize>,
    /// Slots and λ (adaptive variants).
    pub estimates: EstimateLog,
    /// Failed solves and what was applied instead (MPC variants).
    pub fallbacks: Option<FallbackStats>,
    /// Estimator failures (adaptive variants).
    pub degradations: Vec<DegradationEvent>,
    /// Wall time of the run (s).
    pub wall_s: f64,
    /// The largest soft violation a solve planned (MPC variants; 0: none).
    pub max_soft_violation: f64,
    /// The settings the controller was built with (MPC variants).
    pub settings: Option<MpcSettings>,
}

/// Closed-loop bandwidth of the tuned PID (rad/s): 2.5 times below the thrusters' lag pole
/// `1/T` = 5 rad/s, so that the lag the design ignores costs little phase.
pub const PID_TUNED_BANDWIDTH: f64 = 2.0;

/// The tuned PID: Table III's structure (body-frame errors, derivative on the velocity error,
/// conditional integration, ±40 N / ±10 N m) with gains from pole placement on the prior model
/// of each DOF, `(m − X_u̇) ë = τ + X_u ė` (the controller model's mass or yaw inertia and the
/// Wu 2018 prior's added mass and linear damping): all three closed-loop poles at
/// −[`PID_TUNED_BANDWIDTH`] ([`PidConfig::pole_placement`]).
pub fn tuned_pid_config(dt: f64) -> PidConfig {
    use oc_bluerov2::bluerov2::{Model, IZ, M};
    use oc_runtime::model::Dynamics;
    let p = &Model::PARAM_DEFAULTS;
    let inertia = [M - p[0], M - p[4], M - p[8], IZ - p[12]];
    let damping = [-p[1], -p[5], -p[9], -p[13]];
    PidConfig::pole_placement(
        &inertia,
        &damping,
        PID_TUNED_BANDWIDTH,
        PidConfig::default().output_limit,
        dt,
    )
}

/// Builds controller `kind` for `scenario` following `reference`.
pub fn build(
    kind: Kind,
    scenario: &Scenario,
    reference: &dyn Trajectory,
) -> Result<Box<dyn ControllerBox>, SimError> {
    Ok(match kind {
        Kind::Pid => Box::new(Pid::new(PidConfig {
            dt: scenario.mpc.dt,
            ..PidConfig::default()
        })?),
        Kind::PidTuned => Box::new(Pid::new(tuned_pid_config(scenario.mpc.dt))?),
        _ => {
            let training = (kind == Kind::Ampc
                && scenario.mpc.ampc_start == controllers::AmpcStart::Trained)
                .then(|| {
                    training::train(scenario, scenario.mpc.estimator).map_err(|e| e.to_string())
                });
            let (trained, failed) = training::split(training);
            Box::new(
                MpcController::with_identifiers(
                    kind,
                    scenario.mpc,
                    &scenario.plant_config().disturbance,
                    scenario.duration_for(reference),
                    trained,
                )?
                .with_training_failure(failed)
                .with_solver_outage(scenario.faults.solver_outage)
                .with_payload(scenario.faults.payload),
            )
        }
    })
}

/// A controller of the experiments, with what the report reads from it afterwards.
pub trait ControllerBox: Controller {
    /// Solver statuses and estimates (empty for the PID).
    fn take_records(&mut self) -> Records {
        Records::default()
    }

    /// The settings an MPC variant was built with (`None` for the PID).
    fn mpc_settings(&self) -> Option<&MpcSettings> {
        None
    }
}

impl ControllerBox for Pid {}

/// Runs `controller` on a fresh plant starting on `reference`.
pub fn run_controller(
    kind: Kind,
    controller: &mut dyn ControllerBox,
    scenario: &Scenario,
    reference: &dyn Trajectory,
) -> Result<ControllerRun, SimError> {
    let mut plant = Plant::<PlantModel>::new(scenario.plant_config(), &reference.initial_state())?;
    let start = Instant::now();
    let run = run(controller, &mut plant, reference, &scenario.loop_config())?;
    let wall_s = start.elapsed().as_secs_f64();
    let records = controller.take_records();
    Ok(ControllerRun {
        kind,
        run,
        status_counts: records.status_counts,
        estimates: records.estimates,
        fallbacks: records.fallbacks,
        degradations: records.degradations,
        wall_s,
        max_soft_violation: records.max_soft_violation,
        settings: controller.mpc_settings().copied(),
    })
}

/// `rti` or `sqp`.
pub fn solve_mode_name(mode: oc_runtime::adaptive::SolveMode) -> &'static str {
    match mode {
        oc_runtime::adaptive::SolveMode::Rti => "rti",
        oc_runtime::adaptive::SolveMode::Sqp => "sqp",
    }
}
