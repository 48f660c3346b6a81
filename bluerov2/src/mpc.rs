//! The BlueROV2's MPC as a controller of the closed loop: a solver of the controller model
//! ([`crate::bluerov2::Solver`], standard MPC) or an adaptive MPC of it ([`Ampc`], the paper's
//! Algorithm 1), run once per control period behind the [`Controller`] interface, with what keeps
//! it going when a part of it fails:
//!
//! - **The first period** runs a full SQP from the first measurement (every controller starts
//!   from a converged plan); after that either one real-time iteration per period (feedback,
//!   shift, the next period's references and slots, prepare) or a full SQP warm started by the
//!   shift ([`SolveMode`]).
//! - **A failed solve** (a status that is not usable, a non-finite control, or an error of a
//!   solver call) does not end the run: the controller applies the shifted previous plan, then
//!   the safe input ([`crate::fallback`]), and counts it ([`FallbackStats`]).
//! - **The cold restart.** After a failed solve the solver's guess may be what made it fail (a
//!   plan from an absurd sample, with velocities whose damping overflows): the next period starts
//!   its solver from a cold start at the current state — in RTI one iteration from there, as
//!   cheap as any other period (a full SQP each time would take seconds per period when the
//!   solves keep failing, e.g. under a force the thrusters cannot hold). The adaptive MPC starts
//!   from its observer's estimate of the last period while it has an observer.
//! - **Without a measurement** (a dropout) the standard MPC starts from its own prediction
//!   ([`oc_runtime::adaptive::predict`]: its model with the slots of the last period, from the
//!   last initial state with the delivered wrench), not from the held, outdated sample; the
//!   adaptive MPC predicts the same way inside [`AdaptiveMpc::step`].
//! - **A failed estimator** degrades the adaptive MPC to what is left (`oc_runtime::adaptive`,
//!   "Degraded operation"), recorded with its time ([`DegradationEvent`]).
//!
//! Stage `k`'s reference is the trajectory's state at `t + k dt` (pose and velocity
//! feed-forward) and zero wrench; the cost, the bounds and the slots are the solver's, set before
//! it is handed over. The observer and the regressions see the mean wrench the thrusters deliver
//! over the period, not the command ([`DeliveredWrench`]). A period allocates nothing (an error's
//! message aside).
//!
//! ```no_run
//! use oc_bluerov2::bluerov2::Solver;
//! use oc_bluerov2::mpc::{MpcController, PeriodOptions};
//! use oc_bluerov2::{Controller, Lemniscate, Trajectory};
//! use oc_runtime::adaptive::SolveMode;
//! use oc_runtime::sqp::SolverConfig;
//!
//! let solver = Solver::new(SolverConfig::new(20, 0.05)).unwrap();
//! // … weights and bounds: solver.set_weight_all(…), …
//! let mut mpc = MpcController::standard("mpc", solver, SolveMode::Rti);
//! let reference = Lemniscate::default();
//! let x = reference.initial_state(); // the measured state
//! let period = mpc.period(0.0, Some(&x), &x, &reference, PeriodOptions::default());
//! let wrench = period.output.wrench; // to the allocator; then report what it commanded:
//! mpc.applied(&wrench);
//! ```

use std::time::Instant;

use nalgebra::SVector;
pub use oc_runtime::adaptive::SolveMode;
use oc_runtime::adaptive::{predict, AdaptiveError, AdaptiveMpc, AdaptiveStep, Degradation};
use oc_runtime::estimation::Eaob;
use oc_runtime::sqp::{SolveStats, SqpStatus};
use serde::Serialize;

use crate::bluerov2::{Model, Solver, NP, NU, NX, NY, NYN};
use crate::fallback::{Fallback, FallbackStats};
use crate::{ControlOutput, Controller, SimError, ThrusterConfig, Trajectory};

/// The adaptive MPC of the BlueROV2: observer on `[x; w]` (4 disturbance states, all 12 states
/// measured), four groups of four slots ([`crate::identification_groups`]).
pub type Ampc = AdaptiveMpc<Model, NX, NU, NP, NY, NYN, 4, 16, NX, 4>;
/// The observer of [`Ampc`].
pub type Observer = Eaob<Model, NX, NU, NP, 4, 16, NX>;

