//! What oc knows about the BlueROV2 beyond its two models (`bluerov2`, the controller's model,
//! and `bluerov2_plant`, the simulated vehicle): the pieces `oc-runtime` keeps out because they
//! hold the vehicle's names and sizes.
//!
//! - [`identification`]: the four identification groups of the paper (surge, sway, heave, yaw)
//!   by the slot names of `models/bluerov2.rs`.

pub mod identification;

pub use identification::{identification_groups, GROUP_NAMES};
