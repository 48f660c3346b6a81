//! # oc-capi
//!
//! The C ABI of every model of `models/`, built as `liboc_capi.a` and `liboc_capi.so`: for
//! each model `m`, the functions `oc_m_create`, `oc_m_solve`, `oc_m_prepare`, `oc_m_feedback`, …
//! declared in `include/oc_m.h` (generated from the model and checked in; the test `header`
//! fails when it differs from a fresh generation). One library holds every model, with the model
//! name in each symbol: the models share the runtime's code, and a controller that uses two
//! models links one library.
//!
//! The functions are `oc_runtime::c_api!` applied to each model; their contract (return codes,
//! validation, no panics across the boundary, no allocation after creation) is documented in
//! `oc_runtime::capi` and `docs/embedding.md`.
#![deny(missing_docs)]

generated::call_for_each_model!(oc_runtime::c_api);
