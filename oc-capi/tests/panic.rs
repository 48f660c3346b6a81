//! No panic crosses the C boundary: a model that panics inside a solve makes the call return
//! `OC_ERROR_PANIC` with a message, the handle refuses every later call the same way, and
//! `free` still releases it.

use std::ffi::CStr;
use std::ptr::null_mut;

use oc_capi::types::{OC_ERROR_PANIC, OC_OK};
use oc_capi::OcConfig;

/// A model that panics when its `trip` slot is set: a stand-in for a bug in model code.
#[oc_runtime::model(crate = "::oc_runtime")]
pub mod fragile {
    use oc_runtime::Scalar;

    #[states]
    pub struct State<S> {
        pub pos: S,
        pub vel: S,
    }

    #[controls]
    pub struct Control<S> {
        #[bounds(-1.0, 1.0)]
        pub force: S,
    }

    #[params]
    pub struct Params<S> {
        #[default(0.0)]
        pub trip: S,
    }

    pub fn dynamics<S: Scalar>(x: &State<S>, u: &Control<S>, p: &Params<S>) -> State<S> {
        if p.trip.re() > 0.5 {
            panic!("the model trips");
        }
        State {
            pos: x.vel,
            vel: u.force - 0.5 * x.vel,
        }
    }
}

oc_capi::c_api!(c, crate::fragile);

fn message(h: *const c::Solver) -> String {
    // SAFETY: a live handle; the message is NUL terminated.
    unsafe { CStr::from_ptr(c::last_error(h)) }
        .to_string_lossy()
        .into_owned()
}

#[test]
fn a_panic_in_the_model_is_an_error_code_and_poisons_the_handle() {
    let mut cfg = std::mem::MaybeUninit::<OcConfig>::uninit();
    let mut h = null_mut();
    // SAFETY: valid pointers of the stated lengths; one handle, freed once.
    unsafe {
        assert_eq!(c::config_default(cfg.as_mut_ptr(), 10, 0.1), OC_OK);
        assert_eq!(c::create(cfg.as_ptr(), &mut h), OC_OK);
        let x0 = [1.0, 0.0];
        assert_eq!(c::set_x0(h, x0.as_ptr(), 2), OC_OK);
        assert_eq!(c::solve(h), 0, "converges while the model is sound");
        assert_eq!(c::set_params_all(h, [1.0].as_ptr(), 1), OC_OK);
        assert_eq!(c::solve(h), OC_ERROR_PANIC);
        assert!(message(h).contains("panicked"), "{}", message(h));
        // Poisoned: every later call is refused, nothing runs.
        assert_eq!(c::set_params_all(h, [0.0].as_ptr(), 1), OC_ERROR_PANIC);
        assert_eq!(c::prepare(h), OC_ERROR_PANIC);
        assert_eq!(c::solve(h), OC_ERROR_PANIC);
        c::free(h);
    }
}
