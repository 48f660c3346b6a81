//! `oc sim`: the paper's experiments on the simulated BlueROV2 (Section IV).
//!
//! `oc sim lemniscate` compares the controllers on the lemniscate with 10 N disturbances;
//! `oc sim training` identifies the hydrodynamics on the 40 s training trajectory with RLS-FF
//! and RLS-VFF; `oc sim faults` runs the controllers through a set of faults (outliers, dropout,
//! a failed thruster, a force step, a payload, a solver outage). Each run writes a folder (CSV logs, `summary.json`, SVG figures) and prints a
//! table; `--json` prints the summary on standard output instead.

use std::path::PathBuf;

use oc_runtime::adaptive::SolveMode;
use oc_runtime::qp::QpBackend;

use crate::experiments::controllers::SolverOutage;
use crate::experiments::controllers::{Acceleration, AmpcStart, Estimator, Kind, MpcSettings};
use crate::experiments::cost::{table_ii_cost, InputUnits, TABLE_II_HORIZON};
use crate::experiments::faults::{self, Faults};
use crate::experiments::lemniscate::ObstacleMode;
use crate::experiments::{lemniscate, logs, training, Scenario};
use oc_bluerov2::{Dropout, ForceStep, OutlierBurst, ThrusterFailure};

/// Options shared by the experiments.
#[derive(clap::Args, Debug, Clone)]
pub struct Common {
    /// Constant disturbance force along each of NED x, y and z (N). Default: 10 for the
    /// lemniscate (the paper's); for training both of the paper's cases, 0 N (Fig. 3) and 5 N
    /// (Fig. 4), one after the other.
    #[arg(long)]
    pub disturbance: Option<f64>,
    /// Give every MPC the vehicle's real limits as constraints: one row per thruster (its
    /// thrust under the minimum-norm allocation within −39.9…51.5 N) and a soft depth band
    /// 0.5–1.5 m (docs/constraints.md). Off, the MPCs have the ±40 N wrench box only (the
    /// paper's problem).
    #[arg(long)]
    pub constraints: bool,
    /// Two vertical cylinders on the lemniscate's lobes (radius 0.25 m, at the tops of both
    /// lobes) that every MPC keeps 0.25 m clear of through the model's clearance rows:
    /// `soft` (the model's slack weights) or `hard`; `none` for the paper's open water. The
    /// summary gains the minimum clearance, the figures `obstacles.svg`.
    #[arg(long, value_enum, default_value_t = ObstacleMode::None)]
    pub obstacles: ObstacleMode,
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

/// Faults of a lemniscate run (docs/experiments.md, "Faults"); each is off unless its start
/// time is given, and any combination may be given. Times are seconds from the start of the run.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct FaultArgs {
    /// A burst of absurd sensor samples from this time: each sample of the burst has one
    /// component (seeded by --seed) offset by ±--outlier-size.
    #[arg(long, value_name = "T")]
    pub outliers: Option<f64>,
    /// Length of the outlier burst (s).
    #[arg(long, default_value_t = faults::OUTLIER_DURATION, value_name = "S")]
    pub outlier_duration: f64,
    /// Size of an outlier (m, rad, m/s or rad/s, whichever component it hits).
    #[arg(long, default_value_t = faults::OUTLIER_SIZE, value_name = "SIZE")]
    pub outlier_size: f64,
    /// A sensor dropout from this time: no new measurement, the controllers get the last one
    /// (the observers of mpc_eaob and ampc only predict).
    #[arg(long, value_name = "T")]
    pub dropout: Option<f64>,
    /// Length of the dropout (s).
    #[arg(long, default_value_t = faults::DROPOUT_DURATION, value_name = "S")]
    pub dropout_duration: f64,
    /// A thruster stuck at zero thrust from this time (which one: --failed-thruster).
    #[arg(long, value_name = "T")]
    pub thruster_failure: Option<f64>,
    /// The thruster that fails (0-5, the columns of the allocation matrix; 0-3 horizontal,
    /// 4-5 vertical). A vertical one cannot be allocated around with --allocator-knows.
    #[arg(long, default_value_t = faults::FAILED_THRUSTER, value_name = "I")]
    pub failed_thruster: usize,
    /// The allocator is told of the thruster failure and allocates over the other five from
    /// then on (otherwise it keeps commanding the dead thruster).
    #[arg(long)]
    pub allocator_knows: bool,
    /// A step of the inertial force from this time (size: --step-force).
    #[arg(long, value_name = "T")]
    pub disturbance_step: Option<f64>,
    /// The force step along each of NED x, y and z (N), on top of --disturbance.
    #[arg(long, default_value_t = faults::STEP_FORCE, value_name = "N")]
    pub step_force: f64,
    /// A payload picked up at this time: --payload-mass more inertia in surge, sway and heave
    /// and --payload-drag more quadratic damping in every DOF, neutrally buoyant.
    #[arg(long, value_name = "T")]
    pub payload: Option<f64>,
    /// Payload mass (kg).
    #[arg(long, default_value_t = faults::PAYLOAD.0, value_name = "KG")]
    pub payload_mass: f64,
    /// Added quadratic damping as a fraction of the plant's (0.5: +50 %).
    #[arg(long, default_value_t = faults::PAYLOAD.1, value_name = "FRACTION")]
    pub payload_drag: f64,
    /// The MPCs' solvers get no time from this time: every solve ends with a time limit and
    /// the controllers fall back (shifted plan, then zero thrust).
    #[arg(long, value_name = "T")]
    pub solver_outage: Option<f64>,
    /// Length of the solver outage (s).
    #[arg(long, default_value_t = faults::OUTAGE_DURATION, value_name = "S")]
    pub outage_duration: f64,
}

