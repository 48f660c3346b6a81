//! QPs whose only inequalities are input boxes with `lb ≤ ub` are always feasible: the Riccati
//! back end never reports them infeasible, whatever the (finite) data; and data that overflow in
//! the factorisation end with a failure status, quickly, instead of a hang.

use nalgebra::SMatrix;
use oc_runtime::qp::{OcpQp, QpSolution, QpSolver, QpStatus, RiccatiSettings, RiccatiSolver};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A random QP with input boxes only; entries spread over many orders of magnitude.
fn extreme_box_qp(n: usize, seed: u64) -> OcpQp<4, 2> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let wide = |rng: &mut ChaCha8Rng, max_exp: i32| {
        let e = rng.random_range(-max_exp..=max_exp);
        rng.random_range(-1.0..1.0) * 10f64.powi(e)
    };
    let mut qp = OcpQp::<4, 2>::new(n);
    qp.x0 = SMatrix::from_fn(|_, _| wide(&mut rng, 2));
    for st in &mut qp.stages {
        st.a = SMatrix::identity() + SMatrix::from_fn(|_, _| 0.2 * rng.random_range(-1.0..1.0));
        st.b = SMatrix::from_fn(|_, _| wide(&mut rng, 2));
        st.c = SMatrix::from_fn(|_, _| wide(&mut rng, 2));
        let l = SMatrix::<f64, 4, 4>::from_fn(|_, _| wide(&mut rng, 1));
        st.q = l * l.transpose();
        st.r = SMatrix::<f64, 2, 2>::identity() * 10f64.powi(rng.random_range(-4..=3));
        st.qv = SMatrix::from_fn(|_, _| wide(&mut rng, 3));
        st.rv = SMatrix::from_fn(|_, _| wide(&mut rng, 3));
        for i in 0..2 {
            let a = wide(&mut rng, 3);
            let width = 10f64.powi(rng.random_range(-3..=3));
            st.u_lb[i] = a;
            st.u_ub[i] = a + width;
        }
    }
    qp.terminal.q = SMatrix::identity() * 10f64.powi(rng.random_range(-3..=3));
    qp
}

#[test]
fn box_constrained_qps_are_never_reported_infeasible() {
    let n = 15;
    let mut solver = RiccatiSolver::<4, 2>::new(n, RiccatiSettings::default());
    let mut sol = QpSolution::new(n);
    let mut solved = 0;
    let mut counts = std::collections::BTreeMap::new();
    for seed in 0..300 {
        let qp = extreme_box_qp(n, seed);
        let info = solver.solve(&qp, &mut sol).expect("valid data");
        assert_ne!(
            info.status,
            QpStatus::PrimalInfeasible,
            "seed {seed}: a box-constrained QP reported infeasible: {info:?}"
        );
        assert!(sol.is_finite(), "seed {seed}: non-finite solution");
        solved += usize::from(info.status == QpStatus::Solved);
        *counts.entry(format!("{:?}", info.status)).or_insert(0) += 1;
    }
    // With the scaled cold start and the relative tolerances of stagnating iterates, every one
    // of these badly scaled QPs is solved within the default 50 iterations.
    println!("{solved} of 300 solved, {counts:?}");
    assert_eq!(solved, 300, "{counts:?}");
}

#[test]
fn overflowing_factorisation_fails_quickly_instead_of_hanging() {
    // B entries of 1e200: R + B'PB overflows to +inf from finite data.
    let n = 5;
    let mut qp = extreme_box_qp(n, 1);
    for st in &mut qp.stages {
        st.b = SMatrix::from_element(1e200);
    }
    let mut solver = RiccatiSolver::<4, 2>::new(n, RiccatiSettings::default());
    let mut sol = QpSolution::new(n);
    let t = std::time::Instant::now();
    let result = solver.solve(&qp, &mut sol);
    assert!(t.elapsed().as_secs_f64() < 5.0, "took {:?}", t.elapsed());
    // Rejected as invalid data (`Err`) is also an answer.
    if let Ok(info) = result {
        assert_ne!(info.status, QpStatus::Solved, "{info:?}");
    }
}
