//! The full SQP on problems it was not tuned on: large residuals converge fast and stay put,
//! NaN model evaluations and exhausted time budgets give the statuses that say so, and invalid
//! settings are rejected without touching the solver.

use nalgebra::{SMatrix, SVector};
use oc_runtime::model::Dynamics;
use oc_runtime::sqp::{Hessian, SolverConfig, SqpStatus};

use crate::common::stays_put::converges_and_stays_put;

/// A far reference the vehicle cannot reach within the horizon (large residuals, saturated
/// inputs): exact Hessian to KKT 1e-10, then a restart at the solution takes at most one
/// iteration and does not move it.
#[test]
fn bluerov2_large_residual_problem_converges_tightly_and_stays_put() {
    use generated::bluerov2::{Solver, NX, NY, NYN};
    let mut config = SolverConfig::new(20, 0.05);
    config.sqp = config.sqp.with_tol(1e-10);
    config.sqp.max_iter = 100;
    let mut s = Solver::new(config).unwrap();
    let q = [
        300., 300., 150., 10., 10., 150., 10., 10., 10., 10., 10., 10.,
    ];
    let w = SVector::<f64, NY>::from_fn(|i, _| if i < NX { q[i] } else { 0.01 });
    s.set_weight_all(&SMatrix::from_diagonal(&w)).unwrap();
    s.set_terminal_weight(&SMatrix::<f64, NYN, NYN>::from_diagonal(
        &SVector::from_column_slice(&q),
    ))
    .unwrap();
    let mut y = SVector::<f64, NY>::zeros();
    y[0] = 8.0;
    y[1] = -6.0;
    y[5] = 2.5;
    s.set_reference_all(&y).unwrap();
    s.set_terminal_reference(&y.fixed_rows::<NX>(0).into_owned())
        .unwrap();
    let mut x0 = SVector::<f64, NX>::zeros();
    x0[6] = 1.0;
    x0[11] = 0.5;
    s.set_x0(&x0).unwrap();
    s.cold_start();
    let first = converges_and_stays_put(&mut s, "bluerov2");
    assert!(first.iterations <= 40, "{first:?}");
}

/// The plant model (six wrench inputs, full 6-DOF hydrodynamics): a target 10 m away, turned by
/// 3 rad and rolled, from a start that is moving the other way.
#[test]
fn bluerov2_plant_large_residual_problem_converges_tightly_and_stays_put() {
    use generated::bluerov2_plant::{Solver, NU, NX, NY, NYN};
    let mut config = SolverConfig::new(30, 0.05);
    config.sqp = config.sqp.with_tol(1e-10);
    config.sqp.max_iter = 100;
    let mut s = Solver::new(config).unwrap();
    let q = [100., 100., 100., 50., 50., 50., 1., 1., 1., 1., 1., 1.];
    let w = SVector::<f64, NY>::from_fn(|i, _| if i < NX { q[i] } else { 1e-3 });
    s.set_weight_all(&SMatrix::from_diagonal(&w)).unwrap();
    s.set_terminal_weight(&SMatrix::<f64, NYN, NYN>::from_diagonal(
        &SVector::from_column_slice(&q.map(|v| 10.0 * v)),
    ))
    .unwrap();
    let mut y = SVector::<f64, NY>::zeros();
    y[0] = 6.0;
    y[1] = -8.0;
    y[2] = 1.0;
    y[3] = 0.3;
    y[5] = -3.0;
    s.set_reference_all(&y).unwrap();
    s.set_terminal_reference(&y.fixed_rows::<NX>(0).into_owned())
        .unwrap();
    let mut x0 = SVector::<f64, NX>::zeros();
    x0[6] = -0.8;
    x0[7] = 0.4;
    x0[11] = 0.6;
    s.set_x0(&x0).unwrap();
    // The plant declares no bounds; those of the thrusters' reach, roughly.
    let ub = SVector::<f64, NU>::from_column_slice(&[40.0, 40.0, 40.0, 5.0, 5.0, 10.0]);
    s.set_control_bounds_all(&-ub, &ub).unwrap();
    for hessian in [Hessian::Exact, Hessian::Auto] {
        let mut settings = *s.settings();
        settings.hessian = hessian;
        s.set_settings(settings).unwrap();
        s.cold_start();
        converges_and_stays_put(&mut s, &format!("{hessian:?}"));
        let saturated = s.controls()[0]
            .iter()
            .zip(ub.iter())
            .any(|(u, ub)| (u.abs() - ub).abs() < 1e-6);
        assert!(
            saturated,
            "{hessian:?}: no input at its bound: not a large-residual problem"
        );
    }
}

