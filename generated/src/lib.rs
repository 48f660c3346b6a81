//! # generated
//!
//! Every model of `models/` expanded by `#[oc::model]`. Each module holds the model's named
//! structs (`State`, `Control`, `Params`, …), its dimension constants, and a zero-sized `Model`
//! type implementing `oc::model::{Dynamics, LeastSquares}`, from which the runtime builds
//! RK4, the exact Jacobians and the solvers.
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

include!("../../models/bluerov2.rs");
include!("../../models/bluerov2_plant.rs");
include!("../../models/cart_pole.rs");

pub mod bluerov2_vehicle;

/// The file name (in `models/`) of every model expanded here.
pub const MODEL_FILES: [&str; 3] = ["bluerov2.rs", "bluerov2_plant.rs", "cart_pole.rs"];
