//! The four identification groups of `models/bluerov2.rs` (surge, sway, heave, yaw: the velocity
//! state and its added-mass, linear-damping, quadratic-damping and external-force slots), built
//! by the runtime's `IdentificationGroup::from_names` from the model's names, as the BlueROV2's
//! own crate builds them (`oc_bluerov2::identification`): the runtime's tests use the real
//! model without depending on the vehicle's crate.

use generated::bluerov2::{Model, NP, NU, NX};
use oc_runtime::estimation::IdentificationGroup;

/// `(state, [added mass, linear damping, quadratic damping, external force])` per group.
const GROUP_NAMES: [(&str, [&str; 4]); 4] = [
    ("u", ["x_udot", "x_u", "x_uu", "x_ext"]),
    ("v", ["y_vdot", "y_v", "y_vv", "y_ext"]),
    ("w", ["z_wdot", "z_w", "z_ww", "z_ext"]),
    ("r", ["n_rdot", "n_r", "n_rr", "n_ext"]),
];

/// The BlueROV2's four groups: the external force is the reference slot, the added mass the
/// inertia slot.
pub fn identification_groups() -> [IdentificationGroup<4>; 4] {
    GROUP_NAMES.map(|(state, slots)| {
        IdentificationGroup::from_names::<Model, NX, NU, NP>(state, slots, slots[3], Some(slots[0]))
            .unwrap_or_else(|e| panic!("the BlueROV2 group of `{state}`: {e}"))
    })
}
