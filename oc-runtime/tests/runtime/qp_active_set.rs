//! The active-set guess of the Riccati back end (`RiccatiSettings::active_set_guess`): on the
//! right active set one equality-constrained Riccati solve reproduces the solution of an
//! independent solver (clarabel) and satisfies the KKT conditions; on a wrong one the
//! primal–dual active-set corrections or, if they do not repair it, the interior-point method
//! take over and still reach the same solution.

use crate::common::qp::{active_count, kkt_residuals, primal_diff, rand_mat, random_qp, Gen};
use oc_runtime::qp::{
    ClarabelQpSettings, ClarabelQpSolver, OcpQp, QpInfo, QpSolution, QpSolver, QpStatus,
    RiccatiSettings, RiccatiSolver,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const INPUT_BOUNDS: Gen = Gen {
    input_bounds: true,
    state_bounds: false,
    grad_scale: 3.0,
};

fn guessing() -> RiccatiSettings {
    {
        let mut s = RiccatiSettings::default();
        s.warm_start = true;
        s.active_set_guess = true;
        s
    }
}

/// The reference: clarabel, to 1e-10.
fn reference<const NX: usize, const NU: usize>(qp: &OcpQp<NX, NU>) -> QpSolution<NX, NU> {
    let n = qp.horizon();
    let mut cla = ClarabelQpSolver::<NX, NU>::new(n, {
        let mut s = ClarabelQpSettings::default();
        s.tol = oc_runtime::qp::KktTolerances::uniform(1e-10);
        s.max_iter = 200;
        s.verbose = false;
        s
    });
    let mut sol = QpSolution::new(n);
    let info = cla.solve(qp, &mut sol).expect("valid QP");
    assert_eq!(info.status, QpStatus::Solved, "clarabel: {info:?}");
    sol
}

/// Solves `qp` from the guess `sol` with the active-set guess on and checks the result
/// against the reference.
fn solve_and_check(
    qp: &OcpQp<12, 4>,
    sol: &mut QpSolution<12, 4>,
    reference: &QpSolution<12, 4>,
) -> QpInfo {
    let n = qp.horizon();
    let mut ric = RiccatiSolver::<12, 4>::new(n, guessing());
    let info = ric.solve(qp, sol).expect("valid QP");
    assert_eq!(info.status, QpStatus::Solved, "{info:?}");
    // Weakly active bounds (multiplier near zero) leave interior-point solutions ~sqrt(tol)
    // apart in the primal; the objective is sharper.
    let dp = primal_diff(sol, reference);
    assert!(dp < 1e-4, "primal difference to clarabel {dp:e} ({info:?})");
    let (f, f_ref) = (qp.objective(sol), qp.objective(reference));
    assert!(
        (f - f_ref).abs() < 1e-8 * (1.0 + f_ref.abs()),
        "objective {f} vs clarabel {f_ref} ({info:?})"
    );
    let k = kkt_residuals(qp, sol);
    assert!(k.max() < 1e-7, "KKT {k:?} ({info:?})");
    assert!(sol
        .lam_u_lb
        .iter()
        .chain(&sol.lam_u_ub)
        .all(|l| l.min() >= 0.0));
    info
}

#[test]
fn the_right_active_set_is_solved_in_one_riccati_solve() {
    for (n, seed) in [(5, 11), (20, 12), (40, 13)] {
        let qp = random_qp::<12, 4>(n, seed, INPUT_BOUNDS);
        let reference = reference(&qp);
        let (_, active) = active_count(&reference, 1e-6);
        assert!(active >= n, "N = {n}: only {active} active input bounds");
        // The guess: the independent solution's multipliers.
        let mut sol = reference.clone();
        let info = solve_and_check(&qp, &mut sol, &reference);
        assert!(info.active_set_guess, "N = {n}: guess not taken: {info:?}");
        assert_eq!(info.iterations, 1);
        // An exact solve of the equality-constrained QP: far below the IPM's tolerances.
        let k = kkt_residuals(&qp, &sol);
        assert!(k.max() < 1e-10, "N = {n}: KKT {k:?}");
    }
}

#[test]
fn a_wrong_active_set_is_corrected_or_falls_back_to_the_interior_point_method() {
    let qp = random_qp::<12, 4>(20, 21, INPUT_BOUNDS);
    let reference = reference(&qp);
    // No bound held: the unconstrained solution violates the bounds.
    let mut none = QpSolution::new(20);
    let info = solve_and_check(&qp, &mut none, &reference);
    // Either the active-set corrections or the interior-point method took over.
    assert!(info.iterations > 1, "{info:?}");
    // Every bound held, on the wrong side for about half of them: the primal–dual corrections
    // release the wrong ones within `GUESS_ROUNDS` solves.
    let mut all = QpSolution::<12, 4>::new(20);
    all.lam_u_lb.iter_mut().for_each(|l| l.fill(1.0));
    let info = solve_and_check(&qp, &mut all, &reference);
    assert!(info.active_set_guess, "{info:?}");
    assert!(
        info.iterations > 1 && info.iterations <= RiccatiSettings::default().guess_rounds,
        "{info:?}"
    );
    // Gradients 100× larger and every upper bound held: the only one of 480 such guesses
    // (seeds 0..40, gradient scales 3 to 100, lower, upper or no bounds held) the corrections
    // do not repair in `GUESS_ROUNDS` solves; the interior point solves it.
    let big = Gen {
        grad_scale: 100.0,
        ..INPUT_BOUNDS
    };
    let qp = random_qp::<12, 4>(20, 2, big);
    let big_reference = self::reference(&qp);
    let mut all = QpSolution::<12, 4>::new(20);
    all.lam_u_ub.iter_mut().for_each(|l| l.fill(1.0));
    let info = solve_and_check(&qp, &mut all, &big_reference);
    assert!(!info.active_set_guess, "{info:?}");
}

#[test]
fn consecutive_mpc_problems_mostly_keep_their_active_set() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let qp = random_qp::<12, 4>(20, 31, INPUT_BOUNDS);
    let mut sol = reference(&qp);
    let mut hits = 0;
    let runs = 10;
    for _ in 0..runs {
        let mut next = qp.clone();
        next.x0 += rand_mat::<12, 1>(&mut rng, 1e-3);
        for st in &mut next.stages {
            st.qv += rand_mat::<12, 1>(&mut rng, 1e-3);
            st.rv += rand_mat::<4, 1>(&mut rng, 1e-3);
        }
        let r = reference(&next);
        let info = solve_and_check(&next, &mut sol, &r);
        hits += usize::from(info.active_set_guess);
    }
    assert!(hits >= runs - 1, "{hits} of {runs} guesses taken");
}

