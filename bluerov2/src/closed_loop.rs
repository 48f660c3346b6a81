//! The closed loop: a controller against the plant for a given time, logged and scored.
//!
//! Per control period `k` (time `t_k = k · control_dt`): the sensors measure the true state, the
//! controller returns a wrench `[X, Y, Z, N]`, the allocator turns it into thrust commands
//! within the limits (the wrench actually commanded is reported back to the controller), and the
//! plant advances one period. Sensor faults ([`super::faults`]) act between the sensors and the
//! controller: an outlier corrupts the sample, a dropout hands the controller the last sample
//! through [`Controller::control_without_measurement`]. A thruster failure the allocator knows
//! switches to an allocator without that thruster from the failure's time. The log holds, per period, the true and measured state, the
//! reference, the commanded and allocated wrench, the thrust commands and actual thrusts, the
//! disturbance, the solve time and the sensor fault; every `Vec` is reserved before the loop.
//!
//! Metrics (over the logged samples `t_0 … t_{K−1}`): position RMSE `√(mean ‖p − p_ref‖²)` (3-D),
//! yaw RMSE of the wrapped yaw error, maximum position error, solve-time median / p99 / max
//! (nearest rank) when the controller reports them, solver failures and saturated periods.

use oc_runtime::model::Dynamics;

use super::controller::Controller;
use super::faults::{FaultySensors, SensorFaults};
use super::plant::{Plant, PLANT_NP, PLANT_NU, PLANT_NX};
use super::reference::{ReferencePoint, Trajectory};
use super::sensors::{SensorConfig, Sensors};
use super::thrusters::{AllocationMode, Allocator};
use super::{check_finite, wrap_angle, SimError, N_THRUSTERS};

/// Settings of a closed-loop run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosedLoopConfig {
    /// Duration of the run (s); `None`: the reference's duration.
    pub duration: Option<f64>,
    /// Which DOF the allocator reproduces.
    pub allocation: AllocationMode,
    /// The sensors.
    pub sensors: SensorConfig,
    /// Outliers and dropouts between the sensors and the controller.
    pub sensor_faults: SensorFaults,
}

impl Default for ClosedLoopConfig {
    /// The reference's duration, five-DOF allocation (the controllers' four and zero roll),
    /// ideal sensors.
    fn default() -> Self {
        Self {
            duration: None,
            allocation: AllocationMode::Dof5,
            sensors: SensorConfig::ideal(),
            sensor_faults: SensorFaults::none(),
        }
    }
}

/// Time series of a run, one entry per control period.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SimLog {
    /// Time (s).
    pub t: Vec<f64>,
    /// True state.
    pub state: Vec<[f64; PLANT_NX]>,
    /// Measured state (what the controller saw).
    pub measured: Vec<[f64; PLANT_NX]>,
    /// Reference.
    pub reference: Vec<ReferencePoint>,
    /// Wrench `[X, Y, Z, N]` the controller commanded.
    pub wrench_cmd: Vec<[f64; 4]>,
    /// Body wrench `[X, Y, Z, K, M, N]` of the allocated thrust commands.
    pub wrench_alloc: Vec<[f64; 6]>,
    /// Thrust commands (N).
    pub thrust_cmd: Vec<[f64; N_THRUSTERS]>,
    /// Actual thrusts at the start of the period (N).
    pub thrust: Vec<[f64; N_THRUSTERS]>,
    /// Allocation scale factor (1: wrench reproduced, < 1: saturated).
    pub alloc_scale: Vec<f64>,
    /// Inertial disturbance force at the start of the period (N).
    pub disturbance_ned: Vec<[f64; 3]>,
    /// Ocean current in NED at the start of the period (m/s).
    pub current_ned: Vec<[f64; 3]>,
    /// Solve time (ms), NaN when the controller does not report one.
    pub solve_ms: Vec<f64>,
    /// Whether the controller's solver failed.
    pub solver_failed: Vec<bool>,
    /// The sensor fault of the period ([`super::SensorFault::code`]: 0 none, 1 outlier, 2
    /// dropout).
    pub sensor_fault: Vec<u8>,
}

