//! The one interface of every controller in the closed loop (PID, MPC, adaptive MPC, oracle).
//!
//! Each control period the loop calls [`Controller::control`] with the time, the measured state
//! and the reference trajectory (a controller with a horizon samples it ahead), and receives the
//! commanded wrench of the four actuated DOF `[X, Y, Z, N]` (body frame, N and N m). The
//! allocator may scale it down (thruster limits); the wrench the thrusters were actually asked
//! for is then reported back by [`Controller::applied`] (an observer needs it; a PID uses it for
//! anti-windup).

use super::reference::Trajectory;
use super::SimError;

/// What a controller returns for one control period.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlOutput {
    /// Commanded body wrench `[X, Y, Z, N]` (N, N, N, N m).
    pub wrench: [f64; 4],
    /// Time the controller's solver took (ms), if it has one.
    pub solve_ms: Option<f64>,
    /// Whether the solver reported a failure this period (the wrench is its fallback).
    pub solver_failed: bool,
}

/// A controller of the closed loop.
pub trait Controller {
    /// The name used in options, logs and JSON (`pid`, `mpc`, `ampc`, `mpc_eaob`, `oracle`).
    fn name(&self) -> &str;

    /// The wrench for the period starting at `t`, from the measured state `x_meas`
    /// (`[x, y, z, phi, theta, psi, u, v, w, p, q, r]`) and the reference.
    fn control(
        &mut self,
        t: f64,
        x_meas: &[f64; 12],
        reference: &dyn Trajectory,
    ) -> Result<ControlOutput, SimError>;

    /// The wrench for the period starting at `t` when no new measurement arrived (a sensor
    /// dropout): `x_held` is the last sample delivered. Default: [`Controller::control`] with
    /// the held sample (what a controller without an observer can do); a controller with an
    /// observer predicts instead.
    fn control_without_measurement(
        &mut self,
        t: f64,
        x_held: &[f64; 12],
        reference: &dyn Trajectory,
    ) -> Result<ControlOutput, SimError> {
        self.control(t, x_held, reference)
    }

    /// The wrench `[X, Y, Z, N]` the thrusters were commanded after allocation (equal to the
    /// command unless it saturated). Default: ignored.
    fn applied(&mut self, _wrench: &[f64; 4]) {}
}
