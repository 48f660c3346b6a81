//! Identification groups from the model: the regression of eq. 21 for any vehicle model.
//!
//! # The regressor
//!
//! A group is one state row `i` of the model (the velocity of an actuated DOF, e.g. `u`) and `K`
//! parameter slots (e.g. `x_udot, x_u, x_uu, x_ext`), one of which is the *reference* slot that
//! holds the observer's disturbance (`x_ext`). The regressor is built from the model's exact
//! derivatives (one `Dual64` sweep of `f` per slot) at the observer's point — its estimated
//! state `x̂`, the applied input `u` and its parameter vector `p_obs` (zeroed slots 0, `ŵ` in the
//! reference slot):
//!
//! ```text
//! Φ_j = (∂f_i/∂p_j) / (∂f_i/∂p_ref),     y = p_obs,ref + Σ_{j≠ref} Φ_j p_obs,j
//! ```
//!
//! Why: the observer tracks the true acceleration with its own slots, `f_i(x, p_obs) ≈
//! f_i(x, p_true)`. To first order in the slots, `Σ_j ∂f_i/∂p_j (θ_j − p_obs,j) = 0`; dividing by
//! `∂f_i/∂p_ref` gives `y = Φ' Θ`. For a force balance of the form
//! `v_dot = (N(x, u) + D(v; θ) + θ_ext) / (m − θ_a)` with damping linear in its slots — every
//! BlueROV2 DOF — this is exact, not a linearisation: at `θ_a = 0`, `∂f/∂θ_ext = 1/m`,
//! `∂f/∂θ_a = v_dot/m`, `∂f/∂X_u = v/m`, `∂f/∂X_u|u| = |v|v/m`, so `Φ = [v_dot, v, |v|v, 1]` with
//! `v_dot = (N + ŵ)/m` the observer model's acceleration and `y = ŵ`: eq. 21. A slot the
//! observer keeps at a nominal value (not zeroed) enters `y` through the `Σ Φ_j p_obs,j` term, so
//! `Θ` is always the absolute slot value, ready to be written into the solver.
//!
//! # Where the acceleration comes from
//!
//! [`AccelerationSource::Model`] (default): the ratio above as is, i.e. the acceleration of the
//! observer's process model `(τ + ŵ − C v − g)/M_RB` (eq. 12) at the current estimate. It is
//! smooth (no differentiation of noisy velocities), consistent with `ŵ` (the same model produced
//! it) and costs nothing extra. Its weakness: `ŵ` appears in both `y` and `Φ_a`, so the part of
//! the observer's error in `ŵ` that is not explained by the data pulls the added-mass estimate
//! towards `+m` (errors in variables); keep `q_disturbance` high enough that `ŵ` follows the
//! excitation.
//!
//! [`AccelerationSource::FilteredDifference`]: the group's `inertia` regressor is replaced by
//! the difference quotient of the estimated velocity, `(v̂_k − v̂_{k−1})/dt`, and *every* signal of
//! the regression (`Φ` and `y`) is passed through the same first-order low-pass (time constant
//! `T`). Filtering both sides of a linear regression with constant `Θ` preserves it, so the lag
//! of the filter causes no bias; the noise in `Φ_a` is then independent of the noise in `ŵ`.
//!
//! A vehicle's groups are built by [`IdentificationGroup::from_names`] from its model's state and
//! slot names (an unknown name is an error; the BlueROV2's are in
//! `oc_bluerov2::identification`), and [`observer_config_for_groups`] derives
//! the observer's slot roles from groups (reference slots are disturbance states, the others are
//! zeroed).

use nalgebra::SVector;
use num_dual::Dual64;

use super::eaob::EaobConfig;
use super::rls::{Rls, RlsSettings};
use super::{check_finite, lookup, EstimationError};
use crate::model::{lift, Dynamics};

