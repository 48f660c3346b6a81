//! The full SQP with general linear constraints against IPOPT (`tests/data/*.json` with
//! `constraints`, written by `tests/data/constrained_reference.py`): on the surface vessel a
//! docking manoeuvre with input rows, a speed limit and a terminal pose as equalities, and an
//! unreachable pose whose hard version is infeasible and whose soft version reproduces IPOPT's
//! penalised solution; on the BlueROV2 the per-thruster limits and a soft depth band, and its own
//! nonlinear clearance row around a cylinder, soft and hard; the RTI with rows; and the setters'
//! validation.

use generated::surface_vessel::{Model, Solver, NP, NU, NX, NY, NYN};
use nalgebra::{SMatrix, SVector};
use oc_runtime::model::{DeclaredConstraint, LeastSquares};
use oc_runtime::qp::{QpRow, SlackPenalty};
use oc_runtime::sqp::{
    ConstraintSet, Hessian, LinearConstraint, SolverConfig, SqpError, SqpStatus,
};

use crate::common::data::{data_file, floats, trajectory};
use crate::common::stays_put::max_diff;

fn number(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or(f64::INFINITY)
}

/// The linear constraints of a problem file's set `key` (`"path"` or `"terminal"`): the rows
/// not named as one of `own`, the model's rows.
fn constraints<const NX: usize, const NU: usize>(
    pb: &serde_json::Value,
    key: &str,
    own: &[DeclaredConstraint],
) -> Vec<LinearConstraint<NX, NU>> {
    let Some(rows) = pb["constraints"][key].as_array() else {
        return Vec::new();
    };
    rows.iter()
        .filter(|r| !own.iter().any(|d| r["name"] == d.name))
        .map(|r| {
            let c = r
                .get("x")
                .map_or(SVector::zeros(), |v| SVector::from_column_slice(&floats(v)));
            let d = r
                .get("u")
                .map_or(SVector::zeros(), |v| SVector::from_column_slice(&floats(v)));
            let lb = r.get("lower").map_or(f64::NEG_INFINITY, |v| {
                v.as_f64().unwrap_or(f64::NEG_INFINITY)
            });
            let ub = r.get("upper").map_or(f64::INFINITY, number);
            let mut row = QpRow::new(c, d, lb, ub);
            if let Some(s) = r.get("soft") {
                row = row.soft(SlackPenalty::new(number(&s["l1"]), number(&s["l2"])));
            }
            LinearConstraint::new(r["name"].as_str().unwrap(), row)
        })
        .collect()
}

/// The solver of model `M` for a problem file, KKT tolerance 1e-10, cold, with the
/// configuration edited by `edit`.
fn solver_of<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NYN: usize,
>(
    json: &serde_json::Value,
    edit: impl FnOnce(&mut SolverConfig),
) -> oc_runtime::sqp::Solver<M, NX, NU, NP, NY, NYN>
where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    let pb = &json["problem"];
    let n = pb["N"].as_u64().unwrap() as usize;
    let mut config = SolverConfig::new(n, pb["dt_s"].as_f64().unwrap());
    config.sqp = config.sqp.with_tol(1e-10);
    config.sqp.max_iter = 200;
    edit(&mut config);
    let mut s = oc_runtime::sqp::Solver::<M, NX, NU, NP, NY, NYN>::new(config).unwrap();
    let vec = |key: &str| floats(&pb[key]);
    s.set_x0(&SVector::from_column_slice(&vec("x0"))).unwrap();
    if let Some(b) = pb.get("control_bounds") {
        let (lb, ub) = (floats(&b["lower"]), floats(&b["upper"]));
        s.set_control_bounds_all(
            &SVector::from_column_slice(&lb),
            &SVector::from_column_slice(&ub),
        )
        .unwrap();
    }
    s.set_weight_all(&SMatrix::from_diagonal(&SVector::from_column_slice(&vec(
        "W_diag",
    ))))
    .unwrap();
    s.set_terminal_weight(&SMatrix::from_diagonal(&SVector::from_column_slice(&vec(
        "W_N_diag",
    ))))
    .unwrap();
    s.set_reference_all(&SVector::from_column_slice(&vec("y_ref")))
        .unwrap();
    s.set_terminal_reference(&SVector::from_column_slice(&vec("x_ref_terminal")))
        .unwrap();
    let mut p = SVector::<f64, NP>::from_column_slice(&M::PARAM_DEFAULTS);
    for (name, v) in pb["params"].as_object().unwrap() {
        let i = M::PARAM_NAMES.iter().position(|n| n == name).unwrap();
        p[i] = v.as_f64().unwrap();
    }
    s.set_params_all(&p).unwrap();
    let (path, terminal) = (M::PATH_CONSTRAINTS, M::TERMINAL_CONSTRAINTS);
    s.set_constraints(ConstraintSet::Path, &constraints(pb, "path", path))
        .unwrap();
    s.set_constraints(
        ConstraintSet::Terminal,
        &constraints(pb, "terminal", terminal),
    )
    .unwrap();
    // The model's own rows named in the file: their bounds and softness.
    for (set, key, own) in [
        (ConstraintSet::Path, "path", path),
        (ConstraintSet::Terminal, "terminal", terminal),
    ] {
        for r in pb["constraints"][key].as_array().into_iter().flatten() {
            let Some(index) = own.iter().position(|d| r["name"] == d.name) else {
                continue;
            };
            let lb = r.get("lower").map_or(f64::NEG_INFINITY, number);
            let ub = r.get("upper").map_or(f64::INFINITY, number);
            s.set_constraint_bounds(set, None, index, lb, ub).unwrap();
            let soft = r
                .get("soft")
                .map(|p| SlackPenalty::new(number(&p["l1"]), number(&p["l2"])));
            s.set_constraint_softness(set, None, index, soft, soft)
                .unwrap();
        }
    }
    s.cold_start();
    s
}