impl FaultArgs {
    /// The faults asked for, checked.
    pub fn faults(&self) -> Result<Faults, String> {
        let time = |name: &str, v: Option<f64>| -> Result<Option<f64>, String> {
            match v {
                Some(t) if !(t.is_finite() && t >= 0.0) => {
                    Err(format!("--{name} must be a time >= 0 (s)"))
                }
                v => Ok(v),
            }
        };
        if !self.outlier_size.is_finite() {
            return Err("--outlier-size must be finite".into());
        }
        if !self.step_force.is_finite() {
            return Err("--step-force must be finite".into());
        }
        if !(self.payload_mass.is_finite() && self.payload_mass >= 0.0) {
            return Err("--payload-mass must be >= 0 (kg)".into());
        }
        if !(self.payload_drag.is_finite() && self.payload_drag >= 0.0) {
            return Err("--payload-drag must be >= 0 (a fraction of the plant's damping)".into());
        }
        if self.failed_thruster >= oc_bluerov2::N_THRUSTERS {
            return Err("--failed-thruster must be 0-5".into());
        }
        // A fault of a start time and a length, if its start was given.
        let window = |name: &str, start: Option<f64>, length_name: &str, length: f64| match time(
            name, start,
        )? {
            Some(start) => Ok(Some((start, non_negative_length(length_name, length)?))),
            None => Ok::<_, String>(None),
        };
        Ok(Faults {
            outliers: window(
                "outliers",
                self.outliers,
                "outlier-duration",
                self.outlier_duration,
            )?
            .map(|(start, duration)| OutlierBurst {
                start,
                duration,
                magnitude: self.outlier_size,
            }),
            dropout: window(
                "dropout",
                self.dropout,
                "dropout-duration",
                self.dropout_duration,
            )?
            .map(|(start, duration)| Dropout { start, duration }),
            thruster: time("thruster-failure", self.thruster_failure)?.map(|start| {
                ThrusterFailure {
                    start,
                    thruster: self.failed_thruster,
                    known: self.allocator_knows,
                }
            }),
            step: time("disturbance-step", self.disturbance_step)?.map(|start| ForceStep {
                start,
                force_ned: [self.step_force; 3],
            }),
            payload: time("payload", self.payload)?
                .map(|start| faults::payload(start, self.payload_mass, self.payload_drag)),
            solver_outage: window(
                "solver-outage",
                self.solver_outage,
                "outage-duration",
                self.outage_duration,
            )?
            .map(|(start, duration)| SolverOutage { start, duration }),
        })
    }
}

