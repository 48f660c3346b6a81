//! Faults of the simulated BlueROV2, each switched on from a given time: the things a controller
//! on a real vehicle meets and must survive.
//!
//! - [`OutlierBurst`]: the sensors report absurd samples for a while (a USBL fix a kilometre
//!   off, a DVL glitch): one seeded component of each sample offset by `±magnitude`;
//! - [`Dropout`]: no new measurement for a while (lost packets): the controllers get the last
//!   sample, flagged as stale ([`super::Controller::control_without_measurement`]: an observer
//!   then only predicts);
//! - [`ThrusterFailure`]: one T200 stuck at zero thrust; the allocator either knows it (and
//!   re-allocates over the five others) or does not;
//! - [`ForceStep`]: a sudden inertial force (in [`super::DisturbanceConfig::step`]);
//! - [`Payload`]: the vehicle changes (a payload picked up: more inertia and drag, the paper's
//!   motivating case of dynamics that change while running; in [`super::PlantConfig::payload`]).
//!
//! The sensor faults act between the sensors and the controller ([`SensorFaults`], applied by
//! the closed loop); the others on the plant. All are seeded and deterministic.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{check_finite, SimError, N_THRUSTERS};

/// A time window `[start, start + duration)` (s).
fn within(t: f64, start: f64, duration: f64) -> bool {
    t + 1e-9 >= start && t + 1e-9 < start + duration
}

fn check_window(what: &str, start: f64, duration: f64) -> Result<(), SimError> {
    if !(start.is_finite() && start >= 0.0 && duration.is_finite() && duration >= 0.0) {
        return Err(SimError::Config(format!(
            "{what}: start and duration must be finite and >= 0"
        )));
    }
    Ok(())
}

/// A burst of absurd samples.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct OutlierBurst {
    /// Start (s).
    pub start: f64,
    /// Length (s).
    pub duration: f64,
    /// Offset added to one component of each sample, with a random sign (m, rad, m/s, rad/s).
    pub magnitude: f64,
}

/// A time without measurements.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Dropout {
    /// Start (s).
    pub start: f64,
    /// Length (s).
    pub duration: f64,
}

/// What happened to the measurement of one period.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SensorFault {
    /// The sensors' sample as it is.
    #[default]
    None,
    /// A corrupted sample.
    Outlier,
    /// No new sample: the last one is held.
    Dropout,
}

impl SensorFault {
    /// The code written into logs: 0 none, 1 outlier, 2 dropout.
    pub fn code(self) -> u8 {
        match self {
            SensorFault::None => 0,
            SensorFault::Outlier => 1,
            SensorFault::Dropout => 2,
        }
    }
}

/// The sensor faults of a run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorFaults {
    /// A burst of outliers.
    pub outliers: Option<OutlierBurst>,
    /// A dropout (wins over an outlier burst where both apply: no sample, no outlier).
    pub dropout: Option<Dropout>,
    /// Seed of the outliers' components and signs.
    pub seed: u64,
}

impl SensorFaults {
    /// No fault.
    pub fn none() -> Self {
        Self::default()
    }

    /// Checks the configuration.
    pub fn validate(&self) -> Result<(), SimError> {
        if let Some(o) = &self.outliers {
            check_window("outliers", o.start, o.duration)?;
            check_finite("outlier magnitude", &[o.magnitude])?;
        }
        if let Some(d) = &self.dropout {
            check_window("dropout", d.start, d.duration)?;
        }
        Ok(())
    }
}

/// The sensor faults' state: the last sample delivered and the outliers' generator.
#[derive(Debug, Clone)]
pub struct FaultySensors {
    config: SensorFaults,
    rng: ChaCha8Rng,
    held: Option<[f64; 12]>,
}

impl FaultySensors {
    /// Faults `config` (checked).
    pub fn new(config: SensorFaults) -> Result<Self, SimError> {
        config.validate()?;
        Ok(Self {
            config,
            rng: ChaCha8Rng::seed_from_u64(config.seed ^ 0x6f75_746c_6965_7273),
            held: None,
        })
    }

    /// What reaches the controller at `t` of the sensors' sample `z`: the sample (possibly
    /// corrupted) or, in a dropout, the last one delivered (the first sample of a run is always
    /// delivered: a vehicle does not start without a fix).
    pub fn apply(&mut self, t: f64, z: &[f64; 12]) -> ([f64; 12], SensorFault) {
        if let (Some(d), Some(held)) = (&self.config.dropout, self.held) {
            if within(t, d.start, d.duration) {
                return (held, SensorFault::Dropout);
            }
        }
        let mut out = *z;
        let mut fault = SensorFault::None;
        if let Some(o) = &self.config.outliers {
            if within(t, o.start, o.duration) {
                let i = self.rng.random_range(0..12);
                let sign = if self.rng.random::<bool>() { 1.0 } else { -1.0 };
                out[i] += sign * o.magnitude;
                fault = SensorFault::Outlier;
            }
        }
        self.held = Some(out);
        (out, fault)
    }
}

/// One thruster stuck at zero thrust from `start`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ThrusterFailure {
    /// When it fails (s).
    pub start: f64,
    /// Which thruster (`T0 … T5`, the columns of the allocation matrix).
    pub thruster: usize,
    /// Whether the allocator is told (and re-allocates over the others from `start`).
    pub known: bool,
}

impl ThrusterFailure {
    /// Checks the configuration.
    pub fn validate(&self) -> Result<(), SimError> {
        check_window("thruster failure", self.start, 0.0)?;
        if self.thruster >= N_THRUSTERS {
            return Err(SimError::Config(format!(
                "failed thruster {} (there are {N_THRUSTERS}, T0 … T5)",
                self.thruster
            )));
        }
        Ok(())
    }

