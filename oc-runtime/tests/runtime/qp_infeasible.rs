//! Infeasible QPs end with a status that is not `Solved`, without a panic or a NaN.

use nalgebra::{Matrix2, Vector2};
use oc_runtime::qp::{
    ClarabelQpSettings, ClarabelQpSolver, OcpQp, QpSolution, QpSolver, QpStatus, RiccatiSettings,
    RiccatiSolver,
};

/// Double integrator, x_0 = 0, |u| <= 1: the position after `n` steps is at most
/// about n^2 dt^2 / 2, but the terminal bound demands 100.
fn unreachable_target(n: usize) -> OcpQp<2, 1> {
    let dt = 0.1;
    let mut qp = OcpQp::<2, 1>::new(n);
    for st in &mut qp.stages {
        st.a = Matrix2::new(1.0, dt, 0.0, 1.0);
        st.b = Vector2::new(0.5 * dt * dt, dt);
        st.q = Matrix2::identity();
        st.r[(0, 0)] = 0.1;
        st.u_lb[0] = -1.0;
        st.u_ub[0] = 1.0;
    }
    qp.terminal.q = Matrix2::identity();
    qp.terminal.x_lb[0] = 100.0;
    qp
}

/// Contradictory bounds through the dynamics at an intermediate stage: x_2 must be far away.
fn unreachable_intermediate(n: usize) -> OcpQp<2, 1> {
    let mut qp = unreachable_target(n);
    qp.terminal.x_lb[0] = f64::NEG_INFINITY;
    qp.stages[2].x_lb[0] = 50.0;
    qp.stages[2].x_ub[0] = 51.0;
    qp
}

fn check_not_solved(qp: &OcpQp<2, 1>) {
    let n = qp.horizon();
    let mut ric = RiccatiSolver::<2, 1>::new(n, RiccatiSettings::default());
    let mut sol = QpSolution::new(n);
    let info = ric.solve(qp, &mut sol).expect("valid data");
    assert_ne!(info.status, QpStatus::Solved, "riccati: {info:?}");
    assert!(sol.is_finite(), "riccati left a non-finite value");
    println!("riccati: {info:?}");

    let mut cla = ClarabelQpSolver::<2, 1>::new(n, ClarabelQpSettings::default());
    let mut sol = QpSolution::new(n);
    let info = cla.solve(qp, &mut sol).expect("valid data");
    assert_ne!(info.status, QpStatus::Solved, "clarabel: {info:?}");
    assert!(sol.is_finite(), "clarabel left a non-finite value");
    println!("clarabel: {info:?}");
}

#[test]
fn unreachable_terminal_bound() {
    for n in [3, 10, 30] {
        check_not_solved(&unreachable_target(n));
    }
}

#[test]
fn unreachable_intermediate_bound() {
    for n in [3, 10] {
        check_not_solved(&unreachable_intermediate(n));
    }
}

#[test]
fn riccati_reports_primal_infeasible() {
    let qp = unreachable_target(10);
    let mut ric = RiccatiSolver::<2, 1>::new(10, RiccatiSettings::default());
    let mut sol = QpSolution::new(10);
    let info = ric.solve(&qp, &mut sol).expect("valid data");
    assert_eq!(info.status, QpStatus::PrimalInfeasible, "{info:?}");
}

#[test]
fn indefinite_hessian_is_a_numerical_failure_not_nan() {
    // R = -1 with no input bounds: unbounded below; the reduced Hessian is not positive definite.
    let mut qp = unreachable_target(5);
    qp.terminal.x_lb[0] = f64::NEG_INFINITY;
    for st in &mut qp.stages {
        st.r[(0, 0)] = -1.0;
        st.rv[0] = 1.0;
        st.u_lb[0] = f64::NEG_INFINITY;
        st.u_ub[0] = f64::INFINITY;
    }
    let mut ric = RiccatiSolver::<2, 1>::new(5, RiccatiSettings::default());
    let mut sol = QpSolution::new(5);
    let info = ric.solve(&qp, &mut sol).expect("valid data");
    assert!(
        matches!(
            info.status,
            QpStatus::NumericalFailure | QpStatus::DualInfeasible
        ),
        "{info:?}"
    );
    assert!(sol.is_finite());
}
