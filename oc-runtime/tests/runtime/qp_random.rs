//! Random feasible QPs with active input and state bounds: both back ends agree on the primal
//! solution and the objective, and both satisfy the KKT conditions.

use crate::common::qp::{active_count, kkt_residuals, primal_diff, random_qp, Gen};
use oc_runtime::qp::{
    ClarabelQpSettings, ClarabelQpSolver, KktTolerances, OcpQp, QpSolution, QpSolver, QpStatus,
    RiccatiSettings, RiccatiSolver,
};

fn tight() -> RiccatiSettings {
    {
        let mut s = RiccatiSettings::default();
        s.tol = KktTolerances::uniform(1e-10);
        s
    }
}

fn clarabel_tight() -> ClarabelQpSettings {
    {
        let mut s = ClarabelQpSettings::default();
        s.tol = KktTolerances::uniform(1e-10);
        s.max_iter = 200;
        s.verbose = false;
        s
    }
}

/// Solves with both back ends, checks agreement and KKT; returns the riccati solution.
fn compare<const NX: usize, const NU: usize>(qp: &OcpQp<NX, NU>) -> QpSolution<NX, NU> {
    let n = qp.horizon();
    let mut ric = RiccatiSolver::<NX, NU>::new(n, tight());
    let mut sol_r = QpSolution::new(n);
    let info_r = ric.solve(qp, &mut sol_r).expect("valid QP");
    assert_eq!(info_r.status, QpStatus::Solved, "riccati: {info_r:?}");

    let mut cla = ClarabelQpSolver::<NX, NU>::new(n, clarabel_tight());
    let mut sol_c = QpSolution::new(n);
    let info_c = cla.solve(qp, &mut sol_c).expect("valid QP");
    assert_eq!(info_c.status, QpStatus::Solved, "clarabel: {info_c:?}");

    let dp = primal_diff(&sol_r, &sol_c);
    assert!(dp < 1e-7, "N = {n}: primal difference {dp:e}");
    let (fr, fc) = (info_r.objective, info_c.objective);
    assert!(
        (fr - fc).abs() < 1e-7 * (1.0 + fr.abs()),
        "N = {n}: objectives {fr} vs {fc}"
    );
    assert!((fr - qp.objective(&sol_r)).abs() < 1e-12 * (1.0 + fr.abs()));

    let kr = kkt_residuals(qp, &sol_r);
    assert!(kr.max() < 1e-8, "riccati KKT: {kr:?}");
    let kc = kkt_residuals(qp, &sol_c);
    assert!(kc.max() < 1e-6, "clarabel KKT: {kc:?}");
    assert!(sol_r.is_finite() && sol_c.is_finite());
    sol_r
}

#[test]
fn input_bounds_active_nx12_nu4() {
    let g = Gen {
        input_bounds: true,
        state_bounds: false,
        grad_scale: 3.0,
    };
    for (n, seed) in [(5, 21), (10, 22), (20, 23)] {
        let qp = random_qp::<12, 4>(n, seed, g);
        let sol = compare(&qp);
        let (_, au) = active_count(&sol, 1e-6);
        assert!(au > 0, "N = {n}: no input bound active");
    }
}

#[test]
fn state_and_input_bounds_active_nx12_nu4() {
    let g = Gen {
        input_bounds: true,
        state_bounds: true,
        grad_scale: 3.0,
    };
    for (n, seed) in [(5, 31), (10, 32), (20, 33)] {
        let qp = random_qp::<12, 4>(n, seed, g);
        let sol = compare(&qp);
        let (ax, au) = active_count(&sol, 1e-6);
        assert!(ax > 0 && au > 0, "N = {n}: active state {ax}, input {au}");
    }
}

#[test]
fn state_bounds_only_nx12_nu4() {
    let g = Gen {
        input_bounds: false,
        state_bounds: true,
        grad_scale: 3.0,
    };
    for (n, seed) in [(5, 41), (10, 42), (20, 43)] {
        let qp = random_qp::<12, 4>(n, seed, g);
        let sol = compare(&qp);
        let (ax, _) = active_count(&sol, 1e-6);
        assert!(ax > 0, "N = {n}: no state bound active");
    }
}

#[test]
fn small_dimensions_nx2_nu1() {
    let g = Gen {
        input_bounds: true,
        state_bounds: true,
        grad_scale: 3.0,
    };
    let mut active = (0, 0);
    for (n, seed) in [(3, 51), (10, 52), (30, 53)] {
        let qp = random_qp::<2, 1>(n, seed, g);
        let sol = compare(&qp);
        let a = active_count(&sol, 1e-6);
        active = (active.0 + a.0, active.1 + a.1);
    }
    assert!(active.0 > 0 && active.1 > 0, "active {active:?}");
}

#[test]
fn solver_is_reusable_across_problems() {
    let g = Gen {
        input_bounds: true,
        state_bounds: true,
        grad_scale: 3.0,
    };
    let n = 10;
    let mut ric = RiccatiSolver::<12, 4>::new(n, tight());
    for seed in 60..64 {
        let qp = random_qp::<12, 4>(n, seed, g);
        let mut sol = QpSolution::new(n);
        let info = ric.solve(&qp, &mut sol).expect("valid QP");
        assert_eq!(info.status, QpStatus::Solved, "{info:?}");
        assert!(kkt_residuals(&qp, &sol).max() < 1e-8);
    }
    // Then one without bounds: stale bound state must not leak in.
    let qp = random_qp::<12, 4>(
        n,
        70,
        Gen {
            input_bounds: false,
            state_bounds: false,
            grad_scale: 1.0,
        },
    );
    let mut sol = QpSolution::new(n);
    let info = ric.solve(&qp, &mut sol).expect("valid QP");
    assert_eq!(info.status, QpStatus::Solved);
    assert!(kkt_residuals(&qp, &sol).max() < 1e-9);
}