/// One identification group: state row `state` of `f` and `K` parameter slots.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct IdentificationGroup<const K: usize> {
    /// The state row of the model whose balance is regressed (e.g. the surge velocity `u`).
    pub state: usize,
    /// The identified parameter slots, in the order of `Θ`.
    pub slots: [usize; K],
    /// Position in `slots` of the reference slot (the observer's disturbance, regressor 1).
    pub reference: usize,
    /// Position in `slots` of the added-mass slot, whose regressor is the acceleration
    /// (needed by [`AccelerationSource::FilteredDifference`]).
    pub inertia: Option<usize>,
}

/// An observer configuration measuring every state, with the groups' reference slots as
/// disturbance states and their other slots zeroed (the paper's rigid-body observer); other
/// slots keep `M`'s defaults. Noise levels are [`EaobConfig::from_names`]'s defaults.
pub fn observer_config_for_groups<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NW: usize,
    const K: usize,
>(
    dt: f64,
    groups: &[IdentificationGroup<K>; NW],
) -> Result<EaobConfig<NX, NP, NW, NX>, EstimationError>
where
    M: Dynamics<NX, NU, NP>,
{
    let disturbance: [&str; NW] =
        core::array::from_fn(|i| M::PARAM_NAMES[groups[i].slots[groups[i].reference]]);
    let mut zeroed = [""; NP];
    let mut nz = 0;
    for g in groups {
        for (j, &s) in g.slots.iter().enumerate() {
            if j != g.reference && nz < NP {
                zeroed[nz] = M::PARAM_NAMES[s];
                nz += 1;
            }
        }
    }
    EaobConfig::from_names::<M, NU>(dt, disturbance, &zeroed[..nz], M::STATE_NAMES)
}

impl<const K: usize> IdentificationGroup<K> {
    /// A group from names: the state row, the slots (order of `Θ`), the reference slot and the
    /// optional inertia slot (both must be among `slots`).
    pub fn from_names<M, const NX: usize, const NU: usize, const NP: usize>(
        state: &str,
        slots: [&str; K],
        reference: &str,
        inertia: Option<&str>,
    ) -> Result<Self, EstimationError>
    where
        M: Dynamics<NX, NU, NP>,
    {
        let state = lookup(&M::STATE_NAMES, state, "state")?;
        let mut idx = [0; K];
        for (i, name) in slots.iter().enumerate() {
            idx[i] = lookup(&M::PARAM_NAMES, name, "parameter slot")?;
        }
        let position = |name: &str| {
            slots
                .iter()
                .position(|s| *s == name)
                .ok_or_else(|| EstimationError::UnknownName {
                    what: "slot of the group",
                    name: name.to_string(),
                })
        };
        let reference = position(reference)?;
        let inertia = match inertia {
            Some(n) => Some(position(n)?),
            None => None,
        };
        Self::new::<NX, NP>(state, idx, reference, inertia)
    }

    /// A group from indices (checked against `NX` and `NP`).
    pub fn new<const NX: usize, const NP: usize>(
        state: usize,
        slots: [usize; K],
        reference: usize,
        inertia: Option<usize>,
    ) -> Result<Self, EstimationError> {
        if state >= NX {
            return Err(EstimationError::IndexOutOfRange {
                what: "state",
                index: state,
                len: NX,
            });
        }
        if let Some(&s) = slots.iter().find(|s| **s >= NP) {
            return Err(EstimationError::IndexOutOfRange {
                what: "parameter slot",
                index: s,
                len: NP,
            });
        }
        for i in 0..K {
            if slots[..i].contains(&slots[i]) {
                return Err(EstimationError::InvalidSetting(
                    "slot listed twice in a group",
                ));
            }
        }
        if reference >= K || inertia.is_some_and(|a| a >= K || a == reference) {
            return Err(EstimationError::InvalidSetting(
                "reference/inertia must be distinct positions in the group",
            ));
        }
        Ok(Self {
            state,
            slots,
            reference,
            inertia,
        })
    }

