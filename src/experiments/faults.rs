//! The closed loop under faults: the fault set of a run ([`Faults`], one flag each in
//! `oc sim lemniscate`, combinable) and `oc sim faults`, which runs a documented set of
//! [`SCENARIOS`] on the lemniscate for every controller and scores each run before and after
//! its fault.
//!
//! The BlueROV2's numbers live here: the payload of the paper's motivating case (+2 kg,
//! +50 % quadratic damping, [`payload`]), the thruster that fails (T0, front right, a
//! horizontal one: the other three still span `X, Y, N`), the fault time (20 s: one and a half
//! figures of the lemniscate before it, 40 s after).

use std::collections::BTreeMap;

use oc_bluerov2::bluerov2_plant as plant;
use oc_bluerov2::{
    Dropout, FallbackStats, ForceStep, OutlierBurst, Payload, SensorFaults, SimError,
    ThrusterFailure,
};
use serde::Serialize;

use super::controllers::{Kind, MpcController, SolverOutage};
use super::{lemniscate, run_controller, short, training, ControllerRun, Scenario};

/// The faults of a run; every one optional (times in s, as the runtime's types have them).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Faults {
    /// A burst of absurd sensor samples.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub outliers: Option<OutlierBurst>,
    /// A sensor dropout (observer prediction only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dropout: Option<Dropout>,
    /// One thruster stuck at zero.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub thruster: Option<ThrusterFailure>,
    /// A step of the inertial force.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step: Option<ForceStep>,
    /// A payload picked up (the plant changes).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub payload: Option<Payload>,
    /// The MPCs' solvers get no time (every solve fails with a time limit).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub solver_outage: Option<SolverOutage>,
}

impl Faults {
    /// No fault.
    pub fn none() -> Self {
        Self::default()
    }

    /// Whether there is any fault.
    pub fn any(&self) -> bool {
        *self != Self::none()
    }

    /// The sensor faults, seeded by `seed`.
    pub fn sensor_faults(&self, seed: u64) -> SensorFaults {
        SensorFaults {
            outliers: self.outliers,
            dropout: self.dropout,
            seed,
        }
    }

    /// The time of the first fault (s), if any.
    pub fn first_time(&self) -> Option<f64> {
        [
            self.outliers.map(|o| o.start),
            self.dropout.map(|d| d.start),
            self.thruster.map(|f| f.start),
            self.step.map(|s| s.start),
            self.payload.map(|p| p.start),
            self.solver_outage.map(|o| o.start),
        ]
        .into_iter()
        .flatten()
        .reduce(f64::min)
    }

    /// One line for tables and progress ("" for none).
    pub fn describe(&self) -> String {
        let mut parts = Vec::new();
        if let Some(o) = &self.outliers {
            parts.push(format!(
                "outliers ±{} from {} s for {} s",
                short(o.magnitude),
                short(o.start),
                short(o.duration)
            ));
        }
        if let Some(d) = &self.dropout {
            parts.push(format!(
                "dropout from {} s for {} s",
                short(d.start),
                short(d.duration)
            ));
        }
        if let Some(f) = &self.thruster {
            parts.push(format!(
                "T{} dead from {} s ({})",
                f.thruster,
                short(f.start),
                if f.known {
                    "allocator told"
                } else {
                    "allocator not told"
                }
            ));
        }
        if let Some(s) = &self.step {
            parts.push(format!(
                "force step [{}] N NED from {} s",
                s.force_ned.map(short).join(", "),
                short(s.start)
            ));
        }
        if let Some(p) = &self.payload {
            parts.push(format!(
                "payload +{} kg, {:+.0} % quadratic damping from {} s",
                short(p.inertia[0]),
                100.0 * p.quadratic_damping[0] / plant::D_QUAD[0],
                short(p.start)
            ));
        }
        if let Some(o) = &self.solver_outage {
            parts.push(format!(
                "solver outage from {} s for {} s",
                short(o.start),
                short(o.duration)
            ));
        }
        parts.join(", ")
    }
}

