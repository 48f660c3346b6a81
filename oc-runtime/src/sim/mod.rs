//! Closed-loop simulation: a realistic plant, the controllers' common interface, references and
//! the loop that runs them and measures the result.
//!
//! - [`thrusters`]: six T200 thrusters — allocation matrix, asymmetric limits, first-order lag —
//!   and the allocator from a commanded body wrench to thrusts within the limits;
//! - [`disturbance`]: constant and periodic inertial-frame forces and a Gauss–Markov ocean
//!   current, given to the plant in the body frame;
//! - [`sensors`]: noisy (or ideal) measurements of pose and velocity at their own rates;
//! - [`faults`]: sensor outliers and dropouts, a failed thruster, a force step, a payload;
//! - [`plant`]: a 6-DOF plant model (`M: Dynamics<12, 6, 9>`, e.g. `generated::bluerov2_plant`)
//!   integrated by RK4 at a fine internal step, with thrusters and disturbances;
//! - [`controller`]: the [`Controller`] trait every controller of the loop implements;
//!   [`pid`]: the paper's PID baseline;
//! - [`mod@reference`]: the lemniscate and the 40 s training trajectory;
//! - [`closed_loop`]: runs a controller against the plant and logs and scores the run.
//!
//! State vector and frames everywhere: `[x, y, z, phi, theta, psi, u, v, w, p, q, r]`, NED / FRD
//! (`docs/conventions.md`). Everything is seeded and deterministic.

pub mod closed_loop;
pub mod controller;
pub mod disturbance;
pub mod faults;
pub mod pid;
pub mod plant;
pub mod reference;
pub mod sensors;
pub mod thrusters;

pub use closed_loop::{run, ClosedLoopConfig, Metrics, SimLog, SimRun};
pub use controller::{ControlOutput, Controller};
pub use disturbance::{Disturbance, DisturbanceConfig, GaussMarkovCurrent, PeriodicForce};
pub use faults::{
    Dropout, FaultySensors, ForceStep, OutlierBurst, Payload, SensorFault, SensorFaults,
    ThrusterFailure,
};
pub use pid::{Pid, PidConfig};
pub use plant::{Plant, PlantConfig, PLANT_NP, PLANT_NU, PLANT_NX};
pub use reference::{Lemniscate, ReferencePoint, TrainingTrajectory, Trajectory};
pub use sensors::{SensorConfig, Sensors};
pub use thrusters::{Allocation, AllocationMode, Allocator, ThrusterConfig, Thrusters};

/// Number of thrusters of the standard BlueROV2.
pub const N_THRUSTERS: usize = 6;

/// Errors of the simulator.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A configuration value is out of range.
    #[error("invalid configuration: {0}")]
    Config(String),
    /// A NaN or infinity in an input.
    #[error("non-finite value in {what} at index {index}")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Component index.
        index: usize,
    },
    /// The plant state became non-finite (the integration diverged).
    #[error("the plant state became non-finite at t = {t} s")]
    Diverged {
        /// Simulation time (s).
        t: f64,
    },
    /// A controller failed.
    #[error("controller {name} failed at t = {t} s: {message}")]
    Controller {
        /// The controller's name.
        name: String,
        /// Simulation time (s).
        t: f64,
        /// What went wrong.
        message: String,
    },
}

/// The rotation `R_zyx(phi, theta, psi)` from the body frame (FRD) to NED, row major.
pub fn rotation(phi: f64, theta: f64, psi: f64) -> [[f64; 3]; 3] {
    let (sphi, cphi) = phi.sin_cos();
    let (sth, cth) = theta.sin_cos();
    let (spsi, cpsi) = psi.sin_cos();
    [
        [
            cpsi * cth,
            cpsi * sth * sphi - spsi * cphi,
            cpsi * sth * cphi + spsi * sphi,
        ],
        [
            spsi * cth,
            spsi * sth * sphi + cpsi * cphi,
            spsi * sth * cphi - cpsi * sphi,
        ],
        [-sth, cth * sphi, cth * cphi],
    ]
}

/// `Rᵀ a`: a NED vector in the body frame.
pub fn ned_to_body(r: &[[f64; 3]; 3], a: &[f64; 3]) -> [f64; 3] {
    core::array::from_fn(|j| r[0][j] * a[0] + r[1][j] * a[1] + r[2][j] * a[2])
}

/// `R a`: a body-frame vector in NED.
pub fn body_to_ned(r: &[[f64; 3]; 3], a: &[f64; 3]) -> [f64; 3] {
    core::array::from_fn(|i| r[i][0] * a[0] + r[i][1] * a[1] + r[i][2] * a[2])
}

/// `a` wrapped into `(−π, π]`.
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = 2.0 * core::f64::consts::PI;
    let w = a - two_pi * (a / two_pi).round();
    if w <= -core::f64::consts::PI {
        w + two_pi
    } else {
        w
    }
}

pub(crate) fn check_finite(what: &'static str, v: &[f64]) -> Result<(), SimError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(SimError::NonFinite { what, index }),
        None => Ok(()),
    }
}
