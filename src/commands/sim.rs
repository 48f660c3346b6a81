//! `oc sim`: the paper's experiments on the simulated BlueROV2 (Section IV).
//!
//! `oc sim lemniscate` compares the controllers on the lemniscate with 10 N disturbances;
//! `oc sim training` identifies the hydrodynamics on the 40 s training trajectory with RLS-FF
//! and RLS-VFF. Each run writes a folder (CSV logs, `summary.json`, SVG figures) and prints a
//! table; `--json` prints the summary on standard output instead.

use std::path::PathBuf;

use oc_runtime::adaptive::SolveMode;
use oc_runtime::qp::QpBackend;

use crate::experiments::controllers::{Acceleration, AmpcStart, Estimator, Kind, MpcSettings};
use crate::experiments::cost::{table_ii_cost, InputUnits, TABLE_II_HORIZON};
use crate::experiments::{lemniscate, logs, training, Scenario};

/// Options shared by the experiments.
#[derive(clap::Args, Debug, Clone)]
pub struct Common {
    /// Constant disturbance force along each of NED x, y and z (N). Default: 10 for the
    /// lemniscate (the paper's); for training both of the paper's cases, 0 N (Fig. 3) and 5 N
    /// (Fig. 4), one after the other.
    #[arg(long)]
    pub disturbance: Option<f64>,
    /// Amplitude of an added periodic force along each of NED x, y and z (N): period 10 s,
    /// phases 0, 120°, 240°.
    #[arg(long, default_value_t = 0.0)]
    pub periodic: f64,
    /// Add a Gauss–Markov ocean current (from rest, correlation time 10 s, σ = 0.02, 0.02,
    /// 0.005 m/s/√s, at most 0.5 m/s; seeded by --seed). No controller is told about it.
    #[arg(long)]
    pub current: bool,
    /// Noisy sensors (2 cm / 0.5° pose at 10 Hz, 1 cm/s / 0.5°/s velocity at 20 Hz) instead
    /// of ground truth (the paper used ground truth).
    #[arg(long)]
    pub noise: bool,
    /// Seed of the sensor noise and the current.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// MPC horizon (stages of 0.05 s); default Table II's 60.
    #[arg(long, default_value_t = TABLE_II_HORIZON)]
    pub horizon: usize,
    /// What Table II's input weights R = diag(1, 1, 1, 0.5) weigh: the paper's inputs u
    /// (`paper`: R / k² on the wrench, k = 106.5 N, 106.5 N, 75.3 N, 25.8 N m per unit of u, from
    /// the authors' model) or newtons as they are (`newton`).
    #[arg(long, value_enum, default_value_t = InputUnits::Paper)]
    pub r_units: InputUnits,
    /// The adaptive MPC's estimator: RLS-VFF with the paper's settings (`rls_vff`), the
    /// noise-robust RLS-VFF (`rls_vff_robust`) or RLS-FF with λ = 0.98 (`rls_ff`).
    #[arg(long, value_enum, default_value_t = Estimator::RlsVff)]
    pub estimator: Estimator,
    /// Where the adaptive MPC's identification starts: from the 40 s training run in the same
    /// scenario (`trained`, the paper's procedure) or from zero (`cold`).
    #[arg(long, value_enum, default_value_t = AmpcStart::Trained)]
    pub ampc_start: AmpcStart,
    /// Per control period: one real-time iteration (`rti`) or a full SQP (`sqp`).
    #[arg(long, value_enum, default_value_t = Mode::Rti)]
    pub solver: Mode,
    /// QP back end of the MPCs (`riccati`, `clarabel`).
    #[arg(long, default_value_t = QpBackend::Riccati)]
    pub qp: QpBackend,
    /// Duration (s); default: the trajectory's (60 s lemniscate, 40 s training).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Acceleration regressor of the identification (eq. 21): the model's at the observer's
    /// estimate (`model`, exact with ground truth) or a filtered velocity difference
    /// (`filtered`, robust to sensor noise).
    #[arg(long, value_enum, default_value_t = Acceleration::Model)]
    pub acceleration: Acceleration,
    /// Output folder (created; files in it are overwritten). Default: `runs/<experiment>`.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write no files (only the table or the JSON).
    #[arg(long)]
    pub no_files: bool,
    /// Print the summary as JSON on standard output (progress goes to standard error).
    #[arg(long)]
    pub json: bool,
}

/// Solve mode per control period.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Mode {
    /// One SQP real-time iteration (prepare + feedback), as acados' SQP-RTI.
    Rti,
    /// A full SQP to tolerance, warm started by the shifted solution.
    Sqp,
}

