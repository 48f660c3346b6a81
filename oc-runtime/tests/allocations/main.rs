//! The hot paths make no heap allocation after construction, counted by a global allocator that
//! this binary installs (and no other test binary, whose allocations it would count): the
//! Riccati QP's `solve` (`qp_alloc`), the RK4 step and the Jacobians (`integrator_alloc`), the
//! SQP's solve, prepare, feedback, shift and setters (`sqp_alloc`), and the observer's and the
//! identifiers' updates (`estimation_alloc`). The count is per thread, so the tests run in
//! parallel as in any binary.

#[path = "../common/mod.rs"]
mod common;
#[path = "../common/counting.rs"]
mod counting;

mod estimation_alloc;
mod integrator_alloc;
mod qp_alloc;
mod sqp_alloc;
