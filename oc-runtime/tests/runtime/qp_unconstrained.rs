//! Without bounds, both back ends reproduce a dense KKT solve of the QP.

use crate::common::qp::{dense_kkt_solve, pi_diff, primal_diff, random_qp, Gen};
use oc_runtime::qp::{
    ClarabelQpSettings, ClarabelQpSolver, QpSolution, QpSolver, QpStatus, RiccatiSettings,
    RiccatiSolver,
};

const UNCONSTRAINED: Gen = Gen {
    input_bounds: false,
    state_bounds: false,
    grad_scale: 1.0,
};

fn check<const NX: usize, const NU: usize>(n: usize, seed: u64) {
    let qp = random_qp::<NX, NU>(n, seed, UNCONSTRAINED);
    let reference = dense_kkt_solve(&qp);

    let mut ric = RiccatiSolver::<NX, NU>::new(n, RiccatiSettings::default());
    let mut sol = QpSolution::new(n);
    let info = ric.solve(&qp, &mut sol).expect("valid QP");
    assert_eq!(info.status, QpStatus::Solved, "{info:?}");
    assert!(info.iterations <= 2, "{info:?}");
    let (dp, dpi) = (primal_diff(&sol, &reference), pi_diff(&sol, &reference));
    assert!(
        dp < 1e-9 && dpi < 1e-9,
        "riccati vs dense: primal {dp:e}, pi {dpi:e}"
    );
    let obj_ref = qp.objective(&reference);
    assert!((info.objective - obj_ref).abs() < 1e-9 * (1.0 + obj_ref.abs()));

    let mut cla = ClarabelQpSolver::<NX, NU>::new(n, {
        let mut s = ClarabelQpSettings::default();
        s.tol = oc_runtime::qp::KktTolerances::uniform(1e-10);
        s
    });
    let mut sol_c = QpSolution::new(n);
    let info_c = cla.solve(&qp, &mut sol_c).expect("valid QP");
    assert_eq!(info_c.status, QpStatus::Solved, "{info_c:?}");
    let (dp, dpi) = (primal_diff(&sol_c, &reference), pi_diff(&sol_c, &reference));
    assert!(
        dp < 1e-7 && dpi < 1e-7,
        "clarabel vs dense: primal {dp:e}, pi {dpi:e}"
    );
}

#[test]
fn riccati_and_clarabel_match_dense_kkt_nx12_nu4() {
    for (n, seed) in [(1, 1), (5, 2), (10, 3), (20, 4)] {
        check::<12, 4>(n, seed);
    }
}

#[test]
fn riccati_and_clarabel_match_dense_kkt_small_dims() {
    for (n, seed) in [(1, 11), (3, 12), (15, 13)] {
        check::<2, 1>(n, seed);
        check::<3, 2>(n, seed + 100);
        check::<1, 1>(n, seed + 200);
    }
}

#[test]
fn horizon_zero() {
    let qp = random_qp::<3, 1>(0, 5, UNCONSTRAINED);
    let mut ric = RiccatiSolver::<3, 1>::new(0, RiccatiSettings::default());
    let mut sol = QpSolution::new(0);
    let info = ric.solve(&qp, &mut sol).expect("valid QP");
    assert_eq!(info.status, QpStatus::Solved);
    assert_eq!(sol.x[0], qp.x0);
}
