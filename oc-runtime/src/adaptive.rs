//! The adaptive MPC of the paper's Algorithm 1: every control period
//!
//! ```text
//! measure z → EAOB (eqs. 18–19): x̂, ŵ → per DOF RLS(-VFF) on eq. 21: Θ̂ → clamp → solver
//! parameter slots of every stage (line 12) → SQP or SQP-RTI from x̂ → u
//! ```
//!
//! [`AdaptiveMpc`] owns the observer, one identifier per group and the solver. What is written
//! into the slots is an [`Injection`]: the identified parameters (adaptive MPC), or only the
//! observer's lumped disturbance with the nominal hydrodynamics (the authors' earlier MPC + EAOB,
//! kept as an ablation). Estimates are clamped to physically possible values ([`SlotLimits`]):
//! added mass and damping never of the wrong sign and bounded in magnitude, so that a bad transient
//! cannot make the prediction model unstable; every clamp is reported in [`AdaptiveStep`].
//!
//! # Degraded operation
//!
//! An estimator that fails while running (the observer's prediction diverged, an identifier's
//! RLS reported an error) must not stop the vehicle: [`AdaptiveMpc::step`] then drops the
//! failed part for the rest of the run ([`Degradation`]) and carries on with what is left, in
//! the same period:
//!
//! - an identifier failed ([`Degradation::Identification`]): the identified slots go back to the
//!   prior and the observer's disturbance is written as the force the *prior* misses, i.e. MPC +
//!   EAOB. With an observer whose process model zeroes the group's slots (the paper's rigid-body
//!   observer) `ŵ` holds the whole hydrodynamic force, so the reference slot gets
//!   `ŵ − Σ_{j≠ref} Φ_j p_prior,j` (the group's regression of eq. 21 at the estimate, with the
//!   prior's coefficients: the part of `ŵ` the prior does not already model); with an observer
//!   that keeps the prior, `Φ_j p_obs,j = Φ_j p_prior,j` and this is `ŵ` itself;
//! - the observer failed ([`Degradation::Observer`]): standard MPC, the prior in every slot and
//!   the measurement as the initial state (unmeasured states from the solver's own prediction).
//!
//! **No measurement.** A period without a measurement — none arrived (a dropout), or the
//! observer's gate rejected it — is predicted by the prediction model (the solver's model with
//! the slots of the last period, from the last initial state with the applied control): it
//! predicts better than the observer, whose process model holds `ŵ` constant (with the paper's
//! rigid-body observer, the whole damping at the last sample's velocity). The identifiers wait
//! (the regression would fit a prediction), and after [`AdaptiveMpc::set_reacquire_after`] periods (10) without any
//! sample the observer starts again from the next one.
//!
//! A failed estimator is not trusted again in the run: re-initialising it is a decision for
//! whoever runs the vehicle, not for the control loop. Input the caller should not have passed
//! (a non-finite measurement or control) is not a failure: it is rejected with an error and
//! changes nothing, as before.

use nalgebra::SVector;

use crate::estimation::{Eaob, EstimationError, Identifier};
use crate::integrator::rk4_step;
use crate::model::{Dynamics, LeastSquares};
use crate::sqp::{SolveStats, Solver, SqpError, SqpStatus};

/// What the adaptive controller writes into the solver's parameter slots.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Injection {
    /// The identified Θ of every group (Algorithm 1).
    Identified,
    /// Only the observer's disturbance ŵ into the disturbance slots; the other slots keep the
    /// prior (MPC + EAOB). Give it an observer whose process model keeps the prior's
    /// hydrodynamics (no zeroed slots): then ŵ is what the prior misses; with the slots zeroed,
    /// ŵ holds the whole damping and the prediction would count it twice.
    DisturbanceOnly,
}

/// How the solver is run each period.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolveMode {
    /// Full SQP to tolerance, warm started by `shift`.
    Sqp,
    /// One real-time iteration (feedback now, shift + prepare for the next period).
    Rti,
}

/// The default of [`AdaptiveMpc::set_reacquire_after`]: half a second at 20 Hz.
const REACQUIRE_AFTER: usize = 10;

