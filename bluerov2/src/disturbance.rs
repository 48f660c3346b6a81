//! Environmental disturbances, given to the plant as its parameter slots: an external body-frame
//! wrench and the body-frame current velocity.
//!
//! - a constant force in the inertial frame (the paper's 5 N / 10 N along NED x, y, z);
//! - a periodic inertial force `a_i sin(ω t + φ_i)` per axis;
//! - a step of the inertial force from a given time ([`ForceStep`], a fault scenario);
//! - a Gauss–Markov ocean current in NED, `v̇_c = −μ v_c + σ ξ` per axis (white noise `ξ`), sampled
//!   exactly at the plant's internal step,
//!   `v_c,k+1 = e^{−μh} v_c,k + σ √((1 − e^{−2μh}) / (2μ)) n_k`, `n_k ~ N(0, 1)` from a seeded
//!   ChaCha8 generator, clamped to a maximum speed per axis.
//!
//! The inertial quantities are rotated into the body frame with the plant's attitude at the
//! start of each internal step ([`Disturbance::params`]); the plant model sees the forces as its
//! external-wrench slots and the current as its relative-velocity slots.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::faults::ForceStep;
use super::{check_finite, ned_to_body, rotation, SimError};

/// A periodic inertial force `amplitude_i sin(omega t + phase_i)`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PeriodicForce {
    /// Amplitude per NED axis (N).
    pub amplitude: [f64; 3],
    /// Angular frequency (rad/s).
    pub omega: f64,
    /// Phase per axis (rad).
    pub phase: [f64; 3],
}

/// A first-order Gauss–Markov ocean current in NED.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaussMarkovCurrent {
    /// Initial (and mean-reverting-to-zero) current per NED axis (m/s).
    pub initial: [f64; 3],
    /// Inverse correlation time `μ` (1/s, > 0).
    pub mu: f64,
    /// Noise intensity `σ` per axis (m/s per √s).
    pub sigma: [f64; 3],
    /// Largest speed per axis (m/s).
    pub max_speed: f64,
}

impl Default for GaussMarkovCurrent {
    fn default() -> Self {
        Self {
            initial: [0.0; 3],
            mu: 0.1,
            sigma: [0.02, 0.02, 0.005],
            max_speed: 0.5,
        }
    }
}

/// What disturbs the plant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DisturbanceConfig {
    /// Constant force in NED (N).
    pub constant_force: [f64; 3],
    /// An optional periodic force in NED.
    pub periodic: Option<PeriodicForce>,
    /// An optional ocean current.
    pub current: Option<GaussMarkovCurrent>,
    /// An optional step of the inertial force.
    pub step: Option<ForceStep>,
    /// Seed of the current's noise.
    pub seed: u64,
}

impl DisturbanceConfig {
    /// No disturbance.
    pub fn none() -> Self {
        Self::default()
    }

    /// A constant force of `f` newtons along each of NED x, y and z (the paper's scenario).
    pub fn constant(f: f64) -> Self {
        Self {
            constant_force: [f; 3],
            ..Self::default()
        }
    }

    /// Checks the configuration.
    pub fn validate(&self) -> Result<(), SimError> {
        check_finite("constant force", &self.constant_force)?;
        if let Some(s) = &self.step {
            s.validate()?;
        }
        if let Some(p) = &self.periodic {
            check_finite("periodic amplitude", &p.amplitude)?;
            check_finite("periodic phase", &p.phase)?;
            check_finite("periodic omega", &[p.omega])?;
        }
        if let Some(c) = &self.current {
            check_finite("current initial", &c.initial)?;
            check_finite("current sigma", &c.sigma)?;
            if !(c.mu.is_finite() && c.mu > 0.0) {
                return Err(SimError::Config("current mu must be positive".into()));
            }
            if !(c.max_speed.is_finite() && c.max_speed >= 0.0) {
                return Err(SimError::Config("current max_speed must be >= 0".into()));
            }
            if c.sigma.iter().any(|&s| s < 0.0) {
                return Err(SimError::Config("current sigma must be >= 0".into()));
            }
        }
        Ok(())
    }
}

/// The disturbance process: its configuration and the current's state and generator.
#[derive(Debug, Clone)]
pub struct Disturbance {
    config: DisturbanceConfig,
    current: [f64; 3],
    rng: ChaCha8Rng,
}

impl Disturbance {
    /// The process at `t = 0`.
    pub fn new(config: DisturbanceConfig) -> Result<Self, SimError> {
        config.validate()?;
        let current = config.current.map(|c| c.initial).unwrap_or([0.0; 3]);
        Ok(Self {
            config,
            current,
            rng: ChaCha8Rng::seed_from_u64(config.seed),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &DisturbanceConfig {
        &self.config
    }

    /// The inertial (NED) force at time `t` (N).
    pub fn force_ned(&self, t: f64) -> [f64; 3] {
        let mut f = self.config.constant_force;
        if let Some(p) = &self.config.periodic {
            for (i, fi) in f.iter_mut().enumerate() {
                *fi += p.amplitude[i] * (p.omega * t + p.phase[i]).sin();
            }
        }
        if let Some(s) = &self.config.step {
            let d = s.force_at(t);
            for (fi, di) in f.iter_mut().zip(d) {
                *fi += di;
            }
        }
        f
    }

    /// The current velocity in NED (m/s).
    pub fn current_ned(&self) -> [f64; 3] {
        self.current
    }

    /// The plant's nine environment slots for the state `x` at time `t`: the external body
    /// wrench `[X, Y, Z, K, M, N]` (the forces act at the body origin: no moments) and the body
    /// current `[u_c, v_c, w_c]`.
    pub fn params(&self, t: f64, x: &[f64; 12]) -> [f64; 9] {
        let r = rotation(x[3], x[4], x[5]);
        let fb = ned_to_body(&r, &self.force_ned(t));
        let cb = ned_to_body(&r, &self.current);
        [fb[0], fb[1], fb[2], 0.0, 0.0, 0.0, cb[0], cb[1], cb[2]]
    }

    /// Advances the current by `h` seconds (exact Gauss–Markov sampling).
    pub fn step(&mut self, h: f64) {
        let Some(c) = self.config.current else {
            return;
        };
        let a = (-c.mu * h).exp();
        let s = ((1.0 - (-2.0 * c.mu * h).exp()) / (2.0 * c.mu)).sqrt();
        for i in 0..3 {
            let n = standard_normal(&mut self.rng);
            self.current[i] =
                (a * self.current[i] + c.sigma[i] * s * n).clamp(-c.max_speed, c.max_speed);
        }
    }
}

/// A standard normal sample (Box–Muller).
pub(crate) fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    // u1 in (0, 1]: avoids ln(0).
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * core::f64::consts::PI * u2).cos()
}