/// The payload of the paper's motivating case on the BlueROV2: `mass` kg more inertia in surge,
/// sway and heave (a compact payload at the centre: roll, pitch and yaw inertia unchanged) and
/// `drag` (a fraction: 0.5 = +50 %) more quadratic damping in every DOF, from `start`;
/// neutrally buoyant.
pub fn payload(start: f64, mass: f64, drag: f64) -> Payload {
    Payload {
        start,
        inertia: [mass, mass, mass, 0.0, 0.0, 0.0],
        quadratic_damping: plant::D_QUAD.map(|d| drag * d),
    }
}

/// When the faults of `oc sim faults` start (s).
pub const FAULT_TIME: f64 = 20.0;
/// The thruster that fails in `oc sim faults` (T0, front right; horizontal).
pub const FAILED_THRUSTER: usize = 0;
/// Size of an outlier (m, rad, m/s, rad/s): a USBL fix a kilometre off, a DVL reading of a
/// kilometre per second — absurd, but finite.
pub const OUTLIER_SIZE: f64 = 1e3;
/// Length of the outlier burst (s): twenty samples at 20 Hz.
pub const OUTLIER_DURATION: f64 = 1.0;
/// Length of the dropout (s).
pub const DROPOUT_DURATION: f64 = 2.0;
/// The force step (N along each of NED x, y, z, on top of the constant disturbance).
pub const STEP_FORCE: f64 = 5.0;
/// Payload mass (kg) and added quadratic damping (fraction).
pub const PAYLOAD: (f64, f64) = (2.0, 0.5);
/// Length of the solver outage (s): longer than the plan lasts (59 periods, 2.95 s), so that
/// both fallbacks are seen.
pub const OUTAGE_DURATION: f64 = 4.0;
/// The window before a fault that its "before" RMSE covers (s): one period of the lemniscate
/// (`4π` s), so that before and after compare whole figures.
pub const BEFORE_WINDOW: f64 = 4.0 * core::f64::consts::PI;
/// The time a controller is given to recover from a fault (s).
pub const RECOVERY_TIME: f64 = 10.0;

/// The scenarios of `oc sim faults`, by name.
pub const SCENARIOS: [&str; 10] = [
    "none",
    "outliers",
    "dropout",
    "outliers_dropout",
    "thruster_unknown",
    "thruster_known",
    "disturbance_step",
    "payload",
    "solver_outage",
    "all",
];

/// The faults of scenario `name` (of [`SCENARIOS`]) from time `t` (s).
pub fn scenario(name: &str, t: f64) -> Option<Faults> {
    let outliers = Some(OutlierBurst {
        start: t,
        duration: OUTLIER_DURATION,
        magnitude: OUTLIER_SIZE,
    });
    let dropout = |start| {
        Some(Dropout {
            start,
            duration: DROPOUT_DURATION,
        })
    };
    let thruster = |known| {
        Some(ThrusterFailure {
            start: t,
            thruster: FAILED_THRUSTER,
            known,
        })
    };
    let none = Faults::none();
    Some(match name {
        "none" => none,
        "outliers" => Faults { outliers, ..none },
        "dropout" => Faults {
            dropout: dropout(t),
            ..none
        },
        // The dropout 10 s after the burst: two separate events in one run.
        "outliers_dropout" => Faults {
            outliers,
            dropout: dropout(t + 10.0),
            ..none
        },
        "thruster_unknown" => Faults {
            thruster: thruster(false),
            ..none
        },
        "thruster_known" => Faults {
            thruster: thruster(true),
            ..none
        },
        "disturbance_step" => Faults {
            step: Some(ForceStep {
                start: t,
                force_ned: [STEP_FORCE; 3],
            }),
            ..none
        },
        "payload" => Faults {
            payload: Some(payload(t, PAYLOAD.0, PAYLOAD.1)),
            ..none
        },
        "solver_outage" => Faults {
            solver_outage: Some(SolverOutage {
                start: t,
                duration: OUTAGE_DURATION,
            }),
            ..none
        },
        // Everything at once, one after the other.
        "all" => Faults {
            outliers,
            dropout: dropout(t + 5.0),
            thruster: thruster(true),
            step: Some(ForceStep {
                start: t + 10.0,
                force_ned: [STEP_FORCE; 3],
            }),
            payload: Some(payload(t + 15.0, PAYLOAD.0, PAYLOAD.1)),
            solver_outage: Some(SolverOutage {
                start: t + 20.0,
                duration: OUTAGE_DURATION,
            }),
        },
        _ => return None,
    })
}

