//! The simulated vehicle: a 6-DOF plant model integrated by RK4 at a fine internal step, driven
//! by the thrusters and disturbed by the environment.
//!
//! The plant model is any `M: Dynamics<12, 6, 9>` with this contract (that of
//! `crate::bluerov2_plant`): states `[x, y, z, phi, theta, psi, u, v, w, p, q, r]` (NED /
//! FRD), controls the body wrench `[X, Y, Z, K, M, N]`, parameter slots the external body wrench
//! (6) followed by the body-frame current velocity (3).
//!
//! One [`Plant::step`] advances one control period (default 0.05 s, 20 Hz) with the thrust
//! commands held, in internal steps of `inner_dt` (default 1 ms): per internal step the thrusters'
//! lag advances exactly, then one RK4 step of the model is taken with the thrusters' wrench and
//! the disturbance slots held over it (evaluated at the start of the step), then the current
//! advances. Faults ([`super::faults`]): a failed thruster is stuck at zero from its time on; a
//! payload adds its wrench to the external-wrench slots. A fine internal step means the discretisation error does not help the controllers,
//! whose models use the 0.05 s interval.

use std::marker::PhantomData;

use oc_runtime::integrator::rk4;
use oc_runtime::model::Dynamics;

use super::disturbance::{Disturbance, DisturbanceConfig};
use super::faults::{Payload, ThrusterFailure};
use super::thrusters::{ThrusterConfig, Thrusters};
use super::{check_finite, SimError, N_THRUSTERS};

/// States of a plant model.
pub const PLANT_NX: usize = 12;
/// Controls of a plant model (the body wrench).
pub const PLANT_NU: usize = 6;
/// Parameter slots of a plant model (external wrench and body current).
pub const PLANT_NP: usize = 9;

/// Integration settings of the plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantConfig {
    /// Control period: the duration of one [`Plant::step`] (s).
    pub control_dt: f64,
    /// Internal RK4 step (s); `control_dt / inner_dt` is rounded to a whole number of steps.
    pub inner_dt: f64,
    /// The thrusters.
    pub thrusters: ThrusterConfig,
    /// The disturbances.
    pub disturbance: DisturbanceConfig,
    /// A thruster that fails during the run.
    pub thruster_failure: Option<ThrusterFailure>,
    /// A payload picked up during the run.
    pub payload: Option<Payload>,
}

impl Default for PlantConfig {
    fn default() -> Self {
        Self {
            control_dt: 0.05,
            inner_dt: 0.001,
            thrusters: ThrusterConfig::bluerov2(),
            disturbance: DisturbanceConfig::none(),
            thruster_failure: None,
            payload: None,
        }
    }
}

impl PlantConfig {
    /// Number of internal steps per control period.
    pub fn substeps(&self) -> usize {
        ((self.control_dt / self.inner_dt).round() as usize).max(1)
    }

    /// Checks the configuration.
    pub fn validate(&self) -> Result<(), SimError> {
        if !(self.control_dt.is_finite() && self.control_dt > 0.0) {
            return Err(SimError::Config("control_dt must be positive".into()));
        }
        if !(self.inner_dt.is_finite() && self.inner_dt > 0.0 && self.inner_dt <= self.control_dt) {
            return Err(SimError::Config(
                "inner_dt must be positive and at most control_dt".into(),
            ));
        }
        self.thrusters.validate()?;
        if let Some(f) = &self.thruster_failure {
            f.validate()?;
        }
        if let Some(p) = &self.payload {
            p.validate()?;
        }
        self.disturbance.validate()
    }
}

/// The plant: model state, time, thrusters and disturbance process.
#[derive(Debug, Clone)]
pub struct Plant<M> {
    config: PlantConfig,
    x: [f64; PLANT_NX],
    t: f64,
    thrusters: Thrusters,
    disturbance: Disturbance,
    /// The environment slots used in the last internal step.
    last_params: [f64; PLANT_NP],
    /// The payload's inertia gain ([`Payload::inertia_gain`]); zero without a payload.
    payload_gain: [[f64; 6]; 6],
    _model: PhantomData<M>,
}

