//! The C ABI's contract, called as C would call it: every bad input (null pointers, wrong
//! lengths, NaN, stages out of range, impossible bounds, bad settings) is rejected with its code
//! and a message, and the solver behaves afterwards exactly as one that never saw the bad calls.

use std::ffi::CStr;
use std::ptr::{null, null_mut};

use oc_capi::types::{
    OC_ERROR_INVALID, OC_ERROR_LENGTH, OC_ERROR_NON_FINITE, OC_ERROR_NULL, OC_OK,
};
use oc_capi::{OcConfig, OcSettings, OcStats};

// The library's functions for the BlueROV2, expanded here as `oc-capi-lib` expands them (the
// library itself is a staticlib / cdylib, which Rust tests cannot link; `examples.rs` runs C
// against it).
oc_capi::c_api!(c, generated::bluerov2);

const NX: usize = generated::bluerov2::NX;
const NU: usize = generated::bluerov2::NU;
const NP: usize = generated::bluerov2::NP;
const NY: usize = generated::bluerov2::NY;
const N: u32 = 20;

fn message(h: *const c::Solver) -> String {
    // SAFETY: a live handle or null; the message is NUL terminated.
    unsafe { CStr::from_ptr(c::last_error(h)) }
        .to_string_lossy()
        .into_owned()
}

fn config() -> OcConfig {
    let mut cfg = std::mem::MaybeUninit::<OcConfig>::uninit();
    // SAFETY: a writable config.
    assert_eq!(
        unsafe { c::config_default(cfg.as_mut_ptr(), N, 0.05) },
        OC_OK
    );
    // SAFETY: written by config_default.
    unsafe { cfg.assume_init() }
}

fn create() -> *mut c::Solver {
    let mut h = null_mut();
    // SAFETY: valid pointers.
    assert_eq!(unsafe { c::create(&config(), &mut h) }, OC_OK);
    assert!(!h.is_null());
    h
}

/// A problem from far away: x0 off by metres and radians, a reference to go to.
fn load(h: *mut c::Solver) {
    let mut x0 = [0.0; NX];
    x0[0] = 2.0;
    x0[1] = -1.5;
    x0[5] = 1.0;
    let mut y = [0.0; NY];
    y[2] = 1.0;
    let mut w = [0.0; NY * NY];
    for i in 0..NY {
        w[i * NY + i] = if i < NX { 10.0 } else { 0.01 };
    }
    // SAFETY: live handle, arrays of the stated lengths.
    unsafe {
        assert_eq!(c::set_x0(h, x0.as_ptr(), NX), OC_OK);
        assert_eq!(c::set_reference_all(h, y.as_ptr(), NY), OC_OK);
        assert_eq!(c::set_weight_all(h, w.as_ptr(), NY * NY), OC_OK);
    }
}

fn solve_and_controls(h: *mut c::Solver) -> (i32, Vec<f64>, Vec<f64>) {
    let mut u = vec![0.0; N as usize * NU];
    let mut x = vec![0.0; (N as usize + 1) * NX];
    // SAFETY: live handle, buffers of the stated lengths.
    unsafe {
        let status = c::solve(h);
        assert_eq!(c::get_controls(h, u.as_mut_ptr(), u.len()), OC_OK);
        assert_eq!(c::get_states(h, x.as_mut_ptr(), x.len()), OC_OK);
        (status, u, x)
    }
}

#[test]
fn a_solve_through_the_c_abi_converges_and_reports_its_statistics() {
    let h = create();
    let mut before = OcStats::default();
    // SAFETY: live handle, valid out pointer.
    assert_eq!(unsafe { c::get_stats(h, &mut before) }, OC_OK);
    assert_eq!(
        before.status, 8,
        "OC_STATUS_UNSOLVED before any solve: {before:?}"
    );
    load(h);
    let (status, u, _) = solve_and_controls(h);
    assert_eq!(status, 0, "OC_STATUS_CONVERGED; {}", message(h));
    let mut stats = OcStats::default();
    let mut u0 = [0.0; NU];
    // SAFETY: live handle, valid out pointers.
    unsafe {
        assert_eq!(c::get_stats(h, &mut stats), OC_OK);
        assert_eq!(c::get_first_control(h, u0.as_mut_ptr(), NU), OC_OK);
        assert_eq!(c::horizon(h), N);
        c::free(h);
    }
    assert_eq!(stats.status, 0);
    assert!(stats.iterations >= 2, "{stats:?}");
    assert!(
        stats.kkt_scaled.stat <= 1e-6 && stats.kkt.eq <= 1e-8,
        "{stats:?}"
    );
    assert!(stats.time_total > 0.0 && stats.cost > 0.0);
    assert_eq!(&u0[..], &u[..NU]);
}