/// One controller's score in one scenario.
#[derive(Debug, Clone, Serialize)]
pub struct FaultScore {
    /// Whether the run reached its end.
    pub completed: bool,
    /// Why not, if it did not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Position RMSE of the whole run (m).
    pub rmse_position_m: f64,
    /// Position RMSE over [`BEFORE_WINDOW`] before the first fault (m).
    pub rmse_before_m: Option<f64>,
    /// Position RMSE from the first fault to the end (m).
    pub rmse_after_m: Option<f64>,
    /// Position RMSE from [`RECOVERY_TIME`] after the first fault to the end (m).
    pub rmse_settled_m: Option<f64>,
    /// Largest |commanded wrench component| (N, N m), and whether every command was finite.
    pub max_abs_command: f64,
    /// Every command finite.
    pub finite_commands: bool,
    /// Periods the solver failed (MPC variants).
    pub solver_failures: usize,
    /// Fallbacks (MPC variants).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fallbacks: Option<FallbackStats>,
    /// Measurements the observer rejected (`mpc_eaob`, `ampc`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub observer_rejections: Option<usize>,
    /// Estimator failures that degraded the controller (`mpc_eaob`, `ampc`).
    pub degradations: Vec<oc_bluerov2::mpc::DegradationEvent>,
    /// Saturated periods.
    pub saturated_periods: usize,
}

impl FaultScore {
    /// The score of a finished run with faults `faults`.
    pub fn of(r: &ControllerRun, faults: &Faults) -> Self {
        let log = &r.run.log;
        let window = |from: f64, to: f64| {
            let (mut se, mut n) = (0.0, 0usize);
            for k in 0..log.len() {
                if log.t[k] + 1e-9 >= from && log.t[k] + 1e-9 < to {
                    se += log.position_error(k).powi(2);
                    n += 1;
                }
            }
            (n > 0).then(|| (se / n as f64).sqrt())
        };
        let tf = faults.first_time();
        let end = f64::INFINITY;
        let cmds = log.wrench_cmd.iter().flatten();
        FaultScore {
            completed: true,
            error: None,
            rmse_position_m: r.run.metrics.rmse_position_m,
            rmse_before_m: tf.and_then(|t| window(t - BEFORE_WINDOW, t)),
            rmse_after_m: tf.and_then(|t| window(t, end)),
            rmse_settled_m: tf.and_then(|t| window(t + RECOVERY_TIME, end)),
            max_abs_command: cmds.clone().fold(0.0, |m: f64, v| m.max(v.abs())),
            finite_commands: cmds.clone().all(|v| v.is_finite()),
            solver_failures: r.run.metrics.solver_failures,
            fallbacks: r.fallbacks,
            observer_rejections: r.estimates.observer.map(|o| o.rejected),
            degradations: r.degradations.clone(),
            saturated_periods: r.run.metrics.saturated_periods,
        }
    }

    /// The score of a run that ended with `e`.
    pub fn failed(e: &SimError) -> Self {
        FaultScore {
            completed: false,
            error: Some(e.to_string()),
            rmse_position_m: f64::NAN,
            rmse_before_m: None,
            rmse_after_m: None,
            rmse_settled_m: None,
            max_abs_command: f64::NAN,
            finite_commands: false,
            solver_failures: 0,
            fallbacks: None,
            observer_rejections: None,
            degradations: Vec::new(),
            saturated_periods: 0,
        }
    }
}