/// The prediction model's state one period `dt` after the initial state `x` of the last period,
/// with its slots `p` and the control `u` applied in it (RK4 with the model's substeps), or `x`
/// itself if that is not finite: where a controller without a measurement starts from (module
/// docs, "No measurement"). [`AdaptiveMpc`] predicts so, and so does any MPC of a vehicle
/// without an observer.
pub fn predict<M, const NX: usize, const NU: usize, const NP: usize>(
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    p: &SVector<f64, NP>,
    dt: f64,
) -> SVector<f64, NX>
where
    M: Dynamics<NX, NU, NP>,
{
    let next = rk4_step::<M, NX, NU, NP>(x, u, p, dt, M::SUBSTEPS.max(1));
    if next.iter().all(|v| v.is_finite()) {
        next
    } else {
        *x
    }
}

/// Which estimators an [`AdaptiveMpc`] still uses (module docs, "Degraded operation"); ordered
/// from the full controller to standard MPC.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Default)]
pub enum Degradation {
    /// Observer and identifiers: the controller as configured.
    #[default]
    None,
    /// An identifier failed: the observer's disturbance on the prior (MPC + EAOB).
    Identification,
    /// The observer failed: the prior, from the measurement (standard MPC).
    Observer,
}

impl Degradation {
    /// The snake-case name used in reports.
    pub fn name(self) -> &'static str {
        match self {
            Degradation::None => "none",
            Degradation::Identification => "identification",
            Degradation::Observer => "observer",
        }
    }
}

/// Physically possible range of every parameter slot; identified values are clamped into it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlotLimits<const NP: usize> {
    /// Lower limit per slot.
    pub lower: [f64; NP],
    /// Upper limit per slot.
    pub upper: [f64; NP],
}

impl<const NP: usize> SlotLimits<NP> {
    /// Limits from the model's defaults: a slot whose default is negative (Fossen's added-mass and
    /// damping coefficients) stays in `[factor · default, 0]`, a positive one in
    /// `[0, factor · default]`, a zero one (external forces) in `[−zero_limit, zero_limit]`.
    pub fn from_defaults(defaults: &[f64; NP], factor: f64, zero_limit: f64) -> Self {
        let mut lower = [0.0; NP];
        let mut upper = [0.0; NP];
        for i in 0..NP {
            let d = defaults[i];
            (lower[i], upper[i]) = if d < 0.0 {
                (factor * d, 0.0)
            } else if d > 0.0 {
                (0.0, factor * d)
            } else {
                (-zero_limit, zero_limit)
            };
        }
        SlotLimits { lower, upper }
    }
}

