//! # oc-macros
//!
//! `#[oc::model]`: turns a vehicle model written as a plain Rust module into the glue the runtime
//! needs — dimension constants, names, bounds and defaults, conversions between the named structs
//! and fixed-size vectors, and a zero-sized `Model` type implementing `oc::model::Dynamics`
//! and `LeastSquares` (from which the runtime derives RK4, the dual-number Jacobians and the
//! solvers).
//!
//! The macro runs in three stages, each in its own module and testable outside the compiler:
//! `parse` (syntax → the macro's own model description, keeping spans), `check` (one function
//! per rule, every error reported at its token) and `generate` (`quote!` only).
//!
//! The grammar is documented on [`model`].

// `!(a <= b)` rejects NaN together with the out-of-order values (as in oc-runtime).
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod attr;
mod check;
mod ctxt;
mod docs;
mod generate;
mod literals;
mod parse;

#[cfg(test)]
mod tests;

use proc_macro::TokenStream;

/// Expands a model module.
///
/// ```text
/// #[oc::model]                  // or #[oc::model(substeps = 2)]: RK4 substeps per interval
/// pub mod name {
///     use oc::Scalar;
///     #[states]   pub struct State<S>   { pub x: S, /* … */ }
///     #[controls] pub struct Control<S> { #[bounds(-40.0, 40.0)] pub fx: S, /* … */ }
///     #[params]   pub struct Params<S>  { /// doc
///                                         #[default(-5.5)] pub x_udot: S, /* … */ }
///     #[output]   pub struct Output<S>  { /* … */ }          // optional, see below
///     pub fn dynamics<S: Scalar>(x: &State<S>, u: &Control<S>, p: &Params<S>) -> State<S> { … }
///     pub fn output<S: Scalar>(x: &State<S>, u: &Control<S>, p: &Params<S>) -> Output<S> { … }
///     pub fn terminal_output<S: Scalar>(x: &State<S>, p: &Params<S>) -> State<S> { … }
/// }
/// ```
///
/// Without an `#[output]` struct and `output` function, the stage output is `y = [x; u]` and the
/// terminal output `y_N = x` (acados' linear least squares with identity selection).
/// `terminal_output` may return the `#[states]` struct, the `#[output]` struct or a struct marked
/// `#[terminal_output]`.
///
/// Arguments, all optional, separated by commas:
///
/// - `substeps = <integer>`: RK4 substeps per shooting interval (default 1);
/// - `crate = "<path>"`: the path by which the expansion names the `oc` crate (default `::oc`),
///   as serde's `#[serde(crate = "…")]`: `#[oc::model(crate = "::my_reexport::oc")]` in a crate
///   that depends on oc only through `my_reexport`.
///
/// The expansion names the runtime as `::oc::…`: the crate that writes a model depends on the
/// `oc` crate (which re-exports this attribute and the runtime) or passes `crate = "…"`.
#[proc_macro_attribute]
pub fn model(args: TokenStream, input: TokenStream) -> TokenStream {
    expand(args.into(), input.into()).into()
}

/// The whole macro over `proc_macro2` token streams: parse → check → generate. Errors become
/// `compile_error!` invocations at their tokens.
pub(crate) fn expand(
    args: proc_macro2::TokenStream,
    input: proc_macro2::TokenStream,
) -> proc_macro2::TokenStream {
    let cx = ctxt::Ctxt::new();
    let model = parse::parse(&cx, args, input);
    if let Some(model) = &model {
        check::check(&cx, model);
    }
    match (cx.finish(), model) {
        (Ok(()), Some(model)) => generate::generate(&model),
        (Err(errors), _) => errors,
        (Ok(()), None) => unreachable!("parse returns None only after reporting an error"),
    }
}