#[test]
fn bad_inputs_are_rejected_with_their_code_and_change_nothing() {
    let reference = create();
    load(reference);
    let h = create();
    load(h);
    let nan = [f64::NAN; NY * NY];
    let ok = [0.0; NY * NY];
    let mut lower = [-1.0; NX];
    let upper = [1.0; NX];
    lower[2] = 2.0;
    // SAFETY: live handle; every pointer is null or valid for the length the call is told.
    unsafe {
        // Each call's code and message, read right after it.
        macro_rules! rejects {
            ($call:expr, $want:expr, $text:expr $(,)?) => {{
                let got = $call;
                assert_eq!(got, $want, "{}: {}", $text, message(h));
                assert!(
                    message(h).contains($text),
                    "{} not in {:?}",
                    $text,
                    message(h)
                );
            }};
        }
        rejects!(c::set_x0(h, null(), NX), OC_ERROR_NULL, "x0: null");
        rejects!(
            c::set_x0(h, ok.as_ptr(), NX - 1),
            OC_ERROR_LENGTH,
            "expected 12 values, got 11"
        );
        rejects!(
            c::set_x0(h, nan.as_ptr(), NX),
            OC_ERROR_NON_FINITE,
            "x0 at stage 0 is not finite"
        );
        rejects!(
            c::set_reference(h, N as usize, ok.as_ptr(), NY),
            OC_ERROR_INVALID,
            "stage 20"
        );
        rejects!(
            c::set_weight_all(h, nan.as_ptr(), NY * NY),
            OC_ERROR_NON_FINITE,
            "weight"
        );
        rejects!(
            c::set_weight(h, 0, [-1.0; NY * NY].as_ptr(), NY * NY),
            OC_ERROR_INVALID,
            "positive semidefinite",
        );
        rejects!(
            c::set_state_bounds_all(h, lower.as_ptr(), upper.as_ptr(), NX),
            OC_ERROR_INVALID,
            "lower 2 > upper 1",
        );
        rejects!(
            c::set_control_bounds_all(h, nan.as_ptr(), upper.as_ptr(), NU),
            OC_ERROR_NON_FINITE,
            "bounds at stage 0 is not finite",
        );
        rejects!(
            c::set_params_all(h, ok.as_ptr(), NP + 1),
            OC_ERROR_LENGTH,
            "params"
        );
        rejects!(
            c::feedback(h, nan.as_ptr(), NX),
            OC_ERROR_NON_FINITE,
            "x0 at stage 0 is not finite"
        );
        rejects!(c::get_controls(h, null_mut(), 4), OC_ERROR_NULL, "U: null");
        rejects!(
            c::get_states(h, [0.0; 3].as_mut_ptr(), 3),
            OC_ERROR_LENGTH,
            "expected 252"
        );
        rejects!(c::get_stats(h, null_mut()), OC_ERROR_NULL, "stats");
        rejects!(c::set_settings(h, null()), OC_ERROR_NULL, "settings");
        // Settings are validated as a whole.
        let mut s = std::mem::MaybeUninit::<OcSettings>::uninit();
        assert_eq!(c::get_settings(h, s.as_mut_ptr()), OC_OK);
        let before = s.assume_init();
        for bad in [
            OcSettings {
                max_iter: 0,
                ..before
            },
            OcSettings {
                hessian: 7,
                ..before
            },
            OcSettings {
                line_search: 2,
                ..before
            },
            OcSettings {
                max_time: f64::NAN,
                ..before
            },
            OcSettings {
                tol: oc_capi::OcKkt {
                    stat: 0.0,
                    ..before.tol
                },
                ..before
            },
        ] {
            assert_eq!(c::set_settings(h, &bad), OC_ERROR_INVALID, "{bad:?}");
        }
        let mut after = std::mem::MaybeUninit::<OcSettings>::uninit();
        assert_eq!(c::get_settings(h, after.as_mut_ptr()), OC_OK);
        assert_eq!(after.assume_init(), before);
        // A successful call clears the message.
        assert_eq!(c::set_x0(h, ok.as_ptr(), NX), OC_OK);
        assert_eq!(message(h), "");
        load(h);
    }
    // After all that, the same answer as a solver that never saw a bad call, to the bit.
    let (status_a, u_a, x_a) = solve_and_controls(reference);
    let (status_b, u_b, x_b) = solve_and_controls(h);
    assert_eq!(status_a, 0);
    assert_eq!((status_b, u_b, x_b), (status_a, u_a, x_a));
    // SAFETY: live handles, freed once.
    unsafe {
        c::free(h);
        c::free(reference);
    }
}

