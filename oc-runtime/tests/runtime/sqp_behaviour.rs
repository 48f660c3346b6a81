//! SQP and RTI behaviour: bad input is rejected without corrupting the solver, RTI in closed loop
//! approaches the converged SQP solution, and the SQP on the cart-pole satisfies first-order
//! optimality checked independently (single-shooting finite differences).

use nalgebra::{SMatrix, SVector};
use oc_runtime::integrator::rk4_step;
use oc_runtime::model::Dynamics;
use oc_runtime::sqp::{SolverConfig, SqpError, SqpStatus};

/// BlueROV2 setpoint problem with the paper's weights.
fn bluerov2_solver(n: usize) -> generated::bluerov2::Solver {
    use generated::bluerov2::{Solver, NY, NYN};
    let mut s = Solver::new(SolverConfig::new(n, 0.05)).unwrap();
    let q = [
        300.0, 300.0, 150.0, 10.0, 10.0, 150.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0,
    ];
    let mut w = [0.0; NY];
    w[..12].copy_from_slice(&q);
    w[12..].copy_from_slice(&[0.01, 0.01, 0.01, 0.005]);
    s.set_weight_all(&SMatrix::<f64, NY, NY>::from_diagonal(
        &SVector::from_column_slice(&w),
    ))
    .unwrap();
    s.set_terminal_weight(&SMatrix::<f64, NYN, NYN>::from_diagonal(
        &SVector::from_column_slice(&q),
    ))
    .unwrap();
    let mut y = SVector::<f64, NY>::zeros();
    y[0] = 1.0;
    y[1] = -0.5;
    y[2] = 0.5;
    y[5] = 0.3;
    s.set_reference_all(&y).unwrap();
    s.set_terminal_reference(&y.fixed_rows::<12>(0).into_owned())
        .unwrap();
    s
}

#[test]
fn rejected_input_leaves_the_solver_intact() {
    use generated::bluerov2::{NP, NU, NX, NY};
    let mut a = bluerov2_solver(20);
    let mut b = bluerov2_solver(20);
    let bad_x = SVector::<f64, NX>::from_element(f64::NAN);
    assert!(matches!(
        a.set_x0(&bad_x),
        Err(SqpError::NonFinite { what: "x0", .. })
    ));
    assert!(matches!(
        a.feedback(&bad_x),
        Err(SqpError::NonFinite { .. })
    ));
    let mut bad_y = SVector::<f64, NY>::zeros();
    bad_y[3] = f64::INFINITY;
    assert!(a.set_reference(4, &bad_y).is_err());
    assert!(a.set_reference_all(&bad_y).is_err());
    assert!(matches!(
        a.set_reference(20, &SVector::zeros()),
        Err(SqpError::StageOutOfRange { .. })
    ));
    let mut bad_p =
        SVector::<f64, NP>::from_column_slice(&generated::bluerov2::Model::PARAM_DEFAULTS);
    bad_p[0] = f64::NAN;
    assert!(a.set_params_all(&bad_p).is_err());
    assert!(a.set_params(3, &bad_p).is_err());
    let lb = SVector::<f64, NU>::from_element(1.0);
    let ub = SVector::<f64, NU>::from_element(-1.0);
    assert!(matches!(
        a.set_control_bounds_all(&lb, &ub),
        Err(SqpError::InvalidBounds { .. })
    ));
    let mut asym = SMatrix::<f64, NY, NY>::identity();
    asym[(0, 1)] = 1.0;
    assert!(matches!(
        a.set_weight_all(&asym),
        Err(SqpError::InvalidWeight { .. })
    ));
    assert!(matches!(
        a.set_x0_slice(&[0.0; 3]),
        Err(SqpError::Length { .. })
    ));

    // The rejected calls changed nothing: both solvers give the same solution.
    let (sa, sb) = (a.solve(), b.solve());
    assert_eq!(sa.status, SqpStatus::Converged);
    assert_eq!(sb.status, SqpStatus::Converged);
    assert_eq!(a.controls(), b.controls());
    assert_eq!(a.states(), b.states());
}