    /// Whether the thruster has failed at `t`.
    pub fn active(&self, t: f64) -> bool {
        t + 1e-9 >= self.start
    }
}

/// A step of the inertial force from `start`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ForceStep {
    /// When it starts (s).
    pub start: f64,
    /// The added force along NED x, y, z (N).
    pub force_ned: [f64; 3],
}

impl ForceStep {
    /// Checks the configuration.
    pub fn validate(&self) -> Result<(), SimError> {
        check_window("disturbance step", self.start, 0.0)?;
        check_finite("disturbance step", &self.force_ned)
    }

    /// The added force at `t`.
    pub fn force_at(&self, t: f64) -> [f64; 3] {
        if t + 1e-9 >= self.start {
            self.force_ned
        } else {
            [0.0; 3]
        }
    }
}

/// A payload picked up at `start`: more inertia and more drag, neutrally buoyant (a weight
/// would be a heave force step as well, which [`ForceStep`] covers on its own).
///
/// The plant's mass matrix and damping are constants of its model, so the payload acts through
/// the external-wrench slots: the drag `D_Δ |ν_r| ν_r` per DOF exactly, and the inertia as the
/// force `w = −M_Δ ν̇` that makes the model's `M ν̇ = f + w` the vehicle's `(M + M_Δ) ν̇ = f`.
/// With `ν̇₀ = M⁻¹ f` the model's acceleration without it, `ν̇ = (I + M⁻¹ M_Δ)⁻¹ ν̇₀`; the plant
/// measures `M⁻¹` from the model (its response to a unit wrench in each slot) and evaluates
/// `ν̇₀` at the start of each internal step. Solved so, rather than by the previous step's
/// acceleration (a fixed-point iteration of ratio `M_Δ / M`, which diverges once the payload
/// outweighs the vehicle's inertia), any payload mass works.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Payload {
    /// When it is picked up (s).
    pub start: f64,
    /// Added inertia per DOF `[X, Y, Z, K, M, N]` (kg, kg m², ≥ 0).
    pub inertia: [f64; 6],
    /// Added quadratic damping per DOF (N s²/m², N m s²; Fossen's sign: ≤ 0).
    pub quadratic_damping: [f64; 6],
}

impl Payload {
    /// Checks the configuration.
    pub fn validate(&self) -> Result<(), SimError> {
        check_window("payload", self.start, 0.0)?;
        check_finite("payload inertia", &self.inertia)?;
        check_finite("payload damping", &self.quadratic_damping)?;
        if self.inertia.iter().any(|&m| m < 0.0) {
            return Err(SimError::Config("payload inertia must be >= 0".into()));
        }
        if self.quadratic_damping.iter().any(|&d| d > 0.0) {
            return Err(SimError::Config(
                "payload damping must be <= 0 (Fossen's sign: it opposes the motion)".into(),
            ));
        }
        Ok(())
    }

    /// Whether the payload is on at `t`.
    pub fn active(&self, t: f64) -> bool {
        t + 1e-9 >= self.start
    }

    /// The payload's drag, a body wrench, at the relative velocity `nu_r`.
    pub fn drag(&self, nu_r: &[f64; 6]) -> [f64; 6] {
        core::array::from_fn(|i| self.quadratic_damping[i] * nu_r[i].abs() * nu_r[i])
    }

    /// The gain `G` of its inertia force `w = −G ν̇₀` for a vehicle whose acceleration responds
    /// to a body wrench by `minv` (`M⁻¹`): `G = M_Δ (I + M⁻¹ M_Δ)⁻¹`. `None` if `I + M⁻¹ M_Δ` is
    /// singular (not for a positive definite `M`).
    pub fn inertia_gain(&self, minv: &[[f64; 6]; 6]) -> Option<[[f64; 6]; 6]> {
        let m_delta = nalgebra::SMatrix::<f64, 6, 6>::from_diagonal(&self.inertia.into());
        let minv = nalgebra::SMatrix::<f64, 6, 6>::from_fn(|i, j| minv[i][j]);
        let lhs = nalgebra::SMatrix::<f64, 6, 6>::identity() + minv * m_delta;
        let g = m_delta * lhs.try_inverse()?;
        g.iter()
            .all(|v| v.is_finite())
            .then(|| core::array::from_fn(|i| core::array::from_fn(|j| g[(i, j)])))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dropout_holds_the_last_sample_and_outliers_are_seeded() {
        let cfg = SensorFaults {
            outliers: Some(OutlierBurst {
                start: 1.0,
                duration: 0.5,
                magnitude: 1e3,
            }),
            dropout: Some(Dropout {
                start: 2.0,
                duration: 1.0,
            }),
            seed: 3,
        };
        let (mut a, mut b) = (
            FaultySensors::new(cfg).unwrap(),
            FaultySensors::new(cfg).unwrap(),
        );
        let mut last = [0.0; 12];
        for k in 0..80 {
            let t = k as f64 * 0.05;
            let z = [t; 12];
            let (za, fa) = a.apply(t, &z);
            assert_eq!((za, fa), b.apply(t, &z), "seeded");
            let expected = if (1.0..1.5).contains(&(t + 1e-9)) {
                SensorFault::Outlier
            } else if (2.0..3.0).contains(&(t + 1e-9)) {
                SensorFault::Dropout
            } else {
                SensorFault::None
            };
            assert_eq!(fa, expected, "t = {t}");
            match fa {
                SensorFault::None => assert_eq!(za, z),
                SensorFault::Outlier => {
                    assert_eq!(za.iter().filter(|v| (**v - t).abs() > 900.0).count(), 1)
                }
                SensorFault::Dropout => assert_eq!(za, last),
            }
            last = za;
        }
    }
}
