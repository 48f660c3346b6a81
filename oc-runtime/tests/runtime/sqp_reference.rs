//! The full SQP reproduces the independently solved open-loop reference problem
//! (`tests/data/bluerov2_open_loop_N20.json`, KKT residuals below 1e-11 there) with both
//! QP back ends, from the stated initial guess.

use generated::bluerov2::{Solver, NU, NX, NY, NYN};
use nalgebra::{SMatrix, SVector};
use oc_runtime::qp::QpBackend;
use oc_runtime::sqp::{Hessian, SolverConfig, SqpStatus};

use crate::common::data::{data_file, floats};

fn reference() -> serde_json::Value {
    data_file("bluerov2_open_loop_N20.json")
}

fn solve_reference(qp: QpBackend, hessian: Hessian) -> (Solver, serde_json::Value) {
    solve_reference_to(qp, hessian, true)
}

/// With `tight`, to the reference's own KKT level; else with the default tolerances.
fn solve_reference_to(qp: QpBackend, hessian: Hessian, tight: bool) -> (Solver, serde_json::Value) {
    let json = reference();
    let pb = &json["problem"];
    let n = pb["N"].as_u64().unwrap() as usize;
    let dt = pb["dt_s"].as_f64().unwrap();
    let mut config = SolverConfig::new(n, dt).with_qp(qp);
    if tight {
        config.sqp = config.sqp.with_tol(1e-10);
        config.sqp.tol.stat = 1e-9;
        config.sqp.tol.comp = 1e-8; // the interior-point QPs stop at complementarity ~1e-10
        config = config.with_qp_tol(oc_runtime::sqp::KktTolerances::uniform(1e-11));
    }
    config.sqp.hessian = hessian;
    let mut solver = Solver::new(config).unwrap();
    solver.set_x0_slice(&floats(&pb["x0"])).unwrap();
    let w =
        SMatrix::<f64, NY, NY>::from_diagonal(&SVector::from_column_slice(&floats(&pb["W_diag"])));
    let wn = SMatrix::<f64, NYN, NYN>::from_diagonal(&SVector::from_column_slice(&floats(
        &pb["W_N_diag"],
    )));
    solver.set_weight_all(&w).unwrap();
    solver.set_terminal_weight(&wn).unwrap();
    solver
        .set_reference_all(&SVector::from_column_slice(&floats(&pb["y_ref"])))
        .unwrap();
    solver
        .set_terminal_reference(&SVector::from_column_slice(&floats(&pb["x_ref_terminal"])))
        .unwrap();
    let lb = SVector::<f64, NU>::from_column_slice(&floats(&pb["control_bounds"]["lower"]));
    let ub = SVector::<f64, NU>::from_column_slice(&floats(&pb["control_bounds"]["upper"]));
    solver.set_control_bounds_all(&lb, &ub).unwrap();
    solver.cold_start(); // x = x0 = 0 and u = 0 on every stage, as the file states
    let stats = solver.solve();
    assert_eq!(
        stats.status,
        SqpStatus::Converged,
        "{qp}, {hessian}: {stats:?}"
    );
    (solver, json)
}

fn check(qp: QpBackend, hessian: Hessian) {
    let (solver, json) = solve_reference(qp, hessian);
    let sol = &json["solution"];
    let tol = &json["suggested_tolerances"];
    let cost_ref = sol["optimal_cost"].as_f64().unwrap();
    let cost = solver.cost();
    let rel = (cost - cost_ref).abs() / cost_ref.abs();
    assert!(
        rel <= tol["cost_relative"].as_f64().unwrap(),
        "{qp}: cost {cost} vs {cost_ref} (relative {rel:e})"
    );
    let (u_tol, x_tol) = (
        tol["u_absolute"].as_f64().unwrap(),
        tol["x_absolute"].as_f64().unwrap(),
    );
    for (k, row) in sol["U"].as_array().unwrap().iter().enumerate() {
        let e = (solver.controls()[k] - SVector::<f64, NU>::from_column_slice(&floats(row))).amax();
        assert!(e <= u_tol, "{qp}: u_{k} differs by {e:e}");
    }
    for (k, row) in sol["X"].as_array().unwrap().iter().enumerate() {
        let e = (solver.states()[k] - SVector::<f64, NX>::from_column_slice(&floats(row))).amax();
        assert!(e <= x_tol, "{qp}: x_{k} differs by {e:e}");
    }
}

#[test]
fn riccati_reproduces_the_reference_solution_with_every_hessian() {
    check(QpBackend::Riccati, Hessian::Exact);
    check(QpBackend::Riccati, Hessian::GaussNewton);
    check(QpBackend::Riccati, Hessian::Auto);
}

/// With clarabel the exact Hessian must be convexified stage by stage (`sqp::regularise`), which
/// on this problem shifts it by the Hessian's own size; Gauss–Newton is the combination to use.
#[test]
fn clarabel_reproduces_the_reference_solution() {
    check(QpBackend::Clarabel, Hessian::GaussNewton);
}

/// Near the solution an exact-Hessian iteration may keep the previous iteration's curvature
/// when the step is predicted to end within the tolerances (`REUSE_TOL` in `sqp/solve.rs`).
/// With the default tolerances it does so on this problem at the last step. The solve then
/// converges in the 6 iterations it took with the curvature built at every iteration. The
/// reused step takes stationarity from 6.5e-6 to 2.0e-9 (`oc solve
/// tests/data/bluerov2_open_loop_N20.json --hessian exact --max-iter k`), where a fresh one
/// reached 4.3e-13. The cost still matches the reference's to 1e-9 (relative), and every
/// control to 1e-5. At the tight tolerances of `check` the prediction says no (a step to 2e-9
/// would not be within them): the curvature is built at every iteration there.
#[test]
fn the_exact_solve_reuses_the_curvature_for_its_last_step() {
    let (solver, json) = solve_reference_to(QpBackend::Riccati, Hessian::Exact, false);
    let stats = solver.stats();
    assert_eq!(stats.curvature_reuses, 1, "{stats:?}");
    assert!(stats.iterations <= 6, "{stats:?}");
    let sol = &json["solution"];
    let cost_ref = sol["optimal_cost"].as_f64().unwrap();
    let rel = (solver.cost() - cost_ref).abs() / cost_ref;
    assert!(rel <= 1e-9, "cost {} vs {cost_ref}", solver.cost());
    for (k, row) in sol["U"].as_array().unwrap().iter().enumerate() {
        let e = (solver.controls()[k] - SVector::<f64, NU>::from_column_slice(&floats(row))).amax();
        assert!(e <= 1e-5, "u_{k} differs by {e:e}");
    }
    let (tight, _) = solve_reference(QpBackend::Riccati, Hessian::Exact);
    assert_eq!(tight.stats().curvature_reuses, 0, "{:?}", tight.stats());
}
