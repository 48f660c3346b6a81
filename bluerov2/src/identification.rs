//! The BlueROV2's identification groups: per actuated DOF (surge, sway, heave, yaw) the velocity
//! row of `models/bluerov2.rs` and its four slots — added mass, linear damping, quadratic damping
//! and external force — regressed by eq. 21 (`oc_runtime::estimation::identification`).

use oc_runtime::estimation::{EstimationError, IdentificationGroup};
use oc_runtime::model::Dynamics;

/// Slot names of the BlueROV2 groups (`models/bluerov2.rs`): `(state, [added mass, linear
/// damping, quadratic damping, external force])` for surge, sway, heave and yaw. The external
/// force is the reference slot, the added mass the inertia slot.
pub const GROUP_NAMES: [(&str, [&str; 4]); 4] = [
    ("u", ["x_udot", "x_u", "x_uu", "x_ext"]),
    ("v", ["y_vdot", "y_v", "y_vv", "y_ext"]),
    ("w", ["z_wdot", "z_w", "z_ww", "z_ext"]),
    ("r", ["n_rdot", "n_r", "n_rr", "n_ext"]),
];

/// How many of the BlueROV2's parameter slots the groups identify: the first 16, four per group
/// in group order (the obstacle slots after them describe the scene).
pub const IDENTIFIED_SLOTS: usize = 16;

/// The four BlueROV2 groups looked up by name in `M`'s state and slot names: any model with
/// the names of [`GROUP_NAMES`] (`crate::bluerov2::Model`, or a user's variant of it); a
/// model without one of them is an [`EstimationError::UnknownName`].
pub fn identification_groups<M, const NX: usize, const NU: usize, const NP: usize>(
) -> Result<[IdentificationGroup<4>; 4], EstimationError>
where
    M: Dynamics<NX, NU, NP>,
{
    let mut out = [IdentificationGroup {
        state: 0,
        slots: [0; 4],
        reference: 3,
        inertia: Some(0),
    }; 4];
    for (g, (state, slots)) in out.iter_mut().zip(GROUP_NAMES) {
        *g = IdentificationGroup::from_names::<M, NX, NU, NP>(
            state,
            slots,
            slots[3],
            Some(slots[0]),
        )?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_groups_hold_the_first_identified_slots_in_order() {
        use crate::bluerov2::{Model, NP, NU, NX};
        let names = <Model as Dynamics<NX, NU, NP>>::PARAM_NAMES;
        let flat: Vec<&str> = GROUP_NAMES.iter().flat_map(|(_, s)| *s).collect();
        assert_eq!(&names[..IDENTIFIED_SLOTS], &flat[..]);
    }

    #[test]
    fn the_groups_resolve_on_the_bluerov2_and_fail_by_name_elsewhere() {
        use crate::bluerov2::{Model, NP, NU, NX};
        let groups = identification_groups::<Model, NX, NU, NP>().unwrap();
        for (g, (state, slots)) in groups.iter().zip(GROUP_NAMES) {
            assert_eq!(<Model as Dynamics<NX, NU, NP>>::STATE_NAMES[g.state], state);
            let names = g
                .slots
                .map(|s| <Model as Dynamics<NX, NU, NP>>::PARAM_NAMES[s]);
            assert_eq!(names, slots);
            assert_eq!((g.reference, g.inertia), (3, Some(0)));
        }
        use generated::cart_pole::{Model as CartPole, NP as CP, NU as CU, NX as CX};
        let err = identification_groups::<CartPole, CX, CU, CP>().unwrap_err();
        assert!(
            matches!(err, EstimationError::UnknownName { ref name, .. } if name == "u"),
            "{err:?}"
        );
    }
}
