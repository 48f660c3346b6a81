//! General constraints `lb ≤ c'x + d'u ≤ ub`, hard and soft: both back ends satisfy the KKT
//! conditions (checked here, independently of either), agree with each other, reproduce a dense
//! KKT solve where the rows are equalities, and the soft rows behave as an exact penalty.

use nalgebra::SVector;
use oc_runtime::qp::{
    ClarabelQpSettings, ClarabelQpSolver, KktTolerances, OcpQp, QpError, QpRow, QpSolution,
    QpSolver, QpStatus, RiccatiSettings, RiccatiSolver, RowSolution, SlackPenalty,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::common::qp::{dense_kkt_solve, kkt_residuals, primal_diff, rand_mat, random_qp, Gen};

fn riccati(n: usize) -> RiccatiSolver<6, 3> {
    let mut s = RiccatiSettings::default();
    s.tol = KktTolerances::uniform(1e-10);
    RiccatiSolver::new(n, s)
}

fn clarabel(n: usize) -> ClarabelQpSolver<6, 3> {
    let mut s = ClarabelQpSettings::default();
    s.tol = KktTolerances::uniform(1e-10);
    s.max_iter = 200;
    ClarabelQpSolver::new(n, s)
}

/// What the rows of [`with_rows`] are.
#[derive(Clone, Copy)]
struct RowGen {
    /// Soft sides with this penalty (else hard).
    soft: Option<SlackPenalty>,
    /// Put rows on the states too (around the trajectory of `u = 0`, which meets them).
    state_rows: bool,
}

/// A random QP with input boxes `[-1, 1]` and, per stage, two input rows (`|d'u| ≤ 0.6`, as
/// per-thruster limits on a wrench), and with `state_rows` one mixed row `c'x + d'u` within
/// ±0.2 of its value on the trajectory of `u = 0` and one terminal row; `u = 0` meets them all.
fn with_rows(n: usize, seed: u64, g: RowGen) -> OcpQp<6, 3> {
    let mut qp = random_qp::<6, 3>(
        n,
        seed,
        Gen {
            input_bounds: true,
            state_bounds: false,
            grad_scale: 3.0,
        },
    );
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let mut x = qp.x0;
    let soften = |r: QpRow<6, 3>| match g.soft {
        Some(p) => r.soft(p),
        None => r,
    };
    for k in 0..=n {
        if k < n {
            for _ in 0..2 {
                let d = rand_mat::<3, 1>(&mut rng, 1.0);
                qp.rows[k].push(soften(QpRow::new(SVector::zeros(), d, -0.6, 0.6)));
            }
        }
        if g.state_rows && k > 0 {
            let c = rand_mat::<6, 1>(&mut rng, 1.0);
            let d = if k < n {
                rand_mat::<3, 1>(&mut rng, 0.5)
            } else {
                SVector::zeros()
            };
            let v = c.dot(&x);
            let (lb, ub) = if rng.random_range(0.0..1.0) < 0.5 {
                (v - 0.2, v + 0.2)
            } else {
                (v - 0.2, f64::INFINITY)
            };
            qp.rows[k].push(soften(QpRow::new(c, d, lb, ub)));
        }
        if k < n {
            x = qp.stages[k].a * x + qp.stages[k].c;
        }
    }
    qp
}

/// The KKT conditions of a QP with rows ([`kkt_residuals`], written from the documented
/// convention independently of the solvers): their largest residual.
fn kkt(qp: &OcpQp<6, 3>, s: &QpSolution<6, 3>) -> f64 {
    kkt_residuals(qp, s).max()
}

fn solve_both(qp: &OcpQp<6, 3>) -> (QpSolution<6, 3>, QpSolution<6, 3>, f64, f64) {
    let n = qp.horizon();
    let mut sol_r = QpSolution::new(n);
    let info_r = riccati(n).solve(qp, &mut sol_r).expect("valid QP");
    assert_eq!(info_r.status, QpStatus::Solved, "riccati: {info_r:?}");
    let mut sol_c = QpSolution::new(n);
    let info_c = clarabel(n).solve(qp, &mut sol_c).expect("valid QP");
    assert_eq!(info_c.status, QpStatus::Solved, "clarabel: {info_c:?}");
    (sol_r, sol_c, info_r.objective, info_c.objective)
}

fn check_agree(qp: &OcpQp<6, 3>, what: &str) -> QpSolution<6, 3> {
    check_agree_to(qp, what, 1e-6)
}

/// [`check_agree`] with the back ends' primal solutions within `tol` of each other.
fn check_agree_to(qp: &OcpQp<6, 3>, what: &str, tol: f64) -> QpSolution<6, 3> {
    let (sol_r, sol_c, fr, fc) = solve_both(qp);
    let (kr, kc) = (kkt(qp, &sol_r), kkt(qp, &sol_c));
    assert!(kr < 1e-7, "{what}: riccati KKT {kr:e}");
    assert!(kc < 1e-5, "{what}: clarabel KKT {kc:e}");
    let dp = primal_diff(&sol_r, &sol_c);
    assert!(dp < tol, "{what}: primal difference {dp:e}");
    assert!(
        (fr - fc).abs() < 1e-7 * (1.0 + fr.abs()),
        "{what}: objectives {fr} vs {fc}"
    );
    sol_r
}

/// How many row sides hold a force in `s`.
fn active_rows(s: &QpSolution<6, 3>) -> usize {
    s.rows
        .iter()
        .flatten()
        .map(|r| usize::from(r.lam_lb > 1e-6) + usize::from(r.lam_ub > 1e-6))
        .sum()
}

#[test]
fn hard_rows_on_inputs_and_states_meet_kkt_and_clarabel() {
    let mut active = 0;
    for seed in 0..12 {
        let g = RowGen {
            soft: None,
            state_rows: true,
        };
        let qp = with_rows(15, seed, g);
        let s = check_agree(&qp, &format!("seed {seed}"));
        active += active_rows(&s);
    }
    // The check means something only if rows hold: most problems have several active.
    assert!(
        active >= 24,
        "only {active} active row sides over 12 problems"
    );
}

#[test]
fn soft_rows_meet_kkt_and_clarabel_with_l1_l2_and_both() {
    for (i, p) in [
        SlackPenalty::new(0.0, 10.0),
        SlackPenalty::new(5.0, 0.0),
        SlackPenalty::new(1.0, 1.0),
    ]
    .into_iter()
    .enumerate()
    {
        let mut violated = 0;
        for seed in 0..6 {
            let g = RowGen {
                soft: Some(p),
                state_rows: true,
            };
            let qp = with_rows(12, 100 + seed, g);
            let s = check_agree(&qp, &format!("penalty {i}, seed {seed}"));
            violated += s
                .rows
                .iter()
                .flatten()
                .filter(|r| r.slack_lb > 1e-6 || r.slack_ub > 1e-6)
                .count();
        }
        // Cheap slacks are used: the soft rows are violated somewhere.
        assert!(violated > 0, "penalty {i}: no soft row violated");
    }
}

#[test]
fn an_l1_penalty_above_the_multipliers_gives_the_hard_solution() {
    let hard = RowGen {
        soft: None,
        state_rows: true,
    };
    for seed in 0..6 {
        let qp_hard = with_rows(12, 200 + seed, hard);
        let (sol_hard, _, f_hard, _) = solve_both(&qp_hard);
        let lam_max = sol_hard
            .rows
            .iter()
            .flatten()
            .fold(0.0_f64, |m, r| m.max(r.lam_lb).max(r.lam_ub));
        assert!(lam_max > 1e-3, "seed {seed}: no row active");
        let exact = RowGen {
            soft: Some(SlackPenalty::new(2.0 * lam_max + 1.0, 0.0)),
            state_rows: true,
        };
        let qp_soft = with_rows(12, 200 + seed, exact);
        let sol_soft = check_agree(&qp_soft, &format!("seed {seed}"));
        let dp = primal_diff(&sol_hard, &sol_soft);
        assert!(dp < 1e-6, "seed {seed}: soft differs from hard by {dp:e}");
        let slack = sol_soft
            .rows
            .iter()
            .flatten()
            .fold(0.0_f64, |m, r| m.max(r.slack_lb).max(r.slack_ub));
        assert!(
            slack < 1e-7,
            "seed {seed}: slack {slack:e} with an exact penalty"
        );
        let f_soft = qp_soft.objective(&sol_soft);
        assert!((f_hard - f_soft).abs() < 1e-7 * (1.0 + f_hard.abs()));
        // Below the multipliers the penalty buys violations and a lower cost.
        let cheap = RowGen {
            soft: Some(SlackPenalty::new(0.05 * lam_max, 0.0)),
            state_rows: true,
        };
        let qp_cheap = with_rows(12, 200 + seed, cheap);
        // (Slacks at an L1 kink: clarabel's primal is good to about 1e-6 here, while the
        // Riccati solution meets the KKT conditions to 1e-7.)
        let sol_cheap = check_agree_to(&qp_cheap, &format!("seed {seed}, cheap"), 1e-5);
        assert!(qp_cheap.objective(&sol_cheap) < f_hard - 1e-9);
    }
}

#[test]
fn equality_rows_reproduce_a_dense_kkt_solve() {
    // A terminal pose on three states, one input combination per stage and one mixed row at a
    // middle stage, all equalities: what a docking manoeuvre asks for.
    for seed in 0..4 {
        let n = 10;
        let mut qp = random_qp::<6, 3>(
            n,
            300 + seed,
            Gen {
                input_bounds: false,
                state_bounds: false,
                grad_scale: 1.0,
            },
        );
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for k in 0..n {
            let d = rand_mat::<3, 1>(&mut rng, 1.0);
            let v = rng.random_range(-0.5..0.5);
            qp.rows[k].push(QpRow::new(SVector::zeros(), d, v, v));
        }
        let c = rand_mat::<6, 1>(&mut rng, 1.0);
        let d = rand_mat::<3, 1>(&mut rng, 1.0);
        qp.rows[5].push(QpRow::new(c, d, 0.3, 0.3));
        for i in 0..3 {
            let mut c = SVector::<f64, 6>::zeros();
            c[i] = 1.0;
            qp.rows[n].push(QpRow::new(
                c,
                SVector::zeros(),
                0.1 * i as f64,
                0.1 * i as f64,
            ));
        }
        let reference = dense_kkt_solve(&qp);
        let net = |s: &QpSolution<6, 3>| -> Vec<f64> {
            s.rows
                .iter()
                .flatten()
                .map(|r| r.lam_ub - r.lam_lb)
                .collect()
        };
        let nu = net(&reference);
        let (sol_r, sol_c, _, _) = solve_both(&qp);
        for (what, s, tol) in [("riccati", &sol_r, 1e-8), ("clarabel", &sol_c, 1e-6)] {
            let dz = primal_diff(s, &reference);
            let dl = net(s)
                .iter()
                .zip(&nu)
                .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
            let scale = nu.iter().fold(1.0_f64, |m, v| m.max(v.abs()));
            assert!(dz < tol, "seed {seed}, {what}: primal {dz:e}");
            assert!(dl < tol * scale, "seed {seed}, {what}: multipliers {dl:e}");
        }
    }
}

/// Stage 3 asks for `u_0 ≥ 2` through a row while its box says `u_0 ≤ 1`.
fn contradiction(soft: Option<SlackPenalty>) -> OcpQp<6, 3> {
    let g = RowGen {
        soft: None,
        state_rows: false,
    };
    let mut qp = with_rows(8, 7, g);
    let mut d = SVector::<f64, 3>::zeros();
    d[0] = 1.0;
    let mut row = QpRow::new(SVector::zeros(), d, 2.0, f64::INFINITY);
    row.soft_lb = soft;
    qp.rows[3].push(row);
    qp
}

#[test]
fn an_impossible_hard_row_is_primal_infeasible_and_its_soft_version_solves() {
    let qp = contradiction(None);
    let n = qp.horizon();
    let mut sol = QpSolution::new(n);
    let info = riccati(n).solve(&qp, &mut sol).expect("valid QP");
    assert_eq!(info.status, QpStatus::PrimalInfeasible, "riccati: {info:?}");
    let info = clarabel(n).solve(&qp, &mut sol).expect("valid QP");
    assert_eq!(
        info.status,
        QpStatus::PrimalInfeasible,
        "clarabel: {info:?}"
    );

    let qp = contradiction(Some(SlackPenalty::new(10.0, 1.0)));
    let s = check_agree(&qp, "soft contradiction");
    let r = s.rows[3][2];
    // The box holds (hard), so the row gives way by at least 1.
    assert!(r.slack_lb >= 1.0 - 1e-8, "slack {}", r.slack_lb);
    assert!(s.u[3][0] <= 1.0 + 1e-8);
}

#[test]
fn warm_starts_and_the_prepared_solve_reach_the_cold_solution() {
    let g = RowGen {
        soft: Some(SlackPenalty::new(1.0, 10.0)),
        state_rows: true,
    };
    let mut qp = with_rows(15, 42, g);
    let n = qp.horizon();
    let mut cold = riccati(n);
    let mut warm = riccati(n);
    let mut guess = riccati(n);
    warm.set_warm_start(true, false);
    guess.set_warm_start(true, true);
    let mut s_cold = QpSolution::new(n);
    let mut s_warm = QpSolution::new(n);
    let mut s_guess = QpSolution::new(n);
    for step in 0..4 {
        // A shifted initial state, as in a closed loop.
        qp.x0 += SVector::repeat(0.01 * step as f64);
        for (what, solver, s) in [
            ("cold", &mut cold, &mut s_cold),
            ("warm", &mut warm, &mut s_warm),
        ] {
            let info = solver.solve(&qp, s).expect("valid QP");
            assert_eq!(info.status, QpStatus::Solved, "{what}, step {step}");
        }
        guess.prepare(&qp, &s_guess).expect("valid QP");
        let info = guess.solve_prepared(&qp, &mut s_guess).expect("valid QP");
        assert_eq!(info.status, QpStatus::Solved, "prepared, step {step}");
        for (what, s) in [("warm", &s_warm), ("prepared", &s_guess)] {
            let dp = primal_diff(&s_cold, s);
            assert!(dp < 1e-7, "{what}, step {step}: {dp:e}");
            assert!(kkt(&qp, s) < 1e-7, "{what}, step {step}");
        }
    }
}

#[test]
fn bad_rows_are_rejected_and_leave_the_solution_alone() {
    let g = RowGen {
        soft: None,
        state_rows: true,
    };
    let good = with_rows(6, 3, g);
    let n = good.horizon();
    let mut solver = riccati(n);
    let mut sol = QpSolution::new(n);
    solver.solve(&good, &mut sol).expect("valid QP");
    let before = sol.clone();
    type Edit = fn(&mut OcpQp<6, 3>);
    let cases: [(&str, Edit); 6] = [
        ("NaN coefficient", |qp| qp.rows[2][0].c[1] = f64::NAN),
        ("lb > ub", |qp| {
            qp.rows[2][0].lb = 1.0;
            qp.rows[2][0].ub = 0.0;
        }),
        ("NaN bound", |qp| qp.rows[1][0].ub = f64::NAN),
        ("negative penalty", |qp| {
            qp.rows[1][1].soft_lb = Some(SlackPenalty::new(-1.0, 0.0))
        }),
        ("input at the terminal stage", |qp| {
            let n = qp.horizon();
            qp.rows[n][0].d[0] = 1.0;
        }),
        ("rows of another horizon", |qp| {
            qp.rows.pop();
        }),
    ];
    for (what, edit) in cases {
        let mut qp = good.clone();
        edit(&mut qp);
        let err = solver.solve(&qp, &mut sol).expect_err(what);
        assert!(
            matches!(
                err,
                QpError::InvalidRow { .. } | QpError::HorizonMismatch { .. }
            ),
            "{what}: {err}"
        );
        assert_eq!(sol, before, "{what}: the solution changed");
        let e = clarabel(n).solve(&qp, &mut sol).expect_err(what);
        assert_eq!(e.to_string(), err.to_string());
    }
}

#[test]
fn a_terminal_state_pinned_in_every_component_solves() {
    // Six equalities on x_N with input boxes and rows along the way: as two inequalities each,
    // the weights grow without bound and the recursion's cost-to-go loses itself to
    // cancellation; as regularised equalities they solve to the tolerance.
    for seed in 0..20 {
        let g = RowGen {
            soft: None,
            state_rows: false,
        };
        let mut qp = with_rows(30, 500 + seed, g);
        let n = qp.horizon();
        for i in 0..6 {
            let mut c = SVector::<f64, 6>::zeros();
            c[i] = 1.0;
            let v = 0.05 * i as f64;
            qp.rows[n].push(QpRow::new(c, SVector::zeros(), v, v));
        }
        let s = check_agree(&qp, &format!("seed {seed}"));
        for i in 0..6 {
            assert!(
                (s.x[n][i] - 0.05 * i as f64).abs() < 1e-9,
                "seed {seed}: x_N[{i}]"
            );
        }
    }
}

#[test]
fn an_unreachable_terminal_equality_is_primal_infeasible() {
    for seed in 0..10 {
        let g = RowGen {
            soft: None,
            state_rows: false,
        };
        let mut qp = with_rows(10, 600 + seed, g);
        let n = qp.horizon();
        for i in 0..6 {
            let mut c = SVector::<f64, 6>::zeros();
            c[i] = 1.0;
            let v = if i == 0 { 100.0 } else { 0.0 };
            qp.rows[n].push(QpRow::new(c, SVector::zeros(), v, v));
        }
        let mut sol = QpSolution::new(n);
        let info = riccati(n).solve(&qp, &mut sol).expect("valid QP");
        assert_eq!(
            info.status,
            QpStatus::PrimalInfeasible,
            "seed {seed}: riccati {info:?}"
        );
        let info = clarabel(n).solve(&qp, &mut sol).expect("valid QP");
        assert_eq!(
            info.status,
            QpStatus::PrimalInfeasible,
            "seed {seed}: clarabel {info:?}"
        );
    }
}

#[test]
fn a_terminal_box_pinned_in_every_component_solves() {
    // `x_lb = x_ub` on every terminal state (a new user's way to ask for a pose): held as
    // equality rows inside the back end, with the multipliers reported on the box.
    for seed in 0..10 {
        let g = RowGen {
            soft: None,
            state_rows: false,
        };
        let mut qp = with_rows(30, 700 + seed, g);
        for i in 0..6 {
            qp.terminal.x_lb[i] = 0.05 * i as f64;
            qp.terminal.x_ub[i] = 0.05 * i as f64;
        }
        // And one input pinned by its box (left to the box, held exactly).
        qp.stages[4].u_lb[1] = 0.2;
        qp.stages[4].u_ub[1] = 0.2;
        let n = qp.horizon();
        let (sol_r, sol_c, fr, fc) = solve_both(&qp);
        let k = kkt(&qp, &sol_r);
        assert!(k < 1e-7, "seed {seed}: KKT {k:e}");
        // (clarabel's primal is good to about 1e-6 with an input pinned by its box, while the
        // Riccati solution meets the KKT conditions to 1e-7.)
        let dp = primal_diff(&sol_r, &sol_c);
        assert!(dp < 1e-5, "seed {seed}: primal {dp:e}");
        assert!((fr - fc).abs() < 1e-7 * (1.0 + fr.abs()));
        for i in 0..6 {
            assert!((sol_r.x[n][i] - 0.05 * i as f64).abs() < 1e-9);
            let (a, b) = (
                sol_r.lam_x_ub[n][i] - sol_r.lam_x_lb[n][i],
                sol_c.lam_x_ub[n][i] - sol_c.lam_x_lb[n][i],
            );
            assert!(
                (a - b).abs() < 1e-5 * (1.0 + b.abs()),
                "seed {seed}: multiplier {i}: {a} vs {b}"
            );
        }
        assert!((sol_r.u[4][1] - 0.2).abs() < 1e-9);
    }
}

/// Rows without a finite bound (a model's rows that are off) constrain nothing: both back ends
/// give the solution of the same QP without them, the Riccati one bit for bit, with zero
/// multipliers on the rows; once one row is bounded, the rows count again.
#[test]
fn rows_that_are_all_off_are_the_qp_without_them() {
    for seed in 0..6 {
        let g = RowGen {
            soft: Some(SlackPenalty::new(10.0, 1.0)),
            state_rows: true,
        };
        let mut off = with_rows(12, seed, g);
        let mut bare = off.clone();
        bare.rows.iter_mut().for_each(Vec::clear);
        for r in off.rows.iter_mut().flatten() {
            (r.lb, r.ub) = (f64::NEG_INFINITY, f64::INFINITY);
        }
        assert!(!off.has_rows());
        let (mut a, mut b) = (QpSolution::new(12), QpSolution::new(12));
        riccati(12).solve(&off, &mut a).unwrap();
        riccati(12).solve(&bare, &mut b).unwrap();
        assert_eq!((&a.x, &a.u, &a.pi), (&b.x, &b.u, &b.pi), "seed {seed}");
        assert!(a
            .rows
            .iter()
            .flatten()
            .all(|r| *r == RowSolution::default()));
        let mut c = QpSolution::new(12);
        clarabel(12).solve(&off, &mut c).unwrap();
        assert!(primal_diff(&a, &c) < 1e-6, "seed {seed}");
        // One bounded row: the rows are the QP's again (the solution of `with_rows`).
        off.rows[3][0].ub = -0.5;
        assert!(off.has_rows());
        riccati(12).solve(&off, &mut a).unwrap();
        assert!(kkt(&off, &a) < 1e-8, "seed {seed}");
        assert!((off.rows[3][0].value(&a.x[3], &a.u[3]) + 0.5) < 1e-8);
    }
}