    /// The regressor `Φ` and observation `y` at the observer's point `(x, u, p)` (module docs).
    /// Allocation free: `K` dual sweeps of `f`.
    pub fn regression<M, const NX: usize, const NU: usize, const NP: usize>(
        &self,
        x: &SVector<f64, NX>,
        u: &SVector<f64, NU>,
        p: &SVector<f64, NP>,
    ) -> Result<(SVector<f64, K>, f64), EstimationError>
    where
        M: Dynamics<NX, NU, NP>,
    {
        let xa: [f64; NX] = core::array::from_fn(|i| x[i]);
        let ua: [f64; NU] = core::array::from_fn(|i| u[i]);
        let xd: [Dual64; NX] = lift(&xa);
        let ud: [Dual64; NU] = lift(&ua);
        let mut g = SVector::<f64, K>::zeros();
        for (j, &s) in self.slots.iter().enumerate() {
            let pd: [Dual64; NP] =
                core::array::from_fn(|i| Dual64::new(p[i], if i == s { 1.0 } else { 0.0 }));
            g[j] = M::rhs(&xd, &ud, &pd)[self.state].eps;
        }
        let gref = g[self.reference];
        if !(gref.abs() > f64::MIN_POSITIVE && gref.is_finite()) {
            return Err(EstimationError::DegenerateRegressor {
                state: self.state,
                slot: self.slots[self.reference],
            });
        }
        let phi = g / gref;
        check_finite(phi.as_slice(), "regressor")?;
        let mut y = p[self.slots[self.reference]];
        for (j, &s) in self.slots.iter().enumerate() {
            if j != self.reference {
                y += phi[j] * p[s];
            }
        }
        Ok((phi, y))
    }
}

/// Where the acceleration regressor comes from (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum AccelerationSource {
    /// The observer model's acceleration (the derivative ratio as is).
    Model,
    /// Difference quotient of the estimated velocity, with all signals low-passed alike.
    FilteredDifference {
        /// Sampling period (s).
        dt: f64,
        /// Time constant of the first-order low-pass (s).
        time_constant: f64,
    },
}

/// One group's identifier: the regression of the group fed to an [`Rls`].
#[derive(Debug, Clone)]
pub struct Identifier<const K: usize, const CAP: usize = 64> {
    group: IdentificationGroup<K>,
    rls: Rls<K, CAP>,
    source: AccelerationSource,
    phi_f: SVector<f64, K>,
    y_f: f64,
    v_prev: f64,
    primed: bool,
    x_prev: [f64; 32],
    has_prev: bool,
    last_phi: SVector<f64, K>,
    last_y: f64,
}

impl<const K: usize, const CAP: usize> Identifier<K, CAP> {
    /// An identifier for `group` with RLS `rls` and acceleration `source`.
    pub fn new(
        group: IdentificationGroup<K>,
        rls: Rls<K, CAP>,
        source: AccelerationSource,
    ) -> Result<Self, EstimationError> {
        if let AccelerationSource::FilteredDifference { dt, time_constant } = source {
            if group.inertia.is_none() {
                return Err(EstimationError::InvalidSetting(
                    "FilteredDifference needs the group's inertia slot",
                ));
            }
            if !(dt > 0.0 && dt.is_finite() && time_constant >= 0.0 && time_constant.is_finite()) {
                return Err(EstimationError::InvalidSetting(
                    "dt must be positive, the time constant non-negative",
                ));
            }
        }
        Ok(Self {
            group,
            rls,
            source,
            phi_f: SVector::zeros(),
            y_f: 0.0,
            v_prev: 0.0,
            primed: false,
            x_prev: [0.0; 32],
            has_prev: false,
            last_phi: SVector::zeros(),
            last_y: 0.0,
        })
    }