/// One scenario of `oc sim faults`.
#[derive(Debug, Clone, Serialize)]
pub struct ScenarioSummary {
    /// Its name (of [`SCENARIOS`]).
    pub name: String,
    /// What it does.
    pub description: String,
    /// Its faults.
    pub faults: Faults,
    /// Per controller.
    pub controllers: BTreeMap<&'static str, FaultScore>,
}

/// What a controller must do under faults (docs/experiments.md, "Faults"), as measured.
#[derive(Debug, Clone, Serialize)]
pub struct Goals {
    /// Every run completed with finite commands.
    pub all_completed: bool,
    /// Payload: AMPC's RMSE from 10 s after the change over its RMSE before (goal ≤ 1.2).
    pub payload_ampc_settled_over_before: Option<f64>,
    /// Payload: AMPC's RMSE after the change against MPC's and MPC + EAOB's (m).
    pub payload_after_m: BTreeMap<&'static str, f64>,
    /// AMPC's RMSE with outliers, dropout and both over its RMSE without faults (goal ≤ 1.2).
    pub ampc_sensor_fault_ratio: BTreeMap<&'static str, f64>,
    /// Failed thruster: RMSE after the failure with the allocator told and not told (m).
    pub thruster_after_m: BTreeMap<String, f64>,
}

/// The summary of `oc sim faults`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// `"faults"`.
    pub scenario: &'static str,
    /// Disturbances, sensors, plant and estimator settings.
    #[serde(flatten)]
    pub setup: super::Setup,
    /// When the faults start (s).
    pub fault_time_s: f64,
    /// Duration (s).
    pub duration_s: f64,
    /// Per scenario, in the order run.
    pub scenarios: Vec<ScenarioSummary>,
    /// What the controllers must do under faults, measured.
    pub goals: Goals,
}

/// One controller's run in a scenario, or why it ended early.
pub type ScenarioRun = (Kind, Result<ControllerRun, SimError>);

/// Runs `kinds` on the lemniscate in scenario `base` with `faults`; the adaptive MPC starts from
/// `trained` (a training run, done once for every scenario: faults apply only to the
/// lemniscate). A run that fails is scored as not completed; the others go on.
pub fn run_scenario(
    kinds: &[Kind],
    base: &Scenario,
    faults: Faults,
    trained: Option<&training::Training>,
    mut progress: impl FnMut(Kind, &Result<ControllerRun, SimError>),
) -> Result<Vec<ScenarioRun>, SimError> {
    let (trained, failed) = training::split(trained.cloned());
    let reference = lemniscate::reference();
    let scenario = Scenario { faults, ..*base };
    let mut out = Vec::with_capacity(kinds.len());
    for &kind in kinds {
        let r = if kind.is_pid() {
            super::build(kind, &scenario, &reference)
                .and_then(|mut c| run_controller(kind, c.as_mut(), &scenario, &reference))
        } else {
            let mut c = MpcController::with_identifiers(
                kind,
                scenario.mpc,
                &scenario.plant_config().disturbance,
                scenario.duration_for(&reference),
                trained.clone(),
            )?
            .with_training_failure(failed.clone())
            .with_solver_outage(faults.solver_outage)
            .with_payload(faults.payload);
            run_controller(kind, &mut c, &scenario, &reference)
        };
        progress(kind, &r);
        out.push((kind, r));
    }
    Ok(out)
}

