//! Measurements of the plant state: pose and velocity, each with white Gaussian noise of its own
//! level, sampled at its own rate and held between samples (zero-order hold), or the exact state
//! ([`SensorConfig::ideal`], what the paper's experiments used: Gazebo ground truth).
//!
//! Pose = `[x, y, z, phi, theta, psi]` (noise `sigma_position` m on the first three,
//! `sigma_attitude` rad on the angles); velocity = `[u, v, w, p, q, r]` (`sigma_linear_velocity`
//! m/s, `sigma_angular_velocity` rad/s). Seeded ChaCha8 generator: the same seed gives the same
//! measurements.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::disturbance::standard_normal;
use super::{check_finite, SimError};

/// Noise levels and rates of the sensors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorConfig {
    /// Standard deviation of the position noise (m).
    pub sigma_position: f64,
    /// Standard deviation of the attitude noise (rad).
    pub sigma_attitude: f64,
    /// Standard deviation of the linear-velocity noise (m/s).
    pub sigma_linear_velocity: f64,
    /// Standard deviation of the angular-velocity noise (rad/s).
    pub sigma_angular_velocity: f64,
    /// Pose sample rate (Hz); `inf` samples at every call.
    pub pose_rate_hz: f64,
    /// Velocity sample rate (Hz); `inf` samples at every call.
    pub velocity_rate_hz: f64,
    /// Seed of the noise.
    pub seed: u64,
}

impl SensorConfig {
    /// Exact measurements at every call (ground truth).
    pub fn ideal() -> Self {
        Self {
            sigma_position: 0.0,
            sigma_attitude: 0.0,
            sigma_linear_velocity: 0.0,
            sigma_angular_velocity: 0.0,
            pose_rate_hz: f64::INFINITY,
            velocity_rate_hz: f64::INFINITY,
            seed: 0,
        }
    }

    /// Realistic levels: 2 cm / 0.5° pose at 10 Hz (acoustic/visual positioning with an AHRS),
    /// 1 cm/s and 0.5°/s velocity at 20 Hz (DVL and gyros).
    pub fn realistic(seed: u64) -> Self {
        Self {
            sigma_position: 0.02,
            sigma_attitude: 0.5_f64.to_radians(),
            sigma_linear_velocity: 0.01,
            sigma_angular_velocity: 0.5_f64.to_radians(),
            pose_rate_hz: 10.0,
            velocity_rate_hz: 20.0,
            seed,
        }
    }

    /// Whether every measurement is exact and fresh.
    pub fn is_ideal(&self) -> bool {
        self.sigma_position == 0.0
            && self.sigma_attitude == 0.0
            && self.sigma_linear_velocity == 0.0
            && self.sigma_angular_velocity == 0.0
            && self.pose_rate_hz == f64::INFINITY
            && self.velocity_rate_hz == f64::INFINITY
    }

    /// Checks the configuration.
    pub fn validate(&self) -> Result<(), SimError> {
        let sigmas = [
            self.sigma_position,
            self.sigma_attitude,
            self.sigma_linear_velocity,
            self.sigma_angular_velocity,
        ];
        check_finite("sensor noise", &sigmas)?;
        if sigmas.iter().any(|&s| s < 0.0) {
            return Err(SimError::Config("sensor noise must be >= 0".into()));
        }
        for r in [self.pose_rate_hz, self.velocity_rate_hz] {
            if r.is_nan() || r <= 0.0 {
                return Err(SimError::Config("sensor rates must be positive".into()));
            }
        }
        Ok(())
    }
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self::ideal()
    }
}

/// The sensors: last samples and the noise generator.
#[derive(Debug, Clone)]
pub struct Sensors {
    config: SensorConfig,
    rng: ChaCha8Rng,
    pose: [f64; 6],
    velocity: [f64; 6],
    next_pose_t: f64,
    next_velocity_t: f64,
}

impl Sensors {
    /// Sensors that take their first samples at the first call.
    pub fn new(config: SensorConfig) -> Result<Self, SimError> {
        config.validate()?;
        Ok(Self {
            config,
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            pose: [0.0; 6],
            velocity: [0.0; 6],
            next_pose_t: f64::NEG_INFINITY,
            next_velocity_t: f64::NEG_INFINITY,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SensorConfig {
        &self.config
    }

    /// The measured state at time `t` of the true state `x`: fresh samples where a sensor is due
    /// (`t` at or after its next sample time), the held samples otherwise.
    // Index loops: the pose, the velocity and the noise generator are all fields of `self`.
    #[allow(clippy::needless_range_loop)]
    pub fn measure(&mut self, t: f64, x: &[f64; 12]) -> [f64; 12] {
        // A small tolerance so that rates that divide the control period sample every time.
        let due = |next: f64| t + 1e-9 >= next;
        if due(self.next_pose_t) {
            for i in 0..6 {
                let s = if i < 3 {
                    self.config.sigma_position
                } else {
                    self.config.sigma_attitude
                };
                self.pose[i] = x[i] + self.noise(s);
            }
            self.next_pose_t = next_sample(self.next_pose_t, t, self.config.pose_rate_hz);
        }
        if due(self.next_velocity_t) {
            for i in 0..6 {
                let s = if i < 3 {
                    self.config.sigma_linear_velocity
                } else {
                    self.config.sigma_angular_velocity
                };
                self.velocity[i] = x[6 + i] + self.noise(s);
            }
            self.next_velocity_t =
                next_sample(self.next_velocity_t, t, self.config.velocity_rate_hz);
        }
        core::array::from_fn(|i| {
            if i < 6 {
                self.pose[i]
            } else {
                self.velocity[i - 6]
            }
        })
    }

    fn noise(&mut self, sigma: f64) -> f64 {
        if sigma == 0.0 {
            0.0
        } else {
            sigma * standard_normal(&mut self.rng)
        }
    }
}

/// The next sample time after a sample at `t` (on the grid `k / rate` from the first sample).
fn next_sample(previous: f64, t: f64, rate: f64) -> f64 {
    if rate == f64::INFINITY {
        return f64::NEG_INFINITY;
    }
    let period = 1.0 / rate;
    if previous == f64::NEG_INFINITY {
        t + period
    } else {
        let mut next = previous + period;
        while next <= t + 1e-9 {
            next += period;
        }
        next
    }
}