/// What the thrusters deliver, as the estimators see it: the thrusters follow their commands
/// with a first-order lag `T` (the T200's 0.2 s, a data-sheet value every user knows), which
/// acts on the wrench as on each thrust because `τ = B t` is linear. Over one period with the
/// command `c` held, the delivered wrench is `c + (τ₀ − c) e^{−s/T}`; its mean,
/// `c + (τ₀ − c) (T/dt)(1 − e^{−dt/T})`, is the input the observer and the regressions use —
/// the command itself would put the lag into the disturbance, correlated with the acceleration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeliveredWrench {
    decay: f64,
    mean_factor: f64,
    tau: [f64; 4],
}

impl DeliveredWrench {
    /// For lag `time_constant` (s; 0: none) and period `dt` (s), thrusters at rest.
    pub fn new(time_constant: f64, dt: f64) -> Self {
        let (decay, mean_factor) = if time_constant > 0.0 {
            let d = (-dt / time_constant).exp();
            (d, time_constant / dt * (1.0 - d))
        } else {
            (0.0, 0.0)
        };
        Self {
            decay,
            mean_factor,
            tau: [0.0; 4],
        }
    }

    /// The mean wrench over the period that starts now with command `cmd`; advances the lag.
    pub fn apply(&mut self, cmd: &[f64; 4]) -> [f64; 4] {
        let mean = core::array::from_fn(|i| cmd[i] + (self.tau[i] - cmd[i]) * self.mean_factor);
        self.tau = core::array::from_fn(|i| cmd[i] + (self.tau[i] - cmd[i]) * self.decay);
        mean
    }
}

/// An estimator's failure that degraded a controller (`oc_runtime::adaptive::Degradation`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DegradationEvent {
    /// What the controller runs without from then on (`identification`: MPC + EAOB;
    /// `observer`: standard MPC; `training`: the trained identifiers, at `t = 0`, after a failed
    /// training run).
    pub lost: &'static str,
    /// When (s).
    pub t: f64,
    /// The estimator's error.
    pub error: String,
}

/// What a period runs with besides the measurement; the default is nothing.
#[derive(Clone, Copy, Default)]
pub struct PeriodOptions<'a> {
    /// The solve gets no time (a stalled computer): its status is `SqpStatus::TimeLimit`, the
    /// plan is the previous one shifted, and the fallback runs.
    pub skip_solve: bool,
    /// Slots the standard MPC solves with, known from outside (the plant's truth for an oracle,
    /// a current meter): the slots of every stage for the period at time `t` (s). Written at the
    /// period's time before the first period's solve and before every full SQP, and in RTI at
    /// the next period's time before the preparation. The adaptive MPC ignores them (it
    /// identifies its slots).
    pub known_slots: Option<&'a dyn Fn(f64) -> SVector<f64, NP>>,
}

/// What one period did.
#[derive(Debug, Clone)]
pub struct MpcPeriod {
    /// The wrench to command (the solve's first control, or the fallback's) and the period's
    /// time.
    pub output: ControlOutput,
    /// The solve's statistics, or the error of a call of the period (it then fell back).
    pub solve: Result<SolveStats, SimError>,
    /// The adaptive MPC's step (the slots written, the clamps, the degradation) when every call
    /// of the period succeeded.
    pub adaptive: Option<AdaptiveStep<NU, NP>>,
}

/// A period's solve: its statistics, its first control if usable, the adaptive MPC's step.
type Solved = (SolveStats, Option<[f64; 4]>, Option<AdaptiveStep<NU, NP>>);

enum Engine {
    Standard(Box<Solver>),
    Adaptive(Box<Ampc>),
}

/// A standard or adaptive MPC of the BlueROV2 in the closed loop (module docs).
pub struct MpcController {
    name: String,
    mode: SolveMode,
    engine: Engine,
    started: bool,
    delivered: DeliveredWrench,
    y_ref: SVector<f64, NY>,
    fallback: Fallback<NU>,
    degradation: Degradation,
    degradations: Vec<DegradationEvent>,
    /// The last period's solve failed: start this one from scratch (module docs).
    restart: bool,
    /// The initial state of the last period and the wrench delivered in it (the standard
    /// MPC's prediction without a measurement starts from them).
    x_last: SVector<f64, NX>,
    u_applied: SVector<f64, NU>,
}

