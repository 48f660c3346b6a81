//! `oc bench robustness`: the full SQP on a seeded set of random BlueROV2 problems, per Hessian,
//! QP back end and start (cold, or the shifted solution of the previous problem), with the
//! fraction that converged, iterations and solve times; beside it `benches/robustness_casadi.py`
//! solves the same problems (`--write-problems`) with IPOPT and fatrop, and `--reference`
//! compares the costs problem by problem.
//!
//! The set: N, dt, weights and bounds of
//! `tests/data/bluerov2_open_loop_N20.json`; x0 position uniform ±5 m, roll and pitch ±0.3 rad,
//! yaw ±π, linear velocities ±2 m/s, angular rates ±1 rad/s; the external-force slots uniform
//! ±10 N (N m), every other slot its default × (1 + U(−0.5, 0.5)); a constant reference with
//! position ±5 m and yaw ±π, everything else 0.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use generated::bluerov2::{Model, Solver, NX, NY};
use oc_runtime::model::Dynamics;
use oc_runtime::qp::{QpBackend, QpStatus};
use oc_runtime::sqp::{Hessian, SolverConfig, SqpStatus};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::bench::percentile;
use super::solve::positive_finite;
use crate::problem::{Bounds, Problem, Reference};

/// The reference problem whose horizon, step, weights and bounds every random problem takes.
const REFERENCE_FILE: &str = include_str!("../../tests/data/bluerov2_open_loop_N20.json");

/// How each problem is started.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Start {
    /// `x_k = x0`, `u_k = 0`, zero multipliers.
    Cold,
    /// The previous problem's solution shifted by one stage, with the new problem's data, as
    /// an MPC starts; after a solve that did not end usable (`SqpStatus::is_usable`), the cold
    /// start, as an MPC would not keep a failed plan either.
    Warm,
}

/// Options of `oc bench robustness`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Number of random problems (1 to 1000000).
    #[arg(long, default_value_t = 10_000, value_parser = problem_count)]
    pub count: usize,
    /// Number of problems for the clarabel back end (about 10× slower; at most --count).
    #[arg(long, default_value_t = 1_000)]
    pub clarabel_count: usize,
    /// Seed of the problem generator (ChaCha8).
    #[arg(long, default_value_t = 12)]
    pub seed: u64,
    /// Horizon N of every problem (the reference problem's 20 if not given).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub horizon: Option<u64>,
    /// Shooting interval dt of every problem in seconds (the reference problem's 0.05 if not
    /// given; the stage weights are per second, so the cost keeps its scale).
    #[arg(long, value_parser = positive_finite)]
    pub dt: Option<f64>,
    /// RK4 substeps per interval in oc's solves (the model's own, 1 for the BlueROV2, if not
    /// given). The problem file does not carry it: give benches/robustness_casadi.py the same
    /// `--substeps`.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub substeps: Option<u64>,
    /// QP back ends.
    #[arg(long, value_delimiter = ',', default_values_t = vec![QpBackend::Riccati, QpBackend::Clarabel])]
    pub qp: Vec<QpBackend>,
    /// Hessians (`auto`, `exact`, `gauss-newton`).
    #[arg(long, value_delimiter = ',', default_values_t = vec![Hessian::Auto, Hessian::Exact, Hessian::GaussNewton])]
    pub hessian: Vec<Hessian>,
    /// Starts.
    #[arg(long, value_delimiter = ',', value_enum, default_values_t = vec![Start::Cold, Start::Warm])]
    pub start: Vec<Start>,
    /// KKT tolerance (scaled as in docs/solver.md).
    #[arg(long, default_value_t = 1e-6, value_parser = positive_finite)]
    pub tol: f64,
    /// SQP iteration limit.
    #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u64).range(1..))]
    pub max_iter: u64,
    /// Wall-clock budget per solve (s); solves that end past it are counted.
    #[arg(long, default_value_t = 1.0, value_parser = positive_finite)]
    pub max_time: f64,
    /// Write the problem set to FILE (the input of benches/robustness_casadi.py).
    #[arg(long, value_name = "FILE")]
    pub write_problems: Option<PathBuf>,
    /// Results of benches/robustness_casadi.py on the same set (its `--json` output): the
    /// cold-start costs are compared problem by problem with the best of its solvers.
    #[arg(long, value_name = "FILE")]
    pub reference: Option<PathBuf>,
    /// Write the summary and every result as JSON to FILE.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Give every problem the vehicle's per-thruster limits as general constraints
    /// (docs/constraints.md), drawn at random per problem (forward 20–51.5 N, reverse
    /// 15–39.9 N; from their own random stream, so the rest of each problem is the set without
    /// them), and widen the wrench box to ±100 N / ±30 N m so that the rows bind.
    #[arg(long)]
    pub constraints: bool,
}