/// Runs the scenarios `names` (of [`SCENARIOS`]) with faults from `fault_time`;
/// `progress(scenario, controller, run)` is told about each run; `keep(scenario, runs)` gets
/// each scenario's runs (to write them) before they are dropped.
pub fn run(
    names: &[String],
    kinds: &[Kind],
    base: &Scenario,
    fault_time: f64,
    mut progress: impl FnMut(&str, Kind, &Result<ControllerRun, SimError>),
    mut keep: impl FnMut(&str, &[ControllerRun]) -> Result<(), String>,
) -> Result<Summary, String> {
    let trained = if kinds.contains(&Kind::Ampc)
        && base.mpc.ampc_start == super::controllers::AmpcStart::Trained
    {
        // A failed training run degrades the adaptive MPC (it starts untrained); the other
        // controllers' runs go on.
        Some(training::train(base, base.mpc.estimator).map_err(|e| e.to_string()))
    } else {
        None
    };
    let mut scenarios = Vec::with_capacity(names.len());
    for name in names {
        let faults = scenario(name, fault_time).ok_or_else(|| {
            format!(
                "unknown fault scenario `{name}` (one of {})",
                SCENARIOS.join(", ")
            )
        })?;
        let runs = run_scenario(kinds, base, faults, trained.as_ref(), |k, r| {
            progress(name, k, r)
        })
        .map_err(|e| e.to_string())?;
        let controllers = runs
            .iter()
            .map(|(k, r)| {
                let score = match r {
                    Ok(run) => FaultScore::of(run, &faults),
                    Err(e) => FaultScore::failed(e),
                };
                (k.name(), score)
            })
            .collect();
        let finished: Vec<ControllerRun> = runs.into_iter().filter_map(|(_, r)| r.ok()).collect();
        keep(name, &finished)?;
        scenarios.push(ScenarioSummary {
            name: name.clone(),
            description: if faults.any() {
                faults.describe()
            } else {
                "no fault".into()
            },
            faults,
            controllers,
        });
    }
    let goals = goals(&scenarios);
    let reference = lemniscate::reference();
    Ok(Summary {
        scenario: "faults",
        setup: base.setup(),
        fault_time_s: fault_time,
        duration_s: base.duration_for(&reference),
        scenarios,
        goals,
    })
}

fn goals(scenarios: &[ScenarioSummary]) -> Goals {
    let get = |s: &str, c: &str| {
        scenarios
            .iter()
            .find(|x| x.name == s)
            .and_then(|x| x.controllers.get(c))
    };
    let all_completed = scenarios.iter().all(|s| {
        s.controllers
            .values()
            .all(|c| c.completed && c.finite_commands)
    });
    let payload_ampc_settled_over_before =
        get("payload", "ampc").and_then(|c| Some(c.rmse_settled_m? / c.rmse_before_m?));
    let payload_after_m = ["mpc", "mpc_eaob", "ampc", "oracle"]
        .into_iter()
        .filter_map(|c| Some((c, get("payload", c)?.rmse_after_m?)))
        .collect();
    let base = get("none", "ampc").map(|c| c.rmse_position_m);
    let ampc_sensor_fault_ratio = ["outliers", "dropout", "outliers_dropout"]
        .into_iter()
        .filter_map(|s| Some((s, get(s, "ampc")?.rmse_position_m / base?)))
        .collect();
    let mut thruster_after_m = BTreeMap::new();
    for s in ["thruster_unknown", "thruster_known"] {
        for c in Kind::ALL {
            if let Some(v) = get(s, c.name()).and_then(|x| x.rmse_after_m) {
                thruster_after_m.insert(format!("{s}.{}", c.name()), v);
            }
        }
    }
    Goals {
        all_completed,
        payload_ampc_settled_over_before,
        payload_after_m,
        ampc_sensor_fault_ratio,
        thruster_after_m,
    }
}

