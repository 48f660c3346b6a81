//! The paper's Figs. 3–4 experiment: identification on the 40 s training trajectory (surge 0–10 s,
//! sway 10–20 s, heave 20–30 s, yaw 30–40 s), tracked by standard MPC. One observer feeds three
//! sets of identifiers side by side ([`Estimator::ALL`]: RLS-FF with λ = 0.98, RLS-VFF with the
//! paper's settings, and the noise-robust RLS-VFF), so all see the same data; nothing is injected
//! (the tracking is the same for all).
//!
//! Scores per estimator and slot: the truth ([`super::truth`]), the final estimate (end of the
//! run: a slot of surge, excited in 0–10 s, has then gone 30 s without excitation, which is where
//! a constant forgetting factor loses what it learnt), the estimate at the end of its DOF's
//! window, and the spread (standard deviation) of the estimate over the last [`SPREAD_WINDOW`]
//! seconds of that window. Relative errors divide by `|truth|`, or by 1 (N, N m) for a slot
//! whose truth is smaller.

use std::collections::BTreeMap;

use nalgebra::SVector;
use oc_bluerov2::bluerov2::{Model, NP, NU, NX};
use oc_bluerov2::mpc::{DeliveredWrench, Observer};
use oc_bluerov2::{
    ControlOutput, Controller, Disturbance, SimError, TrainingTrajectory, Trajectory,
};
use oc_runtime::estimation::Identifier;
use oc_runtime::model::Dynamics;
use serde::Serialize;

use super::controllers::{observer, Estimator, Kind, MpcController, ObserverModel};
use super::{run_controller, truth, ControllerBox, ControllerRun, Scenario};

/// Seconds at the end of each DOF's window over which the spread is taken.
pub const SPREAD_WINDOW: f64 = 3.0;
/// Number of estimators compared.
pub const NE: usize = Estimator::ALL.len();

/// Per-period log of the identification.
#[derive(Debug, Clone, Default)]
pub struct IdentificationLog {
    /// Time (s).
    pub t: Vec<f64>,
    /// Estimates of each estimator of [`Estimator::ALL`], in slot order.
    pub theta: [Vec<[f64; NP]>; NE],
    /// λ of each group (surge, sway, heave, yaw) of each estimator.
    pub lambda: [Vec<[f64; 4]>; NE],
    /// The truth of every slot at that time.
    pub truth: Vec<[f64; NP]>,
    /// The observer's disturbance estimate `ŵ`.
    pub disturbance: Vec<[f64; 4]>,
}

/// Standard MPC tracking the trajectory with the identification running on the side.
pub struct TrainingController {
    mpc: MpcController,
    observer: Observer,
    estimators: [[Identifier<4>; 4]; NE],
    disturbance: Disturbance,
    delivered: DeliveredWrench,
    u_prev: SVector<f64, NU>,
    started: bool,
    log: IdentificationLog,
}

impl TrainingController {
    /// The controller for `scenario` (its force disturbance defines the truth of the external
    /// slots; a current is not in the truth).
    pub fn new(scenario: &Scenario, duration: f64) -> Result<Self, SimError> {
        let cfg = scenario.plant_config();
        // Reserved up to an hour of periods; longer runs grow the logs as they go.
        let periods = ((duration / scenario.mpc.dt).ceil() as usize + 1)
            .min(oc_bluerov2::SimLog::INITIAL_CAPACITY);
        let source = scenario.mpc.acceleration.source(scenario.mpc.dt);
        Ok(Self {
            mpc: MpcController::new(Kind::Mpc, scenario.mpc, &cfg.disturbance, duration)?,
            observer: observer(scenario.mpc.dt, ObserverModel::RigidBody)?,
            estimators: [
                Estimator::ALL[0].identifiers(source)?,
                Estimator::ALL[1].identifiers(source)?,
                Estimator::ALL[2].identifiers(source)?,
            ],
            disturbance: Disturbance::new(cfg.disturbance)?,
            delivered: DeliveredWrench::new(cfg.thrusters.time_constant, scenario.mpc.dt),
            u_prev: SVector::zeros(),
            started: false,
            log: IdentificationLog {
                t: Vec::with_capacity(periods),
                theta: core::array::from_fn(|_| Vec::with_capacity(periods)),
                lambda: core::array::from_fn(|_| Vec::with_capacity(periods)),
                truth: Vec::with_capacity(periods),
                disturbance: Vec::with_capacity(periods),
            },
        })
    }

    /// The identification log.
    pub fn log(&self) -> &IdentificationLog {
        &self.log
    }

    /// The identifiers of `estimator`, as the run left them.
    pub fn into_identifiers(self, estimator: Estimator) -> [Identifier<4>; 4] {
        let e = Estimator::ALL.iter().position(|&x| x == estimator);
        let [ff, vff, robust] = self.estimators;
        match e {
            Some(0) => ff,
            Some(1) => vff,
            _ => robust,
        }
    }