/// `--count`: a whole number from 1 to 1000000 (the set is held in memory, about 1 kB a problem).
fn problem_count(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(0) => Err("must be at least 1".into()),
        Ok(n) if n > 1_000_000 => Err("must be at most 1000000".into()),
        Ok(n) => Ok(n),
        Err(e) => Err(e.to_string()),
    }
}

/// Errors of the benchmark.
#[derive(Debug, thiserror::Error)]
pub enum RobustnessError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// A file is not what it should be.
    #[error("{path}: {source}")]
    Json {
        /// File.
        path: PathBuf,
        /// Cause.
        source: serde_json::Error,
    },
    /// The solver or a problem was rejected.
    #[error("{0}")]
    Solver(String),
}

#[derive(Deserialize)]
struct ReferenceFile {
    problem: Problem,
}

/// The seeded problem set, with the reference problem's horizon and interval or `horizon`
/// stages of `dt` seconds (the random draws depend on neither).
pub fn problems(
    count: usize,
    seed: u64,
    horizon: Option<usize>,
    dt: Option<f64>,
    constraints: bool,
) -> Vec<Problem> {
    let base: ReferenceFile =
        serde_json::from_str(REFERENCE_FILE).expect("the reference problem parses");
    let mut base = base.problem;
    if let Some(n) = horizon {
        base.N = n;
    }
    if let Some(dt) = dt {
        base.dt_s = dt;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut limits = ChaCha8Rng::seed_from_u64(seed ^ 0x7468_7275_7374);
    let pi = std::f64::consts::PI;
    (0..count)
        .map(|_| {
            let mut x0 = vec![0.0; NX];
            let ranges = [5.0, 5.0, 5.0, 0.3, 0.3, pi, 2.0, 2.0, 2.0, 1.0, 1.0, 1.0];
            for (x, r) in x0.iter_mut().zip(ranges) {
                *x = rng.random_range(-r..r);
            }
            let params: BTreeMap<String, f64> = Model::PARAM_NAMES
                .iter()
                .zip(Model::PARAM_DEFAULTS)
                .map(|(name, d)| {
                    // The scene's slots (the obstacles) stay off and draw nothing.
                    let v = if name.starts_with("obstacle_") {
                        d
                    } else if name.ends_with("_ext") {
                        rng.random_range(-10.0..10.0)
                    } else {
                        d * (1.0 + rng.random_range(-0.5..0.5))
                    };
                    (name.to_string(), v)
                })
                .collect();
            let mut y = vec![0.0; NY];
            for v in y.iter_mut().take(3) {
                *v = rng.random_range(-5.0..5.0);
            }
            y[5] = rng.random_range(-pi..pi);
            Problem {
                x0,
                params,
                x_ref_terminal: y[..NX].to_vec(),
                y_ref: Reference::Constant(y),
                control_bounds: base.control_bounds.clone().or(Some(Bounds {
                    lower: Model::CONTROL_LOWER.to_vec(),
                    upper: Model::CONTROL_UPPER.to_vec(),
                })),
                initial_guess: None,
                ..base.clone()
            }
        })
        .map(|pb| {
            if constraints {
                with_thruster_limits(pb, &mut limits)
            } else {
                pb
            }
        })
        .collect()
}

/// `pb` with per-thruster limits drawn from `rng` as path constraints and a wrench box wide
/// enough for them to bind (`--constraints`).
fn with_thruster_limits(mut pb: Problem, rng: &mut ChaCha8Rng) -> Problem {
    let forward = rng.random_range(20.0..51.5);
    let reverse = rng.random_range(15.0..39.9);
    let rows = oc_bluerov2::constraints::thruster_limits(&oc_bluerov2::Allocator::bluerov2(), None);
    pb.control_bounds = Some(Bounds {
        lower: vec![-100.0, -100.0, -100.0, -30.0],
        upper: vec![100.0, 100.0, 100.0, 30.0],
    });
    pb.constraints = Some(crate::problem::Constraints {
        path: rows
            .iter()
            .map(|r| crate::problem::Constraint {
                name: r.name.clone(),
                x: None,
                u: Some(r.row.d.iter().copied().collect()),
                lower: Some(-reverse),
                upper: Some(forward),
                soft: None,
                soft_lower: None,
                soft_upper: None,
            })
            .collect(),
        terminal: Vec::new(),
    });
    pb
}

#[derive(Serialize)]
struct ProblemSet<'a> {
    generator: String,
    seed: u64,
    model: &'static str,
    problems: Vec<Numbered<'a>>,
}