/// The surface vessel's solver of a problem file with `hessian`.
fn solver(json: &serde_json::Value, hessian: Hessian) -> Solver {
    solver_with(json, |c| c.sqp.hessian = hessian)
}

/// The surface vessel's solver of a problem file with the configuration edited by `edit`.
fn solver_with(json: &serde_json::Value, edit: impl FnOnce(&mut SolverConfig)) -> Solver {
    solver_of::<Model, NX, NU, NP, NY, NYN>(json, edit)
}

/// Converges with the exact and the automatic Hessian, reproduces IPOPT's cost to 1e-8
/// relative and its trajectory to 1e-6; returns the last solver.
fn reproduces_ipopt_with<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NYN: usize,
>(
    file: &str,
) -> oc_runtime::sqp::Solver<M, NX, NU, NP, NY, NYN>
where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    reproduces_ipopt_edited::<M, NX, NU, NP, NY, NYN>(file, |_| {})
}

/// [`reproduces_ipopt_with`] with the solver edited by `edit` before each solve.
fn reproduces_ipopt_edited<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NYN: usize,
>(
    file: &str,
    edit: impl Fn(&mut oc_runtime::sqp::Solver<M, NX, NU, NP, NY, NYN>),
) -> oc_runtime::sqp::Solver<M, NX, NU, NP, NY, NYN>
where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    let json = data_file(file);
    let reference = &json["reference"];
    let cost = reference["optimal_cost"].as_f64().unwrap();
    let (u_ref, x_ref) = (
        trajectory::<NU>(&reference["U"]),
        trajectory::<NX>(&reference["X"]),
    );
    let mut last = None;
    for hessian in [Hessian::Exact, Hessian::Auto] {
        let mut s = solver_of::<M, NX, NU, NP, NY, NYN>(&json, |c| c.sqp.hessian = hessian);
        edit(&mut s);
        let stats = s.solve();
        assert_eq!(
            stats.status,
            SqpStatus::Converged,
            "{file}, {hessian:?}: {stats:?}"
        );
        let rel = (stats.cost - cost).abs() / cost;
        assert!(
            rel < 1e-8,
            "{file}, {hessian:?}: cost {} vs IPOPT {cost}",
            stats.cost
        );
        let (du, dx) = (max_diff(s.controls(), &u_ref), max_diff(s.states(), &x_ref));
        assert!(
            du < 1e-6 && dx < 1e-6,
            "{file}, {hessian:?}: du {du:e}, dx {dx:e}"
        );
        last = Some(s);
    }
    last.unwrap()
}

fn reproduces_ipopt(file: &str) -> Solver {
    reproduces_ipopt_with::<Model, NX, NU, NP, NY, NYN>(file)
}

