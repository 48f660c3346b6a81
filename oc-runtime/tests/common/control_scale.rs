//! The scale of random controls for a model the tests were not written around.

use oc_runtime::model::Dynamics;

/// The half-width of each control's bounds (1 where a bound is infinite).
pub fn control_scale<M, const NX: usize, const NU: usize, const NP: usize>() -> [f64; NU]
where
    M: Dynamics<NX, NU, NP>,
{
    core::array::from_fn(|i| {
        let w = 0.5 * (M::CONTROL_UPPER[i] - M::CONTROL_LOWER[i]);
        if w.is_finite() {
            w
        } else {
            1.0
        }
    })
}