    /// Forgets the previous sample (the regression's midpoint and the filtered difference) and
    /// keeps the [`Rls`]: for a new run that starts from what an earlier one identified (the
    /// paper trains before it tracks).
    pub fn restart(&mut self) {
        self.phi_f = SVector::zeros();
        self.y_f = 0.0;
        self.v_prev = 0.0;
        self.primed = false;
        self.has_prev = false;
    }

    /// An identifier with a fresh [`Rls`] (`Θ = 0`, `P = I/λ_0`, eq. 28) and the model's
    /// acceleration.
    pub fn with_settings(
        group: IdentificationGroup<K>,
        settings: RlsSettings,
    ) -> Result<Self, EstimationError> {
        Self::new(group, Rls::new(settings)?, AccelerationSource::Model)
    }

    /// One identification step at the observer's estimate `x` (its [`state`]), the applied
    /// input `u` and the observer's parameter vector `p` (its [`params`]). Returns the RLS
    /// prediction error, or `None` for the first sample of a filtered difference (no previous
    /// velocity yet). On error nothing changes.
    ///
    /// [`state`]: super::Eaob::state
    /// [`params`]: super::Eaob::params
    pub fn update<M, const NX: usize, const NU: usize, const NP: usize>(
        &mut self,
        x: &SVector<f64, NX>,
        u: &SVector<f64, NU>,
        p: &SVector<f64, NP>,
    ) -> Result<Option<f64>, EstimationError>
    where
        M: Dynamics<NX, NU, NP>,
    {
        check_finite(x.as_slice(), "estimated state")?;
        check_finite(u.as_slice(), "control")?;
        check_finite(p.as_slice(), "observer parameters")?;
        // The observer's ŵ_k is the disturbance that explains the velocity change over the last
        // interval, i.e. w at its midpoint: evaluate the regressor there too.
        let x_mid = if self.has_prev && NX <= 32 {
            SVector::<f64, NX>::from_fn(|i, _| 0.5 * (x[i] + self.x_prev[i]))
        } else {
            *x
        };
        let (mut phi, mut y) = self.group.regression::<M, NX, NU, NP>(&x_mid, u, p)?;
        if NX <= 32 {
            for i in 0..NX {
                self.x_prev[i] = x[i];
            }
            self.has_prev = true;
        }
        if let AccelerationSource::FilteredDifference { dt, time_constant } = self.source {
            let v = x[self.group.state];
            if !self.primed {
                self.v_prev = v;
                self.primed = true;
                // Start the filter at the current values (acceleration 0).
                if let Some(a) = self.group.inertia {
                    phi[a] = 0.0;
                }
                self.phi_f = phi;
                self.y_f = y;
                return Ok(None);
            }
            if let Some(a) = self.group.inertia {
                phi[a] = (v - self.v_prev) / dt;
            }
            self.v_prev = v;
            let alpha = dt / (time_constant + dt);
            self.phi_f += (phi - self.phi_f) * alpha;
            self.y_f += (y - self.y_f) * alpha;
            phi = self.phi_f;
            y = self.y_f;
        }
        let e = self.rls.update(&phi, y)?;
        self.last_phi = phi;
        self.last_y = y;
        Ok(Some(e))
    }

    /// The estimate `Θ`, in the order of the group's slots.
    pub fn theta(&self) -> &SVector<f64, K> {
        self.rls.theta()
    }

    /// Writes `Θ` into the group's slots of a parameter vector.
    pub fn write_into<const NP: usize>(&self, p: &mut SVector<f64, NP>) {
        for (j, &s) in self.group.slots.iter().enumerate() {
            p[s] = self.rls.theta()[j];
        }
    }

    /// The RLS estimator (λ, `P`, last error, F statistic).
    pub fn rls(&self) -> &Rls<K, CAP> {
        &self.rls
    }

    /// The group.
    pub fn group(&self) -> &IdentificationGroup<K> {
        &self.group
    }

    /// The regressor and observation of the last update.
    pub fn last_regression(&self) -> (&SVector<f64, K>, f64) {
        (&self.last_phi, self.last_y)
    }
}