/// `OC_QP_CLARABEL` (1): a solver on clarabel that converges as the Riccati one does, with the
/// feature `clarabel` (which the library, and so `cargo test --workspace`, turns on); without it,
/// `create` rejects the code and says why.
#[test]
fn the_clarabel_code_makes_a_clarabel_solver_only_with_the_feature() {
    let cfg = OcConfig { qp: 1, ..config() };
    let mut h = null_mut();
    // SAFETY: valid pointers; the handle, when made, is freed once.
    unsafe {
        let code = c::create(&cfg, &mut h);
        if cfg!(feature = "clarabel") {
            assert_eq!(code, OC_OK, "{}", message(null()));
            load(h);
            let (status, _, _) = solve_and_controls(h);
            assert_eq!(status, 0, "OC_STATUS_CONVERGED; {}", message(h));
            c::free(h);
        } else {
            assert_eq!(code, OC_ERROR_INVALID);
            assert!(h.is_null());
            assert!(
                message(null()).contains("clarabel QP back end is not compiled in"),
                "{:?}",
                message(null())
            );
        }
    }
}

#[test]
fn null_handles_and_bad_configurations_are_errors_with_a_message() {
    // SAFETY: null handles and valid or null pointers.
    unsafe {
        assert_eq!(c::solve(null_mut()), OC_ERROR_NULL);
        assert!(message(null()).contains("null"));
        assert_eq!(c::horizon(null()), 0);
        c::free(null_mut());
        let mut h = null_mut();
        assert_eq!(c::create(null(), &mut h), OC_ERROR_NULL);
        assert!(h.is_null());
        for (bad, text) in [
            (
                OcConfig {
                    horizon: 0,
                    ..config()
                },
                "horizon",
            ),
            (
                OcConfig {
                    dt: f64::NAN,
                    ..config()
                },
                "dt",
            ),
            (OcConfig { qp: 3, ..config() }, "QP back end"),
            (
                OcConfig {
                    qp_max_iter: 0,
                    ..config()
                },
                "QP iteration",
            ),
        ] {
            let mut h = null_mut();
            assert_eq!(c::create(&bad, &mut h), OC_ERROR_INVALID, "{text}");
            assert!(h.is_null());
            assert!(
                message(null()).contains(text),
                "{text} not in {:?}",
                message(null())
            );
        }
    }
}

#[test]
fn a_model_that_evaluates_to_nan_is_reported_as_a_non_finite_iterate() {
    let h = create();
    load(h);
    use generated::bluerov2::Model;
    use oc_runtime::model::Dynamics;
    let mut p = Model::PARAM_DEFAULTS;
    // m − X_u̇ = 0: the surge acceleration divides by zero.
    let slot = Model::PARAM_NAMES
        .iter()
        .position(|n| *n == "x_udot")
        .expect("a slot");
    p[slot] = 11.5;
    // SAFETY: live handle, arrays of the stated lengths.
    unsafe {
        assert_eq!(c::solve(h), 0);
        assert_eq!(c::set_params_all(h, p.as_ptr(), NP), OC_OK);
        assert_eq!(c::solve(h), 7, "OC_STATUS_NON_FINITE_ITERATE");
        c::free(h);
    }
}