/// A rejected setter leaves the RTI preparation current (the next feedback only solves the
/// prepared QP), for every setter of the problem's data; an accepted one makes it stale.
#[test]
fn rejected_input_keeps_the_rti_preparation() {
    use generated::bluerov2::{NP, NU, NX, NY, NYN};
    let mut s = bluerov2_solver(20);
    s.prepare();
    assert!(s.is_prepared());
    let mut bad_y = SVector::<f64, NY>::zeros();
    bad_y[3] = f64::NAN;
    let mut bad_yn = SVector::<f64, NYN>::zeros();
    bad_yn[0] = f64::INFINITY;
    let mut bad_w = SMatrix::<f64, NY, NY>::identity();
    bad_w[(0, 1)] = 1.0;
    let bad_wn = -SMatrix::<f64, NYN, NYN>::identity();
    let (lo, hi) = (
        SVector::<f64, NU>::repeat(1.0),
        SVector::<f64, NU>::repeat(-1.0),
    );
    let (xlo, xhi) = (
        SVector::<f64, NX>::repeat(1.0),
        SVector::<f64, NX>::repeat(-1.0),
    );
    let mut bad_p =
        SVector::<f64, NP>::from_column_slice(&generated::bluerov2::Model::PARAM_DEFAULTS);
    bad_p[2] = f64::NAN;
    let rejected = [
        s.set_reference(3, &bad_y).is_err(),
        s.set_reference_all(&bad_y).is_err(),
        s.set_reference(20, &SVector::zeros()).is_err(),
        s.set_terminal_reference(&bad_yn).is_err(),
        s.set_weight(2, &bad_w).is_err(),
        s.set_weight_all(&bad_w).is_err(),
        s.set_terminal_weight(&bad_wn).is_err(),
        s.set_control_bounds(1, &lo, &hi).is_err(),
        s.set_control_bounds_all(&lo, &hi).is_err(),
        s.set_state_bounds(4, &xlo, &xhi).is_err(),
        s.set_state_bounds_all(&xlo, &xhi).is_err(),
        s.set_params(5, &bad_p).is_err(),
        s.set_params_all(&bad_p).is_err(),
        s.set_state_guess(21, &SVector::zeros()).is_err(),
        s.set_control_guess(0, &SVector::repeat(f64::NAN)).is_err(),
    ];
    assert!(rejected.iter().all(|r| *r), "{rejected:?}");
    assert!(s.is_prepared(), "a rejected call discarded the preparation");
    s.set_reference(3, &SVector::zeros()).unwrap();
    assert!(
        !s.is_prepared(),
        "an accepted call kept a stale preparation"
    );
}

#[test]
fn invalid_configuration_is_an_error() {
    use generated::bluerov2::Solver;
    assert!(matches!(
        Solver::new(SolverConfig::new(0, 0.05)),
        Err(SqpError::Config(_))
    ));
    assert!(matches!(
        Solver::new(SolverConfig::new(10, f64::NAN)),
        Err(SqpError::Config(_))
    ));
    assert!(matches!(
        Solver::new(SolverConfig::new(10, -0.1)),
        Err(SqpError::Config(_))
    ));
}

#[test]
fn rti_in_closed_loop_approaches_the_converged_solution() {
    use generated::bluerov2::{Model, NP, NX};
    let p = SVector::<f64, NP>::from_column_slice(&Model::PARAM_DEFAULTS);
    let mut rti = bluerov2_solver(20);
    let mut sqp = bluerov2_solver(20);
    let mut x = SVector::<f64, NX>::zeros();
    rti.set_x0(&x).unwrap();
    rti.cold_start();
    let mut gaps = Vec::new();
    for _step in 0..30 {
        // Reference: the converged SQP from the same state (its own warm start).
        sqp.set_x0(&x).unwrap();
        let s = sqp.solve();
        assert_eq!(s.status, SqpStatus::Converged);
        let st = rti.feedback(&x).unwrap();
        assert_eq!(st.status, SqpStatus::RtiStep);
        let u = *rti.first_control();
        gaps.push((u - sqp.first_control()).amax());
        // Plant = the model itself, 4 RK4 substeps.
        x = rk4_step::<Model, 12, 4, { generated::bluerov2::NP }>(&x, &u, &p, 0.05, 4);
        rti.shift();
        rti.prepare();
        sqp.shift();
    }
    // The first RTI step starts from a zero guess far from the optimum (u saturates at 40 N);
    // within a few steps the RTI control is within 1 % of the 40 N bound of the converged one.
    assert!(
        gaps[0] > 1.0,
        "the cold start is far from the solution: {gaps:?}"
    );
    assert!(
        gaps[5..].iter().all(|g| *g < 0.4),
        "RTI does not approach the converged SQP: {gaps:?}"
    );
    assert!(
        gaps[29] < 0.05,
        "RTI does not approach the converged SQP: {gaps:?}"
    );
    // And the vehicle got to the setpoint.
    assert!(
        (x[0] - 1.0).abs() < 0.1 && (x[1] + 0.5).abs() < 0.1,
        "x = {x}"
    );
}

