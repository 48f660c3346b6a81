//! `oc bench`: closed-loop timing of the BlueROV2 solver that other tools can repeat.
//!
//! 800 steps of 0.05 s from rest at the origin; reference `x = 2 sin(ωt)`, `y = 2 sin(ωt) cos(ωt)`,
//! `z = 1`, `ψ = 0`, `ω = 2π/40`, with the matching velocity feed-forward; the cost, horizons and
//! interval of [`BENCH_PROBLEM`] (not the experiments' Table II); plant = the same model (RK4, 4 substeps) with a 10 N force along inertial x, y and z
//! that the controller does not know. Per horizon and QP back end: one RTI step (prepare +
//! feedback) and feedback alone, and one full SQP solve from the warm (shifted) start to KKT
//! tolerance 1e-6 — medians, p99 and allocation counts per step.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use nalgebra::SVector;
use oc_runtime::integrator::rk4_step;
use oc_runtime::model::Dynamics;
use oc_runtime::qp::QpBackend;
use oc_runtime::sim::{ned_to_body, rotation};

use crate::experiments::cost::BENCH_PROBLEM;
use oc_runtime::sqp::{SolverConfig, SqpError};
use serde::Serialize;

/// Counts heap allocations of the whole program, so the benchmark can report them per step,
/// and of each thread (`thread_allocations`, for the tests: the test harness allocates on its
/// own threads while a test runs, which the program-wide count would pick up at random).
pub struct CountingAllocator;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    static THREAD_ALLOCATIONS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

fn count() {
    ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    // `try_with`: the slot may already be gone while the thread is being torn down.
    let _ = THREAD_ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

/// Allocations made so far on the calling thread.
#[cfg(test)]
pub fn thread_allocations() -> usize {
    THREAD_ALLOCATIONS.with(std::cell::Cell::get)
}

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// `--steps`: a whole number from 1 to 1000000 (a run of no steps measures nothing).
fn step_count(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(0) => Err("must be at least 1: a run of no steps measures nothing".into()),
        Ok(n) if n > 1_000_000 => Err("must be at most 1000000".into()),
        Ok(n) => Ok(n),
        Err(e) => Err(e.to_string()),
    }
}

/// Options of `oc bench`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Horizons to measure.
    #[arg(long, value_delimiter = ',', default_values_t = BENCH_PROBLEM.horizons.to_vec())]
    pub horizons: Vec<usize>,
    /// QP back ends to measure (`riccati`, `clarabel`).
    #[arg(long, value_delimiter = ',', default_values_t = vec![QpBackend::Riccati, QpBackend::Clarabel])]
    pub qp: Vec<QpBackend>,
    /// Closed-loop steps per run (0.05 s each; 1 to 1000000).
    #[arg(long, default_value_t = 800, value_parser = step_count)]
    pub steps: usize,
    /// Closed-loop steps for the clarabel runs (it is ~10x slower; 0 = same as --steps).
    #[arg(long, default_value_t = 200)]
    pub clarabel_steps: usize,
    /// Start every interior-point QP cold instead of from the previous QP solution
    /// (`qp_warm_start = false` in `SqpSettings` and `RtiSettings`; the warm start is the default).
    #[arg(long)]
    pub qp_cold_start: bool,
    /// Do not try the previous QP's active set before the interior-point iterations
    /// (`qp_active_set_guess = false` in both drivers' settings; the guess is the default with the warm
    /// start).
    #[arg(long)]
    pub no_active_set_guess: bool,
    /// Time the RTI alone: no full-SQP solver runs beside it in the loop (its columns are NaN,
    /// null in JSON). This is the loop of the C example (oc-capi/examples/c/rti_figure_eight.c),
    /// whose step times are compared with it (docs/embedding.md).
    /// Add the vehicle's real limits as general constraints (docs/constraints.md): one row per
    /// thruster (its thrust under the minimum-norm allocation within −39.9…51.5 N) and a soft
    /// depth band 0.5…1.5 m (L1 100, L2 1000) on every stage; the ±40 N box stays.
    #[arg(long)]
    pub constraints: bool,
    #[arg(long)]
    pub rti_only: bool,
    /// Print the results as JSON on standard output.
    #[arg(long)]
    pub json: bool,
    /// Another benchmark instead of the closed-loop timing.
    #[command(subcommand)]
    pub command: Option<BenchCommand>,
}

/// The benchmarks besides the closed-loop timing.
#[derive(clap::Subcommand, Debug, Clone)]
pub enum BenchCommand {
    /// The full SQP on a seeded set of random BlueROV2 problems (far starts, random slots and
    /// references): converged fractions, iterations and times per Hessian, QP back end and
    /// start; `--write-problems` for benches/robustness_casadi.py, `--reference` to compare
    /// its costs.
    Robustness(super::robustness::Args),
}

#[derive(Serialize)]
struct Report {
    model: &'static str,
    scenario: &'static str,
    runs: Vec<Run>,
}

