//! `oc solve PROBLEM.json`: one open-loop OCP, solved by the full SQP, printed as JSON.
//!
//! The input is the format of `docs/problem-format.md` (crate::problem), e.g.
//! `tests/data/bluerov2_open_loop_N20.json` (its `problem` object, or a file that is only that
//! object). Exit status: 0 converged, 3 solved but not converged (the JSON is printed and says
//! why), 2 bad input.

use std::path::PathBuf;

use oc_runtime::model::LeastSquares;
use oc_runtime::qp::QpBackend;
use oc_runtime::sqp::{Hessian, KktResiduals, SolveStats, Solver, SolverConfig, SqpError};
use serde::{Serialize, Serializer};

use crate::problem::{Problem, ProblemError};

/// Options of `oc solve`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// The problem file (JSON, docs/problem-format.md).
    pub problem: PathBuf,
    /// QP back end: `riccati` (structure exploiting) or `clarabel` (generic sparse).
    #[arg(long, default_value = "riccati")]
    pub qp: QpBackend,
    /// Hessian of the SQP: `auto` (Gauss–Newton while it converges fast, then exact), `exact`
    /// (the Lagrangian's, with the dynamics' curvature, inertia-corrected) or `gauss-newton`
    /// (docs/solver.md).
    #[arg(long, default_value = "auto")]
    pub hessian: Hessian,
    /// KKT tolerance of the SQP (scaled stationarity and complementarity, absolute dynamics and
    /// bound residuals; docs/solver.md). Finite and > 0.
    #[arg(long, default_value_t = 1e-8, value_parser = positive_finite)]
    pub tol: f64,
    /// Maximum SQP iterations (≥ 1).
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
    pub max_iter: u64,
    /// Wall-clock budget of the solve in seconds (> 0; default: none). A solve that runs out
    /// ends with status `time_limit` and the best iterate.
    #[arg(long, value_parser = positive_finite)]
    pub max_time: Option<f64>,
    /// Print the SQP's iterations to standard error, one line each (as IPOPT does): the
    /// iteration, the cost, the four KKT residuals (scaled), the step length, the QP iterations,
    /// the Hessian (`E` exact, `G` Gauss–Newton), the regularisation and what acted.
    #[arg(long)]
    pub verbose: bool,
    /// The largest problem file read, in MB (≥ 1): a bigger input (or an endless one such as
    /// /dev/zero) is an error before it fills the memory.
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u64).range(1..=1 << 20))]
    pub max_input_mb: u64,
}

/// A finite, positive number (clap value parser).
pub fn positive_finite(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|e| format!("{e}"))?;
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("{v} is not a finite positive number"))
    }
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
    /// The file is larger than `--max-input-mb`.
    #[error("{path} is larger than {limit_mb} MB (--max-input-mb raises the limit)")]
    TooLarge {
        /// File.
        path: PathBuf,
        /// The limit (MB).
        limit_mb: u64,
    },
    /// The file is not JSON.
    #[error("{path} is not JSON: {source}")]
    Json {
        /// File.
        path: PathBuf,
        /// Cause.
        source: serde_json::Error,
    },
    /// The file is not a problem of the expected format.
    #[error("{path} is not a problem file: {message}")]
    Parse {
        /// File.
        path: PathBuf,
        /// What is wrong, naming the member.
        message: String,
    },
    /// The problem's data are invalid.
    #[error("{path}: {source}")]
    Problem {
        /// File.
        path: PathBuf,
        /// Cause.
        source: ProblemError,
    },
    /// The problem names a model this program does not have.
    #[error("{path}: unknown model `{model}` (models: {})", generated::MODEL_NAMES.join(", "))]
    UnknownModel {
        /// File.
        path: PathBuf,
        /// The name given.
        model: String,
    },
    /// The solver rejected the configuration.
    #[error(transparent)]
    Solver(#[from] SqpError),
}

/// A number of the output: finite values as JSON numbers, others as the strings `"nan"`,
/// `"inf"`, `"-inf"` (JSON has no non-finite numbers; `null` would lose which it was).
#[derive(Debug, Clone, Copy)]
pub struct Num(pub f64);

impl Serialize for Num {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let v = self.0;
        if v.is_finite() {
            s.serialize_f64(v)
        } else if v.is_nan() {
            s.serialize_str("nan")
        } else if v > 0.0 {
            s.serialize_str("inf")
        } else {
            s.serialize_str("-inf")
        }
    }
}

