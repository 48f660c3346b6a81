//! Online system identification (paper, Section III.A–B and Algorithm 1, lines 5–11).
//!
//! Three parts, each generic over the model type `M: Dynamics<NX, NU, NP>` and over const sizes:
//!
//! - [`Eaob`] ([`eaob`]): the extended active observer, an EKF on the augmented state `[x; w]`
//!   whose process model is the vehicle model with its hydrodynamic slots zeroed (rigid body) and
//!   whose disturbance states `w` sit in chosen parameter slots (the external-force slots), held
//!   constant (`w_dot = 0`). It estimates pose, velocity and the lumped disturbance
//!   `w = τ_env + Δτ` (eq. 10).
//! - [`Rls`] ([`rls`]): recursive least squares with a constant forgetting factor (RLS-FF) or a
//!   variable one stepped by an F-test of the prediction errors (RLS-VFF, eqs. 25–29).
//! - [`IdentificationGroup`] and [`Identifier`] ([`identification`]): per actuated DOF, the
//!   regression `w_i = Φ' Θ` of eq. 21, with the regressor `Φ` built from the model's derivatives
//!   with respect to the group's parameter slots, so a new vehicle model gets identification
//!   without new estimator code.
//!
//! The adaptation loop of one control period is
//!
//! ```text
//! observer.step(&tau, Some(&z))?;                       // eqs. 18–19
//! let p_obs = observer.params();                        // observer slots, w in the ext slots
//! for id in identifiers { id.update::<M, ..>(&observer.state(), &tau, &p_obs)?; }  // eqs. 21–29
//! // id.theta() → written into the solver's parameter slots (done by the adaptive controller)
//! ```
//!
//! Nothing here allocates after construction: every buffer is a fixed-size array or a
//! nalgebra static matrix.

pub mod eaob;
pub mod identification;
pub mod rls;

pub use eaob::{chi2_quantile_999, Eaob, EaobConfig, EaobStats};
pub use identification::{
    observer_config_for_groups, AccelerationSource, IdentificationGroup, Identifier,
};
pub use rls::{Forgetting, Rls, RlsGate, RlsSettings, RlsStats, SampleOutcome, VffSettings};

/// Errors of the estimators. Every fallible call checks its input before it changes any state,
/// so after an error the estimator is exactly as before the call.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EstimationError {
    /// A const-generic size does not match the configuration (e.g. `NA != NX + NW`).
    #[error("dimension mismatch in {what}: expected {expected}, got {got}")]
    DimensionMismatch {
        /// Which size.
        what: &'static str,
        /// The size the configuration implies.
        expected: usize,
        /// The size given.
        got: usize,
    },
    /// A NaN or infinity in an input (measurement, control, regressor, observation).
    #[error("non-finite value in {what} at index {index}")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Component index.
        index: usize,
    },
    /// An index (state, parameter slot) outside its range.
    #[error("{what} index {index} out of range (size {len})")]
    IndexOutOfRange {
        /// Which kind of index.
        what: &'static str,
        /// The index.
        index: usize,
        /// The number of elements.
        len: usize,
    },
    /// A state or parameter-slot name the model does not have.
    #[error("unknown {what} name `{name}`")]
    UnknownName {
        /// `"state"` or `"parameter slot"`.
        what: &'static str,
        /// The name looked up.
        name: String,
    },
    /// A setting outside its valid range (the message says which and why).
    #[error("invalid setting: {0}")]
    InvalidSetting(&'static str),
    /// A matrix that must be positive definite is not (measurement covariance, innovation).
    #[error("{0} is not positive definite")]
    NotPositiveDefinite(&'static str),
    /// The model's derivative with respect to a group's reference (external-force) slot vanishes
    /// at this point, so the regressor of eq. 21 is undefined.
    #[error("∂f/∂p of the reference slot {slot} vanishes in state row {state}")]
    DegenerateRegressor {
        /// The state row of the group.
        state: usize,
        /// The reference parameter slot.
        slot: usize,
    },
    /// The prediction produced a non-finite state or covariance, or a covariance so large that
    /// the innovation covariance no longer factors (model evaluated outside its domain, e.g.
    /// pitch at ±90°); the step was discarded.
    #[error("the prediction diverged (non-finite or numerically meaningless state or covariance)")]
    Diverged,
}

/// Index of `name` in `names`, or an [`EstimationError::UnknownName`].
pub(crate) fn lookup<const N: usize>(
    names: &[&'static str; N],
    name: &str,
    what: &'static str,
) -> Result<usize, EstimationError> {
    names
        .iter()
        .position(|n| *n == name)
        .ok_or_else(|| EstimationError::UnknownName {
            what,
            name: name.to_string(),
        })
}

/// An error if any component of `v` is not finite.
pub(crate) fn check_finite(v: &[f64], what: &'static str) -> Result<(), EstimationError> {
    match v.iter().position(|a| !a.is_finite()) {
        Some(index) => Err(EstimationError::NonFinite { what, index }),
        None => Ok(()),
    }
}