#[test]
fn the_bluerov2_with_per_thruster_limits_and_a_soft_depth_band_reproduces_ipopt() {
    use generated::bluerov2 as rov;
    let file = "bluerov2_thruster_limits.json";
    let s = reproduces_ipopt_with::<
        rov::Model,
        { rov::NX },
        { rov::NU },
        { rov::NP },
        { rov::NY },
        { rov::NYN },
    >(file);
    let json = data_file(file);
    // Both thrust limits bind somewhere, and the depth band's violation is IPOPT's slack.
    let rows = constraints::<{ rov::NX }, { rov::NU }>(&json["problem"], "path", &[]);
    let (mut hi, mut lo) = (false, false);
    for u in s.controls() {
        for r in &rows[..6] {
            let t = r.row.value(&SVector::zeros(), u);
            hi |= (t - r.row.ub).abs() < 1e-6;
            lo |= (t - r.row.lb).abs() < 1e-6;
            assert!(t <= r.row.ub + 1e-9 && t >= r.row.lb - 1e-9);
        }
    }
    assert!(hi && lo, "the thrust limits never bind");
    let worst = json["reference"]["slacks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            (
                s["stage"].as_u64().unwrap() as usize,
                s["value"].as_f64().unwrap(),
            )
        })
        .fold((0, 0.0), |m, s| if s.1 > m.1 { s } else { m });
    let v = s
        .stats()
        .soft_violation
        .expect("the depth band is violated");
    assert_eq!(s.constraint_name(v.set, v.index), Some("depth"));
    assert_eq!(v.stage, worst.0);
    assert!((v.amount - worst.1).abs() < 1e-6, "{v:?} vs {worst:?}");
}

#[test]
fn the_bluerov2_around_a_cylinder_reproduces_ipopt_soft_and_hard() {
    use generated::bluerov2 as rov;
    let file = "bluerov2_obstacle.json";
    let clearance = |s: &oc_runtime::sqp::Solver<
        _,
        { rov::NX },
        { rov::NU },
        { rov::NP },
        { rov::NY },
        { rov::NYN },
    >| {
        s.states()[1..]
            .iter()
            .map(|x| (x[0] - 1.5).hypot(x[1] - 0.1) - 0.5)
            .fold(f64::INFINITY, f64::min)
    };
    let soft = reproduces_ipopt_with::<
        rov::Model,
        { rov::NX },
        { rov::NU },
        { rov::NP },
        { rov::NY },
        { rov::NYN },
    >(file);
    // The cylinder is in the way: the path touches its surface, and L1 above the row's
    // multiplier keeps the soft row exactly (no violation reported).
    let c = clearance(&soft);
    assert!(c.abs() < 1e-6, "the path does not touch the surface: {c}");
    assert!(
        soft.stats().soft_violation.is_none(),
        "{:?}",
        soft.stats().soft_violation
    );
    let lam = soft.constraint_multipliers();
    assert!(
        lam[1..].iter().any(|r| r[0].lam_lb > 1e-3),
        "the row never holds"
    );
    assert!(
        soft.constraint_multipliers()[0][0].lam_lb == 0.0,
        "a state row at stage 0"
    );
    // Hard: the same solution (the exact penalty), also IPOPT's.
    let hard = reproduces_ipopt_edited::<
        rov::Model,
        { rov::NX },
        { rov::NU },
        { rov::NP },
        { rov::NY },
        { rov::NYN },
    >(file, |s| {
        s.set_constraint_softness(ConstraintSet::Path, None, 0, None, None)
            .unwrap();
    });
    assert!(clearance(&hard) >= -1e-9);
}

#[test]
fn the_docking_manoeuvre_reproduces_ipopt_with_its_rows_held() {
    let s = reproduces_ipopt("surface_vessel_docking.json");
    let n = s.horizon();
    // The rows IPOPT found active are active here: the input combinations, the speed limit and
    // the terminal pose (equalities) all hold forces.
    let m = s.constraint_multipliers();
    let force = |k: usize, i: usize| m[k][i].lam_ub - m[k][i].lam_lb;
    for (i, name) in ["surge_sway_thrust", "surge_yaw_mix", "surge_speed"]
        .iter()
        .enumerate()
    {
        assert_eq!(s.constraint_name(ConstraintSet::Path, i), Some(*name));
        assert!(
            (0..n).any(|k| force(k, i).abs() > 1e-3),
            "{name} never active"
        );
    }
    let xn = s.states()[n];
    assert!((xn[0] - 0.5).abs() < 1e-9 && (xn[1] - 0.2).abs() < 1e-9 && xn[3].abs() < 1e-9);
    assert!(s.states().iter().all(|x| x[3] <= 0.12 + 1e-9));
    assert_eq!(s.stats().soft_violation, None);
}