/// The experiments.
#[derive(clap::Subcommand, Debug, Clone)]
pub enum Experiment {
    /// The lemniscate x = 2 cos(0.5 t), y = sin t, z = 1 m, ψ = 0 for 60 s with a 10 N force
    /// along NED x, y and z: position/yaw RMSE, maximum error, solve times and solver statuses
    /// of every controller (Fig. 5).
    Lemniscate {
        /// Controllers to run, in order.
        #[arg(long, value_enum, value_delimiter = ',', default_values_t = Kind::ALL.to_vec())]
        controllers: Vec<Kind>,
        #[command(flatten)]
        common: Common,
    },
    /// The 40 s training trajectory (surge, sway, heave, yaw excited in turn) tracked by standard
    /// MPC, identified by RLS-FF (λ = 0.98), RLS-VFF with the paper's settings and the
    /// noise-robust RLS-VFF side by side: estimates against the truth, λ over time, errors at the
    /// end of each DOF's window and of the run (Figs. 3–4). Runs the paper's two cases, 0 and
    /// 5 N, into `<out>/0n` and `<out>/5n` (`--disturbance D`: only `<out>/Dn`).
    Training {
        #[command(flatten)]
        common: Common,
    },
}

/// Options of `oc sim`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    #[command(subcommand)]
    pub experiment: Experiment,
}

impl Common {
    pub(crate) fn scenario(&self, default_disturbance: f64) -> Result<Scenario, String> {
        let disturbance = self.disturbance.unwrap_or(default_disturbance);
        if !disturbance.is_finite() {
            return Err("--disturbance must be finite".into());
        }
        if !self.periodic.is_finite() {
            return Err("--periodic must be finite".into());
        }
        if self.horizon == 0 {
            return Err("--horizon must be at least 1".into());
        }
        if let Some(d) = self.duration {
            if !(d.is_finite() && d > 0.0) {
                return Err("--duration must be positive".into());
            }
        }
        Ok(Scenario {
            disturbance,
            periodic: self.periodic,
            current: self.current,
            noise: self.noise,
            seed: self.seed,
            mpc: MpcSettings {
                horizon: self.horizon,
                mode: match self.solver {
                    Mode::Rti => SolveMode::Rti,
                    Mode::Sqp => SolveMode::Sqp,
                },
                qp: self.qp,
                acceleration: self.acceleration,
                cost: table_ii_cost(self.r_units),
                estimator: self.estimator,
                ampc_start: self.ampc_start,
                ..MpcSettings::default()
            },
            duration: self.duration,
        })
    }
}

/// The lemniscate with every controller and the defaults (what `oc` with no arguments runs).
pub fn default_args() -> Args {
    Args {
        experiment: Experiment::Lemniscate {
            controllers: Kind::ALL.to_vec(),
            common: Common {
                disturbance: None,
                periodic: 0.0,
                current: false,
                noise: false,
                seed: 1,
                horizon: TABLE_II_HORIZON,
                r_units: InputUnits::Paper,
                estimator: Estimator::RlsVff,
                ampc_start: AmpcStart::Trained,
                solver: Mode::Rti,
                qp: QpBackend::Riccati,
                acceleration: Acceleration::Model,
                duration: None,
                out: None,
                no_files: false,
                json: false,
            },
        },
    }
}

/// Runs `oc sim`.
pub fn run(args: &Args) -> Result<(), String> {
    match &args.experiment {
        Experiment::Lemniscate {
            controllers,
            common,
        } => lemniscate(controllers, common),
        Experiment::Training { common } => training(common),
    }
}

/// Writes the run's folder (unless `--no-files`) and prints the table or the JSON.
fn report<S: serde::Serialize>(
    common: &Common,
    default_out: &str,
    summary: &S,
    table: String,
    write: impl FnOnce(&std::path::Path) -> std::io::Result<()>,
) -> Result<(), String> {
    if !common.no_files {
        let out = common
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from(default_out));
        write(&out).map_err(|e| format!("writing {}: {e}", out.display()))?;
        eprintln!("wrote {}", out.display());
    }
    if common.json {
        let json = serde_json::to_string_pretty(summary).map_err(|e| e.to_string())?;
        println!("{json}");
    } else {
        print!("{table}");
    }
    Ok(())
}

/// Bytes per control period of one run's logs beyond the closed loop's own (the adaptive
/// controllers' slots and λ, the training run's three estimators).
const EXTRA_BYTES_PER_PERIOD: usize = 4 * (16 + 4) * 8;

