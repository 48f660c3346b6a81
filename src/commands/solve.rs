//! `oc solve PROBLEM.json`: one open-loop OCP, solved by the full SQP, printed as JSON.
//!
//! The input is the format of `docs/problem-format.md`, e.g. `tests/data/bluerov2_open_loop_N20.json` (its `problem`
//! object, or a file that is only that object): `N`, `dt_s`, `x0`, `control_bounds`, `W_diag`,
//! `W_N_diag`, `y_ref` (one vector or N), `x_ref_terminal`, optional `params` (slot name → value)
//! and optional `initial_guess` (`{"X": [...], "U": [...]}`; anything else means x = x0, u = 0).

use std::collections::BTreeMap;
use std::path::PathBuf;

use nalgebra::{SMatrix, SVector};
use oc_runtime::model::Dynamics;
use oc_runtime::qp::QpBackend;
use oc_runtime::sqp::{SolveStats, SolverConfig, SqpError};
use serde::{Deserialize, Serialize};

/// Options of `oc solve`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// The problem file (JSON).
    pub problem: PathBuf,
    /// QP back end: `riccati` (structure exploiting) or `clarabel` (generic sparse).
    #[arg(long, default_value = "riccati")]
    pub qp: QpBackend,
    /// KKT tolerance of the SQP (stationarity, dynamics, bounds, complementarity).
    #[arg(long, default_value_t = 1e-8)]
    pub tol: f64,
    /// Maximum SQP iterations.
    #[arg(long, default_value_t = 100)]
    pub max_iter: usize,
}

/// Errors of `oc solve`.
#[derive(Debug, thiserror::Error)]
pub enum SolveError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// The file is not a problem of the expected format.
    #[error("{path} is not a problem file: {source}")]
    Parse {
        /// File.
        path: PathBuf,
        /// Cause.
        source: serde_json::Error,
    },
    /// A vector of the wrong length.
    #[error("`{what}` has {got} values, expected {expected}")]
    Length {
        /// Field.
        what: String,
        /// Given.
        got: usize,
        /// Expected.
        expected: usize,
    },
    /// A parameter slot that the model does not have.
    #[error("unknown parameter slot `{0}` (see `oc model bluerov2`)")]
    UnknownParam(String),
    /// The solver rejected the data.
    #[error(transparent)]
    Solver(#[from] SqpError),
}

#[derive(Deserialize)]
struct File {
    problem: Option<Problem>,
    #[serde(flatten)]
    bare: Option<Problem>,
}

#[derive(Deserialize)]
#[allow(non_snake_case)]
struct Problem {
    N: usize,
    dt_s: f64,
    x0: Vec<f64>,
    control_bounds: Option<Bounds>,
    W_diag: Vec<f64>,
    W_N_diag: Vec<f64>,
    y_ref: serde_json::Value,
    x_ref_terminal: Vec<f64>,
    #[serde(default)]
    params: BTreeMap<String, f64>,
    #[serde(default)]
    initial_guess: serde_json::Value,
}

#[derive(Deserialize)]
struct Bounds {
    lower: Vec<f64>,
    upper: Vec<f64>,
}

#[derive(Serialize)]
struct Output {
    status: oc_runtime::sqp::SqpStatus,
    iterations: usize,
    qp_iterations: usize,
    cost: f64,
    kkt: oc_runtime::sqp::KktResiduals,
    qp: String,
    solve_time_ms: f64,
    linearise_time_ms: f64,
    qp_time_ms: f64,
    #[serde(rename = "U")]
    u: Vec<Vec<f64>>,
    #[serde(rename = "X")]
    x: Vec<Vec<f64>>,
}

fn vector<const D: usize>(what: &str, v: &[f64]) -> Result<SVector<f64, D>, SolveError> {
    if v.len() != D {
        return Err(SolveError::Length {
            what: what.to_string(),
            got: v.len(),
            expected: D,
        });
    }
    Ok(SVector::from_column_slice(v))
}

fn rows(v: &serde_json::Value) -> Option<Vec<Vec<f64>>> {
    v.as_array()?
        .iter()
        .map(|r| r.as_array()?.iter().map(|x| x.as_f64()).collect())
        .collect()
}