#[test]
fn cart_pole_swing_converges_tightly_and_stays_put() {
    use generated::cart_pole::{Solver, NX, NY, NYN};
    let mut config = SolverConfig::new(40, 0.05);
    config.sqp = config.sqp.with_tol(1e-10);
    config.sqp.max_iter = 100;
    let mut s = Solver::new(config).unwrap();
    let w = SVector::<f64, NY>::from_column_slice(&[10.0, 50.0, 1.0, 1.0, 0.01]);
    s.set_weight_all(&SMatrix::from_diagonal(&w)).unwrap();
    let wn = SVector::<f64, NYN>::from_column_slice(&[100.0, 500.0, 10.0, 10.0]);
    s.set_terminal_weight(&SMatrix::from_diagonal(&wn)).unwrap();
    // From hanging down (θ = π) to a reference 1 m away: large residuals all along.
    let x0 = SVector::<f64, NX>::new(0.0, 2.5, 0.0, 0.0);
    s.set_reference_all(&SVector::from_column_slice(&[1.0, 0.0, 0.0, 0.0, 0.0]))
        .unwrap();
    s.set_terminal_reference(&SVector::from_column_slice(&[1.0, 0.0, 0.0, 0.0]))
        .unwrap();
    s.set_x0(&x0).unwrap();
    s.cold_start();
    converges_and_stays_put(&mut s, "cart_pole");
}

/// A model that cannot be evaluated: after a converged solve, slots that make `m − X_u̇ = 0`.
#[test]
fn nan_model_evaluations_are_never_converged() {
    use generated::bluerov2::{Model, Solver, NP, NX, NY};
    let mut s = Solver::new(SolverConfig::new(10, 0.05)).unwrap();
    let mut y = SVector::<f64, NY>::zeros();
    y[0] = 1.0;
    s.set_reference_all(&y).unwrap();
    s.set_x0(&SVector::<f64, NX>::zeros()).unwrap();
    assert_eq!(s.solve().status, SqpStatus::Converged);
    let mut p = SVector::<f64, NP>::from_column_slice(&Model::PARAM_DEFAULTS);
    let i = Model::PARAM_NAMES
        .iter()
        .position(|n| *n == "x_udot")
        .unwrap();
    p[i] = 11.5;
    s.set_params_all(&p).unwrap();
    for hessian in [Hessian::Exact, Hessian::GaussNewton] {
        let mut settings = *s.settings();
        settings.hessian = hessian;
        s.set_settings(settings).unwrap();
        let stats = s.solve();
        assert_eq!(
            stats.status,
            SqpStatus::NonFiniteIterate,
            "{hessian}: {stats:?}"
        );
        assert!(!stats.status.is_usable());
    }
}

#[test]
fn a_time_budget_ends_the_solve_with_time_limit_and_a_finite_iterate() {
    use generated::bluerov2::{Solver, NX, NY};
    let mut s = Solver::new(SolverConfig::new(40, 0.05)).unwrap();
    let mut settings = *s.settings();
    settings.max_time = 1e-5;
    s.set_settings(settings).unwrap();
    let mut y = SVector::<f64, NY>::zeros();
    y[0] = 5.0;
    y[5] = 2.0;
    s.set_reference_all(&y).unwrap();
    s.set_x0(&SVector::<f64, NX>::zeros()).unwrap();
    let stats = s.solve();
    assert_eq!(stats.status, SqpStatus::TimeLimit, "{stats:?}");
    assert!(s.controls().iter().all(|u| u.iter().all(|v| v.is_finite())));
}

#[test]
fn invalid_settings_are_rejected_and_change_nothing() {
    use generated::bluerov2::Solver;
    let mut s = Solver::new(SolverConfig::new(10, 0.05)).unwrap();
    let good = *s.settings();
    let mut cases = Vec::new();
    for t in [0.0, -1.0, f64::INFINITY, f64::NAN] {
        cases.push(good.with_tol(t));
    }
    let mut c = good;
    c.max_iter = 0;
    cases.push(c);
    for t in [0.0, f64::NAN, -1.0] {
        let mut c = good;
        c.max_time = t;
        cases.push(c);
    }
    let mut c = good;
    c.filter.armijo = 1.5;
    cases.push(c);
    for bad in cases {
        assert!(s.set_settings(bad).is_err(), "accepted {bad:?}");
        assert_eq!(*s.settings(), good);
    }
    let mut config = SolverConfig::new(10, 0.05);
    config = config.with_qp_max_iter(0);
    assert!(Solver::new(config).is_err());
}