/// Errors of the adaptive controller.
#[derive(Debug, thiserror::Error)]
pub enum AdaptiveError {
    /// The observer or an identifier rejected its input.
    #[error("estimation: {0}")]
    Estimation(#[from] EstimationError),
    /// The solver rejected its input.
    #[error("solver: {0}")]
    Solver(#[from] SqpError),
    /// A configuration that cannot work.
    #[error("invalid configuration: {0}")]
    Config(&'static str),
}

/// What one period did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptiveStep<const NU: usize, const NP: usize> {
    /// The control to apply.
    pub u: SVector<f64, NU>,
    /// The parameter vector written into every stage.
    pub params: SVector<f64, NP>,
    /// Which slots were clamped this period.
    pub clamped: [bool; NP],
    /// Solver statistics.
    pub stats: SolveStats,
    /// Which estimators were in use at the end of the period.
    pub degradation: Degradation,
}

/// Adaptive MPC for model `M`: observer with `NW` disturbance states (`NA = NX + NW`) measuring
/// `NZ` states, `NW` identification groups of `K` slots each, and an SQP solver.
pub struct AdaptiveMpc<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NYN: usize,
    const NW: usize,
    const NA: usize,
    const NZ: usize,
    const K: usize,
> where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    observer: Eaob<M, NX, NU, NP, NW, NA, NZ>,
    identifiers: [Identifier<K>; NW],
    solver: Solver<M, NX, NU, NP, NY, NYN>,
    prior: SVector<f64, NP>,
    limits: SlotLimits<NP>,
    injection: Injection,
    mode: SolveMode,
    u_prev: SVector<f64, NU>,
    started: bool,
    /// The initial state and the slots of the last period (the prediction without a
    /// measurement starts from them).
    x_last: SVector<f64, NX>,
    p_last: SVector<f64, NP>,
    degradation: Degradation,
    /// The error that caused the last degradation.
    failure: Option<EstimationError>,
    /// Fault injection: the estimator that fails at the next step.
    forced: Degradation,
    /// Fault injection: the next step runs no solve (a time budget of zero).
    skip_solve: bool,
    /// Periods in a row without a measurement.
    unmeasured: usize,
    /// Periods without a measurement after which the observer starts again.
    reacquire_after: usize,
    /// The observer's rejection count at the last step.
    rejections_seen: usize,
}

impl<
        M,
        const NX: usize,
        const NU: usize,
        const NP: usize,
        const NY: usize,
        const NYN: usize,
        const NW: usize,
        const NA: usize,
        const NZ: usize,
        const K: usize,
    > AdaptiveMpc<M, NX, NU, NP, NY, NYN, NW, NA, NZ, K>
where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    /// Puts the parts together. `prior` is the parameter vector of the prediction model before
    /// anything is identified (the slots no group identifies keep it throughout).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        observer: Eaob<M, NX, NU, NP, NW, NA, NZ>,
        identifiers: [Identifier<K>; NW],
        solver: Solver<M, NX, NU, NP, NY, NYN>,
        prior: SVector<f64, NP>,
        limits: SlotLimits<NP>,
        injection: Injection,
        mode: SolveMode,
    ) -> Result<Self, AdaptiveError> {
        if prior.iter().any(|v| !v.is_finite()) {
            return Err(AdaptiveError::Config("the prior parameters must be finite"));
        }
        if (0..NP).any(|i| !(limits.lower[i] <= limits.upper[i])) {
            return Err(AdaptiveError::Config("slot limits need lower <= upper"));
        }
        Ok(AdaptiveMpc {
            observer,
            identifiers,
            solver,
            prior,
            limits,
            injection,
            mode,
            u_prev: SVector::zeros(),
            started: false,
            x_last: SVector::zeros(),
            p_last: prior,
            degradation: Degradation::None,
            failure: None,
            forced: Degradation::None,
            skip_solve: false,
            unmeasured: 0,
            reacquire_after: REACQUIRE_AFTER,
            rejections_seen: 0,
        })
    }

    /// Starts the observer at `x0` with zero disturbance (eq. 17) and the solver from `x0`.
    pub fn initialise(&mut self, x0: &SVector<f64, NX>) -> Result<(), AdaptiveError> {
        self.solver.set_x0(x0)?;
        self.observer.initialise(x0, &SVector::zeros())?;
        self.solver.cold_start();
        self.u_prev = SVector::zeros();
        self.x_last = *x0;
        self.started = false;
        Ok(())
    }

    /// One control period (Algorithm 1, lines 4–13) with the measurement `z` (`None`: none
    /// arrived: the observer only predicts, the identifiers wait, and the MPC starts from its own
    /// prediction, as after a measurement the observer's gate rejected; after [`AdaptiveMpc::set_reacquire_after`] such periods the observer starts again from the
    /// next measurement). References and weights are set on
    /// [`AdaptiveMpc::solver_mut`] before the call (in RTI mode, before [`AdaptiveMpc::prepare`]).
    /// In RTI mode the identified slots reach the QP of the next period. A rejected measurement
    /// (NaN/inf) changes nothing; a failure of the observer or an identifier degrades the
    /// controller (module docs) and the period goes on without it; an error of the solver
    /// leaves the observer and the identifiers already advanced.
    pub fn step(
        &mut self,
        z: Option<&SVector<f64, NZ>>,
    ) -> Result<AdaptiveStep<NU, NP>, AdaptiveError> {
        // Lines 5–6: observer. The first period only corrects (nothing was applied before).
        let reacquire = self.started && self.unmeasured >= self.reacquire_after;
        self.unmeasured = if z.is_some() {
            0
        } else {
            self.unmeasured.saturating_add(1)
        };
        if self.degradation < Degradation::Observer {
            let r = if self.forced == Degradation::Observer {
                Err(EstimationError::Diverged)
            } else if let (true, Some(z)) = (reacquire, z) {
                // Back from a dropout: the observer's own prediction (the rigid body with ŵ
                // held) has drifted further than its covariance says, and its gate would reject
                // the returning measurements. It starts again (eq. 17) from the prediction model's
                // state with the measured components and its last disturbance, then takes the
                // sample.
                match z.iter().all(|v| v.is_finite()) {
                    false => Err(EstimationError::NonFinite {
                        what: "measurement",
                        index: z.iter().position(|v| !v.is_finite()).unwrap_or(0),
                    }),
                    true => {
                        let x0 = self.measured_state(Some(z));
                        let w0 = self.observer.disturbance();
                        self.observer
                            .initialise(&x0, &w0)
                            .and_then(|()| self.observer.update(z))
                    }
                }
            } else if self.started {
                self.observer.step(&self.u_prev, z)
            } else if let Some(z) = z {
                self.observer.update(z)
            } else {
                Ok(())
            };
            match r {
                Ok(()) => {}
                // Bad input, not a failure: rejected, nothing changed.
                Err(e @ EstimationError::NonFinite { .. }) => return Err(e.into()),
                Err(e) => self.degrade(Degradation::Observer, e),
            }
        }
        self.started = true;
        let rejected = self.observer.stats().rejected;
        let rejected_now = rejected > self.rejections_seen;
        self.rejections_seen = rejected;
        let p_obs = self.observer.params();
        // Without a measurement — none arrived, or the gate rejected it — the prediction model
        // (the solver's, with the slots written last period) predicts better than the observer,
        // whose process model holds ŵ — with the paper's rigid-body observer the whole damping
        // at the last sample's velocity — constant.
        let measured = z.is_some() && !rejected_now;
        let x_hat = if self.degradation >= Degradation::Observer {
            self.measured_state(z)
        } else if measured {
            self.observer.state()
        } else {
            self.measured_state(None)
        };
        self.x_last = x_hat;
        // Lines 7–11: identification, only on an accepted measurement: without one the
        // regression would fit a prediction.
        if self.degradation < Degradation::Identification && measured {
            for id in self.identifiers.iter_mut() {
                let r = if self.forced == Degradation::Identification {
                    Err(EstimationError::Diverged)
                } else {
                    id.update::<M, NX, NU, NP>(&x_hat, &self.u_prev, &p_obs)
                        .map(|_| ())
                };
                if let Err(e) = r {
                    self.degrade(Degradation::Identification, e);
                    break;
                }
            }
        } else {
            // The regression's previous sample (its midpoint, the filtered difference) is from
            // before the pause: forget it, so that the next update starts afresh.
            self.identifiers.iter_mut().for_each(Identifier::restart);
        }
        self.forced = Degradation::None;
        // Line 12: injection, clamped.
        let mut p = self.prior;
        match (self.degradation, self.injection) {
            (Degradation::None, Injection::Identified) => {
                for id in &self.identifiers {
                    id.write_into(&mut p);
                }
            }
            (Degradation::Observer, _) => {}
            (_, Injection::DisturbanceOnly) => {
                let w = self.observer.disturbance();
                for (i, &slot) in self.observer.config().disturbance_slots.iter().enumerate() {
                    p[slot] = w[i];
                }
            }
            (Degradation::Identification, Injection::Identified) => {
                for id in &self.identifiers {
                    let g = id.group();
                    let reference = g.slots[g.reference];
                    // The regression fails only where ∂f/∂p_ref vanishes: then the prior alone.
                    if let Ok((phi, y)) =
                        g.regression::<M, NX, NU, NP>(&x_hat, &self.u_prev, &p_obs)
                    {
                        let mut d = y;
                        for (j, &s) in g.slots.iter().enumerate() {
                            if j != g.reference {
                                d -= phi[j] * self.prior[s];
                            }
                        }
                        p[reference] = d;
                    }
                }
            }
        }
        let mut clamped = [false; NP];
        for i in 0..NP {
            let c = p[i].clamp(self.limits.lower[i], self.limits.upper[i]);
            clamped[i] = c != p[i];
            p[i] = c;
        }
        self.p_last = p;
        // Line 13: MPC from the estimate.
        let skip = core::mem::take(&mut self.skip_solve);
        let stats = match self.mode {
            SolveMode::Sqp => {
                self.solver.set_params_all(&p)?;
                self.solver.set_x0(&x_hat)?;
                let s = if skip {
                    Self::no_time()
                } else {
                    self.solver.solve()
                };
                self.u_prev = *self.solver.first_control();
                self.solver.shift();
                s
            }
            SolveMode::Rti => {
                // The QP was prepared with the previous period's estimate (as in acados' RTI,
                // the preparation cannot wait for the measurement); the new one goes into the
                // slots for the next preparation.
                let s = if skip {
                    Self::no_time()
                } else {
                    self.solver.feedback(&x_hat)?
                };
                self.u_prev = *self.solver.first_control();
                self.solver.shift();
                self.solver.set_params_all(&p)?;
                s
            }
        };
        Ok(AdaptiveStep {
            u: self.u_prev,
            params: p,
            clamped,
            stats,
            degradation: self.degradation,
        })
    }

    /// The statistics of a solve that was not run because its time budget was gone.
    fn no_time() -> SolveStats {
        SolveStats {
            status: SqpStatus::TimeLimit,
            ..SolveStats::default()
        }
    }

    /// The initial state without an observer's estimate: the measured components of `z`, the
    /// others (all of them without a measurement) predicted by the prediction model from the
    /// last period's initial state, with its slots and the applied control.
    fn measured_state(&self, z: Option<&SVector<f64, NZ>>) -> SVector<f64, NX> {
        let mut x =
            predict::<M, NX, NU, NP>(&self.x_last, &self.u_prev, &self.p_last, self.solver.dt());
        if let Some(z) = z {
            for (i, &s) in self.observer.config().measured.iter().enumerate() {
                x[s] = z[i];
            }
        }
        x
    }

    fn degrade(&mut self, to: Degradation, e: EstimationError) {
        if to > self.degradation {
            self.degradation = to;
            self.failure = Some(e);
        }
    }

    /// How the solver is run each period.
    pub fn mode(&self) -> SolveMode {
        self.mode
    }

    /// Which estimators are still in use (module docs, "Degraded operation").
    pub fn degradation(&self) -> Degradation {
        self.degradation
    }

    /// After `periods` periods in a row without a measurement the observer starts again from the
    /// next one (its prediction has drifted; default 10, half a second at 20 Hz). At least 1.
    pub fn set_reacquire_after(&mut self, periods: usize) -> Result<(), AdaptiveError> {
        if periods == 0 {
            return Err(AdaptiveError::Config("reacquire_after must be at least 1"));
        }
        self.reacquire_after = periods;
        Ok(())
    }

    /// The estimator's error that caused the current degradation.
    pub fn failure(&self) -> Option<&EstimationError> {
        self.failure.as_ref()
    }

    /// Fault injection, for tests of the degraded paths: at the next [`AdaptiveMpc::step`] the
    /// observer (`Degradation::Observer`) or the first identifier
    /// (`Degradation::Identification`) fails with [`EstimationError::Diverged`] instead of
    /// running. `Degradation::None` injects nothing. With the feature `fault-injection`.
    #[cfg(feature = "fault-injection")]
    pub fn fail_estimator_once(&mut self, which: Degradation) {
        self.forced = which;
    }

    /// Fault injection, for tests of a controller's fallback: the next [`AdaptiveMpc::step`]
    /// runs no solve, as if its time budget had been zero: the status is
    /// [`SqpStatus::TimeLimit`] and the iterate is the previous plan, shifted as usual. With the
    /// feature `fault-injection`.
    #[cfg(feature = "fault-injection")]
    pub fn skip_next_solve(&mut self) {
        self.skip_solve = true;
    }

    /// RTI preparation for the next period (linearisation and QP at the shifted guess, with the
    /// slots of the last [`AdaptiveMpc::step`]). Set the next period's references on
    /// [`AdaptiveMpc::solver_mut`] first. Optional: `step` prepares on demand; a no-op in
    /// [`SolveMode::Sqp`].
    pub fn prepare(&mut self) {
        if self.mode == SolveMode::Rti {
            self.solver.prepare();
        }
    }

    /// Tells the observer which control was actually applied in the period of the last
    /// [`AdaptiveMpc::step`] (e.g. after thruster saturation); by default it assumes the
    /// solver's first control. A non-finite `u` is rejected and changes nothing.
    pub fn set_applied(&mut self, u: &SVector<f64, NU>) -> Result<(), AdaptiveError> {
        if u.iter().any(|v| !v.is_finite()) {
            return Err(AdaptiveError::Config("the applied control must be finite"));
        }
        self.u_prev = *u;
        Ok(())
    }

    /// The solver (for references, weights, bounds).
    pub fn solver_mut(&mut self) -> &mut Solver<M, NX, NU, NP, NY, NYN> {
        &mut self.solver
    }

    /// The solver.
    pub fn solver(&self) -> &Solver<M, NX, NU, NP, NY, NYN> {
        &self.solver
    }

    /// The observer.
    pub fn observer(&self) -> &Eaob<M, NX, NU, NP, NW, NA, NZ> {
        &self.observer
    }

    /// The identifiers, one per group.
    pub fn identifiers(&self) -> &[Identifier<K>; NW] {
        &self.identifiers
    }
}