/// Runs `oc solve`.
pub fn run(args: &Args) -> Result<(), SolveError> {
    let text = std::fs::read_to_string(&args.problem).map_err(|source| SolveError::Read {
        path: args.problem.clone(),
        source,
    })?;
    let file: File = serde_json::from_str(&text).map_err(|source| SolveError::Parse {
        path: args.problem.clone(),
        source,
    })?;
    let pb = file
        .problem
        .or(file.bare)
        .ok_or_else(|| SolveError::Parse {
            path: args.problem.clone(),
            source: serde::de::Error::custom("no `problem` object"),
        })?;
    let out = solve_bluerov2(&pb, args)?;
    println!(
        "{}",
        serde_json::to_string_pretty(&out).expect("serialisable")
    );
    Ok(())
}

fn solve_bluerov2(pb: &Problem, args: &Args) -> Result<Output, SolveError> {
    use generated::bluerov2::{Model, Solver, NP, NU, NX, NY, NYN};
    let mut config = SolverConfig::new(pb.N, pb.dt_s).with_qp(args.qp);
    config.sqp = config.sqp.with_tol(args.tol);
    config.sqp.max_iter = args.max_iter;
    let mut s = Solver::new(config)?;
    s.set_x0(&vector::<NX>("x0", &pb.x0)?)?;
    if let Some(b) = &pb.control_bounds {
        s.set_control_bounds_all(
            &vector::<NU>("lower", &b.lower)?,
            &vector::<NU>("upper", &b.upper)?,
        )?;
    }
    let w = vector::<NY>("W_diag", &pb.W_diag)?;
    s.set_weight_all(&SMatrix::from_diagonal(&w))?;
    let wn = vector::<NYN>("W_N_diag", &pb.W_N_diag)?;
    s.set_terminal_weight(&SMatrix::from_diagonal(&wn))?;
    match rows(&pb.y_ref) {
        Some(r) => {
            if r.len() != pb.N {
                return Err(SolveError::Length {
                    what: "y_ref (stages)".into(),
                    got: r.len(),
                    expected: pb.N,
                });
            }
            for (k, y) in r.iter().enumerate() {
                s.set_reference(k, &vector::<NY>("y_ref", y)?)?;
            }
        }
        None => {
            let y: Vec<f64> =
                serde_json::from_value(pb.y_ref.clone()).map_err(|source| SolveError::Parse {
                    path: args.problem.clone(),
                    source,
                })?;
            s.set_reference_all(&vector::<NY>("y_ref", &y)?)?;
        }
    }
    s.set_terminal_reference(&vector::<NYN>("x_ref_terminal", &pb.x_ref_terminal)?)?;
    let mut p = SVector::<f64, NP>::from_column_slice(&Model::PARAM_DEFAULTS);
    for (name, value) in &pb.params {
        let i = Model::PARAM_NAMES
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| SolveError::UnknownParam(name.clone()))?;
        p[i] = *value;
    }
    s.set_params_all(&p)?;
    s.cold_start();
    if let (Some(xs), Some(us)) = (rows(&pb.initial_guess["X"]), rows(&pb.initial_guess["U"])) {
        for (k, x) in xs.iter().enumerate() {
            s.set_state_guess(k, &vector::<NX>("initial_guess.X", x)?)?;
        }
        for (k, u) in us.iter().enumerate() {
            s.set_control_guess(k, &vector::<NU>("initial_guess.U", u)?)?;
        }
    }
    let stats: SolveStats = s.solve();
    Ok(Output {
        status: stats.status,
        iterations: stats.iterations,
        qp_iterations: stats.qp_iterations,
        cost: s.cost(),
        kkt: stats.kkt,
        qp: args.qp.to_string(),
        solve_time_ms: stats.time_total * 1e3,
        linearise_time_ms: stats.time_linearise * 1e3,
        qp_time_ms: stats.time_qp * 1e3,
        u: s.controls()
            .iter()
            .map(|u| u.iter().copied().collect())
            .collect(),
        x: s.states()
            .iter()
            .map(|x| x.iter().copied().collect())
            .collect(),
    })
}