#[test]
fn an_equality_bound_takes_its_force_from_either_side() {
    let mut qp = random_qp::<12, 4>(10, 41, INPUT_BOUNDS);
    for (k, st) in qp.stages.iter_mut().enumerate() {
        // Input 2 pinned to a value; the unconstrained optimum pulls it up at some stages and
        // down at others.
        st.u_lb[2] = 0.2;
        st.u_ub[2] = 0.2;
        st.rv[2] = if k % 2 == 0 { 2.0 } else { -2.0 };
    }
    let reference = reference(&qp);
    let mut sol = reference.clone();
    let info = solve_and_check(&qp, &mut sol, &reference);
    assert!(info.active_set_guess, "{info:?}");
    assert!(sol.u.iter().all(|u| u[2] == 0.2));
}

#[test]
fn a_guessed_active_state_bound_is_not_tried() {
    let g = Gen {
        state_bounds: true,
        ..INPUT_BOUNDS
    };
    let qp = random_qp::<12, 4>(20, 51, g);
    let reference = reference(&qp);
    assert!(reference
        .lam_x_lb
        .iter()
        .chain(&reference.lam_x_ub)
        .any(|l| l.max() > 1e-3));
    let mut sol = reference.clone();
    let info = solve_and_check(&qp, &mut sol, &reference);
    assert!(!info.active_set_guess, "{info:?}");
}

#[test]
fn a_prepared_solve_is_the_plain_solve_with_the_new_initial_state() {
    let mut rng = ChaCha8Rng::seed_from_u64(61);
    let qp = random_qp::<12, 4>(20, 61, INPUT_BOUNDS);
    let warm = reference(&qp);
    for scale in [1e-3, 3.0] {
        // A new initial state after the preparation; the larger one changes the active set
        // (the guess fails and the interior-point method runs).
        let mut next = qp.clone();
        next.x0 += rand_mat::<12, 1>(&mut rng, scale);
        let (mut plain, mut prepared) = (
            RiccatiSolver::<12, 4>::new(20, guessing()),
            RiccatiSolver::<12, 4>::new(20, guessing()),
        );
        let (mut sol_plain, mut sol_prepared) = (warm.clone(), warm.clone());
        let info_plain = plain.solve(&next, &mut sol_plain).expect("valid");
        prepared.prepare(&qp, &sol_prepared).expect("valid");
        let info = prepared
            .solve_prepared(&next, &mut sol_prepared)
            .expect("valid");
        assert_eq!(info.status, QpStatus::Solved);
        assert_eq!(
            (info.iterations, info.active_set_guess),
            (info_plain.iterations, info_plain.active_set_guess)
        );
        assert_eq!(sol_prepared, sol_plain, "scale {scale}");
        let k = kkt_residuals(&next, &sol_prepared);
        assert!(k.max() < 1e-7, "KKT {k:?}");
    }
}

#[test]
fn a_prepared_solver_rejects_a_bad_initial_state_and_keeps_its_preparation() {
    let qp = random_qp::<12, 4>(20, 71, INPUT_BOUNDS);
    let warm = reference(&qp);
    let mut ric = RiccatiSolver::<12, 4>::new(20, guessing());
    let mut sol = warm.clone();
    ric.prepare(&qp, &sol).expect("valid");
    let mut bad = qp.clone();
    bad.x0[3] = f64::NAN;
    assert!(ric.solve_prepared(&bad, &mut sol).is_err());
    assert_eq!(sol, warm, "the rejected call changed the solution");
    let info = ric.solve_prepared(&qp, &mut sol).expect("valid");
    assert!(info.active_set_guess && info.iterations == 1, "{info:?}");
    assert!(primal_diff(&sol, &warm) < 1e-5);
}