impl SimLog {
    /// Bytes one control period adds to the log (its rows, without the vectors' slack).
    pub const BYTES_PER_PERIOD: usize = core::mem::size_of::<f64>() * 4
        + core::mem::size_of::<[f64; PLANT_NX]>() * 2
        + core::mem::size_of::<ReferencePoint>()
        + core::mem::size_of::<[f64; 4]>()
        + core::mem::size_of::<[f64; 6]>()
        + core::mem::size_of::<[f64; N_THRUSTERS]>() * 2
        + core::mem::size_of::<[f64; 3]>() * 2
        + core::mem::size_of::<bool>()
        + core::mem::size_of::<u8>();

    /// Periods reserved up front by [`run`] (one hour at 20 Hz); longer runs grow the log as
    /// they go, so a long `duration` costs memory only as it is simulated.
    pub const INITIAL_CAPACITY: usize = 72_000;

    /// An empty log with room for `n` periods.
    pub fn with_capacity(n: usize) -> Self {
        Self {
            t: Vec::with_capacity(n),
            state: Vec::with_capacity(n),
            measured: Vec::with_capacity(n),
            reference: Vec::with_capacity(n),
            wrench_cmd: Vec::with_capacity(n),
            wrench_alloc: Vec::with_capacity(n),
            thrust_cmd: Vec::with_capacity(n),
            thrust: Vec::with_capacity(n),
            alloc_scale: Vec::with_capacity(n),
            disturbance_ned: Vec::with_capacity(n),
            current_ned: Vec::with_capacity(n),
            solve_ms: Vec::with_capacity(n),
            solver_failed: Vec::with_capacity(n),
            sensor_fault: Vec::with_capacity(n),
        }
    }

    /// Number of logged periods.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether nothing was logged.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Position error `‖p − p_ref‖` of period `k` (m).
    pub fn position_error(&self, k: usize) -> f64 {
        let (x, r) = (&self.state[k], &self.reference[k].position);
        ((x[0] - r[0]).powi(2) + (x[1] - r[1]).powi(2) + (x[2] - r[2]).powi(2)).sqrt()
    }

    /// Wrapped yaw error `ψ − ψ_ref` of period `k` (rad).
    pub fn yaw_error(&self, k: usize) -> f64 {
        wrap_angle(self.state[k][5] - self.reference[k].psi)
    }
}

/// Scores of a run.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Metrics {
    /// Position RMSE (m).
    pub rmse_position_m: f64,
    /// Yaw RMSE (rad).
    pub rmse_yaw_rad: f64,
    /// Largest position error (m).
    pub max_position_error_m: f64,
    /// Median solve time (ms), if reported.
    pub solve_ms_median: Option<f64>,
    /// 99th percentile of the solve time (ms), if reported.
    pub solve_ms_p99: Option<f64>,
    /// Largest solve time (ms), if reported.
    pub solve_ms_max: Option<f64>,
    /// Periods in which the controller's solver failed.
    pub solver_failures: usize,
    /// Periods in which the allocator had to scale the wrench down.
    pub saturated_periods: usize,
}

impl Metrics {
    /// The metrics of the periods of `log` with `t >= from_t` (0 for the whole run).
    pub fn of(log: &SimLog, from_t: f64) -> Self {
        let idx: Vec<usize> = (0..log.len()).filter(|&k| log.t[k] >= from_t).collect();
        if idx.is_empty() {
            return Self::default();
        }
        let n = idx.len() as f64;
        let (mut se_p, mut se_y, mut max_p) = (0.0, 0.0, 0.0_f64);
        for &k in &idx {
            let e = log.position_error(k);
            se_p += e * e;
            se_y += log.yaw_error(k).powi(2);
            max_p = max_p.max(e);
        }
        let mut times: Vec<f64> = idx
            .iter()
            .map(|&k| log.solve_ms[k])
            .filter(|v| v.is_finite())
            .collect();
        times.sort_by(f64::total_cmp);
        let rank = |q: f64| -> Option<f64> {
            if times.is_empty() {
                None
            } else {
                let i = ((q * times.len() as f64).ceil() as usize).clamp(1, times.len()) - 1;
                Some(times[i])
            }
        };
        Self {
            rmse_position_m: (se_p / n).sqrt(),
            rmse_yaw_rad: (se_y / n).sqrt(),
            max_position_error_m: max_p,
            solve_ms_median: rank(0.5),
            solve_ms_p99: rank(0.99),
            solve_ms_max: times.last().copied(),
            solver_failures: idx.iter().filter(|&&k| log.solver_failed[k]).count(),
            saturated_periods: idx.iter().filter(|&&k| log.alloc_scale[k] < 1.0).count(),
        }
    }
}