#[test]
fn cart_pole_sqp_satisfies_first_order_optimality() {
    use generated::cart_pole::{Model, Solver, NP, NU, NX, NY, NYN};
    let n = 30;
    let dt = 0.05;
    let mut config = SolverConfig::new(n, dt);
    config.sqp = config.sqp.with_tol(1e-9);
    config.sqp.tol.comp = 1e-8;
    let mut s = Solver::new(config).unwrap();
    let w = SVector::<f64, NY>::from_column_slice(&[10.0, 50.0, 1.0, 1.0, 0.01]);
    s.set_weight_all(&SMatrix::from_diagonal(&w)).unwrap();
    let wn = SVector::<f64, NYN>::from_column_slice(&[100.0, 500.0, 10.0, 10.0]);
    s.set_terminal_weight(&SMatrix::from_diagonal(&wn)).unwrap();
    // Tight force bounds so some are active.
    s.set_control_bounds_all(&SVector::from_element(-8.0), &SVector::from_element(8.0))
        .unwrap();
    let x0 = SVector::<f64, NX>::new(0.0, 0.6, 0.0, 0.0);
    s.set_x0(&x0).unwrap();
    s.cold_start();
    let stats = s.solve();
    eprintln!("{stats:?}");
    assert_eq!(stats.status, SqpStatus::Converged, "{stats:?}");

    // Independent check: single shooting. J(U) = cost of the simulated trajectory; at a KKT point
    // dJ/du_k,i = 0 where u is strictly inside its bounds, ≥ 0 at the lower, ≤ 0 at the upper.
    let p = SVector::<f64, NP>::from_column_slice(&Model::PARAM_DEFAULTS);
    let cost = |us: &[SVector<f64, NU>]| -> f64 {
        let mut x = x0;
        let mut j = 0.0;
        for u in us {
            let y = SVector::<f64, NY>::from_column_slice(&[x[0], x[1], x[2], x[3], u[0]]);
            j += 0.5 * dt * y.component_mul(&w).dot(&y);
            x = rk4_step::<Model, NX, NU, NP>(&x, u, &p, dt, Model::SUBSTEPS);
        }
        j + 0.5 * x.component_mul(&wn).dot(&x)
    };
    let us: Vec<SVector<f64, NU>> = s.controls().to_vec();
    // The multiple-shooting states are the simulated ones.
    let mut x = x0;
    for (k, u) in us.iter().enumerate() {
        assert!((s.states()[k] - x).amax() < 1e-8);
        x = rk4_step::<Model, NX, NU, NP>(&x, u, &p, dt, Model::SUBSTEPS);
    }
    let mut active = 0;
    for k in 0..n {
        let h = 1e-6;
        let (mut up, mut um) = (us.clone(), us.clone());
        up[k][0] += h;
        um[k][0] -= h;
        let g = (cost(&up) - cost(&um)) / (2.0 * h);
        let u = us[k][0];
        if u <= -8.0 + 1e-7 {
            active += 1;
            assert!(
                g >= -1e-5,
                "stage {k}: at the lower bound with gradient {g}"
            );
        } else if u >= 8.0 - 1e-7 {
            active += 1;
            assert!(g <= 1e-5, "stage {k}: at the upper bound with gradient {g}");
        } else {
            assert!(
                g.abs() < 1e-5,
                "stage {k}: interior u = {u} with gradient {g}"
            );
        }
    }
    assert!(active > 0, "the test needs active bounds: U = {us:?}");
}
