//! The Riccati solver makes no heap allocation in `solve` after construction.

use crate::common::qp::{random_qp, Gen};
use crate::counting::allocations;
use oc_runtime::qp::{QpSolution, QpSolver, QpStatus, RiccatiSettings, RiccatiSolver};

#[test]
fn riccati_solve_does_not_allocate() {
    let g = Gen {
        input_bounds: true,
        state_bounds: true,
        grad_scale: 3.0,
    };
    let n = 20;
    let qps: Vec<_> = (0..5).map(|s| random_qp::<12, 4>(n, 200 + s, g)).collect();
    let mut sols: Vec<QpSolution<12, 4>> = (0..qps.len()).map(|_| QpSolution::new(n)).collect();
    let mut solver = RiccatiSolver::<12, 4>::new(n, RiccatiSettings::default());
    let mut warm = RiccatiSolver::<12, 4>::new(n, {
        let mut s = RiccatiSettings::default();
        s.warm_start = true;
        s
    });
    // The active-set guess on input bounds only (it is not tried with active state bounds).
    let input_bounds = Gen {
        state_bounds: false,
        ..g
    };
    let guess_qp = random_qp::<12, 4>(n, 300, input_bounds);
    let mut guess_sol = QpSolution::<12, 4>::new(n);
    let mut guessing = RiccatiSolver::<12, 4>::new(n, {
        let mut s = RiccatiSettings::default();
        s.warm_start = true;
        s.active_set_guess = true;
        s
    });
    let first = solver.solve(&qps[0], &mut sols[0]).expect("valid");
    assert_eq!(first.status, QpStatus::Solved);
    guessing.solve(&guess_qp, &mut guess_sol).expect("valid");

    let before = allocations();
    let mut statuses = [QpStatus::NumericalFailure; 10];
    for (i, status) in statuses.iter_mut().enumerate() {
        let j = i % qps.len();
        let s = if i % 2 == 0 { &mut solver } else { &mut warm };
        match s.solve(&qps[j], &mut sols[j]) {
            Ok(info) => *status = info.status,
            Err(_) => *status = QpStatus::NumericalFailure,
        }
    }
    // From its own solution the guess holds; from a cleared one it falls back to the IPM.
    let hit = guessing.solve(&guess_qp, &mut guess_sol).expect("valid");
    guess_sol.lam_u_lb.iter_mut().for_each(|l| l.fill(0.0));
    guess_sol.lam_u_ub.iter_mut().for_each(|l| l.fill(0.0));
    let miss = guessing.solve(&guess_qp, &mut guess_sol).expect("valid");
    let after = allocations();
    assert_eq!(
        after - before,
        0,
        "solve allocated {} times",
        after - before
    );
    assert!(
        statuses.iter().all(|s| *s == QpStatus::Solved),
        "{statuses:?}"
    );
    assert!(
        hit.active_set_guess && hit.status == QpStatus::Solved,
        "{hit:?}"
    );
    assert!(
        miss.iterations > 1 && miss.status == QpStatus::Solved,
        "{miss:?}"
    );
}

#[test]
fn counter_sees_allocations() {
    let before = allocations();
    let v = std::hint::black_box(vec![1u8; 100]);
    assert!(allocations() > before);
    drop(v);
}

/// With general constraints (hard and soft, on inputs and states): after the first solve has
/// shaped the solver and the solution, neither `solve` nor the prepared solve allocates.
#[test]
fn riccati_solve_with_rows_does_not_allocate() {
    use nalgebra::SVector;
    use oc_runtime::qp::{QpRow, SlackPenalty};
    let g = Gen {
        input_bounds: true,
        state_bounds: false,
        grad_scale: 3.0,
    };
    let n = 20;
    let mut qp = random_qp::<12, 4>(n, 400, g);
    for k in 0..=n {
        let mut d = SVector::<f64, 4>::zeros();
        let mut c = SVector::<f64, 12>::zeros();
        c[2] = 1.0;
        if k < n {
            d[0] = 1.0;
            d[1] = -1.0;
            qp.rows[k].push(QpRow::new(SVector::zeros(), d, -0.5, 0.5));
        }
        let soft = QpRow::new(c, SVector::zeros(), -0.2, 0.2).soft(SlackPenalty::new(1.0, 10.0));
        qp.rows[k].push(soft);
    }
    let mut solver = RiccatiSolver::<12, 4>::new(n, RiccatiSettings::default());
    let mut rti = RiccatiSolver::<12, 4>::new(n, {
        let mut s = RiccatiSettings::default();
        s.warm_start = true;
        s.active_set_guess = true;
        s
    });
    let mut sol = QpSolution::new(n);
    let mut rti_sol = QpSolution::new(n);
    assert_eq!(
        solver.solve(&qp, &mut sol).expect("valid").status,
        QpStatus::Solved
    );
    rti.solve(&qp, &mut rti_sol).expect("valid");

    let before = allocations();
    let mut statuses = [QpStatus::NumericalFailure; 4];
    for (i, status) in statuses.iter_mut().enumerate() {
        qp.x0[0] += 0.01;
        *status = solver
            .solve(&qp, &mut sol)
            .map_or(QpStatus::NumericalFailure, |i| i.status);
        if i % 2 == 1 {
            let prepared = rti
                .prepare(&qp, &rti_sol)
                .and_then(|()| rti.solve_prepared(&qp, &mut rti_sol));
            *status = prepared.map_or(QpStatus::NumericalFailure, |i| i.status);
        }
    }
    let after = allocations();
    assert_eq!(
        after - before,
        0,
        "solve allocated {} times",
        after - before
    );
    assert!(
        statuses.iter().all(|s| *s == QpStatus::Solved),
        "{statuses:?}"
    );
}
