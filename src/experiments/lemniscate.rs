//! The paper's Fig. 5 experiment: the lemniscate `x = 2 cos(0.5 t)`, `y = sin t` at 1 m depth,
//! `ψ = 0`, 60 s, starting on the path, with a constant force (10 N by default) along NED x, y
//! and z that no controller is told about (except the oracle); every controller in turn.

use std::collections::BTreeMap;

use oc_bluerov2::constraints::{Cylinder, Obstacles};
use oc_bluerov2::{Lemniscate, Metrics, SimError, Trajectory};
use serde::Serialize;

use super::controllers::Kind;
use super::{build, run_controller, ControllerRun, Scenario};

/// One controller's line of the summary.
#[derive(Debug, Clone, Serialize)]
pub struct ControllerSummary {
    /// Metrics of the whole run (`rmse_position_m`, `rmse_yaw_rad`, `max_position_error_m`,
    /// solve-time median / p99 / max, `solver_failures`, `saturated_periods`).
    #[serde(flatten)]
    pub metrics: Metrics,
    /// How often each solver status occurred.
    pub solver_status: BTreeMap<String, usize>,
    /// Largest |pitch| of the run (deg): surge thrust pitches the vehicle (its horizontal
    /// thrusters sit 7.3 cm below the centre of gravity).
    pub max_abs_pitch_deg: f64,
    /// Wall time of the simulation (s).
    pub wall_s: f64,
    /// What the MPC variants' solvers were built with (absent for the PIDs).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mpc: Option<MpcBuilt>,
    /// The observer's accepted and rejected measurements (`mpc_eaob`, `ampc`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub observer: Option<oc_runtime::estimation::EaobStats>,
    /// Each identification group's (surge, sway, heave, yaw) accepted and rejected samples
    /// (`ampc`; also present for `mpc_eaob`, whose identifiers run but are not injected).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rls: Option<[oc_runtime::estimation::RlsStats; 4]>,
    /// Failed solves and what was applied instead (MPC variants; `docs/experiments.md`,
    /// "Faults").
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fallbacks: Option<oc_bluerov2::FallbackStats>,
    /// Estimator failures that degraded the controller (`mpc_eaob`, `ampc`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub degradations: Vec<oc_bluerov2::mpc::DegradationEvent>,
    /// How close the vehicle came to the obstacles (`--obstacles`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub obstacles: Option<ObstacleMetrics>,
}

/// Whether the lemniscate has obstacles, and how the MPCs keep clear of them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ObstacleMode {
    /// Open water (the paper's).
    None,
    /// Soft clearance rows (the model's slack weights).
    Soft,
    /// Hard clearance rows.
    Hard,
}

/// Radius of the obstacles (m).
pub const OBSTACLE_RADIUS: f64 = 0.25;
/// Clearance the MPCs keep beyond the radius: the vehicle's half-width (0.17 m of its 0.34 m
/// beam) and 8 cm of safety (m).
pub const OBSTACLE_MARGIN: f64 = 0.25;

/// The obstacles of `mode`: two cylinders on the path at the tops of the lobes,
/// `(2 cos(π/4), 1)` and `(−2 cos(π/4), −1)` (reached at t = π/2 s and 3π/2 s), which the
/// reference runs through.
pub fn obstacles(mode: ObstacleMode) -> Option<Obstacles> {
    let top = 2.0 * std::f64::consts::FRAC_PI_4.cos();
    let cylinder = |x: f64, y: f64| Cylinder {
        x,
        y,
        radius: OBSTACLE_RADIUS,
    };
    (mode != ObstacleMode::None).then(|| Obstacles {
        cylinders: [cylinder(top, 1.0), cylinder(-top, -1.0)],
        margin: OBSTACLE_MARGIN,
        hard: mode == ObstacleMode::Hard,
    })
}

/// One controller's closeness to the obstacles over a run, from the plant's true position.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ObstacleMetrics {
    /// Whether the MPCs' rows were hard.
    pub hard: bool,
    /// The smallest distance from an obstacle's surface (m; negative: a collision).
    pub min_clearance_m: f64,
    /// When it happened (s).
    pub min_clearance_t_s: f64,
    /// The largest shortfall of the margin the rows keep, `max(0, margin − clearance)` (m): the
    /// soft rows' slack as the plant realised it.
    pub max_margin_violation_m: f64,
    /// The largest slack a solve planned (m; the worst soft violation of its plan).
    pub max_planned_slack_m: f64,
}

