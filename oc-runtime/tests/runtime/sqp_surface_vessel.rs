//! The full SQP on the surface vessel (`models/surface_vessel.rs`), a model with a coupled
//! sway–yaw mass matrix and quadratic damping that the solver was not tuned on: large-residual
//! tracking problems reach KKT 1e-10, reproduce IPOPT's solution
//! (`tests/data/surface_vessel_large_residual.json`, written by
//! `tests/data/surface_vessel_reference.py`), and a solve restarted at its own solution stays there
//! (Gauss–Newton steps that overshoot near the optimum must not drift away from it).
//! `Hessian::GaussNewton` alone is not tested here: on these problems it does not converge
//! (docs/solver.md, "Gauss–Newton on the surface vessel"), which `Auto` detects and leaves.

use generated::surface_vessel::{Model, Solver, NP, NU, NX, NY, NYN};
use nalgebra::{SMatrix, SVector};
use oc_runtime::model::Dynamics;
use oc_runtime::sqp::{Hessian, SolverConfig, SqpStatus};

use crate::common::data::{data_file, floats, trajectory};

use crate::common::stays_put::{converges_and_stays_put, max_diff};

/// The default parameter slots with the named ones replaced.
fn params(overrides: &[(&str, f64)]) -> SVector<f64, NP> {
    let mut p = SVector::<f64, NP>::from_column_slice(&Model::PARAM_DEFAULTS);
    for (name, value) in overrides {
        let i = Model::PARAM_NAMES.iter().position(|n| n == name).unwrap();
        p[i] = *value;
    }
    p
}

/// A solver for the problem with KKT tolerance 1e-10.
struct Problem {
    n: usize,
    dt: f64,
    x0: SVector<f64, NX>,
    w: SVector<f64, NY>,
    wn: SVector<f64, NYN>,
    y_ref: SVector<f64, NY>,
    x_ref: SVector<f64, NYN>,
    p: SVector<f64, NP>,
}

impl Problem {
    fn solver(&self, hessian: Hessian) -> Solver {
        let mut config = SolverConfig::new(self.n, self.dt);
        config.sqp = config.sqp.with_tol(1e-10);
        config.sqp.max_iter = 100;
        config.sqp.hessian = hessian;
        let mut s = Solver::new(config).unwrap();
        s.set_x0(&self.x0).unwrap();
        s.set_weight_all(&SMatrix::from_diagonal(&self.w)).unwrap();
        s.set_terminal_weight(&SMatrix::from_diagonal(&self.wn))
            .unwrap();
        s.set_reference_all(&self.y_ref).unwrap();
        s.set_terminal_reference(&self.x_ref).unwrap();
        s.set_params_all(&self.p).unwrap();
        s.cold_start();
        s
    }
}

fn example_problem() -> (Problem, serde_json::Value) {
    let json = data_file("surface_vessel_large_residual.json");
    let pb = &json["problem"];
    let overrides: Vec<(String, f64)> = pb["params"]
        .as_object()
        .unwrap()
        .iter()
        .map(|(k, v)| (k.clone(), v.as_f64().unwrap()))
        .collect();
    let overrides: Vec<(&str, f64)> = overrides.iter().map(|(k, v)| (k.as_str(), *v)).collect();
    let problem = Problem {
        n: pb["N"].as_u64().unwrap() as usize,
        dt: pb["dt_s"].as_f64().unwrap(),
        x0: SVector::from_column_slice(&floats(&pb["x0"])),
        w: SVector::from_column_slice(&floats(&pb["W_diag"])),
        wn: SVector::from_column_slice(&floats(&pb["W_N_diag"])),
        y_ref: SVector::from_column_slice(&floats(&pb["y_ref"])),
        x_ref: SVector::from_column_slice(&floats(&pb["x_ref_terminal"])),
        p: params(&overrides),
    };
    (problem, json)
}

#[test]
fn the_sqp_reproduces_the_ipopt_solution_with_the_exact_and_auto_hessians() {
    let (problem, json) = example_problem();
    let reference = &json["reference"];
    let cost = reference["optimal_cost"].as_f64().unwrap();
    let u_ref = trajectory::<NU>(&reference["U"]);
    let x_ref = trajectory::<NX>(&reference["X"]);
    assert_eq!((u_ref.len(), x_ref.len()), (problem.n, problem.n + 1));
    for hessian in [Hessian::Exact, Hessian::Auto] {
        let mut s = problem.solver(hessian);
        let stats = s.solve();
        assert_eq!(stats.status, SqpStatus::Converged, "{hessian:?}: {stats:?}");
        let rel = (stats.cost - cost).abs() / cost;
        assert!(
            rel < 1e-10,
            "{hessian:?}: cost {} vs IPOPT {cost}",
            stats.cost
        );
        let (du, dx) = (max_diff(s.controls(), &u_ref), max_diff(s.states(), &x_ref));
        // IPOPT stops at tol 1e-12 with its own scaling: agreement to ~1e-9 in the controls.
        assert!(du < 1e-6 && dx < 1e-7, "{hessian:?}: du {du:e}, dx {dx:e}");
        converges_and_stays_put(&mut s, &format!("{hessian:?}"));
    }
}

/// A start, a target `(n, e, psi)` and three parameter slots off their defaults.
type Case = ([f64; 6], [f64; 3], [(&'static str, f64); 3]);

#[test]
fn large_residual_tracking_problems_converge_tightly_and_stay_put() {
    // References far beyond what the vessel reaches in the horizon (every input saturates for a
    // while), headings across ±π, a moving start and currents: none of them is the example.
    let cases: [Case; 4] = [
        (
            [0.0, 0.0, 0.0, 0.3, 0.0, 0.0],
            [10.0, -4.0, -2.5],
            [("x_ext", -0.5), ("y_ext", 0.4), ("n_ext", 0.1)],
        ),
        (
            [1.0, 2.0, 3.0, 0.0, 0.2, -0.3],
            [-8.0, 8.0, 0.0],
            [("x_ext", 0.0), ("y_ext", -0.6), ("n_ext", 0.0)],
        ),
        (
            [0.0, 0.0, -1.5, 0.5, -0.1, 0.5],
            [0.0, 0.0, 1.5],
            [("x_u", -1.5), ("y_vv", -20.0), ("n_rdot", -0.5)],
        ),
        (
            [-3.0, 1.0, 0.7, -0.2, 0.0, 0.0],
            [6.0, 6.0, 3.0],
            [("x_uu", -3.0), ("y_v", -2.0), ("n_r", -0.8)],
        ),
    ];
    for (i, (x0, target, overrides)) in cases.iter().enumerate() {
        let mut y_ref = SVector::<f64, NY>::zeros();
        y_ref[0] = target[0];
        y_ref[1] = target[1];
        y_ref[2] = target[2];
        let problem = Problem {
            n: 40,
            dt: 0.1,
            x0: SVector::from_column_slice(x0),
            w: SVector::from_column_slice(&[20.0, 20.0, 10.0, 1.0, 1.0, 1.0, 0.05, 0.05, 0.05]),
            wn: SVector::from_column_slice(&[200.0, 200.0, 100.0, 10.0, 10.0, 10.0]),
            y_ref,
            x_ref: y_ref.fixed_rows::<NYN>(0).into_owned(),
            p: params(overrides),
        };
        for hessian in [Hessian::Exact, Hessian::Auto] {
            let mut s = problem.solver(hessian);
            converges_and_stays_put(&mut s, &format!("case {i}, {hessian:?}"));
        }
    }
}
