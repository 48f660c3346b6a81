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

// The C ABI, with the feature `capi` only: a crate that does not ask compiles none of it.
/// The C ABI of a model (the crate `oc-capi`; feature `capi`): the `#[repr(C)]` types, the
/// handle behind the C functions, and the header writer (`capi::common_header`).
#[cfg(feature = "capi")]
pub use oc_capi as capi;
/// `oc::c_api!(name, path::to::model)`: the model's `extern "C"` functions `oc_<name>_…` in a
/// module `name`, with its C header `name::header()` (feature `capi`; the macro of `oc-capi`).
#[cfg(feature = "capi")]
pub use oc_capi::c_api;