/// KKT residuals with [`Num`] entries.
#[derive(Serialize)]
struct Kkt {
    stat: Num,
    eq: Num,
    ineq: Num,
    comp: Num,
}

impl From<KktResiduals> for Kkt {
    fn from(k: KktResiduals) -> Self {
        Kkt {
            stat: Num(k.stat),
            eq: Num(k.eq),
            ineq: Num(k.ineq),
            comp: Num(k.comp),
        }
    }
}

#[derive(Serialize)]
struct Output {
    model: &'static str,
    status: &'static str,
    /// The QP back end's status when `status` is `qp_failure`.
    #[serde(skip_serializing_if = "Option::is_none")]
    qp_status: Option<String>,
    converged: bool,
    iterations: usize,
    qp_iterations: usize,
    /// Second-order corrections, Gauss–Newton fallbacks of the exact Hessian, iterations that
    /// kept the previous iteration's curvature, step-backs and restorations by rollout
    /// (docs/solver.md).
    soc_steps: usize,
    gauss_newton_steps: usize,
    curvature_reuses: usize,
    step_backs: usize,
    restorations: usize,
    cost: Num,
    kkt: Kkt,
    kkt_scaled: Kkt,
    qp: String,
    hessian: String,
    solve_time_ms: f64,
    linearise_time_ms: f64,
    qp_time_ms: f64,
    /// The soft constraint violated most at the solution (absent: none violated).
    #[serde(skip_serializing_if = "Option::is_none")]
    soft_violation: Option<SoftReport>,
    /// With `status` `infeasible`: the constraint the linearised problem cannot meet.
    #[serde(skip_serializing_if = "Option::is_none")]
    infeasible: Option<InfeasibleReport>,
    #[serde(rename = "U")]
    u: Vec<Vec<Num>>,
    #[serde(rename = "X")]
    x: Vec<Vec<Num>>,
}

/// The constraint an infeasible problem cannot meet, by name (`x_lb[i]`, `x_ub[i]` for a state
/// bound).
#[derive(Serialize)]
struct InfeasibleReport {
    constraint: String,
    stage: usize,
    amount: Num,
}

/// A soft constraint's violation, by name.
#[derive(Serialize)]
struct SoftReport {
    constraint: String,
    set: &'static str,
    stage: usize,
    amount: Num,
}

