//! Nothing allocates after `create` through the C ABI: a counting allocator behind the library
//! sees no allocation on the calling thread over closed-loop periods of the RTI (setters,
//! feedback, getters, shift, prepare), full solves, and rejected calls with their messages.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::ptr::null_mut;

use oc_capi::types::OC_OK;
use oc_capi::{OcConfig, OcStats};

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator; only counts (per thread: the test harness
// allocates on its own threads).
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

// The library's functions for the BlueROV2, expanded here as `oc-capi-lib` expands them (the
// library itself is a staticlib / cdylib, which Rust tests cannot link; `examples.rs` runs C
// against it).
oc_capi::c_api!(c, generated::bluerov2);

const NX: usize = generated::bluerov2::NX;
const NU: usize = generated::bluerov2::NU;
const NY: usize = generated::bluerov2::NY;
const N: usize = 20;

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

#[test]
fn rti_periods_solves_and_rejected_calls_do_not_allocate() {
    // The counter sees allocations on this thread (so a zero below means something).
    let a = allocations();
    drop(std::hint::black_box(Vec::<u8>::with_capacity(8)));
    assert_eq!(allocations(), a + 1);
    let mut cfg = std::mem::MaybeUninit::<OcConfig>::uninit();
    let mut h = null_mut();
    let mut w = [0.0; NY * NY];
    for i in 0..NY {
        w[i * NY + i] = if i < NX { 100.0 } else { 0.01 };
    }
    let mut x = [0.0; NX];
    let (mut u, mut big_u, mut big_x) = ([0.0; NU], [0.0; N * NU], [0.0; (N + 1) * NX]);
    let mut stats = OcStats::default();
    let mut y = [0.0; NY];
    // SAFETY: valid pointers of the stated lengths throughout; one handle, freed at the end.
    unsafe {
        assert_eq!(c::config_default(cfg.as_mut_ptr(), N as u32, 0.05), OC_OK);
        assert_eq!(c::create(cfg.as_ptr(), &mut h), OC_OK);
        assert_eq!(c::set_weight_all(h, w.as_ptr(), w.len()), OC_OK);
        let mut period = |step: usize, x: &mut [f64; NX]| {
            let t = step as f64 * 0.05;
            for k in 0..N {
                y[0] = (0.2 * (t + k as f64 * 0.05)).sin();
                y[2] = 1.0;
                assert_eq!(c::set_reference(h, k, y.as_ptr(), NY), OC_OK);
            }
            assert_eq!(c::set_x0(h, x.as_ptr(), NX), OC_OK);
            assert_eq!(c::feedback(h, x.as_ptr(), NX), 2, "OC_STATUS_RTI_STEP");
            assert_eq!(c::get_first_control(h, u.as_mut_ptr(), NU), OC_OK);
            assert_eq!(c::get_controls(h, big_u.as_mut_ptr(), big_u.len()), OC_OK);
            assert_eq!(c::get_states(h, big_x.as_mut_ptr(), big_x.len()), OC_OK);
            assert_eq!(c::get_stats(h, &mut stats), OC_OK);
            x.copy_from_slice(&big_x[NX..2 * NX]);
            assert_eq!(c::shift(h), OC_OK);
            assert_eq!(c::prepare(h), OC_OK);
        };
        // Warm-up: the first periods size what is sized lazily.
        for step in 0..20 {
            period(step, &mut x);
        }
        let before = allocations();
        for step in 20..120 {
            period(step, &mut x);
        }
        assert_eq!(allocations() - before, 0, "RTI periods");
        // Full solves from the warm start, and rejected calls that write their messages.
        let before = allocations();
        for _ in 0..5 {
            assert_eq!(c::solve(h), 0, "OC_STATUS_CONVERGED");
            assert!(c::set_x0(h, [f64::NAN; NX].as_ptr(), NX) < 0);
            assert!(c::set_reference(h, 99, y.as_ptr(), NY) < 0);
            assert!(c::set_weight_all(h, w.as_ptr(), 3) < 0);
        }
        assert_eq!(allocations() - before, 0, "solves and rejected calls");
        c::free(h);
    }
}