/// A length of time given as option `--name` (s, finite and >= 0).
fn non_negative_length(name: &str, v: f64) -> Result<f64, String> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(format!("--{name} must be >= 0 (s)"))
    }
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
        faults: FaultArgs,
        #[command(flatten)]
        common: Common,
    },
    /// The lemniscate under a documented set of faults (docs/experiments.md, "Faults"), every
    /// controller in each: none (the baseline), outliers (a 1 s burst of ±1000 samples),
    /// dropout (2 s without measurements), outliers_dropout (both, 10 s apart),
    /// thruster_unknown and thruster_known (T0 dead; the allocator not told / told),
    /// disturbance_step (+5 N along NED x, y, z), payload (+2 kg, +50 % quadratic damping),
    /// solver_outage (4 s without solves), all (everything, one after the other). Prints per
    /// scenario and controller the position RMSE (whole run, before, after and 10 s after the
    /// fault), fallbacks, observer rejections, estimator failures, whether the run completed
    /// and the largest command, and what a controller must do under faults, measured; writes `faults.csv`, `summary.json` and
    /// per scenario `<scenario>/<controller>.csv` and `<scenario>/errors.svg`. The adaptive MPC
    /// is trained once (without faults) and starts every scenario from that training.
    Faults {
        /// Scenarios to run, in order.
        #[arg(long, value_delimiter = ',', default_values_t = faults::SCENARIOS.map(String::from).to_vec())]
        scenarios: Vec<String>,
        /// Controllers to run, in order.
        #[arg(long, value_enum, value_delimiter = ',', default_values_t = Kind::ALL.to_vec())]
        controllers: Vec<Kind>,
        /// When the faults start (s); the combined scenarios place their later faults after it.
        #[arg(long, default_value_t = faults::FAULT_TIME)]
        fault_time: f64,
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
            // Shorter than one control period, nothing is simulated and the scores would read
            // as perfect tracking.
            let dt = MpcSettings::default().dt;
            if d < dt {
                return Err(format!(
                    "--duration must be at least one control period ({dt} s)"
                ));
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
                constraints: self.constraints,
                obstacles: lemniscate::obstacles(self.obstacles),
                ..MpcSettings::default()
            },
            duration: self.duration,
            faults: Faults::none(),
        })
    }
}

