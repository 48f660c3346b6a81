//! The settings whose defaults were fitted on BlueROV2 runs, on two models they were not fitted
//! on: the cart-pole swing-up and the surface vessel's large-residual problem
//! (`tests/data/`). Each fitted setting is set to its neutral value (the rule off, or IPOPT's
//! value), and the default must do no harm: it converges where the neutral value converges, in at
//! most a few more iterations.

use nalgebra::{SMatrix, SVector};
use oc_runtime::model::{Dynamics, LeastSquares};
use oc_runtime::sqp::{Solver, SolverConfig, SqpSettings, SqpStatus};

use crate::common::data::{data_file, floats};

/// One fitted setting: its name and the settings with it neutral.
type Neutral = (&'static str, fn(&mut SqpSettings));

const NEUTRAL: [Neutral; 7] = [
    ("hessian_policy.reuse_tol = 0", |s| {
        s.hessian_policy.reuse_tol = 0.0
    }),
    ("inertia.held_search_start = 0", |s| {
        s.inertia.held_search_start = 0
    }),
    ("convex_fallback.held_pins_after = never", |s| {
        s.convex_fallback.held_pins_after = usize::MAX
    }),
    (
        "convex_fallback.min_curvature_fraction = 1 (plain Gauss–Newton)",
        |s| s.convex_fallback.min_curvature_fraction = 1.0,
    ),
    ("filter.theta_max_factor = 1e4 (IPOPT)", |s| {
        s.filter.theta_max_factor = 1e4
    }),
    ("filter.theta_growth = off", |s| {
        s.filter.theta_growth = 1e300
    }),
    ("recovery.short_steps = 0 (never)", |s| {
        s.recovery.short_steps = 0
    }),
];

/// Status and iterations of the problem of `file` solved from its cold start with `settings`.
fn solve<M, const NX: usize, const NU: usize, const NP: usize, const NY: usize, const NYN: usize>(
    file: &str,
    settings: SqpSettings,
) -> (SqpStatus, usize)
where
    M: LeastSquares<NX, NU, NP, NY, NYN> + Dynamics<NX, NU, NP>,
{
    let v = data_file(file);
    let p = &v["problem"];
    let mut config = SolverConfig::new(
        p["N"].as_u64().unwrap() as usize,
        p["dt_s"].as_f64().unwrap(),
    );
    config.sqp = settings;
    let mut s = Solver::<M, NX, NU, NP, NY, NYN>::new(config).unwrap();
    let vec = |key: &str| floats(&p[key]);
    s.set_x0(&SVector::from_column_slice(&vec("x0"))).unwrap();
    s.set_weight_all(&SMatrix::from_diagonal(&SVector::from_column_slice(&vec(
        "W_diag",
    ))))
    .unwrap();
    s.set_terminal_weight(&SMatrix::from_diagonal(&SVector::from_column_slice(&vec(
        "W_N_diag",
    ))))
    .unwrap();
    s.set_reference_all(&SVector::from_column_slice(&vec("y_ref")))
        .unwrap();
    s.set_terminal_reference(&SVector::from_column_slice(&vec("x_ref_terminal")))
        .unwrap();
    if let Some(b) = p.get("control_bounds") {
        s.set_control_bounds_all(
            &SVector::from_column_slice(&floats(&b["lower"])),
            &SVector::from_column_slice(&floats(&b["upper"])),
        )
        .unwrap();
    }
    let mut slots = SVector::<f64, NP>::from_column_slice(&M::PARAM_DEFAULTS);
    if let Some(ps) = p.get("params").and_then(|v| v.as_object()) {
        for (name, value) in ps {
            let i = M::PARAM_NAMES.iter().position(|n| n == name).unwrap();
            slots[i] = value.as_f64().unwrap();
        }
    }
    s.set_params_all(&slots).unwrap();
    s.cold_start();
    let stats = s.solve();
    (stats.status, stats.iterations)
}

fn check<M, const NX: usize, const NU: usize, const NP: usize, const NY: usize, const NYN: usize>(
    file: &str,
    max_iter: usize,
) where
    M: LeastSquares<NX, NU, NP, NY, NYN> + Dynamics<NX, NU, NP>,
{
    let mut base = SqpSettings::default();
    base.max_iter = max_iter;
    let (status, iterations) = solve::<M, NX, NU, NP, NY, NYN>(file, base);
    eprintln!("{file}: defaults {status:?} in {iterations}");
    assert_eq!(status, SqpStatus::Converged, "{file} with the defaults");
    for (name, neutral) in NEUTRAL {
        let mut s = base;
        neutral(&mut s);
        let (st, it) = solve::<M, NX, NU, NP, NY, NYN>(file, s);
        eprintln!("{file}: {name}: {st:?} in {it}");
        if st == SqpStatus::Converged {
            assert!(
                iterations <= it + 3,
                "{file}: the default of {name} costs {iterations} iterations against {it}"
            );
        }
    }
}

#[test]
fn the_fitted_defaults_do_no_harm_on_the_cart_pole() {
    use generated::cart_pole::{Model, NP, NU, NX, NY, NYN};
    check::<Model, NX, NU, NP, NY, NYN>("cart_pole_swing_up.json", 200);
}

#[test]
fn the_fitted_defaults_do_no_harm_on_the_surface_vessel() {
    use generated::surface_vessel::{Model, NP, NU, NX, NY, NYN};
    check::<Model, NX, NU, NP, NY, NYN>("surface_vessel_large_residual.json", 100);
}
