//! # oc-bluerov2
//!
//! The BlueROV2 beyond its two models: the pieces that hold the vehicle's names and sizes, kept
//! out of the vehicle-independent `oc-runtime` and out of the model registry `generated`, so
//! that a program that only wants a solver pulls none of them (nor `rand`). The two
//! models are re-exported: [`bluerov2`] (the controller's model, `models/bluerov2.rs`) and
//! [`bluerov2_plant`] (the simulated vehicle, `models/bluerov2_plant.rs`).
//!
//! - [`identification`]: the four identification groups of the paper (surge, sway, heave, yaw)
//!   by the slot names of `models/bluerov2.rs`;
//! - [`thrusters`]: six T200 thrusters — allocation matrix, asymmetric limits, first-order lag —
//!   and the allocator from a commanded body wrench to thrusts within the limits (also what a
//!   controller embedding the BlueROV2 solver needs to drive the real vehicle);
//! - [`disturbance`]: constant and periodic inertial-frame forces and a Gauss–Markov ocean
//!   current, given to the plant in the body frame;
//! - [`sensors`]: noisy (or ideal) measurements of pose and velocity at their own rates;
//! - [`faults`]: sensor outliers and dropouts, a failed thruster, a force step, a payload;
//! - [`plant`]: the simulated vehicle (`M: Dynamics<12, 6, 9>`, [`bluerov2_plant`]) integrated
//!   by RK4 at a fine internal step, with thrusters and disturbances;
//! - [`controller`]: the [`Controller`] trait every controller of the loop implements (the
//!   wrench of the four commanded DOF `[X, Y, Z, N]`); [`pid`]: the paper's PID baseline;
//! - [`mod@reference`]: the lemniscate and the 40 s training trajectory;
//! - [`closed_loop`]: runs a controller against the plant and logs and scores the run;
//! - [`mpc`]: the standard and the adaptive MPC of the BlueROV2 as a [`Controller`], with the
//!   fallback of a failed solve ([`fallback`]: the shifted plan, then zero thrust), the cold
//!   restart after it and the prediction without a measurement — what a Rust program driving
//!   the vehicle needs around the generated solver.
//!
//! State vector and frames everywhere: `[x, y, z, phi, theta, psi, u, v, w, p, q, r]`, NED / FRD
//! (`docs/conventions.md`). Everything is seeded and deterministic. The error type and the
//! frames' kinematics are vehicle independent: [`oc_runtime::sim`].
#![deny(missing_docs)]

/// The controller's model of the BlueROV2 (`models/bluerov2.rs`, expanded in `generated`).
pub use generated::bluerov2;
/// The simulated BlueROV2 (`models/bluerov2_plant.rs`, expanded in `generated`).
pub use generated::bluerov2_plant;

pub mod closed_loop;
pub mod constraints;
pub mod controller;
pub mod disturbance;
pub mod fallback;
pub mod faults;
pub mod identification;
pub mod mpc;
pub mod pid;
pub mod plant;
pub mod reference;
pub mod sensors;
pub mod thrusters;

pub use closed_loop::{run, ClosedLoopConfig, Metrics, SimLog, SimRun};
pub use controller::{ControlOutput, Controller};
pub use disturbance::{Disturbance, DisturbanceConfig, GaussMarkovCurrent, PeriodicForce};
pub use fallback::{FallbackStats, SAFE_WRENCH};
pub use faults::{
    Dropout, FaultySensors, ForceStep, OutlierBurst, Payload, SensorFault, SensorFaults,
    ThrusterFailure,
};
pub use identification::{identification_groups, GROUP_NAMES, IDENTIFIED_SLOTS};
pub use mpc::{MpcController, MpcPeriod, PeriodOptions};
pub use oc_runtime::sim::SimError;
pub use pid::{Pid, PidConfig};
pub use plant::{Plant, PlantConfig, PLANT_NP, PLANT_NU, PLANT_NX};
pub use reference::{Lemniscate, ReferencePoint, TrainingTrajectory, Trajectory};
pub use sensors::{SensorConfig, Sensors};
pub use thrusters::{Allocation, AllocationMode, Allocator, ThrusterConfig, Thrusters};

// The submodules' helpers from the runtime (`super::…`).
use oc_runtime::sim::{check_finite, ned_to_body, rotation, wrap_angle};

/// Number of thrusters of the standard BlueROV2.
pub const N_THRUSTERS: usize = 6;