/// The lemniscate with every controller and the defaults (what `oc` with no arguments runs).
pub fn default_args() -> Args {
    Args {
        experiment: Experiment::Lemniscate {
            controllers: Kind::ALL.to_vec(),
            faults: FaultArgs::default(),
            common: Common {
                disturbance: None,
                constraints: false,
                obstacles: ObstacleMode::None,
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
            faults,
            common,
        } => lemniscate(controllers, faults, common),
        Experiment::Faults {
            scenarios,
            controllers,
            fault_time,
            common,
        } => fault_scenarios(scenarios, controllers, *fault_time, common),
        Experiment::Training { common } => training(common),
    }
}

/// `--controllers` names each controller once (a second run would overwrite the first's row).
fn check_distinct(kinds: &[Kind]) -> Result<(), String> {
    for (i, k) in kinds.iter().enumerate() {
        if kinds[..i].contains(k) {
            return Err(format!("--controllers: `{}` is named twice", k.name()));
        }
    }
    Ok(())
}

/// Up front, before any simulation: the run's folder (unless `--no-files`) exists or can be
/// made, and a file can be written in it, so a bad `--out` costs no finished run.
fn check_out(common: &Common, default_out: &str) -> Result<(), String> {
    if common.no_files {
        return Ok(());
    }
    let out = common
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(default_out));
    let probe = out.join(".oc-write-check");
    std::fs::create_dir_all(&out)
        .and_then(|()| std::fs::write(&probe, b""))
        .and_then(|()| std::fs::remove_file(&probe))
        .map_err(|e| format!("--out {}: cannot write there: {e}", out.display()))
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
        let stale = crate::files::not_written(&out);
        if !stale.is_empty() {
            let names: Vec<String> = stale
                .iter()
                .take(5)
                .map(|p| p.strip_prefix(&out).unwrap_or(p).display().to_string())
                .collect();
            let more = if stale.len() > 5 { ", …" } else { "" };
            eprintln!(
                "note: {} also holds {} file(s) this run did not write (an earlier run's?): \
                 {}{more}",
                out.display(),
                stale.len(),
                names.join(", ")
            );
        }
    }
    if common.json {
        let json = serde_json::to_string_pretty(summary).map_err(|e| e.to_string())?;
        outln!("{json}");
    } else {
        out!("{table}");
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
    let per_period = (oc_bluerov2::SimLog::BYTES_PER_PERIOD + EXTRA_BYTES_PER_PERIOD) as f64;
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

fn lemniscate(kinds: &[Kind], faults: &FaultArgs, common: &Common) -> Result<(), String> {
    if kinds.is_empty() {
        return Err("--controllers: name at least one controller".into());
    }
    check_distinct(kinds)?;
    let scenario = Scenario {
        faults: faults.faults()?,
        ..common.scenario(10.0)?
    };
    check_out(common, "runs/lemniscate")?;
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

fn fault_scenarios(
    names: &[String],
    kinds: &[Kind],
    fault_time: f64,
    common: &Common,
) -> Result<(), String> {
    if kinds.is_empty() || names.is_empty() {
        return Err("--controllers, --scenarios: name at least one".into());
    }
    check_distinct(kinds)?;
    if !(fault_time.is_finite() && fault_time >= 0.0) {
        return Err("--fault-time must be a time >= 0 (s)".into());
    }
    if let Some(n) = names
        .iter()
        .find(|n| !faults::SCENARIOS.contains(&n.as_str()))
    {
        return Err(format!(
            "--scenarios: unknown scenario `{n}` (one of {})",
            faults::SCENARIOS.join(", ")
        ));
    }
    let scenario = common.scenario(10.0)?;
    if let Some(d) = scenario.duration {
        check_duration_fits(d, scenario.mpc.dt, kinds.len())?;
    }
    let end = scenario.duration_for(&lemniscate::reference());
    if fault_time >= end {
        return Err(format!(
            "--fault-time {fault_time} s is not before the run's end ({end} s): no fault would happen"
        ));
    }
    check_out(common, "runs/faults")?;
    eprintln!(
        "faults on the lemniscate, {}: {} scenarios × {} controllers",
        scenario.setup().describe(),
        names.len(),
        kinds.len()
    );
    let out = (!common.no_files).then(|| {
        common
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from("runs/faults"))
    });
    let summary = faults::run(
        names,
        kinds,
        &scenario,
        fault_time,
        |sc, k, r| match r {
            Ok(r) => eprintln!(
                "  {sc:<17} {:<9} {:.1} s in {:.1} s: position RMSE {:.3} m",
                k.name(),
                r.run.log.len() as f64 * scenario.mpc.dt,
                r.wall_s,
                r.run.metrics.rmse_position_m
            ),
            Err(e) => eprintln!("  {sc:<17} {:<9} did not complete: {e}", k.name()),
        },
        |sc, runs| match &out {
            Some(dir) => logs::write_fault_runs(&dir.join(sc), sc, runs)
                .map_err(|e| format!("writing {}: {e}", dir.join(sc).display())),
            None => Ok(()),
        },
    )?;
    let table = faults::table(&summary);
    report(common, "runs/faults", &summary, table, |dir| {
        logs::write_faults(dir, &summary)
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
    check_out(common, "runs/training")?;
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
        outln!("{json}");
    } else {
        out!("{table}");
    }
    Ok(())
}