/// The table of `oc sim faults`.
pub fn table(s: &Summary) -> String {
    use std::fmt::Write as _;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "\nfaults on the lemniscate, {}, faults from {} s, {:.0} s",
        s.setup.describe(),
        s.fault_time_s,
        s.duration_s
    );
    let _ = writeln!(
        out,
        "{:<17} {:<9} {:>8} {:>8} {:>8} {:>8} {:>9} {:>9} {:>6} {:>9} {:>7}",
        "scenario",
        "ctrl",
        "rmse_m",
        "before",
        "after",
        "settled",
        "fallback",
        "obs_rej",
        "degr",
        "completed",
        "max_cmd"
    );
    let f = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.4}"));
    for sc in &s.scenarios {
        for (name, c) in &sc.controllers {
            let fb = c.fallbacks.map_or("-".into(), |b| {
                format!("{}+{}", b.shifted_plan, b.safe_input)
            });
            let _ = writeln!(
                out,
                "{:<17} {:<9} {:>8} {:>8} {:>8} {:>8} {:>9} {:>9} {:>6} {:>9} {:>7.1}",
                sc.name,
                name,
                f(c.completed.then_some(c.rmse_position_m)),
                f(c.rmse_before_m),
                f(c.rmse_after_m),
                f(c.rmse_settled_m),
                fb,
                c.observer_rejections.map_or("-".into(), |v| v.to_string()),
                c.degradations.len(),
                if c.completed && c.finite_commands {
                    "yes"
                } else {
                    "NO"
                },
                c.max_abs_command
            );
            if let Some(e) = &c.error {
                let _ = writeln!(out, "    {e}");
            }
        }
    }
    out.push_str(
        "(RMSE of the position in m: whole run, one figure (4π s) before the first fault, from it \
         to the end, from 10 s after it to the end; fallback = shifted-plan + safe-input periods; \
         obs_rej = measurements the observer rejected; degr = estimator failures; max_cmd = \
         largest |commanded wrench component| in N or N m)\n",
    );
    let g = &s.goals;
    let _ = writeln!(
        out,
        "goals: every run completed with finite commands: {}",
        if g.all_completed { "yes" } else { "NO" }
    );
    if let Some(r) = g.payload_ampc_settled_over_before {
        let _ = writeln!(
            out,
            "  payload: ampc RMSE 10 s after the change / before = {r:.3} (goal <= 1.2: {}); after \
             the change: {}",
            if r <= 1.2 { "met" } else { "MISSED" },
            g.payload_after_m
                .iter()
                .map(|(c, v)| format!("{c} {v:.4}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    for (sc, r) in &g.ampc_sensor_fault_ratio {
        let _ = writeln!(
            out,
            "  {sc}: ampc RMSE / without faults = {r:.3} (goal <= 1.2: {})",
            if *r <= 1.2 { "met" } else { "MISSED" }
        );
    }
    out
}

/// The faults CSV: one row per scenario and controller.
pub fn csv(s: &Summary) -> String {
    use std::fmt::Write as _;
    let mut out = String::from(
        "scenario,controller,completed,rmse_position_m,rmse_before_m,rmse_after_m,\
         rmse_settled_m,fallback_shifted_plan,fallback_safe_input,solver_failures,\
         observer_rejections,degradations,saturated_periods,max_abs_command\n",
    );
    let f = |v: Option<f64>| {
        v.filter(|v| v.is_finite())
            .map_or(String::new(), |v| v.to_string())
    };
    for sc in &s.scenarios {
        for (name, c) in &sc.controllers {
            let _ = writeln!(
                out,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                sc.name,
                name,
                c.completed && c.finite_commands,
                f(Some(c.rmse_position_m)),
                f(c.rmse_before_m),
                f(c.rmse_after_m),
                f(c.rmse_settled_m),
                c.fallbacks
                    .map_or(String::new(), |b| b.shifted_plan.to_string()),
                c.fallbacks
                    .map_or(String::new(), |b| b.safe_input.to_string()),
                c.solver_failures,
                c.observer_rejections
                    .map_or(String::new(), |v| v.to_string()),
                c.degradations.len(),
                c.saturated_periods,
                f(Some(c.max_abs_command)),
            );
        }
    }
    out
}