#[derive(Serialize)]
struct Run {
    #[serde(rename = "N")]
    n: usize,
    qp: String,
    qp_warm_start: bool,
    qp_active_set_guess: bool,
    /// Whether the thruster rows and the depth band were on (`--constraints`).
    constraints: bool,
    steps: usize,
    rti_ms_median: f64,
    rti_ms_p99: f64,
    prepare_ms_median: f64,
    feedback_ms_median: f64,
    sqp_ms_median: f64,
    sqp_ms_p99: f64,
    sqp_iterations_mean: f64,
    rti_qp_iterations_mean: f64,
    sqp_qp_iterations_mean: f64,
    /// Fraction of the RTI QPs solved on their guessed active set.
    rti_qp_active_set_hit_rate: f64,
    /// Fraction of the full-SQP QPs solved on their guessed active set.
    sqp_qp_active_set_hit_rate: f64,
    sqp_not_converged: usize,
    rti_position_rmse_m: f64,
    allocations_per_step: f64,
}

/// The `q`-quantile of `v` (nearest rank; sorts `v`), NaN for no values.
pub(crate) fn percentile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    if v.is_empty() {
        return f64::NAN;
    }
    let i = ((v.len() - 1) as f64 * q).round() as usize;
    v[i]
}

/// Runs `oc bench`.
pub fn run(args: &Args) -> Result<(), SqpError> {
    let mut runs = Vec::new();
    for &n in &args.horizons {
        for &qp in &args.qp {
            let steps = if qp == QpBackend::Clarabel && args.clarabel_steps > 0 {
                args.clarabel_steps.min(args.steps)
            } else {
                args.steps
            };
            if !args.json {
                eprintln!("N = {n}, {qp}: {steps} closed-loop steps …");
            }
            runs.push(closed_loop(
                n,
                qp,
                steps,
                !args.qp_cold_start,
                !args.no_active_set_guess,
                args.rti_only,
                args.constraints,
            )?);
        }
    }
    let report = Report {
        model: "bluerov2",
        scenario: "figure-eight x = 2 sin(wt), y = 2 sin(wt) cos(wt), z = 1, w = 2pi/40; 10 N inertial x, y, z",
        runs,
    };
    if args.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&report).expect("serialisable")
        );
    } else {
        outln!(
            "{:>4} {:>9} {:>6} {:>10} {:>10} {:>12} {:>10} {:>10} {:>8} {:>9} {:>9} {:>10} {:>7}",
            "N",
            "qp",
            "steps",
            "rti_med",
            "rti_p99",
            "feedback_med",
            "sqp_med",
            "sqp_p99",
            "sqp_it",
            "rti_qp_it",
            "guess_hit",
            "rmse_m",
            "allocs"
        );
        for r in &report.runs {
            outln!(
                "{:>4} {:>9} {:>6} {:>8.3}ms {:>8.3}ms {:>10.3}ms {:>8.3}ms {:>8.3}ms {:>8.2} {:>9.2} {:>8.0}% {:>10.4} {:>7.1}",
                r.n, r.qp, r.steps, r.rti_ms_median, r.rti_ms_p99, r.feedback_ms_median, r.sqp_ms_median,
                r.sqp_ms_p99, r.sqp_iterations_mean, r.rti_qp_iterations_mean,
                100.0 * r.rti_qp_active_set_hit_rate, r.rti_position_rmse_m, r.allocations_per_step
            );
        }
    }
    Ok(())
}

