//! Nothing in solve / prepare / feedback / shift / the setters allocates (counting allocator).

use nalgebra::{SMatrix, SVector};
use oc_runtime::model::Dynamics;
use oc_runtime::sqp::{Hessian, SolverConfig};

use crate::counting::allocations;

#[test]
fn the_hot_path_does_not_allocate_with_any_hessian() {
    for hessian in [Hessian::Exact, Hessian::GaussNewton, Hessian::Auto] {
        hot_path(hessian);
    }
}

fn hot_path(hessian: Hessian) {
    use generated::bluerov2::{Model, Solver, NP, NU, NX, NY, NYN};
    let mut s = Solver::new(SolverConfig::new(20, 0.05)).unwrap();
    let mut settings = *s.settings();
    settings.hessian = hessian;
    s.set_settings(settings).unwrap();
    let mut rti = *s.rti_settings();
    rti.hessian = hessian;
    s.set_rti_settings(rti).unwrap();
    let w = SMatrix::<f64, NY, NY>::from_diagonal(&SVector::from_element(10.0));
    let wn = SMatrix::<f64, NYN, NYN>::from_diagonal(&SVector::from_element(10.0));
    let mut y = SVector::<f64, NY>::zeros();
    let p = SVector::<f64, NP>::from_column_slice(&Model::PARAM_DEFAULTS);
    let mut x = SVector::<f64, NX>::zeros();
    s.solve(); // first call outside the count
    let before = allocations();
    for step in 0..20 {
        // Far references (saturated inputs, large multipliers) and near ones.
        y[0] = if step % 2 == 0 {
            0.1 * step as f64
        } else {
            8.0
        };
        y[5] = 0.3 * step as f64;
        s.set_reference_all(&y).unwrap();
        s.set_reference(3, &y).unwrap();
        s.set_terminal_reference(&y.fixed_rows::<12>(0).into_owned())
            .unwrap();
        s.set_weight_all(&w).unwrap();
        s.set_terminal_weight(&wn).unwrap();
        s.set_params_all(&p).unwrap();
        s.set_params(5, &p).unwrap();
        s.set_control_bounds_all(&SVector::from_element(-40.0), &SVector::from_element(40.0))
            .unwrap();
        s.set_x0(&x).unwrap();
        let _ = s.set_x0(&SVector::<f64, NX>::from_element(f64::NAN)); // rejected, no allocation
        s.solve();
        s.shift();
        s.prepare();
        s.feedback(&x).unwrap();
        x = s.states()[1];
        let u: SVector<f64, NU> = *s.first_control();
        assert!(u.iter().all(|v| v.is_finite()));
    }
    let after = allocations();
    assert_eq!(
        after - before,
        0,
        "allocations in the solver's hot path ({hessian})"
    );
}

