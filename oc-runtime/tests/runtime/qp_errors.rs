//! Bad input gives a clear error and leaves the solution untouched.

use crate::common::qp::{random_qp, Gen};
use oc_runtime::qp::{
    AnyQpSolver, ClarabelQpSettings, OcpQp, QpBackend, QpError, QpSolution, QpSolver, QpStatus,
    RiccatiSettings,
};

const G: Gen = Gen {
    input_bounds: true,
    state_bounds: true,
    grad_scale: 3.0,
};

fn solver(backend: QpBackend, n: usize) -> AnyQpSolver<4, 2> {
    // Both back ends' defaults: tolerance 1e-8, 50 and 100 iterations.
    AnyQpSolver::new(
        backend,
        n,
        RiccatiSettings::default(),
        ClarabelQpSettings::default(),
    )
}

fn solvers(n: usize) -> [AnyQpSolver<4, 2>; 2] {
    [
        solver(QpBackend::Riccati, n),
        solver(QpBackend::Clarabel, n),
    ]
}

/// A solved solution, to see that a failing call does not touch it.
fn solved(n: usize) -> QpSolution<4, 2> {
    let qp = random_qp::<4, 2>(n, 7, G);
    let mut sol = QpSolution::new(n);
    let mut s = solver(QpBackend::Riccati, n);
    let info = s.solve(&qp, &mut sol).expect("valid");
    assert_eq!(info.status, QpStatus::Solved);
    sol
}

fn expect_err(qp: &OcpQp<4, 2>, check: impl Fn(&QpError) -> bool) {
    let n = qp.horizon();
    for mut s in solvers(n) {
        let mut sol = solved(n);
        let before = sol.clone();
        let err = s.solve(qp, &mut sol).expect_err("bad data must be refused");
        assert!(check(&err), "{:?}: unexpected error {err:?}", s.backend());
        assert_eq!(sol, before, "{:?} touched the solution", s.backend());
        // The solver still works afterwards.
        let good = random_qp::<4, 2>(n, 8, G);
        let info = s.solve(&good, &mut sol).expect("valid");
        assert_eq!(info.status, QpStatus::Solved);
        println!("{:?}: {err}", s.backend());
    }
}

#[test]
fn nan_in_dynamics() {
    let mut qp = random_qp::<4, 2>(6, 1, G);
    qp.stages[3].a[(1, 2)] = f64::NAN;
    expect_err(&qp, |e| {
        matches!(
            e,
            QpError::NonFinite {
                what: "a",
                stage: 3
            }
        )
    });
}

#[test]
fn infinity_in_cost() {
    let mut qp = random_qp::<4, 2>(6, 1, G);
    qp.stages[0].qv[0] = f64::INFINITY;
    expect_err(&qp, |e| {
        matches!(
            e,
            QpError::NonFinite {
                what: "qv",
                stage: 0
            }
        )
    });
    let mut qp = random_qp::<4, 2>(6, 1, G);
    qp.terminal.q[(0, 0)] = f64::NEG_INFINITY;
    expect_err(&qp, |e| matches!(e, QpError::NonFinite { stage: 6, .. }));
    let mut qp = random_qp::<4, 2>(6, 1, G);
    qp.x0[2] = f64::NAN;
    expect_err(&qp, |e| matches!(e, QpError::NonFinite { what: "x0", .. }));
}

#[test]
fn nan_bound() {
    let mut qp = random_qp::<4, 2>(6, 1, G);
    qp.stages[2].u_ub[1] = f64::NAN;
    expect_err(&qp, |e| {
        matches!(
            e,
            QpError::NonFinite {
                what: "u_ub",
                stage: 2
            }
        )
    });
}

#[test]
fn lower_above_upper() {
    let mut qp = random_qp::<4, 2>(6, 1, G);
    qp.stages[4].x_lb[1] = 2.0;
    qp.stages[4].x_ub[1] = 1.0;
    expect_err(
        &qp,
        |e| matches!(e, QpError::InvalidBounds { stage: 4, index: 1, lower, upper } if *lower == 2.0 && *upper == 1.0),
    );
    let mut qp = random_qp::<4, 2>(6, 1, G);
    qp.stages[1].u_lb[0] = 5.0;
    expect_err(&qp, |e| {
        matches!(
            e,
            QpError::InvalidBounds {
                stage: 1,
                index: 4,
                ..
            }
        )
    });
}

#[test]
fn stage_zero_state_bounds_are_ignored() {
    let mut qp = random_qp::<4, 2>(6, 1, G);
    qp.stages[0].x_lb[0] = 10.0;
    qp.stages[0].x_ub[0] = -10.0;
    for mut s in solvers(6) {
        let mut sol = QpSolution::new(6);
        let info = s
            .solve(&qp, &mut sol)
            .expect("stage-0 state bounds are ignored");
        assert_eq!(info.status, QpStatus::Solved);
    }
}

#[test]
fn horizon_mismatch() {
    let qp = random_qp::<4, 2>(6, 1, G);
    for mut s in solvers(5) {
        let mut sol = QpSolution::new(5);
        let err = s.solve(&qp, &mut sol).expect_err("wrong horizon");
        assert!(
            matches!(
                err,
                QpError::HorizonMismatch {
                    expected: 5,
                    got: 6
                }
            ),
            "{err:?}"
        );
    }
    for mut s in solvers(6) {
        let mut sol = QpSolution::new(4);
        let err = s.solve(&qp, &mut sol).expect_err("wrong solution size");
        assert!(
            matches!(
                err,
                QpError::HorizonMismatch {
                    expected: 6,
                    got: 4
                }
            ),
            "{err:?}"
        );
    }
}

#[test]
fn backend_from_str() {
    assert_eq!("riccati".parse::<QpBackend>(), Ok(QpBackend::Riccati));
    assert_eq!("Clarabel".parse::<QpBackend>(), Ok(QpBackend::Clarabel));
    assert!("hpipm".parse::<QpBackend>().is_err());
    assert_eq!(QpBackend::default(), QpBackend::Riccati);
    assert_eq!(QpBackend::Clarabel.to_string(), "clarabel");
}