/// The obstacle metrics of a run: its log and the largest slack its solves planned.
pub fn obstacle_metrics(o: &Obstacles, log: &oc_bluerov2::SimLog, planned: f64) -> ObstacleMetrics {
    let (mut min, mut at) = (f64::INFINITY, 0.0);
    for (x, t) in log.state.iter().zip(&log.t) {
        let c = o.clearance(x[0], x[1]);
        if c < min {
            (min, at) = (c, *t);
        }
    }
    ObstacleMetrics {
        hard: o.hard,
        min_clearance_m: min,
        min_clearance_t_s: at,
        max_margin_violation_m: (o.margin - min).max(0.0),
        max_planned_slack_m: planned,
    }
}

/// The horizon, interval and cost an MPC's solver was built with, read from the controller.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct MpcBuilt {
    /// Horizon (stages).
    pub horizon: usize,
    /// Shooting interval (s).
    pub dt: f64,
    /// Weights on the controller model's states and inputs (N, N m).
    pub cost: super::cost::MpcCost,
    /// The adaptive MPC's estimator (used by `ampc`).
    pub estimator: super::controllers::Estimator,
    /// Where the adaptive MPC's identification started (used by `ampc`).
    pub ampc_start: super::controllers::AmpcStart,
}

/// The summary of `oc sim lemniscate` (`summary.json`, `--json`).
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// `"lemniscate"`.
    pub scenario: &'static str,
    /// Disturbances, sensors, plant and estimator settings.
    #[serde(flatten)]
    pub setup: super::Setup,
    /// MPC horizon.
    pub horizon: usize,
    /// `rti` or `sqp`.
    pub solve_mode: &'static str,
    /// Duration (s).
    pub duration_s: f64,
    /// Per controller, in the order run.
    pub controllers: BTreeMap<&'static str, ControllerSummary>,
}

/// The reference.
pub fn reference() -> Lemniscate {
    Lemniscate::default()
}

/// Runs `kinds` on the lemniscate; `progress` is told about each finished run.
pub fn run(
    kinds: &[Kind],
    scenario: &Scenario,
    mut progress: impl FnMut(&ControllerRun),
) -> Result<(Summary, Vec<ControllerRun>), SimError> {
    let reference = reference();
    let mut runs = Vec::with_capacity(kinds.len());
    for &kind in kinds {
        let mut c = build(kind, scenario, &reference)?;
        let r = run_controller(kind, c.as_mut(), scenario, &reference)?;
        progress(&r);
        runs.push(r);
    }
    let summary = summarise(&runs, scenario, reference.duration());
    Ok((summary, runs))
}

/// The summary of `runs`.
pub fn summarise(runs: &[ControllerRun], scenario: &Scenario, duration: f64) -> Summary {
    let controllers = runs
        .iter()
        .map(|r| {
            let max_pitch = r
                .run
                .log
                .state
                .iter()
                .map(|x| x[4].abs())
                .fold(0.0, f64::max);
            (
                r.kind.name(),
                ControllerSummary {
                    metrics: r.run.metrics,
                    solver_status: r.status_counts.clone(),
                    max_abs_pitch_deg: max_pitch.to_degrees(),
                    wall_s: r.wall_s,
                    mpc: r.settings.map(|s| MpcBuilt {
                        horizon: s.horizon,
                        dt: s.dt,
                        cost: s.cost,
                        estimator: s.estimator,
                        ampc_start: s.ampc_start,
                    }),
                    observer: r.estimates.observer,
                    rls: r.estimates.rls,
                    fallbacks: r.fallbacks,
                    degradations: r.degradations.clone(),
                    obstacles: scenario
                        .mpc
                        .obstacles
                        .map(|o| obstacle_metrics(&o, &r.run.log, r.max_soft_violation)),
                },
            )
        })
        .collect();
    Summary {
        scenario: "lemniscate",
        setup: scenario.setup(),
        horizon: scenario.mpc.horizon,
        solve_mode: super::solve_mode_name(scenario.mpc.mode),
        duration_s: scenario.duration.unwrap_or(duration),
        controllers,
    }
}
