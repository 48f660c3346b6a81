//! What the runtime's test binaries share (`#[path = "../common/mod.rs"] mod common;` in each):
//! random QPs and their independent checks ([`qp`]), the files of `tests/data/` ([`data`]), the
//! scale of random controls ([`control_scale`]), the restart check of the full SQP
//! ([`stays_put`]) and the BlueROV2's identification groups ([`groups`]).
//!
//! The counting allocator (`counting.rs`) is not among them: it installs itself as the global
//! allocator of the binary that declares it, which is the `allocations` binary alone.

// Each binary uses a part.
#![allow(dead_code)]

pub mod control_scale;
pub mod data;
pub mod groups;
pub mod qp;
pub mod stays_put;