/// With general constraints (hard input rows, soft depth rows, a terminal row) and the
/// iteration log on: after one pass of the loop has shaped the memory, neither the loop nor the
/// constraint setters allocate.
#[test]
fn the_hot_path_does_not_allocate_with_constraints() {
    use generated::bluerov2::{Solver, NU, NX, NY};
    use oc_runtime::qp::{QpRow, SlackPenalty};
    use oc_runtime::sqp::{ConstraintSet, LinearConstraint};
    let mut s = Solver::new(SolverConfig::new(20, 0.05)).unwrap();
    let unit_u = |i: usize| SVector::<f64, NU>::from_fn(|j, _| f64::from(u8::from(i == j)));
    let unit_x = |i: usize| SVector::<f64, NX>::from_fn(|j, _| f64::from(u8::from(i == j)));
    let soft = SlackPenalty::new(100.0, 1000.0);
    let path = [
        LinearConstraint::new(
            "surge_sway",
            QpRow::new(SVector::zeros(), unit_u(0) + unit_u(1), -50.0, 50.0),
        ),
        LinearConstraint::new(
            "depth",
            QpRow::new(unit_x(2), SVector::zeros(), -0.5, 0.5).soft(soft),
        ),
    ];
    let terminal = [LinearConstraint::new(
        "final_depth",
        QpRow::new(unit_x(2), SVector::zeros(), -0.2, 0.2).soft(soft),
    )];
    s.set_constraints(ConstraintSet::Path, &path).unwrap();
    s.set_constraints(ConstraintSet::Terminal, &terminal)
        .unwrap();
    let mut settings = *s.settings();
    settings.log_iterations = true;
    s.set_settings(settings).unwrap();
    let w = SMatrix::<f64, NY, NY>::from_diagonal(&SVector::from_element(10.0));
    s.set_weight_all(&w).unwrap();
    let mut y = SVector::<f64, NY>::zeros();
    let mut x = SVector::<f64, NX>::zeros();
    let mut step = |s: &mut Solver, i: usize, x: &mut SVector<f64, NX>| {
        y[0] = 3.0 + 0.1 * i as f64;
        y[2] = if i.is_multiple_of(2) { 1.0 } else { -1.0 };
        s.set_reference_all(&y).unwrap();
        s.set_constraint_bounds(ConstraintSet::Path, None, 1, -0.5 - 0.01 * i as f64, 0.5)
            .unwrap();
        s.set_constraint_softness(ConstraintSet::Path, Some(3), 1, Some(soft), None)
            .unwrap();
        let _ = s.set_constraint_bounds(ConstraintSet::Path, None, 9, 0.0, 1.0); // rejected
        s.set_x0(x).unwrap();
        s.solve();
        s.shift();
        s.prepare();
        s.feedback(x).unwrap();
        *x = s.states()[1];
        assert!(s.first_control().iter().all(|v| v.is_finite()));
        assert!(s
            .stats()
            .soft_violation
            .is_none_or(|v| v.amount.is_finite()));
    };
    step(&mut s, 0, &mut x); // shapes the memory, outside the count
    let before = allocations();
    for i in 1..15 {
        step(&mut s, i, &mut x);
    }
    let after = allocations();
    assert_eq!(
        after - before,
        0,
        "allocations in the hot path with constraints"
    );
    assert!(!s.iteration_log().is_empty());
}

/// The BlueROV2 with input rates (`RateSolver`): the RTI loop with its rate limits on, and
/// the rate setters, allocate nothing.
#[test]
fn the_rate_limited_rti_loop_does_not_allocate() {
    use generated::bluerov2::{RateModel, RateSolver, NU, NX, NY_RATES};
    let mut s = RateSolver::new(SolverConfig::new(20, 0.05)).unwrap();
    let w = SMatrix::<f64, NY_RATES, NY_RATES>::from_diagonal(&SVector::from_element(10.0));
    s.set_weight_all(&w).unwrap();
    let mut y = SVector::<f64, NY_RATES>::zeros();
    let (mut x, mut u) = (SVector::<f64, NX>::zeros(), SVector::<f64, NU>::zeros());
    s.set_rate_bounds(None, &SVector::repeat(-2.0), &SVector::repeat(2.0))
        .unwrap();
    s.prepare();
    s.feedback(&RateModel::state(&x, &u)).unwrap(); // first call outside the count
    let before = allocations();
    for step in 0..20 {
        y[0] = if step % 2 == 0 {
            0.1 * step as f64
        } else {
            8.0
        };
        s.set_reference_all(&y).unwrap();
        s.set_rate_bounds(
            Some(step % 20),
            &SVector::repeat(-1.0),
            &SVector::repeat(1.0),
        )
        .unwrap();
        s.set_rate_weight(None, &SVector::repeat(0.1)).unwrap();
        s.prepare();
        s.feedback(&RateModel::state(&x, &u)).unwrap();
        u = *s.first_control();
        x[0] += 0.01;
        s.shift();
    }
    assert_eq!(
        allocations() - before,
        0,
        "the rate-limited RTI loop allocated"
    );
}