impl MpcController {
    /// Standard MPC: `solver` (its cost, bounds and slots set) run in `mode`; `name` is the
    /// controller's in errors and logs.
    pub fn standard(name: impl Into<String>, solver: Solver, mode: SolveMode) -> Self {
        let (n, dt) = (solver.horizon(), solver.dt());
        Self::with_engine(name.into(), Engine::Standard(Box::new(solver)), mode, n, dt)
    }

    /// Adaptive MPC: `ampc` (its solver's cost and bounds set) run in its own mode.
    pub fn adaptive(name: impl Into<String>, ampc: Ampc) -> Self {
        let (n, dt, mode) = (ampc.solver().horizon(), ampc.solver().dt(), ampc.mode());
        Self::with_engine(name.into(), Engine::Adaptive(Box::new(ampc)), mode, n, dt)
    }

    fn with_engine(name: String, engine: Engine, mode: SolveMode, horizon: usize, dt: f64) -> Self {
        Self {
            name,
            mode,
            engine,
            started: false,
            delivered: DeliveredWrench::new(ThrusterConfig::bluerov2().time_constant, dt),
            y_ref: SVector::zeros(),
            fallback: Fallback::new(horizon),
            degradation: Degradation::None,
            degradations: Vec::with_capacity(2),
            restart: false,
            x_last: SVector::zeros(),
            u_applied: SVector::zeros(),
        }
    }

    /// Thrusters with the lag `time_constant` (s; 0: none) instead of the T200's
    /// ([`ThrusterConfig::bluerov2`]), for [`DeliveredWrench`].
    pub fn with_thruster_lag(mut self, time_constant: f64) -> Self {
        self.delivered = DeliveredWrench::new(time_constant, self.solver().dt());
        self
    }

    /// How the solver is run each period.
    pub fn mode(&self) -> SolveMode {
        self.mode
    }

    /// The solver (of the adaptive MPC: its solver); its controls are the plan, shifted to the
    /// next period.
    pub fn solver(&self) -> &Solver {
        match &self.engine {
            Engine::Standard(s) => s,
            Engine::Adaptive(a) => a.solver(),
        }
    }

    /// The solver, to change the problem between periods (weights, bounds; the references are
    /// the trajectory's).
    pub fn solver_mut(&mut self) -> &mut Solver {
        match &mut self.engine {
            Engine::Standard(s) => s,
            Engine::Adaptive(a) => a.solver_mut(),
        }
    }

    /// The adaptive MPC, if this is one.
    pub fn adaptive_mpc(&self) -> Option<&Ampc> {
        match &self.engine {
            Engine::Standard(_) => None,
            Engine::Adaptive(a) => Some(a),
        }
    }

    /// The adaptive MPC, if this is one (e.g. for its fault injection).
    pub fn adaptive_mpc_mut(&mut self) -> Option<&mut Ampc> {
        match &mut self.engine {
            Engine::Standard(_) => None,
            Engine::Adaptive(a) => Some(a),
        }
    }

    /// The fallbacks so far.
    pub fn fallbacks(&self) -> &FallbackStats {
        self.fallback.stats()
    }

    /// The degradations so far.
    pub fn degradations(&self) -> &[DegradationEvent] {
        &self.degradations
    }

    /// Records that the controller starts without what a run before the task would have given
    /// it (`lost`: `training`, the identifiers a failed training run did not deliver, so they
    /// start untrained), and why, as a degradation at `t = 0`.
    pub fn note_start_without(&mut self, lost: &'static str, error: String) {
        self.degradations.push(DegradationEvent {
            lost,
            t: 0.0,
            error,
        });
    }

    /// The degradations so far, handed over (none are left).
    pub fn take_degradations(&mut self) -> Vec<DegradationEvent> {
        std::mem::take(&mut self.degradations)
    }