    fn identify(&mut self, t: f64, x_meas: &[f64; 12]) -> Result<(), SimError> {
        let err = |e: oc_runtime::estimation::EstimationError| SimError::Controller {
            name: "training".into(),
            t,
            message: e.to_string(),
        };
        let z = SVector::<f64, NX>::from_column_slice(x_meas);
        if self.started {
            self.observer.step(&self.u_prev, Some(&z)).map_err(err)?;
        } else {
            self.observer.update(&z).map_err(err)?;
        }
        self.started = true;
        let x_hat = self.observer.state();
        let p_obs = self.observer.params();
        for (e, ids) in self.estimators.iter_mut().enumerate() {
            let mut theta = [0.0; NP];
            let mut lambda = [0.0; 4];
            for (g, id) in ids.iter_mut().enumerate() {
                id.update::<Model, NX, NU, NP>(&x_hat, &self.u_prev, &p_obs)
                    .map_err(err)?;
                for (j, &s) in id.group().slots.iter().enumerate() {
                    theta[s] = id.theta()[j];
                }
                lambda[g] = id.rls().lambda();
            }
            self.log.theta[e].push(theta);
            self.log.lambda[e].push(lambda);
        }
        self.log.t.push(t);
        let force = self.disturbance.force_ned(t);
        self.log.truth.push(truth::slots(x_meas, &force).into());
        let w = self.observer.disturbance();
        self.log.disturbance.push([w[0], w[1], w[2], w[3]]);
        Ok(())
    }
}

impl Controller for TrainingController {
    fn name(&self) -> &str {
        "mpc"
    }

    fn control(
        &mut self,
        t: f64,
        x_meas: &[f64; 12],
        reference: &dyn Trajectory,
    ) -> Result<ControlOutput, SimError> {
        self.identify(t, x_meas)?;
        self.mpc.control(t, x_meas, reference)
    }

    fn applied(&mut self, wrench: &[f64; 4]) {
        self.u_prev = SVector::from_column_slice(&self.delivered.apply(wrench));
        self.mpc.applied(wrench);
    }
}

impl ControllerBox for TrainingController {
    fn take_records(&mut self) -> super::controllers::Records {
        self.mpc.take_records()
    }

    fn mpc_settings(&self) -> Option<&super::controllers::MpcSettings> {
        self.mpc.mpc_settings()
    }
}

/// One slot's scores for one estimator.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct SlotScore {
    /// The truth at the end of the run.
    pub truth: f64,
    /// The estimate at the end of the run (after the other DOF's windows: what forgetting
    /// did to it while the slot was not excited).
    pub final_estimate: f64,
    /// `|final − truth| / max(|truth|, 1)`.
    pub relative_error: f64,
    /// The truth over the last seconds of the slot's DOF window (mean).
    pub window_truth: f64,
    /// The estimate at the end of the slot's DOF window.
    pub window_estimate: f64,
    /// `|window estimate − window truth| / max(|window truth|, 1)`.
    pub window_relative_error: f64,
    /// Standard deviation of the estimate over the last seconds of the window.
    pub spread: f64,
}

/// One estimator's scores.
#[derive(Debug, Clone, Serialize)]
pub struct EstimatorSummary {
    /// Per slot name.
    pub params: BTreeMap<&'static str, SlotScore>,
    /// Mean relative error at the end of the run over the slots.
    pub mean_relative_error: f64,
    /// Mean relative error at the end of each slot's window.
    pub mean_window_relative_error: f64,
    /// Mean of `spread / max(|truth|, 1)` over the slots.
    pub mean_relative_spread: f64,
    /// λ at the end of each DOF's window (surge, sway, heave, yaw).
    pub final_lambda: [f64; 4],
}

/// The summary of `oc sim training` (`summary.json`, `--json`).
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// `"training"`.
    pub scenario: &'static str,
    /// Disturbances, sensors, plant and estimator settings.
    #[serde(flatten)]
    pub setup: super::Setup,
    /// Duration (s).
    pub duration_s: f64,
    /// Seconds at the end of each window over which spreads are taken.
    pub spread_window_s: f64,
    /// Position RMSE of the tracking MPC (m).
    pub tracking_rmse_position_m: f64,
    /// `rls_ff` and `rls_vff`.
    pub estimators: BTreeMap<&'static str, EstimatorSummary>,
}

/// Several training runs (`oc sim training` runs the paper's two cases, 0 and 5 N).
#[derive(Debug, Clone, Serialize)]
pub struct Cases {
    /// `"training"`.
    pub scenario: &'static str,
    /// One summary per disturbance, in the order run.
    pub cases: Vec<Summary>,
}

/// The folder of the case with `disturbance` N: `0n`, `5n`, `2.5n`.
pub fn case_folder(disturbance: f64) -> String {
    format!("{disturbance}n")
}

/// The reference.
pub fn reference() -> TrainingTrajectory {
    TrainingTrajectory::default()
}