#[test]
fn an_unreachable_pose_is_infeasible_hard_and_ipopts_penalised_solution_soft() {
    let s = reproduces_ipopt("surface_vessel_unreachable_pose.json");
    let json = data_file("surface_vessel_unreachable_pose.json");
    let reference = &json["reference"];
    assert_eq!(reference["hard_status"], "Infeasible_Problem_Detected");
    let n = s.horizon();
    // The slacks are the violations, and the worst is reported by name and stage.
    let mut worst = (String::new(), 0.0_f64);
    for sl in reference["slacks"].as_array().unwrap() {
        let v = sl["value"].as_f64().unwrap();
        if v > worst.1 {
            worst = (sl["name"].as_str().unwrap().to_string(), v);
        }
    }
    let report = s.stats().soft_violation.expect("a soft row is violated");
    assert_eq!(report.set, ConstraintSet::Terminal);
    assert_eq!(report.stage, n);
    assert_eq!(
        s.constraint_name(ConstraintSet::Terminal, report.index),
        Some(worst.0.as_str())
    );
    assert!(
        (report.amount - worst.1).abs() < 1e-6,
        "{report:?} vs {worst:?}"
    );

    // Hard, the QP at the first iterate already has no feasible point: the status says so and
    // names the row.
    let mut hard = solver(&json, Hessian::Auto);
    for i in 0..6 {
        hard.set_constraint_softness(ConstraintSet::Terminal, None, i, None, None)
            .unwrap();
    }
    let stats = hard.solve();
    assert_eq!(stats.status, SqpStatus::Infeasible, "{stats:?}");
    // The elastic QP misses the pose by what the vessel cannot cover: metres, in x or y.
    let inf = stats.infeasibility.expect("the constraint is named");
    assert_eq!(inf.stage, n);
    let name = hard.constraint_label(inf.constraint);
    assert!(
        matches!(name.as_str(), "dock_x" | "dock_y"),
        "{inf:?}: {name}"
    );
    assert!(inf.amount > 1.0, "{inf:?}");
}

#[test]
fn constraint_setters_reject_bad_input_and_change_nothing() {
    let json = data_file("surface_vessel_docking.json");
    let mut s = solver(&json, Hessian::Auto);
    let n = s.horizon();
    let before = |s: &Solver| {
        (0..=n)
            .flat_map(|k| {
                (0..3).filter_map(move |i| {
                    let set = if k == n {
                        ConstraintSet::Terminal
                    } else {
                        ConstraintSet::Path
                    };
                    s.ocp().constraint(set, i, k).copied()
                })
            })
            .collect::<Vec<_>>()
    };
    let start = before(&s);
    let path = ConstraintSet::Path;
    let cases: Vec<(&str, Result<(), SqpError>)> = vec![
        (
            "lb > ub",
            s.set_constraint_bounds(path, Some(3), 0, 1.0, 0.0),
        ),
        (
            "NaN bound",
            s.set_constraint_bounds(path, None, 1, f64::NAN, 0.0),
        ),
        (
            "unknown row",
            s.set_constraint_bounds(path, None, 7, 0.0, 1.0),
        ),
        (
            "stage N in the path set",
            s.set_constraint_bounds(path, Some(n), 0, 0.0, 1.0),
        ),
        (
            "negative penalty",
            s.set_constraint_softness(path, None, 0, Some(SlackPenalty::new(-1.0, 0.0)), None),
        ),
        (
            "input coefficients at the terminal stage",
            s.set_constraints(
                ConstraintSet::Terminal,
                &[LinearConstraint::new(
                    "bad",
                    QpRow::new(SVector::zeros(), SVector::repeat(1.0), 0.0, 1.0),
                )],
            ),
        ),
        (
            "a name twice",
            s.set_constraints(
                path,
                &[
                    LinearConstraint::new(
                        "a",
                        QpRow::new(SVector::zeros(), SVector::repeat(1.0), 0.0, 1.0),
                    ),
                    LinearConstraint::new(
                        "a",
                        QpRow::new(SVector::zeros(), SVector::repeat(1.0), 0.0, 1.0),
                    ),
                ],
            ),
        ),
    ];
    for (what, r) in cases {
        assert!(r.is_err(), "{what} accepted");
    }
    assert_eq!(before(&s), start, "a rejected call changed the constraints");
    // Accepted: a bound at one stage only, 1e20 as no bound.
    s.set_constraint_bounds(path, Some(4), 2, -1e20, 0.1)
        .unwrap();
    let row = s.ocp().constraint(path, 2, 4).unwrap();
    assert_eq!((row.lb, row.ub), (f64::NEG_INFINITY, 0.1));
    assert_eq!(s.ocp().constraint(path, 2, 5).unwrap().ub, 0.12);
}

