//! # oc-runtime
//!
//! Everything of oc that does not depend on a particular vehicle:
//!
//! - [`mod@model`]: the contract between the code `#[oc::model]` generates and the runtime — the
//!   [`Scalar`] trait the model is written against, and the [`model::Dynamics`] /
//!   [`model::LeastSquares`] traits a generated model implements;
//! - [`integrator`]: the RK4 map of a model and its exact Jacobians by forward-mode dual numbers;
//! - [`qp`]: the optimal-control-structured QP and its back ends (`riccati`, `clarabel`);
//! - [`sqp`]: the multiple-shooting SQP / SQP-RTI solver over a generated model;
//! - [`estimation`]: the EAOB observer, RLS-FF / RLS-VFF and identification groups;
//! - [`adaptive`]: Algorithm 1 — observer + identifiers + injection into the solver's slots;
//! - [`sim`]: what a closed-loop simulation of any vehicle shares (its error type, the NED / FRD
//!   kinematics); the BlueROV2's simulator is the crate `oc-bluerov2`.
//!
//! Conventions (frames, signs, units) are in `docs/conventions.md` of the repository.
#![deny(missing_docs)]
// `!(a <= b)` is how this crate rejects NaN together with out-of-range values; the
// `partial_cmp` form clippy suggests hides that.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod adaptive;
mod adjoint;
pub mod constraint_derivatives;
pub mod estimation;
mod finite;
pub mod input_rates;
pub mod integrator;
pub mod kkt;
pub mod model;
pub mod qp;
pub mod sim;
pub mod sqp;
#[cfg(test)]
mod test_model;

pub use model::Scalar;
/// The model attribute, which users reach as `oc::model` through the facade crate `oc` (the name
/// the expansion uses for the runtime); with this crate alone, `#[oc_runtime::model(crate =
/// "::oc_runtime")]`.
pub use oc_macros::model;

pub use nalgebra;
pub use num_dual;
