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

use nalgebra::SVector;

use crate::estimation::{Eaob, EstimationError, Identifier};
use crate::model::LeastSquares;
use crate::sqp::{SolveStats, Solver, SqpError};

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
        })
    }

    /// Starts the observer at `x0` with zero disturbance (eq. 17) and the solver from `x0`.
    pub fn initialise(&mut self, x0: &SVector<f64, NX>) -> Result<(), AdaptiveError> {
        self.solver.set_x0(x0)?;
        self.observer.initialise(x0, &SVector::zeros())?;
        self.solver.cold_start();
        self.u_prev = SVector::zeros();
        self.started = false;
        Ok(())
    }

    /// One control period (Algorithm 1, lines 4–13) with the measurement `z` (`None`: none
    /// arrived, the observer only predicts). References and weights are set on
    /// [`AdaptiveMpc::solver_mut`] before the call (in RTI mode, before [`AdaptiveMpc::prepare`]).
    /// In RTI mode the identified slots reach the QP of the next period. A rejected measurement (NaN/inf) changes
    /// nothing; an error raised later in the period (an identifier's or the solver's) leaves the
    /// observer already advanced.
    pub fn step(
        &mut self,
        z: Option<&SVector<f64, NZ>>,
    ) -> Result<AdaptiveStep<NU, NP>, AdaptiveError> {
        // Lines 5–6: observer. The first period only corrects (nothing was applied before).
        if self.started {
            self.observer.step(&self.u_prev, z)?;
        } else if let Some(z) = z {
            self.observer.update(z)?;
        }
        self.started = true;
        let x_hat = self.observer.state();
        let p_obs = self.observer.params();
        // Lines 7–11: identification.
        for id in self.identifiers.iter_mut() {
            id.update::<M, NX, NU, NP>(&x_hat, &self.u_prev, &p_obs)?;
        }
        // Line 12: injection, clamped.
        let mut p = self.prior;
        match self.injection {
            Injection::Identified => {
                for id in &self.identifiers {
                    id.write_into(&mut p);
                }
            }
            Injection::DisturbanceOnly => {
                let w = self.observer.disturbance();
                for (i, &slot) in self.observer.config().disturbance_slots.iter().enumerate() {
                    p[slot] = w[i];
                }
            }
        }
        let mut clamped = [false; NP];
        for i in 0..NP {
            let c = p[i].clamp(self.limits.lower[i], self.limits.upper[i]);
            clamped[i] = c != p[i];
            p[i] = c;
        }
        // Line 13: MPC from the estimate.
        let stats = match self.mode {
            SolveMode::Sqp => {
                self.solver.set_params_all(&p)?;
                self.solver.set_x0(&x_hat)?;
                let s = self.solver.solve();
                self.u_prev = *self.solver.first_control();
                self.solver.shift();
                s
            }
            SolveMode::Rti => {
                // The QP was prepared with the previous period's estimate (as in acados' RTI,
                // the preparation cannot wait for the measurement); the new one goes into the
                // slots for the next preparation.
                let s = self.solver.feedback(&x_hat)?;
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
        })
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