#[derive(Serialize)]
struct Numbered<'a> {
    id: usize,
    #[serde(flatten)]
    problem: &'a Problem,
}

/// One solve.
#[derive(Serialize, Clone)]
struct Outcome {
    id: usize,
    status: String,
    iterations: usize,
    cost: f64,
    time_ms: f64,
    /// Of `time_ms`, linearising and building QPs (`SolveStats::time_linearise`).
    time_linearise_ms: f64,
    /// Of `time_ms`, in the QP back end (`SolveStats::time_qp`).
    time_qp_ms: f64,
    qp_iterations: usize,
    /// QPs solved on the active set of their warm start.
    qp_active_set_hits: usize,
    soc_steps: usize,
    gauss_newton_steps: usize,
    kkt_stat_scaled: f64,
    kkt_eq: f64,
    /// With `--constraints`: the largest violation of a hard general constraint at the
    /// returned iterate.
    #[serde(skip_serializing_if = "Option::is_none")]
    hard_violation: Option<f64>,
}

/// Figures of one configuration.
#[derive(Serialize)]
struct Summary {
    qp: String,
    hessian: String,
    start: Start,
    problems: usize,
    converged: usize,
    acceptable: usize,
    failed: usize,
    converged_fraction: f64,
    statuses: BTreeMap<String, usize>,
    false_infeasible: usize,
    /// With `--constraints`: converged with a hard constraint violated by more than 1e-6.
    #[serde(skip_serializing_if = "Option::is_none")]
    converged_violating: Option<usize>,
    past_max_time: usize,
    iterations_median: f64,
    iterations_p99: f64,
    iterations_max: f64,
    time_ms_median: f64,
    time_ms_p99: f64,
    time_ms_max: f64,
    /// Fractions of the total solve time spent linearising / in the QP back end; the rest is
    /// the line search's trial points, the convexification and bookkeeping.
    time_share_linearise: f64,
    time_share_qp: f64,
    /// QP iterations per SQP iteration (all solves together).
    qp_iterations_per_iteration: f64,
    /// Against the best of the reference solvers (cold start only, with `--reference`).
    #[serde(skip_serializing_if = "Option::is_none")]
    versus_reference: Option<Versus>,
    /// Against each reference solver on its own, by solver name.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    versus_each: BTreeMap<String, Versus>,
}

