//! What a closed-loop simulation of any vehicle shares: its error type and the kinematics of
//! the NED / FRD frames (`docs/conventions.md`).
//!
//! The simulator of the BlueROV2 — its plant wrapper, six thrusters and their allocation,
//! disturbances, sensors, faults, the controllers' interface, the PID, the paper's references
//! and the closed loop — is sized for that vehicle (12 states, 9 environment slots, 4 commanded
//! DOF, 6 thrusters) and lives in the vehicle's own crate, `oc-bluerov2` (`bluerov2/` of the
//! repository; `docs/architecture.md`, "Where the vehicle lives").

/// Errors of a closed-loop simulation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A configuration value is out of range.
    #[error("invalid configuration: {0}")]
    Config(String),
    /// A NaN or infinity in an input.
    #[error("non-finite value in {what} at index {index}")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Component index.
        index: usize,
    },
    /// The plant state became non-finite (the integration diverged).
    #[error("the plant state became non-finite at t = {t:.3} s")]
    Diverged {
        /// Simulation time (s).
        t: f64,
    },
    /// A controller failed.
    #[error("controller {name} failed at t = {t:.3} s: {message}")]
    Controller {
        /// The controller's name.
        name: String,
        /// Simulation time (s).
        t: f64,
        /// What went wrong.
        message: String,
    },
}

/// The rotation `R_zyx(phi, theta, psi)` from the body frame (FRD) to NED, row major.
pub fn rotation(phi: f64, theta: f64, psi: f64) -> [[f64; 3]; 3] {
    let (sphi, cphi) = phi.sin_cos();
    let (sth, cth) = theta.sin_cos();
    let (spsi, cpsi) = psi.sin_cos();
    [
        [
            cpsi * cth,
            cpsi * sth * sphi - spsi * cphi,
            cpsi * sth * cphi + spsi * sphi,
        ],
        [
            spsi * cth,
            spsi * sth * sphi + cpsi * cphi,
            spsi * sth * cphi - cpsi * sphi,
        ],
        [-sth, cth * sphi, cth * cphi],
    ]
}

/// `Rᵀ a`: a NED vector in the body frame.
pub fn ned_to_body(r: &[[f64; 3]; 3], a: &[f64; 3]) -> [f64; 3] {
    core::array::from_fn(|j| r[0][j] * a[0] + r[1][j] * a[1] + r[2][j] * a[2])
}

/// `R a`: a body-frame vector in NED.
pub fn body_to_ned(r: &[[f64; 3]; 3], a: &[f64; 3]) -> [f64; 3] {
    core::array::from_fn(|i| r[i][0] * a[0] + r[i][1] * a[1] + r[i][2] * a[2])
}

/// `a` wrapped into `(−π, π]`.
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = 2.0 * core::f64::consts::PI;
    let w = a - two_pi * (a / two_pi).round();
    if w <= -core::f64::consts::PI {
        w + two_pi
    } else {
        w
    }
}

/// `Ok` if every value of `v` is finite, else [`SimError::NonFinite`] naming `what` and the
/// first bad index (the simulator's check of every input it takes).
pub fn check_finite(what: &'static str, v: &[f64]) -> Result<(), SimError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(SimError::NonFinite { what, index }),
        None => Ok(()),
    }
}