/// A finished training run.
pub struct TrainingRun {
    /// The closed loop.
    pub run: ControllerRun,
    /// The identification.
    pub identification: IdentificationLog,
}

impl std::ops::Deref for TrainingRun {
    type Target = ControllerRun;
    fn deref(&self) -> &ControllerRun {
        &self.run
    }
}

/// Runs the training experiment.
pub fn run(scenario: &Scenario) -> Result<(Summary, TrainingRun), SimError> {
    let reference = reference();
    let duration = scenario.duration_for(&reference);
    let mut c = TrainingController::new(scenario, duration)?;
    let run = run_controller(Kind::Mpc, &mut c, scenario, &reference)?;
    let identification = c.log().clone();
    let summary = summarise(&identification, &reference, scenario, duration, &run);
    Ok((
        summary,
        TrainingRun {
            run,
            identification,
        },
    ))
}

/// The training run of `scenario` (its disturbances, sensors and MPC settings, the training
/// trajectory's duration) without logs: the identifiers of `estimator` at its end, what the
/// adaptive MPC starts the lemniscate from.
pub fn train(scenario: &Scenario, estimator: Estimator) -> Result<[Identifier<4>; 4], SimError> {
    let reference = reference();
    // The training run is the paper's, before the task: the task's faults are not in it.
    let scenario = Scenario {
        duration: None,
        faults: super::faults::Faults::none(),
        ..*scenario
    };
    let duration = scenario.duration_for(&reference);
    let mut c = TrainingController::new(&scenario, duration)?;
    run_controller(Kind::Mpc, &mut c, &scenario, &reference)?;
    Ok(c.into_identifiers(estimator))
}

/// A training run's outcome: the identifiers, or why it failed.
pub type Training = Result<[Identifier<4>; 4], String>;

/// The identifiers of `training` (if it ran and succeeded) and its error (if it failed).
pub fn split(training: Option<Training>) -> (Option<[Identifier<4>; 4]>, Option<String>) {
    match training {
        Some(Ok(ids)) => (Some(ids), None),
        Some(Err(e)) => (None, Some(e)),
        None => (None, None),
    }
}

/// The DOF window (0 surge … 3 yaw) of slot `s` (four slots per group, in group order).
pub fn dof_of_slot(s: usize) -> usize {
    s / 4
}

fn summarise(
    log: &IdentificationLog,
    reference: &TrainingTrajectory,
    scenario: &Scenario,
    duration: f64,
    run: &ControllerRun,
) -> Summary {
    let mut estimators = BTreeMap::new();
    for (e, est) in Estimator::ALL.iter().enumerate() {
        let name = est.name();
        let mut params = BTreeMap::new();
        let (mut err_sum, mut win_sum, mut spread_sum) = (0.0, 0.0, 0.0);
        let mut final_lambda = [f64::NAN; 4];
        let Some(end_of_run) = log.t.len().checked_sub(1) else {
            continue;
        };
        for s in 0..oc_bluerov2::IDENTIFIED_SLOTS {
            let (_, end) = reference.window_of(dof_of_slot(s));
            let end = end.min(duration);
            let idx: Vec<usize> = (0..log.t.len())
                .filter(|&k| log.t[k] < end && log.t[k] >= end - SPREAD_WINDOW)
                .collect();
            let Some(&last) = idx.last() else { continue };
            let values: Vec<f64> = idx.iter().map(|&k| log.theta[e][k][s]).collect();
            let window_truth = idx.iter().map(|&k| log.truth[k][s]).sum::<f64>() / idx.len() as f64;
            let mean = values.iter().sum::<f64>() / values.len() as f64;
            let spread = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>()
                / values.len() as f64)
                .sqrt();
            let window_estimate = log.theta[e][last][s];
            let truth = log.truth[end_of_run][s];
            let final_estimate = log.theta[e][end_of_run][s];
            let score = SlotScore {
                truth,
                final_estimate,
                relative_error: (final_estimate - truth).abs() / truth.abs().max(1.0),
                window_truth,
                window_estimate,
                window_relative_error: (window_estimate - window_truth).abs()
                    / window_truth.abs().max(1.0),
                spread,
            };
            err_sum += score.relative_error;
            win_sum += score.window_relative_error;
            spread_sum += spread / window_truth.abs().max(1.0);
            params.insert(Model::PARAM_NAMES[s], score);
            final_lambda[dof_of_slot(s)] = log.lambda[e][last][dof_of_slot(s)];
        }
        let n = params.len().max(1) as f64;
        estimators.insert(
            name,
            EstimatorSummary {
                params,
                mean_relative_error: err_sum / n,
                mean_window_relative_error: win_sum / n,
                mean_relative_spread: spread_sum / n,
                final_lambda,
            },
        );
    }
    Summary {
        scenario: "training",
        setup: scenario.setup(),
        duration_s: duration,
        spread_window_s: SPREAD_WINDOW,
        tracking_rmse_position_m: run.run.metrics.rmse_position_m,
        estimators,
    }
}