/// Cost comparison with reference costs (one solver's, or the best of several) on the problems
/// both solved.
#[derive(Serialize, Clone, Copy, Debug, PartialEq)]
struct Versus {
    /// Problems the reference solved.
    reference_solved: usize,
    /// Of those, converged here too.
    both_solved: usize,
    /// Of those, cost within 1e-6 (relative) of the reference cost or lower.
    same_or_lower_cost: usize,
    /// Of `same_or_lower_cost`, lower by more than 1e-6 (relative): a better local minimum.
    lower_cost: usize,
    /// Cost higher by more than 1e-6 (relative): another local minimum.
    higher_cost: usize,
    /// Largest relative excess over the reference cost.
    worst_relative_excess: f64,
}

/// Relative cost difference below which two solvers reached the same minimum.
const SAME_COST: f64 = 1e-6;

/// The costs of the problems the reference solvers solved.
struct ReferenceCosts {
    /// Per problem, the lowest cost of any solver.
    best: BTreeMap<usize, f64>,
    /// Per solver, per problem.
    by_solver: BTreeMap<String, BTreeMap<usize, f64>>,
}

#[derive(Deserialize)]
struct CasadiResults {
    results: Vec<CasadiResult>,
}

#[derive(Deserialize)]
struct CasadiResult {
    id: usize,
    solver: String,
    success: bool,
    cost: Option<f64>,
}

/// Up front: a file can be written at `path` (its folder exists and takes a file; the path is
/// no folder), so a bad `--json` costs no finished campaign.
fn check_writable(path: &std::path::Path) -> Result<(), RobustnessError> {
    let io = |source| RobustnessError::Io {
        path: path.to_path_buf(),
        source,
    };
    if path.is_dir() {
        return Err(io(std::io::Error::other("is a folder")));
    }
    let folder = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let probe = folder.join(format!(".oc-write-check-{}", std::process::id()));
    std::fs::write(&probe, b"")
        .and_then(|()| std::fs::remove_file(&probe))
        .map_err(io)
}

/// Runs `oc bench robustness`.
pub fn run(args: &Args) -> Result<(), RobustnessError> {
    if let Some(path) = &args.json {
        check_writable(path)?;
    }
    let set = problems(
        args.count,
        args.seed,
        args.horizon.map(|n| n as usize),
        args.dt,
        args.constraints,
    );
    if let Some(path) = &args.write_problems {
        let file = ProblemSet {
            generator: format!(
                "oc bench robustness --seed {} --count {}{}{}{}",
                args.seed,
                args.count,
                args.horizon
                    .map_or(String::new(), |n| format!(" --horizon {n}")),
                args.dt.map_or(String::new(), |dt| format!(" --dt {dt}")),
                if args.constraints {
                    " --constraints"
                } else {
                    ""
                }
            ),
            seed: args.seed,
            model: Model::NAME,
            problems: set
                .iter()
                .enumerate()
                .map(|(id, problem)| Numbered { id, problem })
                .collect(),
        };
        let text = serde_json::to_string(&file).expect("serialisable");
        crate::files::write_atomic(path, text.as_bytes()).map_err(|source| {
            RobustnessError::Io {
                path: path.clone(),
                source,
            }
        })?;
        eprintln!("wrote {} problems to {}", set.len(), path.display());
    }
    let reference = match &args.reference {
        Some(path) => Some(read_reference(path)?),
        None => None,
    };
    let mut summaries = Vec::new();
    let mut all = Vec::new();
    for &qp in &args.qp {
        for &hessian in &args.hessian {
            for &start in &args.start {
                let count = if qp == QpBackend::Clarabel {
                    args.clarabel_count.min(set.len())
                } else {
                    set.len()
                };
                let outcomes = solve_set(&set[..count], qp, hessian, start, args)?;
                let (versus, versus_each) = match (&reference, start) {
                    (Some(r), Start::Cold) => (
                        Some(compare(&outcomes, &r.best)),
                        r.by_solver
                            .iter()
                            .map(|(name, costs)| (name.clone(), compare(&outcomes, costs)))
                            .collect(),
                    ),
                    _ => (None, BTreeMap::new()),
                };
                let s = summarise(
                    &outcomes,
                    qp,
                    hessian,
                    start,
                    args.max_time,
                    versus,
                    versus_each,
                );
                print_summary(&s);
                summaries.push(s);
                all.push((qp.to_string(), hessian.to_string(), start, outcomes));
            }
        }
    }
    if let Some(path) = &args.json {
        #[derive(Serialize)]
        struct Run {
            qp: String,
            hessian: String,
            start: Start,
            results: Vec<Outcome>,
        }
        #[derive(Serialize)]
        struct Report {
            seed: u64,
            count: usize,
            horizon: usize,
            dt_s: f64,
            substeps: Option<u64>,
            tol: f64,
            max_iter: u64,
            max_time_s: f64,
            summary: Vec<Summary>,
            runs: Vec<Run>,
        }
        let report = Report {
            seed: args.seed,
            count: args.count,
            horizon: set.first().map_or(0, |p| p.N),
            dt_s: set.first().map_or(0.0, |p| p.dt_s),
            substeps: args.substeps,
            tol: args.tol,
            max_iter: args.max_iter,
            max_time_s: args.max_time,
            summary: summaries,
            runs: all
                .into_iter()
                .map(|(qp, hessian, start, results)| Run {
                    qp,
                    hessian,
                    start,
                    results,
                })
                .collect(),
        };
        // Non-finite costs of failed solves have no JSON number: write them as null here
        // (serde_json does), documented in docs/solver.md.
        let text = serde_json::to_string(&report).expect("serialisable");
        crate::files::write_atomic(path, text.as_bytes()).map_err(|source| {
            RobustnessError::Io {
                path: path.clone(),
                source,
            }
        })?;
    }
    Ok(())
}