impl<M> Plant<M>
where
    M: Dynamics<PLANT_NX, PLANT_NU, PLANT_NP>,
{
    /// A plant in the state `x0` at `t = 0`, thrusters at rest.
    pub fn new(config: PlantConfig, x0: &[f64; PLANT_NX]) -> Result<Self, SimError> {
        config.validate()?;
        check_finite("initial state", x0)?;
        let disturbance = Disturbance::new(config.disturbance)?;
        let last_params = disturbance.params(0.0, x0);
        let payload_gain = match &config.payload {
            Some(p) => p
                .inertia_gain(&acceleration_per_wrench::<M>(x0, &last_params))
                .ok_or_else(|| {
                    SimError::Config(
                        "the payload's inertia makes the plant's mass matrix singular".into(),
                    )
                })?,
            None => [[0.0; 6]; 6],
        };
        Ok(Self {
            config,
            x: *x0,
            t: 0.0,
            thrusters: Thrusters::new(config.thrusters)?,
            disturbance,
            last_params,
            payload_gain,
            _model: PhantomData,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &PlantConfig {
        &self.config
    }

    /// The true state.
    pub fn state(&self) -> &[f64; PLANT_NX] {
        &self.x
    }

    /// Simulation time (s).
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The thrusters (actual thrusts).
    pub fn thrusters(&self) -> &Thrusters {
        &self.thrusters
    }

    /// The disturbance process.
    pub fn disturbance(&self) -> &Disturbance {
        &self.disturbance
    }

    /// The environment slots (external body wrench, body current) of the last internal step.
    pub fn environment(&self) -> &[f64; PLANT_NP] {
        &self.last_params
    }

    /// Advances one control period with the thrust commands `thrust_cmd` held.
    pub fn step(&mut self, thrust_cmd: &[f64; N_THRUSTERS]) -> Result<(), SimError> {
        check_finite("thrust command", thrust_cmd)?;
        self.advance(|thrusters, h| {
            thrusters.step(thrust_cmd, h);
            thrusters.wrench()
        })
    }

    /// Advances one control period with a body wrench applied directly (no thrusters, no lag):
    /// for open-loop tests of the model.
    pub fn step_wrench(&mut self, tau: &[f64; PLANT_NU]) -> Result<(), SimError> {
        check_finite("wrench", tau)?;
        self.advance(|_, _| *tau)
    }

    /// One control period of internal steps; `wrench(thrusters, h)` gives the body wrench held
    /// over each internal step of length `h` (evaluated at its start).
    fn advance(
        &mut self,
        mut wrench: impl FnMut(&mut Thrusters, f64) -> [f64; PLANT_NU],
    ) -> Result<(), SimError> {
        let n = self.config.substeps();
        let h = self.config.control_dt / n as f64;
        let t0 = self.t;
        for k in 0..n {
            let t = t0 + k as f64 * h;
            if let Some(f) = &self.config.thruster_failure {
                if f.active(t) && !self.thrusters.failed()[f.thruster] {
                    self.thrusters.fail(f.thruster);
                }
            }
            let tau = wrench(&mut self.thrusters, h);
            self.last_params = self.disturbance.params(t, &self.x);
            if let Some(p) = self.config.payload.filter(|p| p.active(t)) {
                let c = &self.last_params;
                let x = &self.x;
                let nu_r = [x[6] - c[6], x[7] - c[7], x[8] - c[8], x[9], x[10], x[11]];
                for (slot, wi) in self.last_params.iter_mut().zip(p.drag(&nu_r)) {
                    *slot += wi;
                }
                // The inertia force from the acceleration without it (`Payload` docs).
                let xdot = M::rhs(&self.x, &tau, &self.last_params);
                for (slot, g) in self.last_params.iter_mut().zip(&self.payload_gain) {
                    *slot -= (0..6).map(|j| g[j] * xdot[6 + j]).sum::<f64>();
                }
            }
            self.x =
                rk4::<M, f64, PLANT_NX, PLANT_NU, PLANT_NP>(&self.x, &tau, &self.last_params, h, 1);
            self.disturbance.step(h);
        }
        self.t = t0 + self.config.control_dt;
        if self.x.iter().any(|v| !v.is_finite()) {
            return Err(SimError::Diverged { t: self.t });
        }
        Ok(())
    }
}

/// `M⁻¹` of a plant model: the response of its acceleration `ν̇` to a unit body wrench in each
/// external-wrench slot, at `x` with zero thrust. Exact for the contract's models, whose
/// acceleration is affine in that wrench with a constant mass matrix.
fn acceleration_per_wrench<M>(x: &[f64; PLANT_NX], params: &[f64; PLANT_NP]) -> [[f64; 6]; 6]
where
    M: Dynamics<PLANT_NX, PLANT_NU, PLANT_NP>,
{
    let tau = [0.0; PLANT_NU];
    let base = M::rhs(x, &tau, params);
    let mut minv = [[0.0; 6]; 6];
    for j in 0..6 {
        let mut p = *params;
        p[j] += 1.0;
        let xdot = M::rhs(x, &tau, &p);
        for (i, row) in minv.iter_mut().enumerate() {
            row[j] = xdot[6 + i] - base[6 + i];
        }
    }
    minv
}