fn closed_loop(
    n: usize,
    qp: QpBackend,
    steps: usize,
    qp_warm_start: bool,
    qp_active_set_guess: bool,
    rti_only: bool,
    constraints: bool,
) -> Result<Run, SqpError> {
    use generated::bluerov2::{Model, Solver, NP, NX, NY};
    let dt = BENCH_PROBLEM.dt;
    let make = || -> Result<Solver, SqpError> {
        let mut config = SolverConfig::new(n, dt).with_qp(qp);
        config.sqp = config.sqp.with_tol(1e-6);
        config.sqp.max_iter = 50;
        config.sqp.qp_warm_start = qp_warm_start;
        config.sqp.qp_active_set_guess = qp_active_set_guess;
        config.rti.qp_warm_start = qp_warm_start;
        config.rti.qp_active_set_guess = qp_active_set_guess;
        let mut s = Solver::new(config)?;
        BENCH_PROBLEM.cost.apply(&mut s)?;
        if constraints {
            let mut rows = oc_bluerov2::constraints::thruster_limits(
                &oc_bluerov2::Allocator::bluerov2(),
                None,
            );
            let depth = oc_runtime::qp::SlackPenalty::new(100.0, 1000.0);
            rows.push(oc_bluerov2::constraints::depth_band(0.5, 1.5, depth));
            s.set_constraints(oc_runtime::sqp::ConstraintSet::Path, &rows)?;
        }
        Ok(s)
    };
    let (mut rti, mut sqp) = (make()?, make()?);
    // The full SQP's figures, NaN when it does not run.
    let sqp_mean = |v: f64| if rti_only { f64::NAN } else { v };
    let omega = 2.0 * std::f64::consts::PI / 40.0;
    let reference = |t: f64| -> SVector<f64, NY> {
        let (s, c) = ((omega * t).sin(), (omega * t).cos());
        let mut y = SVector::<f64, NY>::zeros();
        y[0] = 2.0 * s;
        y[1] = 2.0 * s * c;
        y[2] = 1.0;
        // Velocity feed-forward (ψ = 0: body = inertial velocity).
        y[6] = 2.0 * omega * c;
        y[7] = 2.0 * omega * (c * c - s * s);
        y
    };
    let set_refs = |s: &mut Solver, t0: f64| -> Result<(), SqpError> {
        for k in 0..n {
            s.set_reference(k, &reference(t0 + k as f64 * dt))?;
        }
        s.set_terminal_reference(
            &reference(t0 + n as f64 * dt)
                .fixed_rows::<12>(0)
                .into_owned(),
        )
    };
    let defaults = SVector::<f64, NP>::from_column_slice(&Model::PARAM_DEFAULTS);
    let mut x = SVector::<f64, NX>::zeros();
    // Sized up front: the timing logs must not allocate inside the counted window.
    let log = || Vec::<f64>::with_capacity(steps);
    let (mut t_rti, mut t_prep, mut t_fb, mut t_sqp) = (log(), log(), log(), log());
    let (mut iters, mut not_converged, mut sq_err) = (0usize, 0usize, 0.0);
    let mut allocations = 0usize;
    let (mut rti_qp_iters, mut sqp_qp_iters) = (0usize, 0usize);
    let (mut rti_hits, mut sqp_hits, mut sqp_qps) = (0usize, 0usize, 0usize);
    set_refs(&mut rti, 0.0)?;
    rti.set_x0(&x)?;
    rti.cold_start();
    rti.prepare();
    for step in 0..steps {
        let t = step as f64 * dt;
        let a0 = ALLOCATIONS.load(Ordering::Relaxed);
        // RTI: feedback on the measurement, then prepare the next step (shift + new references).
        let t0 = Instant::now();
        let fb_stats = rti.feedback(&x)?;
        let fb = t0.elapsed().as_secs_f64();
        rti_qp_iters += fb_stats.qp_iterations;
        rti_hits += fb_stats.qp_active_set_hits;
        let u = *rti.first_control();
        let t1 = Instant::now();
        rti.shift();
        set_refs(&mut rti, t + dt)?;
        rti.prepare();
        let prep = t1.elapsed().as_secs_f64();
        // Full SQP from its warm start at the same state.
        if !rti_only {
            set_refs(&mut sqp, t)?;
            sqp.set_x0(&x)?;
            let t2 = Instant::now();
            let s = sqp.solve();
            t_sqp.push(t2.elapsed().as_secs_f64() * 1e3);
            sqp.shift();
            iters += s.iterations;
            sqp_qp_iters += s.qp_iterations;
            sqp_hits += s.qp_active_set_hits;
            sqp_qps += s.iterations;
            if s.status != oc_runtime::sqp::SqpStatus::Converged {
                not_converged += 1;
            }
        }
        allocations += ALLOCATIONS.load(Ordering::Relaxed) - a0;
        t_fb.push(fb * 1e3);
        t_prep.push(prep * 1e3);
        t_rti.push((fb + prep) * 1e3);
        // Plant: the model with 10 N along inertial x, y, z, expressed in the body frame.
        let mut p = defaults;
        let body = ned_to_body(&rotation(x[3], x[4], x[5]), &[10.0, 10.0, 10.0]);
        p[3] = body[0];
        p[7] = body[1];
        p[11] = body[2];
        x = rk4_step::<Model, NX, 4, NP>(&x, &u, &p, dt, 4);
        let r = reference(t + dt);
        sq_err += (x[0] - r[0]).powi(2) + (x[1] - r[1]).powi(2) + (x[2] - r[2]).powi(2);
    }
    Ok(Run {
        n,
        qp: qp.to_string(),
        qp_warm_start,
        qp_active_set_guess: qp_warm_start && qp_active_set_guess,
        constraints,
        steps,
        rti_ms_median: percentile(&mut t_rti.clone(), 0.5),
        rti_ms_p99: percentile(&mut t_rti, 0.99),
        prepare_ms_median: percentile(&mut t_prep, 0.5),
        feedback_ms_median: percentile(&mut t_fb, 0.5),
        sqp_ms_median: percentile(&mut t_sqp.clone(), 0.5),
        sqp_ms_p99: percentile(&mut t_sqp, 0.99),
        sqp_iterations_mean: sqp_mean(iters as f64 / steps.max(1) as f64),
        rti_qp_iterations_mean: rti_qp_iters as f64 / steps.max(1) as f64,
        sqp_qp_iterations_mean: sqp_mean(sqp_qp_iters as f64 / steps.max(1) as f64),
        rti_qp_active_set_hit_rate: rti_hits as f64 / steps.max(1) as f64,
        sqp_qp_active_set_hit_rate: sqp_mean(sqp_hits as f64 / sqp_qps.max(1) as f64),
        sqp_not_converged: not_converged,
        rti_position_rmse_m: (sq_err / steps.max(1) as f64).sqrt(),
        allocations_per_step: allocations as f64 / steps.max(1) as f64,
    })
}