fn read_reference(path: &PathBuf) -> Result<ReferenceCosts, RobustnessError> {
    let text = std::fs::read_to_string(path).map_err(|source| RobustnessError::Io {
        path: path.clone(),
        source,
    })?;
    let r: CasadiResults = serde_json::from_str(&text).map_err(|source| RobustnessError::Json {
        path: path.clone(),
        source,
    })?;
    let mut costs = ReferenceCosts {
        best: BTreeMap::new(),
        by_solver: BTreeMap::new(),
    };
    for res in r.results {
        if let (true, Some(c)) = (res.success, res.cost) {
            let e = costs.best.entry(res.id).or_insert(f64::INFINITY);
            *e = c.min(*e);
            costs
                .by_solver
                .entry(res.solver)
                .or_default()
                .insert(res.id, c);
        }
    }
    Ok(costs)
}

fn solve_set(
    set: &[Problem],
    qp: QpBackend,
    hessian: Hessian,
    start: Start,
    args: &Args,
) -> Result<Vec<Outcome>, RobustnessError> {
    let first = &set[0];
    let mut config = SolverConfig::new(first.N, first.dt_s).with_qp(qp);
    config.sqp = config.sqp.with_tol(args.tol);
    config.sqp.max_iter = usize::try_from(args.max_iter).unwrap_or(usize::MAX);
    config.sqp.hessian = hessian;
    config.sqp.max_time = args.max_time;
    config.substeps = args
        .substeps
        .map(|n| usize::try_from(n).unwrap_or(usize::MAX));
    let mut s = Solver::new(config).map_err(|e| RobustnessError::Solver(e.to_string()))?;
    let t0 = Instant::now();
    let mut out = Vec::with_capacity(set.len());
    let mut usable = false;
    for (id, pb) in set.iter().enumerate() {
        pb.apply(&mut s)
            .map_err(|e| RobustnessError::Solver(format!("problem {id}: {e}")))?;
        if start == Start::Cold || !usable {
            s.cold_start();
        } else {
            s.shift();
        }
        let stats = s.solve();
        usable = stats.status.is_usable();
        out.push(Outcome {
            id,
            status: match stats.status {
                SqpStatus::QpFailure(q) => format!("qp_failure_{q:?}").to_lowercase(),
                other => other.name().to_string(),
            },
            iterations: stats.iterations,
            cost: stats.cost,
            time_ms: stats.time_total * 1e3,
            time_linearise_ms: stats.time_linearise * 1e3,
            time_qp_ms: stats.time_qp * 1e3,
            qp_iterations: stats.qp_iterations,
            qp_active_set_hits: stats.qp_active_set_hits,
            soc_steps: stats.soc_steps,
            gauss_newton_steps: stats.gauss_newton_steps,
            kkt_stat_scaled: stats.kkt_scaled.stat,
            kkt_eq: stats.kkt.eq,
            hard_violation: pb.constraints.as_ref().map(|_| hard_violation(&s)),
        });
        if matches!(
            stats.status,
            SqpStatus::QpFailure(QpStatus::PrimalInfeasible) | SqpStatus::Infeasible
        ) {
            // Input boxes and input rows that hold at zero only: every QP is feasible, so
            // this is a false report.
            out.last_mut().expect("pushed").status = "false_infeasible".into();
        }
        if (id + 1) % 1000 == 0 {
            eprintln!(
                "  {qp}, {hessian}, {start:?}: {}/{} problems, {:.1} s",
                id + 1,
                set.len(),
                t0.elapsed().as_secs_f64()
            );
        }
    }
    Ok(out)
}