/// An error up front when the logs of `runs` runs of `duration` s at `dt` would not fit in the
/// memory this machine has available (`MemAvailable` of `/proc/meminfo`; where that cannot be
/// read only the address space limits the run). The logs grow as the run goes (twice the rows
/// counted, for the vectors' growth), so a run that fits costs only what it simulated.
fn check_duration_fits(duration: f64, dt: f64, runs: usize) -> Result<(), String> {
    let periods = (duration / dt).ceil();
    let per_period = (oc_runtime::sim::SimLog::BYTES_PER_PERIOD + EXTRA_BYTES_PER_PERIOD) as f64;
    let bytes = 2.0 * periods * per_period * runs.max(1) as f64;
    let available = available_memory().unwrap_or(isize::MAX as f64);
    if bytes > available {
        return Err(format!(
            "--duration {duration}: the logs of {runs} run(s) need about {} ({periods:.3e} \
             periods of {dt} s), more than the {} this machine has available; shorten the run",
            human_bytes(bytes),
            human_bytes(available)
        ));
    }
    Ok(())
}

/// `MemAvailable` of `/proc/meminfo` (bytes), if it can be read.
fn available_memory() -> Option<f64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

fn human_bytes(b: f64) -> String {
    let units = ["B", "kB", "MB", "GB", "TB", "PB", "EB"];
    let mut v = b;
    let mut i = 0;
    while v >= 1000.0 && i + 1 < units.len() {
        v /= 1000.0;
        i += 1;
    }
    format!("{v:.1} {}", units[i])
}

fn lemniscate(kinds: &[Kind], common: &Common) -> Result<(), String> {
    if kinds.is_empty() {
        return Err("--controllers: name at least one controller".into());
    }
    let scenario = common.scenario(10.0)?;
    if let Some(d) = scenario.duration {
        check_duration_fits(d, scenario.mpc.dt, kinds.len())?;
    }
    eprintln!(
        "lemniscate, {}: {} controllers",
        scenario.setup().describe(),
        kinds.len()
    );
    let (summary, runs) = lemniscate::run(kinds, &scenario, |r| {
        eprintln!(
            "  {:<9} {:>5.1} s simulated in {:.1} s: position RMSE {:.3} m",
            r.kind.name(),
            r.run.log.len() as f64 * scenario.mpc.dt,
            r.wall_s,
            r.run.metrics.rmse_position_m
        )
    })
    .map_err(|e| e.to_string())?;
    let table = logs::lemniscate_table(&summary);
    report(common, "runs/lemniscate", &summary, table, |dir| {
        logs::write_lemniscate(dir, &summary, &runs)
    })
}

fn training(common: &Common) -> Result<(), String> {
    // The paper's two cases (Figs. 3 and 4) unless one disturbance is asked for.
    let disturbances = match common.disturbance {
        Some(d) => vec![d],
        None => vec![0.0, 5.0],
    };
    let mut summaries = Vec::with_capacity(disturbances.len());
    let mut table = String::new();
    let root = common
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs/training"));
    for d in disturbances {
        let scenario = common.scenario(d)?;
        let scenario = Scenario {
            disturbance: d,
            ..scenario
        };
        if let Some(duration) = scenario.duration {
            // The MPC's run and the three estimators' identification logs.
            check_duration_fits(duration, scenario.mpc.dt, 2)?;
        }
        eprintln!(
            "training trajectory, {}: MPC tracking, {}",
            scenario.setup().describe(),
            Estimator::ALL.map(Estimator::label).join(", ")
        );
        let (summary, run) = training::run(&scenario).map_err(|e| e.to_string())?;
        eprintln!(
            "  {:.1} s simulated in {:.1} s: tracking RMSE {:.3} m",
            run.run.run.log.len() as f64 * scenario.mpc.dt,
            run.wall_s,
            run.run.run.metrics.rmse_position_m
        );
        table += &logs::training_table(&summary);
        if !common.no_files {
            let out = root.join(training::case_folder(d));
            logs::write_training(&out, &summary, &run)
                .map_err(|e| format!("writing {}: {e}", out.display()))?;
            eprintln!("wrote {}", out.display());
        }
        summaries.push(summary);
    }
    let all = training::Cases {
        scenario: "training",
        cases: summaries,
    };
    if common.json {
        let json = serde_json::to_string_pretty(&all).map_err(|e| e.to_string())?;
        println!("{json}");
    } else {
        print!("{table}");
    }
    Ok(())
}