/// The outcome of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct SimRun {
    /// The controller's name.
    pub controller: String,
    /// The reference's name.
    pub reference: String,
    /// Time series.
    pub log: SimLog,
    /// Scores of the whole run.
    pub metrics: Metrics,
}

/// Runs `controller` against `plant` (from its current state and time) following `reference`.
///
/// Stops at the first error of the controller, the allocator or the plant.
pub fn run<M>(
    controller: &mut dyn Controller,
    plant: &mut Plant<M>,
    reference: &dyn Trajectory,
    config: &ClosedLoopConfig,
) -> Result<SimRun, SimError>
where
    M: Dynamics<PLANT_NX, PLANT_NU, PLANT_NP>,
{
    let duration = config.duration.unwrap_or_else(|| reference.duration());
    if !(duration.is_finite() && duration >= 0.0) {
        return Err(SimError::Config("duration must be >= 0 and finite".into()));
    }
    let dt = plant.config().control_dt;
    let steps = (duration / dt).round() as usize;
    let allocator = Allocator::new(plant.config().thrusters, config.allocation)?;
    // The allocator that knows of a thruster failure, if it is told.
    let informed = match plant.config().thruster_failure {
        Some(f) if f.known => Some((
            f,
            Allocator::without_thruster(plant.config().thrusters, config.allocation, f.thruster)?,
        )),
        _ => None,
    };
    let mut sensors = Sensors::new(config.sensors)?;
    let mut faults = FaultySensors::new(config.sensor_faults)?;
    let mut log = SimLog::with_capacity(steps.min(SimLog::INITIAL_CAPACITY));
    for _ in 0..steps {
        let t = plant.time();
        let x = *plant.state();
        let (xm, fault) = faults.apply(t, &sensors.measure(t, &x));
        let out = if fault == super::SensorFault::Dropout {
            controller.control_without_measurement(t, &xm, reference)?
        } else {
            controller.control(t, &xm, reference)?
        };
        check_finite("controller wrench", &out.wrench).map_err(|e| SimError::Controller {
            name: controller.name().to_string(),
            t,
            message: e.to_string(),
        })?;
        let alloc = match &informed {
            Some((f, a)) if f.active(t) => a.allocate4(&out.wrench)?,
            _ => allocator.allocate4(&out.wrench)?,
        };
        let w = &alloc.wrench;
        controller.applied(&[w[0], w[1], w[2], w[5]]);

        log.t.push(t);
        log.state.push(x);
        log.measured.push(xm);
        log.reference.push(reference.sample(t));
        log.wrench_cmd.push(out.wrench);
        log.wrench_alloc.push(alloc.wrench);
        log.thrust_cmd.push(alloc.thrust);
        log.thrust.push(*plant.thrusters().thrust());
        log.alloc_scale.push(alloc.scale);
        log.disturbance_ned.push(plant.disturbance().force_ned(t));
        log.current_ned.push(plant.disturbance().current_ned());
        log.solve_ms.push(out.solve_ms.unwrap_or(f64::NAN));
        log.solver_failed.push(out.solver_failed);
        log.sensor_fault.push(fault.code());

        plant.step(&alloc.thrust)?;
    }
    let metrics = Metrics::of(&log, 0.0);
    Ok(SimRun {
        controller: controller.name().to_string(),
        reference: reference.name().to_string(),
        log,
        metrics,
    })
}