/// The text of `path`, at most `limit_mb` MB of it: read through a limit, so a device that
/// never ends is refused as a file too large, not read until the memory runs out.
fn read_limited(path: &std::path::Path, limit_mb: u64) -> Result<String, SolveError> {
    use std::io::Read;
    let read_error = |source| SolveError::Read {
        path: path.to_path_buf(),
        source,
    };
    let limit = limit_mb.saturating_mul(1 << 20);
    let file = std::fs::File::open(path).map_err(read_error)?;
    let mut bytes = Vec::new();
    file.take(limit.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(read_error)?;
    if bytes.len() as u64 > limit {
        return Err(SolveError::TooLarge {
            path: path.to_path_buf(),
            limit_mb,
        });
    }
    String::from_utf8(bytes)
        .map_err(|e| read_error(std::io::Error::new(std::io::ErrorKind::InvalidData, e)))
}

/// Runs `oc solve`: prints the solution and returns whether the solve converged.
pub fn run(args: &Args) -> Result<bool, SolveError> {
    let text = read_limited(&args.problem, args.max_input_mb)?;
    let json: serde_json::Value =
        serde_json::from_str(&text).map_err(|source| SolveError::Json {
            path: args.problem.clone(),
            source,
        })?;
    let pb = crate::problem::parse(json).map_err(|message| SolveError::Parse {
        path: args.problem.clone(),
        message,
    })?;
    // One arm per model of `models/` (its module name is the model's name).
    let model = pb.model_name();
    let with_path = |source| SolveError::Problem {
        path: args.problem.clone(),
        source,
    };
    let out = generated::with_model!(model.as_str(), m => if pb.input_rates.is_some() {
        let rates = pb
            .with_input_rates::<m::Model, { m::NX }, { m::NU }, { m::NP }, { m::NY }, { m::NYN }>()
            .map_err(with_path)?;
        solve_model::<
            m::RateModel,
            { m::NX_RATES },
            { m::NU },
            { m::NP },
            { m::NY_RATES },
            { m::NYN },
        >(&rates, args, m::NX)?
    } else {
        solve_model::<m::Model, { m::NX }, { m::NU }, { m::NP }, { m::NY }, { m::NYN }>(
            &pb, args, m::NX,
        )?
    }, other => {
        return Err(SolveError::UnknownModel {
            path: args.problem.clone(),
            model: other.to_string(),
        })
    });
    outln!(
        "{}",
        serde_json::to_string_pretty(&out).expect("serialisable")
    );
    Ok(out.converged)
}

fn solve_model<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NYN: usize,
>(
    pb: &Problem,
    args: &Args,
    model_states: usize,
) -> Result<Output, SolveError>
where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    let mut config = SolverConfig::new(pb.N, pb.dt_s).with_qp(args.qp);
    config.sqp = config.sqp.with_tol(args.tol);
    config.sqp.max_iter = usize::try_from(args.max_iter).unwrap_or(usize::MAX);
    config.sqp.hessian = args.hessian;
    config.sqp.max_time = args.max_time.unwrap_or(f64::INFINITY);
    config.sqp.log_iterations = args.verbose;
    let mut s = Solver::<M, NX, NU, NP, NY, NYN>::new(config)?;
    let with_path = |source| SolveError::Problem {
        path: args.problem.clone(),
        source,
    };
    pb.apply(&mut s).map_err(with_path)?;
    pb.apply_guess(&mut s).map_err(with_path)?;
    let stats: SolveStats = s.solve();
    if args.verbose {
        print_log(s.iteration_log());
    }
    let nums = |v: &[f64]| v.iter().map(|&x| Num(x)).collect::<Vec<_>>();
    Ok(Output {
        model: M::NAME,
        status: stats.status.name(),
        // The QP's own status in the case style of every status (snake_case).
        qp_status: match stats.status {
            oc_runtime::sqp::SqpStatus::QpFailure(q) => serde_json::to_value(q).ok(),
            oc_runtime::sqp::SqpStatus::QpRejected(r) => serde_json::to_value(r).ok(),
            _ => None,
        }
        .and_then(|v| v.as_str().map(str::to_owned)),
        converged: stats.status == oc_runtime::sqp::SqpStatus::Converged,
        iterations: stats.iterations,
        qp_iterations: stats.qp_iterations,
        soc_steps: stats.soc_steps,
        gauss_newton_steps: stats.gauss_newton_steps,
        curvature_reuses: stats.curvature_reuses,
        step_backs: stats.step_backs,
        restorations: stats.restorations,
        cost: Num(s.cost()),
        kkt: stats.kkt.into(),
        kkt_scaled: stats.kkt_scaled.into(),
        qp: args.qp.to_string(),
        hessian: args.hessian.to_string(),
        solve_time_ms: stats.time_total * 1e3,
        linearise_time_ms: stats.time_linearise * 1e3,
        qp_time_ms: stats.time_qp * 1e3,
        soft_violation: stats.soft_violation.map(|v| SoftReport {
            constraint: s
                .constraint_name(v.set, v.index)
                .unwrap_or_default()
                .to_string(),
            set: v.set.name(),
            stage: v.stage,
            amount: Num(v.amount),
        }),
        infeasible: stats.infeasibility.map(|i| InfeasibleReport {
            constraint: s.constraint_label(i.constraint),
            stage: i.stage,
            amount: Num(i.amount),
        }),
        u: s.controls().iter().map(|u| nums(u.as_slice())).collect(),
        // The model's states (with input rates, the held inputs are `u` one stage before).
        x: s.states()
            .iter()
            .map(|x| nums(&x.as_slice()[..model_states]))
            .collect(),
    })
}

/// The iteration log as a table on standard error (a closed stderr is not an error).
fn print_log(log: &[oc_runtime::sqp::IterationRecord]) {
    use std::io::Write;
    let mut err = std::io::stderr().lock();
    let _ = writeln!(
        err,
        "{:>4} {:>15} {:>9} {:>9} {:>9} {:>9} {:>9} {:>5} H {:>8} policy",
        "iter", "cost", "stat", "eq", "ineq", "comp", "step", "qp_it", "reg"
    );
    for r in log {
        let k = r.kkt_scaled;
        let _ = writeln!(
            err,
            "{:>4} {:>15.8e} {:>9.2e} {:>9.2e} {:>9.2e} {:>9.2e} {:>9.2e} {:>5} {} {:>8.1e} {}",
            r.iteration,
            r.cost,
            k.stat,
            k.eq,
            k.ineq,
            k.comp,
            r.step,
            r.qp_iterations,
            match (r.policy, r.exact_hessian) {
                (oc_runtime::sqp::Policy::Stop, _) => '-',
                (_, true) => 'E',
                (_, false) => 'G',
            },
            r.regularisation,
            r.policy.name()
        );
    }
}
