//! # oc-capi-lib
//!
//! The C ABI of every model of `models/`, built as `liboc_capi.a` and `liboc_capi.so`: for
//! each model `m`, the functions `oc_m_create`, `oc_m_solve`, `oc_m_prepare`, `oc_m_feedback`, …
//! declared in `oc-capi/include/oc_m.h`, which includes `oc-capi/include/oc_common.h` (generated
//! and checked in; the test `header` of `oc-capi` fails when one differs from a fresh
//! generation). One library holds every model, with the model name in each symbol: the models
//! share the runtime's code, and a controller that uses two models links one library.
//!
//! The functions are `oc_capi::c_api!` applied to each model; their contract (return codes,
//! validation, no panics across the boundary, no allocation after creation) is documented in
//! the crate `oc-capi` and `docs/embedding.md`.
//!
//! The BlueROV2 also comes with its input rates (`generated::bluerov2::rates`, the model with the
//! thrust applied last as states and the rates as rows `X_rate` …, docs/constraints.md):
//! `oc_bluerov2_rates_*`, declared in `oc-capi/include/oc_bluerov2_rates.h`.
#![deny(missing_docs)]

generated::call_for_each_model!(oc_capi::c_api);
oc_capi::c_api!(bluerov2_rates, generated::bluerov2::rates);