    /// One period starting at `t`: the solve (or the fallback) from the measurement `z`, or with
    /// none (a dropout) from the prediction; `x_held` is the last sample delivered (the first
    /// period's initial state without a measurement; the adaptive MPC's initial state after its
    /// observer failed). Never an error: a failed call falls back, and the next period starts
    /// from a cold start (module docs).
    pub fn period(
        &mut self,
        t: f64,
        z: Option<&[f64; 12]>,
        x_held: &[f64; 12],
        reference: &dyn Trajectory,
        options: PeriodOptions<'_>,
    ) -> MpcPeriod {
        let start = Instant::now();
        let solved = self.solve(t, z, x_held, reference, options);
        self.started = true;
        self.restart = !matches!(solved, Ok((_, Some(_), _)));
        let u = solved.as_ref().ok().and_then(|(_, u, _)| *u);
        let wrench = match u {
            Some(u) => u,
            None => self.fallback.fall_back(),
        };
        let (solve, adaptive) = match solved {
            Ok((stats, _, step)) => (Ok(stats), step),
            Err(e) => (Err(e), None),
        };
        MpcPeriod {
            output: ControlOutput {
                wrench,
                solve_ms: Some(start.elapsed().as_secs_f64() * 1e3),
                solver_failed: u.is_none(),
            },
            solve,
            adaptive,
        }
    }

    fn set_references(
        name: &str,
        solver: &mut Solver,
        y_ref: &mut SVector<f64, NY>,
        t: f64,
        reference: &dyn Trajectory,
    ) -> Result<(), SimError> {
        let n = solver.horizon();
        let dt = solver.dt();
        for k in 0..=n {
            let x = reference.sample(t + k as f64 * dt).state();
            y_ref.fixed_rows_mut::<12>(0).copy_from_slice(&x);
            let r = if k < n {
                solver.set_reference(k, y_ref)
            } else {
                solver.set_terminal_reference(&y_ref.fixed_rows::<12>(0).into_owned())
            };
            r.map_err(|e| runtime_error(name, t, e))?;
        }
        Ok(())
    }

    /// The solve of one period: its statistics, its first control if it is usable (a usable
    /// status and a finite control), and the adaptive MPC's step; the plan of a usable solve
    /// is kept for the fallback.
    fn solve(
        &mut self,
        t: f64,
        z: Option<&[f64; 12]>,
        x_held: &[f64; 12],
        reference: &dyn Trajectory,
        options: PeriodOptions<'_>,
    ) -> Result<Solved, SimError> {
        let skip = options.skip_solve;
        // After a failed solve the next one starts from a cold start (module docs).
        let restart = self.restart && !skip && self.started;
        let first = !self.started;
        let rti = self.mode == SolveMode::Rti;
        let mut y_ref = self.y_ref;
        let name = self.name.as_str();
        // Failures from here on happen while running: reported with the time and the
        // controller, not as configuration.
        let fail = |e: &dyn std::fmt::Display| runtime_error(name, t, e);
        let (stats, usable, step) = match &mut self.engine {
            Engine::Standard(s) => {
                let dt = s.dt();
                // Without a measurement the MPC starts from its own prediction (module docs),
                // not from the held, outdated sample.
                let x = match z {
                    Some(z) => SVector::<f64, NX>::from_column_slice(z),
                    None if self.started => predict::<Model, NX, NU, NP>(
                        &self.x_last,
                        &self.u_applied,
                        s.ocp().params(0),
                        dt,
                    ),
                    None => SVector::<f64, NX>::from_column_slice(x_held),
                };
                self.x_last = x;
                // Known slots: those of now before a solve from scratch; in RTI, those of the
                // next period go into the preparation below.
                if first || !rti {
                    if let Some(slots) = options.known_slots {
                        s.set_params_all(&slots(t)).map_err(|e| fail(&e))?;
                    }
                    Self::set_references(name, s, &mut y_ref, t, reference)?;
                }
                if restart {
                    s.set_x0(&x).map_err(|e| fail(&e))?;
                    s.cold_start();
                }
                let stats = if skip {
                    let mut st = *s.stats();
                    st.status = SqpStatus::TimeLimit;
                    st
                } else if first || !rti {
                    s.set_x0(&x).map_err(|e| fail(&e))?;
                    s.solve()
                } else {
                    s.feedback(&x).map_err(|e| fail(&e))?
                };
                let usable = usable(&stats, s.first_control());
                if usable.is_some() {
                    self.fallback.accept(&s.controls()[1..]);
                }
                s.shift();
                if rti {
                    if let Some(slots) = options.known_slots {
                        s.set_params_all(&slots(t + dt)).map_err(|e| fail(&e))?;
                    }
                    Self::set_references(name, s, &mut y_ref, t + dt, reference)?;
                    s.prepare();
                }
                (stats, usable, None)
            }
            Engine::Adaptive(a) => {
                let x = SVector::<f64, NX>::from_column_slice(x_held);
                if first || !rti {
                    Self::set_references(name, a.solver_mut(), &mut y_ref, t, reference)?;
                }
                if restart {
                    // From the estimate of the last period (the measurement may be absurd).
                    let seed = if a.degradation() < Degradation::Observer {
                        a.observer().state()
                    } else {
                        x
                    };
                    let s = a.solver_mut();
                    s.set_x0(&seed).map_err(|e| fail(&e))?;
                    s.cold_start();
                } else if first {
                    // A converged plan to start from, as for the standard MPC.
                    a.initialise(&x).map_err(|e| fail(&e))?;
                    a.solver_mut().solve();
                }
                if skip {
                    a.skip_next_solve();
                }
                let zv = z.map(|z| SVector::<f64, NX>::from_column_slice(z));
                let step = match a.step(zv.as_ref()) {
                    // A non-finite sample is rejected unchanged: the period goes on as a
                    // dropout (prediction only).
                    Err(AdaptiveError::Estimation(_)) => a.step(None),
                    r => r,
                }
                .map_err(|e| fail(&e))?;
                if step.degradation > self.degradation {
                    self.degradation = step.degradation;
                    self.degradations.push(DegradationEvent {
                        lost: step.degradation.name(),
                        t,
                        error: a.failure().map(|e| e.to_string()).unwrap_or_default(),
                    });
                }
                let usable = usable(&step.stats, &step.u);
                if usable.is_some() {
                    // The step has shifted the solver: its stages are the coming periods'.
                    let n = a.solver().horizon();
                    self.fallback.accept(&a.solver().controls()[..n - 1]);
                }
                if rti {
                    let dt = a.solver().dt();
                    Self::set_references(name, a.solver_mut(), &mut y_ref, t + dt, reference)?;
                    a.prepare();
                }
                (step.stats, usable, Some(step))
            }
        };
        self.y_ref = y_ref;
        Ok((stats, usable, step))
    }
}

