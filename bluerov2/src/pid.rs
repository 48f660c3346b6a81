//! The PID baseline of the paper (Table III): one PID per surge, sway, heave and yaw.
//!
//! Per DOF `i` with the position error rotated into the body frame,
//! `e = Rᵀ(φ, θ, ψ) (p_ref − p)` and `e_ψ = wrap(ψ_ref − ψ)`, the error rate taken from the
//! velocities (no differentiation of noisy positions, no derivative kick),
//! `ė = Rᵀ v_ref − ν_1` and `ė_ψ = ψ̇_ref − r`, the command is
//!
//! ```text
//! τ_i = sat( Kp_i e_i + Ki_i I_i + Kd_i ė_i ),   I_i ← I_i + e_i dt
//! ```
//!
//! with output limits `sat` and anti-windup by clamping (conditional integration): the
//! integrator does not move while the output is saturated — by the PID's own limit or by the
//! thrusters (reported through [`Controller::applied`]) — in the direction of the error, and
//! `|Ki_i I_i|` never exceeds the output limit.

use super::controller::{ControlOutput, Controller};
use super::reference::Trajectory;
use super::{check_finite, ned_to_body, rotation, wrap_angle, SimError};

/// Gains and limits of the PID (surge, sway, heave, yaw).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidConfig {
    /// Proportional gains (N/m, N/m, N/m, N m/rad).
    pub kp: [f64; 4],
    /// Integral gains (N/(m s), …).
    pub ki: [f64; 4],
    /// Derivative gains (N s/m, …).
    pub kd: [f64; 4],
    /// Output limits `|τ_i| ≤ limit_i` (N, N, N, N m).
    pub output_limit: [f64; 4],
    /// Control period, the integration step of `I` (s).
    pub dt: f64,
}

impl Default for PidConfig {
    /// The paper's Table III gains; limits ±40 N and ±10 N m (the MPC's input bounds); 0.05 s.
    fn default() -> Self {
        Self {
            kp: [5.0, 5.0, 5.0, 7.0],
            ki: [0.05, 0.05, 0.05, 0.1],
            kd: [1.2, 1.2, 1.2, 0.6],
            output_limit: [40.0, 40.0, 40.0, 10.0],
            dt: 0.05,
        }
    }
}

impl PidConfig {
    /// Gains by pole placement per DOF on `inertia_i ë = τ − damping_i ė` (a mass, or yaw
    /// inertia, with linear damping `damping_i >= 0`): the closed loop
    /// `inertia s³ + (damping + Kd) s² + Kp s + Ki` gets a triple pole at `−omega`, i.e.
    /// `Kp = 3 m ω²`, `Ki = m ω³`, `Kd = max(3 m ω − d, 0)`.
    pub fn pole_placement(
        inertia: &[f64; 4],
        damping: &[f64; 4],
        omega: f64,
        output_limit: [f64; 4],
        dt: f64,
    ) -> Self {
        Self {
            kp: core::array::from_fn(|i| 3.0 * inertia[i] * omega * omega),
            ki: core::array::from_fn(|i| inertia[i] * omega.powi(3)),
            kd: core::array::from_fn(|i| (3.0 * inertia[i] * omega - damping[i]).max(0.0)),
            output_limit,
            dt,
        }
    }

    /// Checks the configuration.
    pub fn validate(&self) -> Result<(), SimError> {
        check_finite("kp", &self.kp)?;
        check_finite("ki", &self.ki)?;
        check_finite("kd", &self.kd)?;
        if self.output_limit.iter().any(|&l| l.is_nan() || l <= 0.0) {
            return Err(SimError::Config(
                "PID output limits must be positive".into(),
            ));
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(SimError::Config("PID dt must be positive".into()));
        }
        Ok(())
    }
}

/// The PID controller.
#[derive(Debug, Clone, PartialEq)]
pub struct Pid {
    config: PidConfig,
    integral: [f64; 4],
    /// Integrator step and command of the last period (for the anti-windup in `applied`).
    last_increment: [f64; 4],
    last_command: [f64; 4],
}

impl Pid {
    /// A PID with zero integrators.
    pub fn new(config: PidConfig) -> Result<Self, SimError> {
        config.validate()?;
        Ok(Self {
            config,
            integral: [0.0; 4],
            last_increment: [0.0; 4],
            last_command: [0.0; 4],
        })
    }

    /// The configuration.
    pub fn config(&self) -> &PidConfig {
        &self.config
    }

    /// The integrators `I` (m s, m s, m s, rad s).
    pub fn integral(&self) -> &[f64; 4] {
        &self.integral
    }

    /// Clears the integrators.
    pub fn reset(&mut self) {
        self.integral = [0.0; 4];
        self.last_increment = [0.0; 4];
    }
}

impl Controller for Pid {
    fn name(&self) -> &str {
        "pid"
    }

    // One index runs over the four DOF of several arrays.
    #[allow(clippy::needless_range_loop)]
    fn control(
        &mut self,
        t: f64,
        x: &[f64; 12],
        reference: &dyn Trajectory,
    ) -> Result<ControlOutput, SimError> {
        check_finite("measured state", x)?;
        let r = reference.sample(t);
        let rot = rotation(x[3], x[4], x[5]);
        let dp = [
            r.position[0] - x[0],
            r.position[1] - x[1],
            r.position[2] - x[2],
        ];
        let eb = ned_to_body(&rot, &dp);
        let vb = ned_to_body(&rot, &r.velocity);
        let e = [eb[0], eb[1], eb[2], wrap_angle(r.psi - x[5])];
        let de = [vb[0] - x[6], vb[1] - x[7], vb[2] - x[8], r.psi_rate - x[11]];
        let c = &self.config;
        let mut wrench = [0.0; 4];
        for i in 0..4 {
            let lim = c.output_limit[i];
            let pd = c.kp[i] * e[i] + c.kd[i] * de[i];
            let mut inc = e[i] * c.dt;
            let candidate = pd + c.ki[i] * (self.integral[i] + inc);
            // Conditional integration: no integration into saturation.
            if candidate.abs() > lim && candidate * e[i] > 0.0 {
                inc = 0.0;
            }
            let mut integral = self.integral[i] + inc;
            if c.ki[i] != 0.0 {
                let imax = lim / c.ki[i].abs();
                integral = integral.clamp(-imax, imax);
            }
            inc = integral - self.integral[i];
            self.integral[i] = integral;
            self.last_increment[i] = inc;
            wrench[i] = (pd + c.ki[i] * integral).clamp(-lim, lim);
        }
        self.last_command = wrench;
        Ok(ControlOutput {
            wrench,
            solve_ms: None,
            solver_failed: false,
        })
    }

    #[allow(clippy::needless_range_loop)]
    fn applied(&mut self, wrench: &[f64; 4]) {
        // The thrusters saturated this DOF: undo the step of the integrator if it pushed further
        // into the saturation.
        for i in 0..4 {
            let cmd = self.last_command[i];
            let scaled_down = wrench[i].abs() < cmd.abs() - 1e-9;
            if scaled_down && self.last_increment[i] * cmd > 0.0 {
                self.integral[i] -= self.last_increment[i];
                self.last_increment[i] = 0.0;
            }
        }
    }
}