#[test]
fn rk4_step_is_the_models_rk4_map_and_checks_its_arrays() {
    use generated::bluerov2::Model;
    use oc_runtime::model::Dynamics;
    let x = [
        0.1, -0.2, 0.3, 0.05, -0.04, 0.6, 0.5, -0.3, 0.2, 0.1, -0.1, 0.3,
    ];
    let u = [10.0, -5.0, 3.0, 1.0];
    let p = Model::PARAM_DEFAULTS;
    let mut next = [0.0; NX];
    // `rk4_step` on `x`, `p` with the given control, its length, `dt` and output (3 substeps).
    let step = |u: &[f64], u_len: usize, dt: f64, out: *mut f64| {
        // SAFETY: `x`, `u` and `p` hold at least the lengths passed; `out` is `NX` writable
        // values or deliberately null.
        unsafe {
            c::rk4_step(
                x.as_ptr(),
                NX,
                u.as_ptr(),
                u_len,
                p.as_ptr(),
                NP,
                dt,
                3,
                out,
                NX,
            )
        }
    };
    assert_eq!(step(&u, NU, 0.05, next.as_mut_ptr()), OC_OK);
    // The rejected calls below write nothing: `next` is checked against the reference after them.
    assert_eq!(step(&u, NU - 1, 0.05, next.as_mut_ptr()), OC_ERROR_LENGTH);
    assert!(message(null()).starts_with("u:"), "{}", message(null()));
    assert_eq!(step(&u, NU, 0.0, next.as_mut_ptr()), OC_ERROR_INVALID);
    assert_eq!(
        step(&[f64::NAN; NU], NU, 0.05, next.as_mut_ptr()),
        OC_ERROR_NON_FINITE
    );
    assert_eq!(message(null()), "u is not finite");
    assert_eq!(step(&u, NU, 0.05, null_mut()), OC_ERROR_NULL);
    // A step the model cannot take in floating point (dt = 1e308): an error, not OC_OK with NaN.
    assert_eq!(step(&u, NU, 1e308, next.as_mut_ptr()), OC_ERROR_NON_FINITE);
    assert!(
        message(null()).contains("not finite"),
        "{}",
        message(null())
    );
    // Substeps beyond 1000 would take minutes (UINT32_MAX hung): rejected.
    // SAFETY: as above.
    let many = unsafe {
        c::rk4_step(
            x.as_ptr(),
            NX,
            u.as_ptr(),
            NU,
            p.as_ptr(),
            NP,
            0.05,
            u32::MAX,
            next.as_mut_ptr(),
            NX,
        )
    };
    assert_eq!(many, OC_ERROR_INVALID);
    assert!(
        message(null()).contains("at most 1000"),
        "{}",
        message(null())
    );
    // Against three explicit RK4 steps of the model's right-hand side (not the runtime's RK4).
    let f = |x: &[f64; NX]| Model::rhs(x, &u, &p);
    let mut xr = x;
    let h = 0.05 / 3.0;
    for _ in 0..3 {
        let k1 = f(&xr);
        let k2 = f(&std::array::from_fn(|i| xr[i] + 0.5 * h * k1[i]));
        let k3 = f(&std::array::from_fn(|i| xr[i] + 0.5 * h * k2[i]));
        let k4 = f(&std::array::from_fn(|i| xr[i] + h * k3[i]));
        xr = std::array::from_fn(|i| xr[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    }
    for i in 0..NX {
        assert!(
            (next[i] - xr[i]).abs() <= 1e-12 * (1.0 + xr[i].abs()),
            "{i}"
        );
    }
}

/// Per-thruster-like limits on the inputs and a soft terminal depth row through the C ABI: bad
/// calls are rejected with their code and change nothing, the solve equals the Rust solver's
/// with the same constraints bit for bit, a violated soft row and an infeasible hard one are
/// reported in `oc_stats`.
#[test]
fn constraints_through_the_c_abi_are_the_rust_solvers() {
    use oc_runtime::qp::{QpRow, SlackPenalty};
    use oc_runtime::sqp::{ConstraintSet, LinearConstraint};
    // Rows: X + Y ≤ 15 and X − Y ≥ −15 on the inputs; terminal depth within 1 cm (soft).
    let d = [1.0, 1.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0];
    let (lower, upper) = ([f64::NEG_INFINITY, -15.0], [15.0, f64::INFINITY]);
    let names = [c"sum".as_ptr(), c"difference".as_ptr()];
    let mut depth = [0.0; NX];
    depth[2] = 1.0;
    let depth_name = [c"final_depth".as_ptr()];
    let h = create();
    load(h);
    // SAFETY: live handle; every pointer is null or valid for the length the call is told.
    unsafe {
        let (path, terminal) = (0, 1);
        assert_eq!(
            c::set_constraints(
                h,
                7,
                2,
                null(),
                d.as_ptr(),
                lower.as_ptr(),
                upper.as_ptr(),
                null()
            ),
            OC_ERROR_INVALID
        );
        assert_eq!(
            c::set_constraints(
                h,
                path,
                2,
                null(),
                d.as_ptr(),
                null(),
                upper.as_ptr(),
                null()
            ),
            OC_ERROR_NULL
        );
        let bad_names = [c"sum".as_ptr(), null()];
        assert_eq!(
            c::set_constraints(
                h,
                path,
                2,
                null(),
                d.as_ptr(),
                lower.as_ptr(),
                upper.as_ptr(),
                bad_names.as_ptr()
            ),
            OC_ERROR_NULL
        );
        assert_eq!(
            c::set_constraints(
                h,
                terminal,
                1,
                depth.as_ptr(),
                d.as_ptr(),
                [-0.2].as_ptr(),
                [0.2].as_ptr(),
                null()
            ),
            OC_ERROR_INVALID
        );
        assert!(message(h).contains("terminal"), "{}", message(h));
        assert_eq!(
            c::set_constraints(
                h,
                path,
                2,
                null(),
                d.as_ptr(),
                lower.as_ptr(),
                upper.as_ptr(),
                names.as_ptr()
            ),
            OC_OK
        );
        assert_eq!(
            c::set_constraints(
                h,
                terminal,
                1,
                depth.as_ptr(),
                null(),
                [-0.01].as_ptr(),
                [0.01].as_ptr(),
                depth_name.as_ptr()
            ),
            OC_OK
        );
        assert_eq!(
            c::set_constraint_bounds(h, path, 3, 0, 1.0, 0.0),
            OC_ERROR_INVALID
        );
        assert_eq!(
            c::set_constraint_bounds(h, path, -2, 0, 0.0, 1.0),
            OC_ERROR_INVALID
        );
        assert_eq!(
            c::set_constraint_bounds(h, path, -1, 5, 0.0, 1.0),
            OC_ERROR_INVALID
        );
        assert_eq!(
            c::set_constraint_softness(h, terminal, -1, 0, 1, -1.0, 0.0, 1, 1.0, 1.0),
            OC_ERROR_INVALID
        );
        assert_eq!(
            c::set_constraint_softness(h, terminal, -1, 0, 1, 0.01, 0.1, 1, 0.01, 0.1),
            OC_OK
        );
    }
    let (status, u, _) = solve_and_controls(h);
    assert_eq!(status, 0, "{}", message(h));

    let mut s = generated::bluerov2::Solver::new({
        let mut cfg = oc_runtime::sqp::SolverConfig::new(N as usize, 0.05);
        cfg.sqp = cfg.sqp.with_tol(1e-8);
        cfg
    })
    .unwrap();
    {
        let mut x0 = nalgebra::SVector::<f64, NX>::zeros();
        (x0[0], x0[1], x0[5]) = (2.0, -1.5, 1.0);
        let mut y = nalgebra::SVector::<f64, NY>::zeros();
        y[2] = 1.0;
        let w = nalgebra::SMatrix::<f64, NY, NY>::from_fn(|i, j| match (i == j, i < NX) {
            (false, _) => 0.0,
            (true, true) => 10.0,
            (true, false) => 0.01,
        });
        s.set_x0(&x0).unwrap();
        s.set_reference_all(&y).unwrap();
        s.set_weight_all(&w).unwrap();
    }
    let dv = |i: usize| nalgebra::SVector::<f64, NU>::from_column_slice(&d[i * NU..(i + 1) * NU]);
    let rows = [
        LinearConstraint::new(
            "sum",
            QpRow::new(nalgebra::SVector::zeros(), dv(0), lower[0], upper[0]),
        ),
        LinearConstraint::new(
            "difference",
            QpRow::new(nalgebra::SVector::zeros(), dv(1), lower[1], upper[1]),
        ),
    ];
    s.set_constraints(ConstraintSet::Path, &rows).unwrap();
    let depth_row = QpRow::new(
        nalgebra::SVector::from_column_slice(&depth),
        nalgebra::SVector::zeros(),
        -0.01,
        0.01,
    )
    .soft(SlackPenalty::new(0.01, 0.1));
    s.set_constraints(
        ConstraintSet::Terminal,
        &[LinearConstraint::new("final_depth", depth_row)],
    )
    .unwrap();
    s.solve();
    let rust: Vec<f64> = s
        .controls()
        .iter()
        .flat_map(|u| u.iter().copied())
        .collect();
    assert_eq!(u, rust, "the C solver differs from the Rust one");
    let mut stats = OcStats::default();
    // SAFETY: live handle, valid out pointer.
    assert_eq!(unsafe { c::get_stats(h, &mut stats) }, OC_OK);
    // The reference asks for 1 m of depth and the slack is cheap: the soft terminal row gives
    // way, and says so.
    assert_eq!(
        (stats.soft_set, stats.soft_index, stats.soft_stage),
        (1, 0, N),
        "{stats:?}"
    );
    let want = s.stats().soft_violation.unwrap().amount;
    assert_eq!(stats.soft_amount, want);
    assert_eq!(stats.infeasible_kind, -1);

    // Hard, the terminal row cannot hold against an initial depth it cannot leave in time.
    // SAFETY: live handle.
    unsafe {
        assert_eq!(
            c::set_constraint_softness(h, 1, -1, 0, 0, 0.0, 0.0, 0, 0.0, 0.0),
            OC_OK
        );
        let mut x0 = [0.0; NX];
        x0[2] = 5.0;
        assert_eq!(c::set_x0(h, x0.as_ptr(), NX), OC_OK);
        assert_eq!(c::solve(h), 12, "OC_STATUS_INFEASIBLE: {}", message(h));
        assert_eq!(c::get_stats(h, &mut stats), OC_OK);
        c::free(h);
    }
    assert_eq!(
        (
            stats.infeasible_kind,
            stats.infeasible_index,
            stats.infeasible_stage
        ),
        (1, 0, N),
        "{stats:?}"
    );
    assert!(stats.infeasible_amount > 1.0, "{stats:?}");
}

/// The iteration log through the C ABI: off by default (no records), on through the settings;
/// the records are the solve's (one per iterate, the last one the stop at the solve's cost),
/// written up to the caller's capacity; null pointers are rejected.
#[test]
fn the_iteration_log_reaches_a_c_caller() {
    use oc_capi::types::OcIteration;
    let h = create();
    load(h);
    let mut count = 99usize;
    // SAFETY: live handle; valid pointers or null with capacity 0.
    unsafe {
        assert_eq!(c::solve(h), 0, "{}", message(h));
        assert_eq!(
            c::get_iteration_log(h, std::ptr::null_mut(), 0, &mut count),
            OC_OK
        );
        assert_eq!(count, 0, "the log is off by default");
        let mut s = std::mem::MaybeUninit::<OcSettings>::uninit();
        assert_eq!(c::get_settings(h, s.as_mut_ptr()), OC_OK);
        let mut s = s.assume_init();
        s.log_iterations = 2;
        assert_eq!(c::set_settings(h, &s), OC_ERROR_INVALID);
        s.log_iterations = 1;
        assert_eq!(c::set_settings(h, &s), OC_OK);
        c::cold_start(h);
        assert_eq!(c::solve(h), 0, "{}", message(h));
        let mut stats = OcStats::default();
        assert_eq!(c::get_stats(h, &mut stats), OC_OK);
        assert_eq!(
            c::get_iteration_log(h, std::ptr::null_mut(), 0, &mut count),
            OC_OK
        );
        assert_eq!(count, stats.iterations as usize + 1);
        let mut log = vec![OcIteration::default(); count + 3];
        assert_eq!(
            c::get_iteration_log(h, log.as_mut_ptr(), 2, &mut count),
            OC_OK
        );
        assert!(
            log[2].iteration == 0 && log[2].cost == 0.0,
            "written beyond the capacity"
        );
        assert_eq!(
            c::get_iteration_log(h, log.as_mut_ptr(), log.len(), &mut count),
            OC_OK
        );
        for (i, r) in log[..count].iter().enumerate() {
            assert_eq!(r.iteration as usize, i);
        }
        let last = log[count - 1];
        assert_eq!(
            (last.policy, last.cost),
            (5, stats.cost),
            "OC_POLICY_STOP at the solve's cost"
        );
        let qp: u32 = log[..count].iter().map(|r| r.qp_iterations).sum();
        assert_eq!(qp, stats.qp_iterations);
        assert_eq!(
            c::get_iteration_log(h, std::ptr::null_mut(), 1, &mut count),
            OC_ERROR_NULL
        );
        assert_eq!(
            c::get_iteration_log(h, log.as_mut_ptr(), 1, std::ptr::null_mut()),
            OC_ERROR_NULL
        );
        c::free(h);
    }
}

/// The model's own rows through the C ABI: the BlueROV2's `clearance_1` (index 0 of the path
/// set, `OC_BLUEROV2_H_CLEARANCE_1`), bounded below with a cylinder in its slots, keeps every
/// planned state off the cylinder that the unconstrained plan crosses.
#[test]
fn the_models_own_rows_are_set_through_the_c_abi() {
    use generated::bluerov2::Model;
    use oc_runtime::model::Dynamics;
    let mut p: Vec<f64> = Model::PARAM_DEFAULTS.to_vec();
    let slot = |name: &str| Model::PARAM_NAMES.iter().position(|n| *n == name).unwrap();
    let (cx, cy, r) = (1.85, -1.40, 0.1);
    p[slot("obstacle_1_x")] = cx;
    p[slot("obstacle_1_y")] = cy;
    p[slot("obstacle_1_r")] = r;
    let closest = |x: &[f64]| {
        x.chunks(NX)
            .skip(1)
            .map(|s| (s[0] - cx).hypot(s[1] - cy) - r)
            .fold(f64::INFINITY, f64::min)
    };
    let path = 0; // OC_CONSTRAINTS_PATH
    let h = create();
    load(h);
    // SAFETY: live handle, arrays of the stated lengths.
    unsafe {
        assert_eq!(c::set_params_all(h, p.as_ptr(), NP), OC_OK);
    }
    let (status, _, free) = solve_and_controls(h);
    assert_eq!(status, 0);
    assert!(closest(&free) < -0.05, "the free plan crosses the cylinder");
    // SAFETY: live handle.
    unsafe {
        assert_eq!(
            c::set_constraint_bounds(h, path, -1, 0, 0.0, f64::INFINITY),
            OC_OK
        );
    }
    let (status, _, kept) = solve_and_controls(h);
    assert_eq!(status, 0, "{}", message(h));
    assert!(closest(&kept) > -1e-6, "{}", closest(&kept));
    // SAFETY: freed once.
    unsafe { c::free(h) };
}

/// Random abuse of the setters through the C ABI (seeded): a null or a real array of a random
/// length (the right one, shorter, longer, empty), entries from ordinary numbers, 0, ±1e300,
/// 1e-300, ±inf and NaN, stages in range, beyond it and near `SIZE_MAX`. Every call returns
/// `OC_OK` or an error code with a message, never `OC_ERROR_PANIC`; a rejected call leaves the
/// states, controls and statistics as they were; solves in between return a status.
#[test]
fn random_abuse_of_the_setters_returns_codes_and_changes_nothing_when_rejected() {
    struct Xorshift(u64);
    impl Xorshift {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            self.0
        }
        fn below(&mut self, n: usize) -> usize {
            (self.next() % n as u64) as usize
        }
        fn number(&mut self) -> f64 {
            const ODD: [f64; 8] = [
                0.0,
                -0.0,
                1e300,
                -1e300,
                1e-300,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NAN,
            ];
            if self.below(10) < 9 {
                (self.next() % 10_000) as f64 / 1000.0 - 5.0
            } else {
                ODD[self.below(ODD.len())]
            }
        }
        /// A length near `right`: right (most often), shorter, longer or empty.
        fn length(&mut self, right: usize) -> usize {
            match self.below(8) {
                0 => 0,
                1 => right.saturating_sub(1),
                2 => right + 1,
                _ => right,
            }
        }
        fn stage(&mut self) -> usize {
            match self.below(10) {
                0 => usize::MAX - self.below(3),
                1 => N as usize + self.below(3),
                _ => self.below(N as usize),
            }
        }
    }
    let h = create();
    load(h);
    let mut rng = Xorshift(0x9E37_79B9_7F4A_7C15);
    let observe = |h: *mut c::Solver| {
        let mut x = vec![0.0; (N as usize + 1) * NX];
        let mut u = vec![0.0; N as usize * NU];
        let mut stats = std::mem::MaybeUninit::<OcStats>::zeroed();
        // SAFETY: a live handle and buffers of the lengths given.
        unsafe {
            assert_eq!(c::get_states(h, x.as_mut_ptr(), x.len()), OC_OK);
            assert_eq!(c::get_controls(h, u.as_mut_ptr(), u.len()), OC_OK);
            assert_eq!(c::get_stats(h, stats.as_mut_ptr()), OC_OK);
        }
        // SAFETY: written by get_stats.
        let stats = unsafe { stats.assume_init() };
        format!("{x:?} {u:?} {} {}", stats.status, stats.iterations)
    };
    let (mut ok, mut errors) = (0, 0);
    for call in 0..4000 {
        let before = observe(h);
        let which = rng.below(11);
        let right = match which {
            0 | 10 => NX,
            1 | 2 => NY,
            3 | 4 => NY * NY,
            5 | 6 => NU,
            7 => NX,
            8 => NP,
            _ => NU,
        };
        let len = rng.length(right);
        let a: Vec<f64> = (0..len).map(|_| rng.number()).collect();
        let b: Vec<f64> = (0..len).map(|_| rng.number()).collect();
        let null_a = rng.below(20) == 0;
        let pa = if null_a { null() } else { a.as_ptr() };
        let pb = b.as_ptr();
        let k = rng.stage();
        // SAFETY: a live handle; every pointer is null or an array of `len` entries.
        let code = unsafe {
            match which {
                0 => c::set_x0(h, pa, len),
                1 => c::set_reference(h, k, pa, len),
                2 => c::set_reference_all(h, pa, len),
                3 => c::set_weight(h, k, pa, len),
                4 => c::set_weight_all(h, pa, len),
                5 => c::set_control_bounds(h, k, pa, pb, len),
                6 => c::set_control_bounds_all(h, pa, pb, len),
                7 => c::set_state_bounds(h, k, pa, pb, len),
                8 => c::set_params(h, k, pa, len),
                9 => c::set_control_guess(h, k, pa, len),
                _ => c::set_state_guess(h, k, pa, len),
            }
        };
        assert_ne!(
            code,
            oc_capi::types::OC_ERROR_PANIC,
            "call {call}: {}",
            message(h)
        );
        if code == OC_OK {
            ok += 1;
        } else {
            errors += 1;
            assert!(code < 0, "call {call}: code {code}");
            assert!(!message(h).is_empty(), "call {call}: no message");
            assert_eq!(
                before,
                observe(h),
                "call {call} ({which}) was rejected but changed the solver"
            );
        }
        if call % 500 == 499 {
            // SAFETY: a live handle.
            let status = unsafe { c::solve(h) };
            assert!(status >= 0, "solve returned {status}: {}", message(h));
            // SAFETY: a live handle.
            unsafe { c::cold_start(h) };
        }
    }
    println!("{ok} calls accepted, {errors} rejected");
    assert!(ok > 500 && errors > 500, "{ok} / {errors}");
    // SAFETY: created above, freed once.
    unsafe { c::free(h) };
}

// The BlueROV2 with its input rates, as `oc-capi-lib` expands it.
oc_capi::c_api!(rates, generated::bluerov2::rates);

/// The rate-limited BlueROV2 through the C ABI (`oc_bluerov2_rates_*`): the wrench's rates
/// bounded by the rows `fx_rate` … (the generic row setter, by index), the rate cost in the
/// rates' block of the weight, the thrust applied last in `x0`. The full SQP converges to the
/// Rust `RateSolver`'s controls bit for bit, and every rate, `u_0 − u_{−1}` included, keeps its
/// limit.
#[test]
fn the_rate_limited_bluerov2_through_the_c_abi_is_the_rust_rate_solver() {
    use generated::bluerov2::{RateModel, RateSolver, NX_RATES, NYN, NY_RATES};
    use oc_runtime::sqp::{ConstraintSet, SolverConfig};
    let n = 20;
    let u_prev = nalgebra::SVector::<f64, NU>::from([3.0, -3.0, 2.0, 0.5]);
    let x0: nalgebra::SVector<f64, NX_RATES> =
        RateModel::state(&nalgebra::SVector::<f64, NX>::zeros(), &u_prev);
    let mut y = [0.0; NY_RATES];
    y[0] = 1.0;
    y[2] = 0.5;
    let mut w = [0.0; NY_RATES * NY_RATES];
    for i in 0..NY_RATES {
        w[i * NY_RATES + i] = match i {
            i if i < NX => 10.0,
            i if i < NX + NU => 0.01,
            _ => 0.1,
        };
    }
    let mut wn = [0.0; NYN * NYN];
    for i in 0..NYN {
        wn[i * NYN + i] = 10.0;
    }
    let (limit, first_rate_row) = (1.0, 2);
    // Rust.
    let mut rs = RateSolver::new(SolverConfig::new(n, 0.05)).unwrap();
    rs.set_x0(&x0).unwrap();
    rs.set_reference_all(&nalgebra::SVector::from(y)).unwrap();
    rs.set_terminal_reference(&nalgebra::SVector::from_column_slice(&y[..NYN]))
        .unwrap();
    rs.set_weight_all(&nalgebra::SMatrix::from_row_slice(&w))
        .unwrap();
    rs.set_terminal_weight(&nalgebra::SMatrix::from_row_slice(&wn))
        .unwrap();
    for i in 0..NU {
        rs.set_constraint_bounds(ConstraintSet::Path, None, first_rate_row + i, -limit, limit)
            .unwrap();
    }
    let rust = rs.solve();
    assert_eq!(rust.status, oc_runtime::sqp::SqpStatus::Converged);
    // C.
    let mut cfg = std::mem::MaybeUninit::<OcConfig>::uninit();
    let mut h = null_mut();
    let mut u = vec![0.0; n * NU];
    // SAFETY: writable config and handle, live handle, arrays of the stated lengths.
    let status = unsafe {
        assert_eq!(
            rates::config_default(cfg.as_mut_ptr(), n as u32, 0.05),
            OC_OK
        );
        assert_eq!(rates::create(cfg.as_ptr(), &mut h), OC_OK);
        assert_eq!(rates::set_x0(h, x0.as_ptr(), NX_RATES), OC_OK);
        assert_eq!(rates::set_reference_all(h, y.as_ptr(), NY_RATES), OC_OK);
        assert_eq!(rates::set_terminal_reference(h, y.as_ptr(), NYN), OC_OK);
        assert_eq!(rates::set_weight_all(h, w.as_ptr(), w.len()), OC_OK);
        assert_eq!(rates::set_terminal_weight(h, wn.as_ptr(), wn.len()), OC_OK);
        for i in 0..NU {
            let row = first_rate_row + i;
            assert_eq!(
                rates::set_constraint_bounds(h, 0, -1, row, -limit, limit),
                OC_OK
            );
        }
        let status = rates::solve(h);
        assert_eq!(rates::get_controls(h, u.as_mut_ptr(), u.len()), OC_OK);
        rates::free(h);
        status
    };
    assert_eq!(status, 0, "converged");
    let same = rs
        .controls()
        .iter()
        .flat_map(|uk| uk.iter())
        .zip(&u)
        .all(|(a, b)| a.to_bits() == b.to_bits());
    assert!(same, "the C controls are the Rust solver's, bit for bit");
    let mut before = u_prev;
    let mut active = 0;
    for uk in u.chunks(NU) {
        for i in 0..NU {
            let rate = (uk[i] - before[i]).abs();
            assert!(rate <= limit + 1e-8, "rate {rate}");
            active += usize::from(rate > limit - 1e-6);
        }
        before = nalgebra::SVector::from_column_slice(uk);
    }
    assert!(
        active > 0,
        "no limit active: the test would not see one broken"
    );
}