/// The largest violation of a hard path constraint at the solver's iterate (its controls).
fn hard_violation(s: &Solver) -> f64 {
    use oc_runtime::sqp::ConstraintSet;
    let mut worst = 0.0_f64;
    for (k, u) in s.controls().iter().enumerate() {
        let x = &s.states()[k];
        for i in 0.. {
            let Some(row) = s.ocp().constraint(ConstraintSet::Path, i, k) else {
                break;
            };
            let g = row.value(x, u);
            if row.soft_lb.is_none() {
                worst = worst.max(row.lb - g);
            }
            if row.soft_ub.is_none() {
                worst = worst.max(g - row.ub);
            }
        }
    }
    worst
}

/// The converged costs of `outcomes` against the reference costs `reference` (by problem id).
fn compare(outcomes: &[Outcome], reference: &BTreeMap<usize, f64>) -> Versus {
    let mut v = Versus {
        reference_solved: 0,
        both_solved: 0,
        same_or_lower_cost: 0,
        lower_cost: 0,
        higher_cost: 0,
        worst_relative_excess: 0.0,
    };
    for o in outcomes {
        let Some(&c) = reference.get(&o.id) else {
            continue;
        };
        v.reference_solved += 1;
        if o.status != "converged" {
            continue;
        }
        v.both_solved += 1;
        let excess = (o.cost - c) / c.abs().max(1e-12);
        v.worst_relative_excess = v.worst_relative_excess.max(excess);
        if excess <= SAME_COST {
            v.same_or_lower_cost += 1;
            v.lower_cost += usize::from(excess < -SAME_COST);
        } else {
            v.higher_cost += 1;
        }
    }
    v
}

fn summarise(
    outcomes: &[Outcome],
    qp: QpBackend,
    hessian: Hessian,
    start: Start,
    max_time: f64,
    versus_reference: Option<Versus>,
    versus_each: BTreeMap<String, Versus>,
) -> Summary {
    let mut statuses = BTreeMap::new();
    for o in outcomes {
        *statuses.entry(o.status.to_string()).or_insert(0) += 1;
    }
    let count = |name: &str| statuses.get(name).copied().unwrap_or(0);
    let (converged, acceptable) = (count("converged"), count("acceptable"));
    let mut it: Vec<f64> = outcomes.iter().map(|o| o.iterations as f64).collect();
    let mut t: Vec<f64> = outcomes.iter().map(|o| o.time_ms).collect();
    let sum = |f: fn(&Outcome) -> f64| outcomes.iter().map(f).sum::<f64>();
    Summary {
        qp: qp.to_string(),
        hessian: hessian.to_string(),
        start,
        problems: outcomes.len(),
        converged,
        acceptable,
        failed: outcomes.len() - converged - acceptable,
        converged_fraction: converged as f64 / outcomes.len().max(1) as f64,
        false_infeasible: count("false_infeasible"),
        converged_violating: outcomes.first().and_then(|o| o.hard_violation).map(|_| {
            outcomes
                .iter()
                .filter(|o| o.status == "converged" && o.hard_violation.is_some_and(|v| v > 1e-6))
                .count()
        }),
        past_max_time: outcomes
            .iter()
            .filter(|o| o.time_ms > max_time * 1e3)
            .count(),
        statuses,
        iterations_median: percentile(&mut it, 0.5),
        iterations_p99: percentile(&mut it, 0.99),
        iterations_max: percentile(&mut it, 1.0),
        time_ms_median: percentile(&mut t, 0.5),
        time_ms_p99: percentile(&mut t, 0.99),
        time_ms_max: percentile(&mut t, 1.0),
        time_share_linearise: sum(|o| o.time_linearise_ms) / sum(|o| o.time_ms),
        time_share_qp: sum(|o| o.time_qp_ms) / sum(|o| o.time_ms),
        qp_iterations_per_iteration: sum(|o| o.qp_iterations as f64) / sum(|o| o.iterations as f64),
        versus_reference,
        versus_each,
    }
}

