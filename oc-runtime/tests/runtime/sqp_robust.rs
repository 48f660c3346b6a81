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

/// Random abuse of every setter (seeded): stages in and out of range; entries drawn from
/// ordinary numbers, 0, ±1e300, 1e-300, ±inf and NaN; swapped bounds; negative or asymmetric
/// weights; slack penalties of any sign. A rejected call must leave the problem, the iterate and
/// the preparation exactly as they were (compared in full through `Debug`), and the solver must
/// still solve, prepare and feed back without a panic, with a status that is honest
/// (`Converged` only with finite residuals within tolerance).
#[test]
fn random_abuse_of_every_setter_is_rejected_cleanly_or_accepted() {
    use generated::bluerov2::{Solver, NP, NU, NX, NY, NYN};
    use oc_runtime::qp::SlackPenalty;
    use oc_runtime::sqp::ConstraintSet;
    use rand::{Rng, SeedableRng};
    let n = 8;
    let mut s = Solver::new(SolverConfig::new(n, 0.05)).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(44);
    type Rng8 = rand_chacha::ChaCha8Rng;
    fn number(rng: &mut Rng8) -> f64 {
        const ODD: [f64; 8] = [
            0.0,
            -0.0,
            1e300,
            -1e300,
            1e-300,
            f64::INFINITY,
            -f64::INFINITY,
            f64::NAN,
        ];
        if rng.random_bool(0.9) {
            rng.random_range(-5.0..5.0)
        } else {
            ODD[rng.random_range(0..ODD.len())]
        }
    }
    fn vector<const D: usize>(rng: &mut Rng8) -> SVector<f64, D> {
        SVector::from_fn(|_, _| number(rng))
    }
    let snapshot = |s: &Solver| {
        format!(
            "{:?} {:?} {:?} {:?} {}",
            s.ocp(),
            s.states(),
            s.controls(),
            s.x0(),
            s.is_prepared()
        )
    };
    let (mut accepted, mut rejected) = (0, 0);
    for call in 0..3000 {
        if call % 100 == 0 {
            s.prepare();
        }
        let before = snapshot(&s);
        let k = rng.random_range(0..n + 3);
        let result = match rng.random_range(0..14) {
            0 => s.set_x0(&vector::<NX>(&mut rng)),
            1 => s.set_reference(k, &vector::<NY>(&mut rng)),
            2 => s.set_terminal_reference(&vector::<NYN>(&mut rng)),
            3 | 4 => {
                let d = vector::<NY>(&mut rng);
                let mut w = SMatrix::<f64, NY, NY>::from_diagonal(&d);
                if rng.random_bool(0.3) {
                    w[(0, 1)] = number(&mut rng);
                }
                if rng.random_bool(0.5) {
                    s.set_weight(k, &w)
                } else {
                    s.set_weight_all(&w)
                }
            }
            5 => {
                let d = vector::<NYN>(&mut rng);
                s.set_terminal_weight(&SMatrix::from_diagonal(&d))
            }
            6 | 7 => {
                let a = vector::<NU>(&mut rng);
                let b = vector::<NU>(&mut rng);
                if rng.random_bool(0.5) {
                    s.set_control_bounds(k, &a, &b)
                } else {
                    s.set_control_bounds_all(&a.inf(&b), &a.sup(&b))
                }
            }
            8 => {
                let a = vector::<NX>(&mut rng);
                let b = a.add_scalar(rng.random_range(-1.0..100.0));
                s.set_state_bounds(k, &a, &b)
            }
            9 => s.set_params(k, &vector::<NP>(&mut rng)),
            10 => s.set_state_guess(k, &vector::<NX>(&mut rng)),
            11 => s.set_control_guess(k, &vector::<NU>(&mut rng)),
            12 => {
                let set = if rng.random_bool(0.8) {
                    ConstraintSet::Path
                } else {
                    ConstraintSet::Terminal
                };
                let stage = rng.random_bool(0.5).then_some(k);
                let (lb, ub) = (number(&mut rng), number(&mut rng));
                s.set_constraint_bounds(set, stage, rng.random_range(0..4), lb, ub)
            }
            _ => {
                let stage = rng.random_bool(0.5).then_some(k);
                let p = SlackPenalty::new(number(&mut rng), number(&mut rng));
                s.set_constraint_softness(
                    ConstraintSet::Path,
                    stage,
                    rng.random_range(0..4),
                    Some(p),
                    rng.random_bool(0.5).then_some(p),
                )
            }
        };
        match result {
            Ok(()) => accepted += 1,
            Err(e) => {
                rejected += 1;
                assert!(!e.to_string().is_empty());
                assert_eq!(
                    before,
                    snapshot(&s),
                    "call {call}: the rejected call ({e}) changed the solver"
                );
            }
        }
        if call % 300 == 299 {
            let mut config = *s.settings();
            config.max_iter = 5;
            s.set_settings(config).unwrap();
            let stats = s.solve();
            if stats.status == SqpStatus::Converged {
                assert!(stats.kkt.is_finite() && stats.kkt_scaled.within(&config.tol));
            }
            let x0 = *s.x0();
            let _ = s.feedback(&x0);
            s.shift();
        }
    }
    println!("{accepted} calls accepted, {rejected} rejected");
    assert!(accepted > 300 && rejected > 300, "{accepted} / {rejected}");
}