#[test]
fn rti_iterations_at_a_fixed_state_reach_the_constrained_sqp_solution() {
    // Preparation and feedback with the rows (the constraints' shift goes into the
    // preparation), repeated at the same x̂_0: the RTI is then an SQP with full steps. The
    // docking problem is ill-conditioned (inputs saturated on the way to a pinned terminal
    // state): a QP tolerance of 1e-8 leaves the controls 1e-4 from the optimum, so the RTI's QPs
    // get the tolerance the full SQP tightens its own to.
    let json = data_file("surface_vessel_docking.json");
    let mut sqp = solver(&json, Hessian::Auto);
    assert_eq!(sqp.solve().status, SqpStatus::Converged);
    let mut rti = solver_with(&json, |c| {
        *c = c.with_qp_tol(oc_runtime::qp::KktTolerances::uniform(1e-12));
    });
    let mut r = *rti.rti_settings();
    r.hessian = Hessian::Exact;
    rti.set_rti_settings(r).unwrap();
    let x0 = *rti.x0();
    for _ in 0..20 {
        rti.prepare();
        let stats = rti.feedback(&x0).unwrap();
        assert!(stats.status.is_usable(), "{stats:?}");
    }
    let (du, dx) = (
        max_diff(rti.controls(), sqp.controls()),
        max_diff(rti.states(), sqp.states()),
    );
    assert!(du < 1e-6 && dx < 1e-7, "du {du:e}, dx {dx:e}");
    assert!((rti.cost() - sqp.cost()).abs() < 1e-10 * sqp.cost());
}

#[test]
fn an_unreachable_state_bound_is_named_with_its_stage() {
    // Surge at most −0.1 m/s after one interval of 0.1 s from rest: −1 m/s², 25 N where the
    // box allows 2 N. The elastic QP gives way there and nowhere else.
    let json = data_file("surface_vessel_docking.json");
    let mut s = solver(&json, Hessian::Auto);
    let mut ub = SVector::<f64, NX>::repeat(f64::INFINITY);
    ub[3] = -0.1;
    s.set_state_bounds(1, &SVector::repeat(f64::NEG_INFINITY), &ub)
        .unwrap();
    let stats = s.solve();
    assert_eq!(stats.status, SqpStatus::Infeasible, "{stats:?}");
    let inf = stats.infeasibility.unwrap();
    assert_eq!(
        (s.constraint_label(inf.constraint).as_str(), inf.stage),
        ("x_ub[3]", 1),
        "{inf:?}"
    );
    assert!(inf.amount > 0.05 && inf.amount < 0.1, "{inf:?}");
}

#[test]
fn a_terminal_pose_as_a_state_box_with_equal_bounds_is_the_docking_solution() {
    // What a new user writes first: `x_lb = x_ub` at stage N instead of terminal rows. The
    // back end holds such pinned components as equalities: the same solution as IPOPT's with
    // the rows.
    let file = "surface_vessel_docking.json";
    let pose = trajectory::<NX>(&data_file(file)["reference"]["X"])
        .last()
        .copied()
        .unwrap();
    reproduces_ipopt_edited::<Model, NX, NU, NP, NY, NYN>(file, |s| {
        s.set_constraints(ConstraintSet::Terminal, &[]).unwrap();
        let n = s.horizon();
        s.set_state_bounds(n, &pose, &pose).unwrap();
    });
}