fn print_summary(s: &Summary) {
    outln!(
        "{:>8} {:>12} {:>5}: {:>6} problems, converged {:>7.3}% ({}), acceptable {}, failed {}, \
         iterations {}/{}/{} (median/p99/max), time {:.2}/{:.2}/{:.2} ms, past max_time {}, \
         false infeasible {}",
        s.qp,
        s.hessian,
        format!("{:?}", s.start).to_lowercase(),
        s.problems,
        100.0 * s.converged_fraction,
        s.converged,
        s.acceptable,
        s.failed,
        s.iterations_median,
        s.iterations_p99,
        s.iterations_max,
        s.time_ms_median,
        s.time_ms_p99,
        s.time_ms_max,
        s.past_max_time,
        s.false_infeasible
    );
    outln!(
        "{:>28} time: {:.0}% linearising, {:.0}% QP ({:.1} QP iterations per SQP iteration), \
         {:.0}% line search and the rest",
        "",
        100.0 * s.time_share_linearise,
        100.0 * s.time_share_qp,
        s.qp_iterations_per_iteration,
        100.0 * (1.0 - s.time_share_linearise - s.time_share_qp)
    );
    let failures: Vec<String> = s
        .statuses
        .iter()
        .filter(|(k, _)| k.as_str() != "converged")
        .map(|(k, v)| format!("{k} {v}"))
        .collect();
    if !failures.is_empty() {
        outln!("{:>28} not converged: {}", "", failures.join(", "));
    }
    // The best of the solvers is a line of its own only if it is not one solver's.
    if let (Some(v), false) = (&s.versus_reference, s.versus_each.len() == 1) {
        let names: Vec<&str> = s.versus_each.keys().map(String::as_str).collect();
        print_versus(&format!("the best of {}", names.join(", ")), v);
    }
    for (name, v) in &s.versus_each {
        print_versus(name, v);
    }
    if let Some(v) = s.converged_violating {
        outln!(
            "{:>28} converged with a hard constraint violated (> 1e-6): {v}",
            ""
        );
    }
}

