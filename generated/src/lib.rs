//! # generated
//!
//! Every model of `models/` expanded by `#[oc::model]`. Each module holds the model's named
//! structs (`State`, `Control`, `Params`, …), its dimension constants, and a zero-sized `Model`
//! type implementing `oc::model::{Dynamics, LeastSquares}`, from which the runtime builds
//! RK4, the exact Jacobians and the solvers.
//!
//! This crate is the model registry and nothing else: what a vehicle needs beyond its models
//! (the BlueROV2's thrusters, plant, controllers, …) is a crate of its own that depends on this
//! one (`oc-bluerov2`), so that a program that only wants a solver pulls no simulator.
//!
//! ```
//! use generated::bluerov2::{Control, Model, Params, State, NX};
//! let x = State::from_array([0.0; NX]);
//! let u = Control { fx: 10.0, fy: 0.0, fz: 0.0, mz: 0.0 };
//! let lin = Model::linearise(&x, &u, &Params::DEFAULTS, 0.05);
//! assert!(lin.x_next[6] > 0.0); // surge speeds up
//! assert!(lin.b[(6, 0)] > 0.0);
//! ```
#![deny(missing_docs)]

// Every model of `models/`, `MODEL_NAMES`, `with_model!`, `for_each_model!` and
// `call_for_each_model!`, written by `build.rs`: a model is added by adding its file.
include!(concat!(env!("OUT_DIR"), "/models.rs"));
