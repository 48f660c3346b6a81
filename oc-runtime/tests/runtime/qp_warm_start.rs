//! A warm start from the previous solution needs fewer iterations on a perturbed problem.

use crate::common::qp::{kkt_residuals, primal_diff, rand_mat, random_qp, Gen};
use oc_runtime::qp::{QpSolution, QpSolver, QpStatus, RiccatiSettings, RiccatiSolver};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[test]
fn warm_start_takes_fewer_iterations() {
    let g = Gen {
        input_bounds: true,
        state_bounds: true,
        grad_scale: 3.0,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    for (n, seed) in [(10, 81), (20, 82)] {
        let qp = random_qp::<12, 4>(n, seed, g);
        let mut cold = RiccatiSolver::<12, 4>::new(n, RiccatiSettings::default());
        let mut warm = RiccatiSolver::<12, 4>::new(n, {
            let mut s = RiccatiSettings::default();
            s.warm_start = true;
            s
        });
        let mut sol = QpSolution::new(n);
        let first = cold.solve(&qp, &mut sol).expect("valid");
        assert_eq!(first.status, QpStatus::Solved);

        let mut qp2 = qp.clone();
        qp2.x0 += rand_mat::<12, 1>(&mut rng, 1e-3);
        for st in &mut qp2.stages {
            st.qv += rand_mat::<12, 1>(&mut rng, 1e-3);
            st.rv += rand_mat::<4, 1>(&mut rng, 1e-3);
        }
        let mut sol_cold = QpSolution::new(n);
        let info_cold = cold.solve(&qp2, &mut sol_cold).expect("valid");
        let info_warm = warm.solve(&qp2, &mut sol).expect("valid");
        println!(
            "N = {n}: first {} cold {} warm {}",
            first.iterations, info_cold.iterations, info_warm.iterations
        );
        assert_eq!(info_cold.status, QpStatus::Solved);
        assert_eq!(info_warm.status, QpStatus::Solved);
        assert!(
            info_warm.iterations < info_cold.iterations,
            "warm {} vs cold {}",
            info_warm.iterations,
            info_cold.iterations
        );
        assert!(primal_diff(&sol, &sol_cold) < 1e-6);
        assert!(kkt_residuals(&qp2, &sol).max() < 1e-7);
    }
}