/// One line of the cost comparison with `name`.
fn print_versus(name: &str, v: &Versus) {
    outln!(
        "{:>28} vs {name}: {} solved by it, {} by both, {} at its cost or lower ({} lower), {} \
         higher (worst +{:.2e} relative)",
        "",
        v.reference_solved,
        v.both_solved,
        v.same_or_lower_cost,
        v.lower_cost,
        v.higher_cost,
        v.worst_relative_excess
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome(id: usize, status: &str, cost: f64) -> Outcome {
        Outcome {
            id,
            status: status.into(),
            iterations: 1,
            cost,
            time_ms: 1.0,
            time_linearise_ms: 0.0,
            time_qp_ms: 0.0,
            qp_iterations: 1,
            qp_active_set_hits: 0,
            soc_steps: 0,
            gauss_newton_steps: 0,
            kkt_stat_scaled: 0.0,
            kkt_eq: 0.0,
            hard_violation: None,
        }
    }

    #[test]
    fn the_thruster_limits_draw_from_their_own_stream() {
        let base = problems(4, 12, None, None, false);
        let limited = problems(4, 12, None, None, true);
        for (a, b) in base.iter().zip(&limited) {
            assert_eq!(
                (&a.x0, &a.params, &a.x_ref_terminal),
                (&b.x0, &b.params, &b.x_ref_terminal)
            );
            assert!(a.constraints.is_none());
            let rows = &b.constraints.as_ref().unwrap().path;
            assert_eq!(rows.len(), 6);
            let (lo, hi) = (rows[0].lower.unwrap(), rows[0].upper.unwrap());
            assert!((-39.9..=-15.0).contains(&lo) && (20.0..=51.5).contains(&hi));
        }
    }

    #[test]
    fn another_horizon_or_interval_keeps_the_random_draws() {
        let base = problems(3, 12, None, None, false);
        let long = problems(3, 12, Some(60), Some(0.1), false);
        for (a, b) in base.iter().zip(&long) {
            assert_eq!((a.N, b.N), (20, 60));
            assert_eq!((a.dt_s, b.dt_s), (0.05, 0.1));
            assert_eq!(a.x0, b.x0);
            assert_eq!(a.params, b.params);
            assert_eq!(a.x_ref_terminal, b.x_ref_terminal);
        }
    }

    /// Two reference solvers that disagree on problem 1 and each miss one problem; the counts
    /// are worked out by hand.
    #[test]
    fn costs_are_compared_with_each_solver_and_with_the_best() {
        let dir = std::env::temp_dir().join(format!("oc-robustness-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("reference.json");
        let results = serde_json::json!({"results": [
            {"id": 0, "solver": "ipopt", "success": true, "cost": 100.0},
            {"id": 0, "solver": "fatrop", "success": true, "cost": 100.00001},
            {"id": 1, "solver": "ipopt", "success": true, "cost": 200.0},
            {"id": 1, "solver": "fatrop", "success": true, "cost": 190.0},
            {"id": 2, "solver": "ipopt", "success": false, "cost": 1.0},
            {"id": 2, "solver": "fatrop", "success": true, "cost": 50.0},
            {"id": 3, "solver": "ipopt", "success": true, "cost": 10.0},
            {"id": 3, "solver": "fatrop", "success": false, "cost": null},
        ]});
        std::fs::write(&path, results.to_string()).unwrap();
        let r = read_reference(&path).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(r.best.len(), 4);
        assert_eq!(r.best[&1], 190.0);
        assert_eq!(r.best[&2], 50.0);
        let outcomes = [
            outcome(0, "converged", 100.0), // IPOPT's; below fatrop's by 1e-7: the same
            outcome(1, "converged", 195.0), // below IPOPT's, above fatrop's
            outcome(2, "converged", 49.0),  // below fatrop's
            outcome(3, "max_iterations", 5.0), // not converged: not compared
            outcome(4, "converged", 1.0),   // no reference
        ];
        let v = |solved, both, same, lower, higher, worst| Versus {
            reference_solved: solved,
            both_solved: both,
            same_or_lower_cost: same,
            lower_cost: lower,
            higher_cost: higher,
            worst_relative_excess: worst,
        };
        let ipopt = compare(&outcomes, &r.by_solver["ipopt"]);
        assert_eq!(ipopt, v(3, 2, 2, 1, 0, 0.0));
        let fatrop = compare(&outcomes, &r.by_solver["fatrop"]);
        let worst = fatrop.worst_relative_excess;
        assert!((worst - 5.0 / 190.0).abs() < 1e-15, "{worst}");
        assert_eq!(fatrop, v(3, 3, 2, 1, 1, worst));
        let best = compare(&outcomes, &r.best);
        assert_eq!(best, v(4, 3, 2, 1, 1, worst));
    }
}
