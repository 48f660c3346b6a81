//! # oc-capi
//!
//! The C ABI of an oc model, for controllers written in C or C++.
//!
//! [`c_api!`]`(name, path::to::model_module)` emits, for one `#[oc::model]` module, the
//! `extern "C"` functions `oc_<name>_create`, `…_solve`, `…_feedback`, … (the list is the
//! header's, [`header()`]) in a module `name`, with `name::header()`, the model's C
//! header. Their bodies are the generic [`Handle`] functions, so the per-model code is one line
//! per function. The types, codes and statuses every model shares are in one header of their
//! own, [`common_header()`] (`oc_common.h`), which each model's header includes.
//!
//! Who uses it: the package `oc-capi-lib` of the oc repository applies [`c_api!`] to every model
//! of `models/` and builds `liboc_capi.a` and `liboc_capi.so`; a user's own crate applies it to
//! its own model (`oc::c_api!` with the feature `capi` of `oc`, and `crate-type =
//! ["staticlib"]`). A Rust program that calls the solver from Rust needs none of this crate.
//! `docs/embedding.md` of the repository has the build commands and the C and C++ examples.
//!
//! The contract at the boundary: every function returns a code (`OC_OK`, a negative
//! `OC_ERROR_*`, or for `solve` / `feedback` the solver status ≥ 0); null pointers, wrong
//! lengths and non-finite values are rejected without touching the solver; a panic never crosses
//! (it poisons the handle); nothing allocates after `create`.
//!
//! The headers of a crate of one's own, written by a test of that crate (or by any program
//! that links it; run it again after a change of the model):
//!
//! ```ignore
//! oc::c_api!(quad2d_c, crate::quad2d); // symbols oc_quad2d_c_create, …; module quad2d_c
//!
//! #[test]
//! fn write_the_c_headers() {
//!     std::fs::create_dir_all("include").unwrap();
//!     std::fs::write("include/oc_common.h", oc::capi::common_header()).unwrap();
//!     std::fs::write("include/oc_quad2d_c.h", quad2d_c::header()).unwrap();
//! }
//! ```
#![deny(missing_docs)]

pub mod handle;
pub mod header;
pub mod types;

pub use handle::Handle;
pub use header::{common_header, header};
pub use types::{OcConfig, OcKkt, OcSettings, OcStats};