/// A failure of controller `name` at time `t` of a run (a solver's or an estimator's error):
/// [`SimError::Controller`], never a configuration error.
fn runtime_error(name: &str, t: f64, e: impl std::fmt::Display) -> SimError {
    SimError::Controller {
        name: name.to_string(),
        t,
        message: e.to_string(),
    }
}

/// The first control of a solve if the solve can be used: a usable status and finite numbers.
fn usable(stats: &SolveStats, u: &SVector<f64, NU>) -> Option<[f64; 4]> {
    (stats.status.is_usable() && u.iter().all(|v| v.is_finite())).then(|| [u[0], u[1], u[2], u[3]])
}

impl Controller for MpcController {
    fn name(&self) -> &str {
        &self.name
    }

    fn control(
        &mut self,
        t: f64,
        x_meas: &[f64; 12],
        reference: &dyn Trajectory,
    ) -> Result<ControlOutput, SimError> {
        let period = self.period(t, Some(x_meas), x_meas, reference, PeriodOptions::default());
        Ok(period.output)
    }

    /// No new measurement: the MPC starts from its prediction (module docs).
    fn control_without_measurement(
        &mut self,
        t: f64,
        x_held: &[f64; 12],
        reference: &dyn Trajectory,
    ) -> Result<ControlOutput, SimError> {
        let period = self.period(t, None, x_held, reference, PeriodOptions::default());
        Ok(period.output)
    }

    /// The mean wrench the thrusters deliver over the period ([`DeliveredWrench`]) is what the
    /// prediction without a measurement and the adaptive MPC's observer take as applied.
    fn applied(&mut self, wrench: &[f64; 4]) {
        let mean = SVector::from_column_slice(&self.delivered.apply(wrench));
        self.u_applied = mean;
        if let Engine::Adaptive(a) = &mut self.engine {
            // The allocator's wrench is finite (it checked the command).
            let _ = a.set_applied(&mean);
        }
    }
}
