//! The runtime's algorithms against references they did not compute, one module per topic, in
//! one test binary (one link instead of one per file): the QP back ends against a dense KKT solve
//! and clarabel (`qp_*`), the SQP and RTI against the independent reference solutions of
//! `tests/data/`, on problems they were not tuned on and on the surface vessel (`sqp_*`), the
//! Jacobians and the exact Hessian against finite differences (`jacobians`, `exact_hessian`), RK4
//! against independent integrations (`rk4`), the linearisation cache (`linearisation_cache`),
//! the EAOB and the RLS against known truths (`estimation_*`) and Algorithm 1 end to end
//! (`adaptive`).
//!
//! The real models come from `generated` (a dev-dependency: this binary links the one copy of
//! `oc_runtime` that `generated` is built against). The allocation counts are a binary of their
//! own (`tests/allocations/`): it installs a counting global allocator.

#[path = "../common/mod.rs"]
mod common;

mod adaptive;
mod estimation_eaob;
mod estimation_identify;
mod estimation_rls;
mod exact_hessian;
mod fitted_defaults;
mod jacobians;
mod linearisation_cache;
mod qp_active_set;
mod qp_box_feasible;
mod qp_errors;
mod qp_infeasible;
mod qp_random;
mod qp_rows;
mod qp_unconstrained;
mod qp_warm_start;
mod rk4;
mod sqp_behaviour;
mod sqp_constraints;
mod sqp_reference;
mod sqp_robust;
mod sqp_surface_vessel;
