//! Reference trajectories: position (NED), yaw, and their first and second derivatives (velocity
//! feed-forward for the controllers).
//!
//! - [`Lemniscate`]: the paper's figure eight `x = 2 cos(0.5 t)`, `y = sin t` at constant depth,
//!   `ψ = 0` (it starts at `(2, 0)`, on the path).
//! - [`TrainingTrajectory`]: the paper's 40 s identification run, one DOF excited at a time —
//!   surge 0–10 s, sway 10–20 s, heave 20–30 s, yaw 30–40 s — by a two-tone sinusoid
//!   `d(τ) = A sin²(π τ / T) (sin(ω₁ τ) + ½ sin(ω₂ τ))` in its window (`τ` the time in the window,
//!   `T` its length): the envelope makes position and velocity continuous at the window edges and
//!   the two tones excite acceleration, velocity and `|v| v` with different ratios.

use super::rotation;

/// One reference sample.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct ReferencePoint {
    /// Position in NED (m).
    pub position: [f64; 3],
    /// Yaw (rad).
    pub psi: f64,
    /// Velocity in NED (m/s).
    pub velocity: [f64; 3],
    /// Yaw rate (rad/s).
    pub psi_rate: f64,
    /// Acceleration in NED (m/s²).
    pub acceleration: [f64; 3],
    /// Yaw acceleration (rad/s²).
    pub psi_acceleration: f64,
}

impl ReferencePoint {
    /// The twelve-state vector this point asks for: pose, zero roll and pitch, and the body
    /// velocity of the reference velocity at the reference attitude.
    pub fn state(&self) -> [f64; 12] {
        let r = rotation(0.0, 0.0, self.psi);
        let v = super::ned_to_body(&r, &self.velocity);
        [
            self.position[0],
            self.position[1],
            self.position[2],
            0.0,
            0.0,
            self.psi,
            v[0],
            v[1],
            v[2],
            0.0,
            0.0,
            self.psi_rate,
        ]
    }
}

/// A reference trajectory the closed loop follows.
pub trait Trajectory {
    /// A short name (logs, tables).
    fn name(&self) -> &str;
    /// Duration of the trajectory (s).
    fn duration(&self) -> f64;
    /// The reference at time `t` (defined for every `t`, also beyond the duration: controllers
    /// with a horizon look ahead).
    fn sample(&self, t: f64) -> ReferencePoint;
    /// The state on the trajectory at `t = 0` (the natural initial state of a run).
    fn initial_state(&self) -> [f64; 12] {
        self.sample(0.0).state()
    }
}

/// The lemniscate `x = a cos(ω t)`, `y = b sin(2 ω t)`, `z = depth`, `ψ = 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lemniscate {
    /// Amplitude along x (m).
    pub a: f64,
    /// Amplitude along y (m).
    pub b: f64,
    /// Angular frequency of the x motion (rad/s).
    pub omega: f64,
    /// Depth (m, positive down).
    pub depth: f64,
    /// Duration (s).
    pub duration: f64,
}

impl Default for Lemniscate {
    /// The paper's: `a = 2`, `b = 1`, `ω = 0.5`, depth 1 m, 60 s.
    fn default() -> Self {
        Self {
            a: 2.0,
            b: 1.0,
            omega: 0.5,
            depth: 1.0,
            duration: 60.0,
        }
    }
}

impl Trajectory for Lemniscate {
    fn name(&self) -> &str {
        "lemniscate"
    }

    fn duration(&self) -> f64 {
        self.duration
    }

    fn sample(&self, t: f64) -> ReferencePoint {
        let w = self.omega;
        let (s1, c1) = (w * t).sin_cos();
        let (s2, c2) = (2.0 * w * t).sin_cos();
        ReferencePoint {
            position: [self.a * c1, self.b * s2, self.depth],
            psi: 0.0,
            velocity: [-self.a * w * s1, 2.0 * self.b * w * c2, 0.0],
            psi_rate: 0.0,
            acceleration: [-self.a * w * w * c1, -4.0 * self.b * w * w * s2, 0.0],
            psi_acceleration: 0.0,
        }
    }
}

/// The 40 s training trajectory (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainingTrajectory {
    /// Amplitudes `A` of surge (x, m), sway (y, m), heave (z, m) and yaw (ψ, rad).
    pub amplitude: [f64; 4],
    /// The two tones `ω₁, ω₂` (rad/s).
    pub omega: [f64; 2],
    /// Length of each DOF's window (s).
    pub window: f64,
    /// Base position (NED, m) around which the DOF are excited.
    pub base: [f64; 3],
}

impl Default for TrainingTrajectory {
    /// Amplitudes 0.4 m, 0.4 m, 0.3 m, 0.6 rad; tones 0.15 Hz and 0.4 Hz; 10 s windows; base
    /// `(0, 0, 1)`.
    fn default() -> Self {
        Self {
            amplitude: [0.4, 0.4, 0.3, 0.6],
            omega: [
                2.0 * core::f64::consts::PI * 0.15,
                2.0 * core::f64::consts::PI * 0.4,
            ],
            window: 10.0,
            base: [0.0, 0.0, 1.0],
        }
    }
}

impl TrainingTrajectory {
    /// The DOF (0 surge, 1 sway, 2 heave, 3 yaw) excited at time `t`, if any.
    pub fn active_dof(&self, t: f64) -> Option<usize> {
        if t.is_nan() || t < 0.0 || self.window <= 0.0 {
            return None;
        }
        let k = (t / self.window).floor() as usize;
        (k < 4).then_some(k)
    }

    /// The window `[start, end)` of DOF `dof` (s).
    pub fn window_of(&self, dof: usize) -> (f64, f64) {
        (dof as f64 * self.window, (dof + 1) as f64 * self.window)
    }

    /// `(d, ḋ, d̈)` of the excitation at time `tau` into a window.
    fn excitation(&self, amplitude: f64, tau: f64) -> (f64, f64, f64) {
        let k = core::f64::consts::PI / self.window;
        let se = (k * tau).sin();
        let e = se * se;
        let e1 = k * (2.0 * k * tau).sin();
        let e2 = 2.0 * k * k * (2.0 * k * tau).cos();
        let [w1, w2] = self.omega;
        let (s1, c1) = (w1 * tau).sin_cos();
        let (s2, c2) = (w2 * tau).sin_cos();
        let s = s1 + 0.5 * s2;
        let s_1 = w1 * c1 + 0.5 * w2 * c2;
        let s_2 = -w1 * w1 * s1 - 0.5 * w2 * w2 * s2;
        (
            amplitude * e * s,
            amplitude * (e1 * s + e * s_1),
            amplitude * (e2 * s + 2.0 * e1 * s_1 + e * s_2),
        )
    }
}

impl Trajectory for TrainingTrajectory {
    fn name(&self) -> &str {
        "training"
    }

    fn duration(&self) -> f64 {
        4.0 * self.window
    }

    fn sample(&self, t: f64) -> ReferencePoint {
        let mut r = ReferencePoint {
            position: self.base,
            ..ReferencePoint::default()
        };
        if let Some(dof) = self.active_dof(t) {
            let tau = t - self.window_of(dof).0;
            let (d, d1, d2) = self.excitation(self.amplitude[dof], tau);
            if dof < 3 {
                r.position[dof] += d;
                r.velocity[dof] = d1;
                r.acceleration[dof] = d2;
            } else {
                r.psi = d;
                r.psi_rate = d1;
                r.psi_acceleration = d2;
            }
        }
        r
    }
}
