// The crate documentation is the repository's README: its "Writing a model" program is this
// crate's doc-test, so the README's code compiles (and runs) as shown.
#![doc = include_str!("../../README.md")]
#![deny(missing_docs)]

// The facade: the runtime's modules (`model`, `integrator`, `qp`, `sqp`, `estimation`,
// `adaptive`, …), `Scalar`, and the `nalgebra` and `num_dual` the generated code uses.
pub use oc_runtime::*;

/// The model attribute, `#[oc::model]` (documented in full in `oc-macros`): on a module, it
/// generates the model's named structs' conversions, dimension constants, names, bounds and
/// defaults, the `Model` type with `rk4` and `linearise`, and the `Solver` alias. The expansion
/// names this crate as `::oc`; `#[oc::model(crate = "…")]` names it otherwise.
pub use oc_macros::model;