/// Emits the C ABI of one model module: `c_api!(name, path::to::module)` defines a module
/// `name` holding `extern "C"` functions exported as `oc_<name>_<function>` (the Rust path
/// `name::solve` is the C name `oc_<name>_solve`), the handle type `name::Solver`, and
/// `name::header()`, the C header that declares them ([`header()`]).
///
/// The module is `name` itself, so `name` cannot be the model module's own name in the same
/// module; for C names after the model's, put the line in a module of its own (the symbols do
/// not depend on where the module is).
///
/// ```ignore
/// #[oc::model]
/// pub mod point_mass { /* … */ }
/// oc::c_api!(point_mass_c, crate::point_mass); // symbols oc_point_mass_c_create, …
/// let text = point_mass_c::header();           // the text of oc_point_mass_c.h
///
/// mod c {
///     oc::c_api!(point_mass, crate::point_mass); // symbols oc_point_mass_create, …
/// }
/// ```
#[macro_export]
macro_rules! c_api {
    ($name:ident, $model:path) => {
        /// The C ABI of the model (`oc_capi`): `extern "C"` functions exported as
        /// `oc_<name>_<function>`, documented in the generated header ([`header`]).
        #[allow(clippy::missing_safety_doc, missing_docs)]
        pub mod $name {
            use ::std::ffi::c_char;
            use $crate::{OcConfig, OcSettings, OcStats};
            use $model as model;

            /// The handle type behind `oc_<name>_solver *`.
            pub type Solver = $crate::Handle<
                model::Model,
                { model::NX },
                { model::NU },
                { model::NP },
                { model::NY },
                { model::NYN },
            >;

            /// The C header of these functions.
            pub fn header() -> ::std::string::String {
                $crate::header::<
                    model::Model,
                    { model::NX },
                    { model::NU },
                    { model::NP },
                    { model::NY },
                    { model::NYN },
                >(stringify!($name))
            }

            #[export_name = concat!("oc_", stringify!($name), "_config_default")]
            pub unsafe extern "C" fn config_default(c: *mut OcConfig, n: u32, dt: f64) -> i32 {
                unsafe { Solver::config_default(c, n, dt) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_create")]
            pub unsafe extern "C" fn create(c: *const OcConfig, out: *mut *mut Solver) -> i32 {
                unsafe { Solver::create(c, out) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_free")]
            pub unsafe extern "C" fn free(h: *mut Solver) {
                unsafe { Solver::free(h) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_last_error")]
            pub unsafe extern "C" fn last_error(h: *const Solver) -> *const c_char {
                unsafe { Solver::last_error(h) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_horizon")]
            pub unsafe extern "C" fn horizon(h: *const Solver) -> u32 {
                unsafe { Solver::horizon(h) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_get_settings")]
            pub unsafe extern "C" fn get_settings(h: *mut Solver, s: *mut OcSettings) -> i32 {
                unsafe { Solver::get_settings(h, s) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_set_settings")]
            pub unsafe extern "C" fn set_settings(h: *mut Solver, s: *const OcSettings) -> i32 {
                unsafe { Solver::set_settings(h, s) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_set_x0")]
            pub unsafe extern "C" fn set_x0(h: *mut Solver, v: *const f64, len: usize) -> i32 {
                unsafe { Solver::set_x0(h, v, len) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_set_reference")]
            pub unsafe extern "C" fn set_reference(
                h: *mut Solver,
                k: usize,
                v: *const f64,
                len: usize,
            ) -> i32 {
                unsafe { Solver::set_reference(h, k, v, len) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_set_reference_all")]
            pub unsafe extern "C" fn set_reference_all(
                h: *mut Solver,
                v: *const f64,
                len: usize,
            ) -> i32 {
                unsafe { Solver::set_reference_all(h, v, len) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_set_terminal_reference")]
            pub unsafe extern "C" fn set_terminal_reference(
                h: *mut Solver,
                v: *const f64,
                len: usize,
            ) -> i32 {
                unsafe { Solver::set_terminal_reference(h, v, len) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_set_weight")]
            pub unsafe extern "C" fn set_weight(
                h: *mut Solver,
                k: usize,
                v: *const f64,
                len: usize,
            ) -> i32 {
                unsafe { Solver::set_weight(h, k, v, len) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_set_weight_all")]
            pub unsafe extern "C" fn set_weight_all(
                h: *mut Solver,
                v: *const f64,
                len: usize,
            ) -> i32 {
                unsafe { Solver::set_weight_all(h, v, len) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_set_terminal_weight")]
            pub unsafe extern "C" fn set_terminal_weight(
                h: *mut Solver,
                v: *const f64,
                len: usize,
            ) -> i32 {
                unsafe { Solver::set_terminal_weight(h, v, len) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_set_control_bounds")]
            pub unsafe extern "C" fn set_control_bounds(
                h: *mut Solver,
                k: usize,
                lower: *const f64,
                upper: *const f64,
                len: usize,
            ) -> i32 {
                unsafe { Solver::set_control_bounds(h, k, lower, upper, len) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_set_control_bounds_all")]
            pub unsafe extern "C" fn set_control_bounds_all(
                h: *mut Solver,
                lower: *const f64,
                upper: *const f64,
                len: usize,
            ) -> i32 {
                unsafe { Solver::set_control_bounds_all(h, lower, upper, len) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_set_constraints")]
            #[allow(clippy::too_many_arguments)]
            pub unsafe extern "C" fn set_constraints(
                h: *mut Solver,
                set: i32,
                count: usize,
                c: *const f64,
                d: *const f64,
                lower: *const f64,
                upper: *const f64,
                names: *const *const c_char,
            ) -> i32 {
                unsafe { Solver::set_constraints(h, set, count, c, d, lower, upper, names) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_set_constraint_bounds")]
            pub unsafe extern "C" fn set_constraint_bounds(
                h: *mut Solver,
                set: i32,
                stage: i64,
                index: usize,
                lower: f64,
                upper: f64,
            ) -> i32 {
                unsafe { Solver::set_constraint_bounds(h, set, stage, index, lower, upper) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_set_constraint_softness")]
            #[allow(clippy::too_many_arguments)]
            pub unsafe extern "C" fn set_constraint_softness(
                h: *mut Solver,
                set: i32,
                stage: i64,
                index: usize,
                soft_lower: i32,
                l1_lower: f64,
                l2_lower: f64,
                soft_upper: i32,
                l1_upper: f64,
                l2_upper: f64,
            ) -> i32 {
                unsafe {
                    Solver::set_constraint_softness(
                        h, set, stage, index, soft_lower, l1_lower, l2_lower, soft_upper, l1_upper,
                        l2_upper,
                    )
                }
            }
            #[export_name = concat!("oc_", stringify!($name), "_set_state_bounds")]
            pub unsafe extern "C" fn set_state_bounds(
                h: *mut Solver,
                k: usize,
                lower: *const f64,
                upper: *const f64,
                len: usize,
            ) -> i32 {
                unsafe { Solver::set_state_bounds(h, k, lower, upper, len) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_set_state_bounds_all")]
            pub unsafe extern "C" fn set_state_bounds_all(
                h: *mut Solver,
                lower: *const f64,
                upper: *const f64,
                len: usize,
            ) -> i32 {
                unsafe { Solver::set_state_bounds_all(h, lower, upper, len) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_set_params")]
            pub unsafe extern "C" fn set_params(
                h: *mut Solver,
                k: usize,
                v: *const f64,
                len: usize,
            ) -> i32 {
                unsafe { Solver::set_params(h, k, v, len) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_set_params_all")]
            pub unsafe extern "C" fn set_params_all(
                h: *mut Solver,
                v: *const f64,
                len: usize,
            ) -> i32 {
                unsafe { Solver::set_params_all(h, v, len) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_set_state_guess")]
            pub unsafe extern "C" fn set_state_guess(
                h: *mut Solver,
                k: usize,
                v: *const f64,
                len: usize,
            ) -> i32 {
                unsafe { Solver::set_state_guess(h, k, v, len) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_set_control_guess")]
            pub unsafe extern "C" fn set_control_guess(
                h: *mut Solver,
                k: usize,
                v: *const f64,
                len: usize,
            ) -> i32 {
                unsafe { Solver::set_control_guess(h, k, v, len) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_solve")]
            pub unsafe extern "C" fn solve(h: *mut Solver) -> i32 {
                unsafe { Solver::solve(h) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_prepare")]
            pub unsafe extern "C" fn prepare(h: *mut Solver) -> i32 {
                unsafe { Solver::prepare(h) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_feedback")]
            pub unsafe extern "C" fn feedback(h: *mut Solver, v: *const f64, len: usize) -> i32 {
                unsafe { Solver::feedback(h, v, len) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_shift")]
            pub unsafe extern "C" fn shift(h: *mut Solver) -> i32 {
                unsafe { Solver::shift(h) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_cold_start")]
            pub unsafe extern "C" fn cold_start(h: *mut Solver) -> i32 {
                unsafe { Solver::cold_start(h) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_get_first_control")]
            pub unsafe extern "C" fn get_first_control(
                h: *mut Solver,
                v: *mut f64,
                len: usize,
            ) -> i32 {
                unsafe { Solver::get_first_control(h, v, len) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_get_controls")]
            pub unsafe extern "C" fn get_controls(h: *mut Solver, v: *mut f64, len: usize) -> i32 {
                unsafe { Solver::get_controls(h, v, len) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_get_states")]
            pub unsafe extern "C" fn get_states(h: *mut Solver, v: *mut f64, len: usize) -> i32 {
                unsafe { Solver::get_states(h, v, len) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_get_iteration_log")]
            pub unsafe extern "C" fn get_iteration_log(
                h: *mut Solver,
                out: *mut $crate::types::OcIteration,
                capacity: usize,
                count: *mut usize,
            ) -> i32 {
                unsafe { Solver::get_iteration_log(h, out, capacity, count) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_get_stats")]
            pub unsafe extern "C" fn get_stats(h: *mut Solver, s: *mut OcStats) -> i32 {
                unsafe { Solver::get_stats(h, s) }
            }
            #[export_name = concat!("oc_", stringify!($name), "_rk4_step")]
            #[allow(clippy::too_many_arguments)]
            pub unsafe extern "C" fn rk4_step(
                x: *const f64,
                x_len: usize,
                u: *const f64,
                u_len: usize,
                p: *const f64,
                p_len: usize,
                dt: f64,
                substeps: u32,
                x_next: *mut f64,
                x_next_len: usize,
            ) -> i32 {
                unsafe {
                    Solver::rk4_step(
                        x, x_len, u, u_len, p, p_len, dt, substeps, x_next, x_next_len,
                    )
                }
            }
        }
    };
}
