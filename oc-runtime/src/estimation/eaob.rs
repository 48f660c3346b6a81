//! The extended active observer (EAOB): an EKF on the augmented state `[x; w]` (paper, §III.A).
//!
//! # Model
//!
//! The process model is the vehicle model `f(x, u, p)` evaluated with the observer's parameter
//! vector: the slots marked `zeroed` are 0 (for the paper: every added-mass and damping slot, so
//! `f` is the rigid body of eqs. 10–12), the `NW` `disturbance_slots` carry the disturbance
//! states `w` (for the paper: the external-force slots), and every other slot keeps its value
//! from `params`. Which slots are which is configuration ([`EaobConfig`]), not code. The
//! disturbance is held constant, `w_dot = 0`, so `w` absorbs what the rigid body leaves out:
//! `w = M_A v_dot + D(v) v + τ_env` (eq. 20), in the units of the slots (N, N m).
//!
//! The augmented size `NA` must equal `NX + NW`; stable Rust cannot compute it from the other
//! const parameters, so it is its own parameter and [`Eaob::new`] checks it.
//!
//! # Prediction (eq. 18) and update (eq. 19)
//!
//! Over one period `dt` (in `substeps` equal steps) RK4 integrates
//! `[x; w]_dot = [f(x, u, p(w)); 0]` and, along it, the covariance ODE `P_dot = F P + P F' + Q`,
//! with `F = ∂[f; 0]/∂[x; w]` evaluated exactly at every RK4 stage by [`rhs_linearise`]: the `x`
//! columns are `∂f/∂x`, the `w` columns the `∂f/∂p` columns of the disturbance slots. The
//! covariance ODE is solved in its variation-of-constants form (`Φ` by RK4, see
//! `Eaob::predicted`), which keeps `P` positive semi-definite by construction. `Q = diag(q_state, q_disturbance)` is the process-noise intensity (per
//! second); `q_disturbance` sets how fast `w` may move (random walk).
//!
//! The measurement is a configurable subset `measured` of the states (default: all 12 of the
//! BlueROV2, pose from USBL/depth/AHRS and body velocity from DVL/gyro), so `h(x) = H x` with a
//! selection matrix `H`; components flagged in `wrap_angle` have their innovation wrapped to
//! `(−π, π]`. The gain is `K = P H' (H P H' + R)^{-1}` (Cholesky), the covariance update the
//! Joseph form `P = (I − K H) P (I − K H)' + K R K'`, which stays symmetric positive
//! semi-definite under rounding, unlike `(I − K H) P`. After every prediction and update `P` is
//! symmetrised and its diagonal floored at `min_variance`.
//!
//! Initialisation (eq. 17): [`Eaob::initialise`] with the initial mean `[x_0; w_0]` and
//! `P_0 = diag(p0_state, p0_disturbance)`.
//!
//! # The applied wrench as a measurement (eq. 14)
//!
//! The paper lists `τ = M_RB v_dot + C(v) v + g(η) − w` as a measurement row. With the
//! acceleration `v_dot` taken from the process model, as it must be in an EKF whose state has
//! no acceleration, `v_dot = M_RB^{-1} (τ + w − C(v) v − g(η))` (eq. 12), and substituting gives
//! `h_τ(x, w) = τ` identically, for every `x` and `w`: the predicted measurement equals the
//! applied input, the innovation is zero (or pure actuator noise) and `H_τ = ∂h_τ/∂[x; w] = 0`,
//! so the gain of that row is zero and it changes neither the estimate nor `P`. The row carries
//! no information; it only restates that `τ` is the model's input. What the row expresses is
//! used where it belongs: `τ` enters the process model as the known input `u`, and `w` becomes
//! observable through the velocity measurements (w drives `v_dot`, which integrates into `v`).
//! An *independent* acceleration measurement (an IMU's accelerometer) would make the row
//! informative; that is another sensor model (`measured` rows of an acceleration output), not
//! eq. 14. This observer therefore takes `τ` as the input of [`Eaob::step`] and measures only
//! states.
//!
//! # Robustness
//!
//! A measurement or control with NaN/inf is rejected with [`EstimationError::NonFinite`] before
//! anything changes; `None` as the measurement gives a prediction-only step; a prediction or
//! update that produces non-finite numbers, or a covariance so large that `H P H' + R` no longer
//! factors (the prediction went through the model's singularity at pitch ±90°), is discarded
//! ([`EstimationError::Diverged`]). Nothing allocates after construction.
//!
//! **Innovation gate.** A finite measurement can still be absurd (a DVL glitch of 1e10 m/s).
//! Before the update the normalised innovation squared `d² = y' S⁻¹ y`, `S = H P H' + R`, is
//! compared with `gate` (default: the 99.9 % quantile of χ²(NZ), 33.1 for the 12 measured
//! states of the BlueROV2, [`chi2_quantile_999`]). A measurement with `d² > gate` is rejected:
//! the step keeps the prediction (as with `None`), the estimate and `P` are not corrected, and
//! [`Eaob::stats`] counts it. This is not an error: the call returns `Ok`.
//!
//! **Recovery.** A run of rejections means either a burst of bad samples or an observer that is
//! wrong (the vehicle really moved where the model did not predict). After `recover_after`
//! consecutive rejections (default 10, half a second at 20 Hz), each further rejection
//! multiplies every variance (the diagonal of `P`) by `inflation` (default 4), each capped at
//! `max_variance` (default 1e6; the cap stops the inflation, the predictions in between still
//! grow `P` as during a dropout). `S` grows with `P`, so a consistent measurement stream is
//! accepted again after a few more samples, and the observer is never stuck; a stream of absurd
//! samples (an innovation beyond `sqrt(gate · max_variance)`, ≈ 6 km) stays rejected.
//! Adding a non-negative diagonal keeps `P` symmetric positive definite; the Joseph form and
//! the symmetrisation keep it so under every accepted update.

use core::marker::PhantomData;

use nalgebra::{SMatrix, SVector};

use super::{check_finite, lookup, EstimationError};
use crate::integrator::rhs_linearise;
use crate::model::Dynamics;

/// Configuration of an [`Eaob`] with `NX` states, `NP` parameter slots, `NW` disturbance states
/// and `NZ` measured states.
#[derive(Debug, Clone, PartialEq)]
pub struct EaobConfig<const NX: usize, const NP: usize, const NW: usize, const NZ: usize> {
    /// Sampling period (s): one [`Eaob::step`] predicts over `dt`.
    pub dt: f64,
    /// RK4 substeps per period.
    pub substeps: usize,
    /// Values of the slots that are neither zeroed nor disturbance states.
    pub params: [f64; NP],
    /// Slots set to zero in the process model (the hydrodynamics the disturbance absorbs).
    pub zeroed: [bool; NP],
    /// The slot of each disturbance state (`w_i` is written into slot `disturbance_slots[i]`).
    pub disturbance_slots: [usize; NW],
    /// The measured states, in the order of the measurement vector.
    pub measured: [usize; NZ],
    /// Wrap the innovation of this measurement component to `(−π, π]` (angles).
    pub wrap_angle: [bool; NZ],
    /// Measurement-noise covariance `R` (symmetric positive definite).
    pub r: SMatrix<f64, NZ, NZ>,
    /// Process-noise intensity of the states (diagonal of `Q`, per second).
    pub q_state: [f64; NX],
    /// Process-noise intensity of the disturbance states (random walk, per second).
    pub q_disturbance: [f64; NW],
    /// Initial variance of the states (eq. 17).
    pub p0_state: [f64; NX],
    /// Initial variance of the disturbance states (eq. 17).
    pub p0_disturbance: [f64; NW],
    /// Floor of the diagonal of `P`.
    pub min_variance: f64,
    /// Threshold of the innovation gate: a measurement whose normalised innovation squared
    /// `d² = y' S⁻¹ y` exceeds it is rejected (default: the 99.9 % quantile of χ² with `NZ`
    /// degrees of freedom, [`chi2_quantile_999`]; `f64::INFINITY` turns the gate off).
    pub gate: f64,
    /// After this many consecutive rejections the observer starts to doubt itself rather than
    /// the sensor: every further rejection multiplies the variances by `inflation` (default 10
    /// rejections).
    pub recover_after: usize,
    /// Factor by which each variance (diagonal of `P`) grows per rejection once
    /// `recover_after` is reached (default 4).
    pub inflation: f64,
    /// Cap of each variance under inflation (default 1e6): an inflated observer accepts
    /// any measurement within about `sqrt(gate · max_variance)` of its estimate (≈ 6 km for
    /// the BlueROV2), and nothing beyond, so a stream of absurd samples stays rejected.
    pub max_variance: f64,
}

/// The 99.9 % quantile of the χ² distribution with `dof` degrees of freedom, by the
/// Wilson–Hilferty approximation `k (1 − 2/(9k) + z √(2/(9k)))³` with `z = 3.0902` (the
/// standard normal's 99.9 % quantile); relative error below 1.5 % for `k >= 3` (k = 4: 18.72 against 18.47, k = 12: 33.07
/// against the exact 32.91), exact tables for `k = 1, 2` (10.83, 13.82).
pub fn chi2_quantile_999(dof: usize) -> f64 {
    match dof {
        0 => 0.0,
        1 => 10.828,
        2 => 13.816,
        k => {
            let k = k as f64;
            let a = 2.0 / (9.0 * k);
            k * (1.0 - a + 3.0902 * a.sqrt()).powi(3)
        }
    }
}

/// Counts of the observer's measurement updates ([`Eaob::stats`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct EaobStats {
    /// Measurements accepted (the update was applied).
    pub accepted: usize,
    /// Measurements rejected by the innovation gate (the state and `P` were left as predicted).
    pub rejected: usize,
    /// Rejections in a row up to now (0 after an accepted measurement).
    pub consecutive_rejections: usize,
    /// Times `P` was inflated to recover from a run of rejections.
    pub inflations: usize,
    /// The normalised innovation squared `d²` of the last measurement (accepted or not).
    pub last_nis: f64,
}

impl<const NX: usize, const NP: usize, const NW: usize, const NZ: usize>
    EaobConfig<NX, NP, NW, NZ>
{
    /// A configuration from names: `disturbance` slots hold `w`, `zeroed` slots are set to
    /// zero, the others keep the model's defaults; `measured` are state names. Noise levels get
    /// neutral defaults (`R = 1e-4 I`, `Q_x = 1e-6`, `Q_w = 10`, `P_0 = 1` for states, `100` for
    /// disturbances); the model's angle states (`#[angle]`, [`Dynamics::ANGLE_STATES`]) are
    /// wrapped. Unknown names are errors.
    pub fn from_names<M, const NU: usize>(
        dt: f64,
        disturbance: [&str; NW],
        zeroed: &[&str],
        measured: [&str; NZ],
    ) -> Result<Self, EstimationError>
    where
        M: Dynamics<NX, NU, NP>,
    {
        let mut disturbance_slots = [0; NW];
        for (slot, name) in disturbance_slots.iter_mut().zip(disturbance) {
            *slot = lookup(&M::PARAM_NAMES, name, "parameter slot")?;
        }
        let mut zero = [false; NP];
        for name in zeroed {
            zero[lookup(&M::PARAM_NAMES, name, "parameter slot")?] = true;
        }
        let mut meas = [0; NZ];
        let mut wrap = [false; NZ];
        for i in 0..NZ {
            meas[i] = lookup(&M::STATE_NAMES, measured[i], "state")?;
            wrap[i] = M::ANGLE_STATES[meas[i]];
        }
        Ok(Self {
            dt,
            substeps: M::SUBSTEPS.max(1),
            params: M::PARAM_DEFAULTS,
            zeroed: zero,
            disturbance_slots,
            measured: meas,
            wrap_angle: wrap,
            r: SMatrix::identity() * 1e-4,
            q_state: [1e-6; NX],
            q_disturbance: [10.0; NW],
            p0_state: [1.0; NX],
            p0_disturbance: [100.0; NW],
            min_variance: 1e-12,
            gate: chi2_quantile_999(NZ),
            recover_after: 10,
            inflation: 4.0,
            max_variance: 1e6,
        })
    }
}

/// The EAOB for model `M`; `NA = NX + NW` is the augmented size (checked by [`Eaob::new`]).
#[derive(Debug, Clone)]
pub struct Eaob<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NW: usize,
    const NA: usize,
    const NZ: usize,
> {
    config: EaobConfig<NX, NP, NW, NZ>,
    base: SVector<f64, NP>,
    q: SVector<f64, NA>,
    xa: SVector<f64, NA>,
    p: SMatrix<f64, NA, NA>,
    innovation: SVector<f64, NZ>,
    stats: EaobStats,
    _model: PhantomData<M>,
}

impl<
        M,
        const NX: usize,
        const NU: usize,
        const NP: usize,
        const NW: usize,
        const NA: usize,
        const NZ: usize,
    > Eaob<M, NX, NU, NP, NW, NA, NZ>
where
    M: Dynamics<NX, NU, NP>,
{
    /// Checks the configuration and builds the observer, initialised at `x = 0`, `w = 0` with
    /// `P_0` from the configuration (call [`Eaob::initialise`] for eq. 17).
    pub fn new(config: EaobConfig<NX, NP, NW, NZ>) -> Result<Self, EstimationError> {
        if NA != NX + NW {
            return Err(EstimationError::DimensionMismatch {
                what: "augmented state NA = NX + NW",
                expected: NX + NW,
                got: NA,
            });
        }
        if !(config.dt > 0.0 && config.dt.is_finite()) || config.substeps == 0 {
            return Err(EstimationError::InvalidSetting(
                "dt must be positive and finite, substeps >= 1",
            ));
        }
        for (i, &s) in config.disturbance_slots.iter().enumerate() {
            if s >= NP {
                return Err(EstimationError::IndexOutOfRange {
                    what: "disturbance slot",
                    index: s,
                    len: NP,
                });
            }
            if config.zeroed[s] {
                return Err(EstimationError::InvalidSetting(
                    "a disturbance slot is also marked zeroed",
                ));
            }
            if config.disturbance_slots[..i].contains(&s) {
                return Err(EstimationError::InvalidSetting(
                    "disturbance slot listed twice",
                ));
            }
        }
        for &m in &config.measured {
            if m >= NX {
                return Err(EstimationError::IndexOutOfRange {
                    what: "measured state",
                    index: m,
                    len: NX,
                });
            }
        }
        check_finite(&config.params, "observer parameters")?;
        check_finite(config.r.as_slice(), "R")?;
        let nonneg = |v: &[f64]| v.iter().all(|a| a.is_finite() && *a >= 0.0);
        if !(nonneg(&config.q_state)
            && nonneg(&config.q_disturbance)
            && nonneg(&config.p0_state)
            && nonneg(&config.p0_disturbance)
            && config.min_variance >= 0.0)
        {
            return Err(EstimationError::InvalidSetting(
                "Q, P_0 and the variance floor must be finite and non-negative",
            ));
        }
        if config.gate.is_nan() || config.gate <= 0.0 {
            return Err(EstimationError::InvalidSetting("the gate must be positive"));
        }
        let inflation_ok = config.inflation >= 1.0 && config.inflation.is_finite();
        let variance_ok = config.max_variance > 0.0 && config.max_variance.is_finite();
        if !inflation_ok || !variance_ok || config.recover_after == 0 {
            return Err(EstimationError::InvalidSetting(
                "inflation must be finite and >= 1, max_variance positive, recover_after >= 1",
            ));
        }
        if (config.r + config.r.transpose()).cholesky().is_none() {
            return Err(EstimationError::NotPositiveDefinite("R"));
        }
        let mut base = SVector::<f64, NP>::from_column_slice(&config.params);
        for (b, &z) in base.iter_mut().zip(&config.zeroed) {
            if z {
                *b = 0.0;
            }
        }
        let q = SVector::<f64, NA>::from_fn(|i, _| {
            if i < NX {
                config.q_state[i]
            } else {
                config.q_disturbance[i - NX]
            }
        });
        let mut obs = Self {
            config,
            base,
            q,
            xa: SVector::zeros(),
            p: SMatrix::zeros(),
            innovation: SVector::zeros(),
            stats: EaobStats::default(),
            _model: PhantomData,
        };
        obs.initialise(&SVector::zeros(), &SVector::zeros())?;
        Ok(obs)
    }

    /// Eq. 17: sets the estimate to `[x0; w0]` and `P` to `diag(p0_state, p0_disturbance)`.
    pub fn initialise(
        &mut self,
        x0: &SVector<f64, NX>,
        w0: &SVector<f64, NW>,
    ) -> Result<(), EstimationError> {
        check_finite(x0.as_slice(), "initial state")?;
        check_finite(w0.as_slice(), "initial disturbance")?;
        for i in 0..NX {
            self.xa[i] = x0[i];
        }
        for i in 0..NW {
            self.xa[NX + i] = w0[i];
        }
        self.p = SMatrix::zeros();
        for i in 0..NA {
            self.p[(i, i)] = if i < NX {
                self.config.p0_state[i]
            } else {
                self.config.p0_disturbance[i - NX]
            }
            .max(self.config.min_variance);
        }
        self.innovation = SVector::zeros();
        self.stats.consecutive_rejections = 0;
        Ok(())
    }

    /// One period: prediction over `dt` with the applied wrench `u` (eq. 18), then the update
    /// with the measurement `z` (eq. 19) if there is one. On error nothing changes.
    pub fn step(
        &mut self,
        u: &SVector<f64, NU>,
        z: Option<&SVector<f64, NZ>>,
    ) -> Result<(), EstimationError> {
        check_finite(u.as_slice(), "control")?;
        if let Some(z) = z {
            check_finite(z.as_slice(), "measurement")?;
        }
        let (mut xa, mut p) = self.predicted(u)?;
        let mut innovation = self.innovation;
        let mut stats = self.stats;
        if let Some(z) = z {
            self.corrected(&mut xa, &mut p, z, &mut innovation, &mut stats)?;
        }
        self.xa = xa;
        self.p = p;
        self.innovation = innovation;
        self.stats = stats;
        Ok(())
    }

    /// Prediction only (eq. 18).
    pub fn predict(&mut self, u: &SVector<f64, NU>) -> Result<(), EstimationError> {
        self.step(u, None)
    }

    /// Update only (eq. 19) with the measurement `z`.
    pub fn update(&mut self, z: &SVector<f64, NZ>) -> Result<(), EstimationError> {
        check_finite(z.as_slice(), "measurement")?;
        let (mut xa, mut p, mut innovation) = (self.xa, self.p, self.innovation);
        let mut stats = self.stats;
        self.corrected(&mut xa, &mut p, z, &mut innovation, &mut stats)?;
        self.xa = xa;
        self.p = p;
        self.innovation = innovation;
        self.stats = stats;
        Ok(())
    }

    /// The observer's parameter vector for the augmented state `xa`.
    fn params_of(&self, xa: &SVector<f64, NA>) -> SVector<f64, NP> {
        let mut p = self.base;
        for (i, &s) in self.config.disturbance_slots.iter().enumerate() {
            p[s] = xa[NX + i];
        }
        p
    }

    /// `[f; 0]` at `xa` and `F Φ` (the tangent-linear map of the augmented dynamics applied to
    /// `phi`).
    fn derivative(
        &self,
        xa: &SVector<f64, NA>,
        phi: &SMatrix<f64, NA, NA>,
        u: &SVector<f64, NU>,
    ) -> (SVector<f64, NA>, SMatrix<f64, NA, NA>) {
        let x = SVector::<f64, NX>::from_fn(|i, _| xa[i]);
        let lin = rhs_linearise::<M, NX, NU, NP>(&x, u, &self.params_of(xa));
        let mut f = SMatrix::<f64, NA, NA>::zeros();
        let mut dx = SVector::<f64, NA>::zeros();
        for r in 0..NX {
            dx[r] = lin.f[r];
            for c in 0..NX {
                f[(r, c)] = lin.dfdx[(r, c)];
            }
            for (i, &s) in self.config.disturbance_slots.iter().enumerate() {
                f[(r, NX + i)] = lin.dfdp[(r, s)];
            }
        }
        (dx, f * phi)
    }

    /// Eq. 18 over `dt`: RK4 on the state, and on the covariance ODE `P_dot = F P + P F' + Q` in
    /// its variation-of-constants form `P(t+h) = Φ P Φ' + ∫ Φ Q Φ'`, with the transition matrix
    /// `Φ` integrated by RK4 along the state (`Φ_dot = F Φ`, `Φ(t) = I`) and the `Q` integral by
    /// the trapezoidal rule `h/2 (Φ Q Φ' + Q)`. This solves the same ODE to the same order as
    /// RK4 applied to `P` directly, but stays positive semi-definite by construction (direct RK4
    /// on `P` was measured to produce negative eigenvalues of −4e-7 at `dt = 0.05` for the
    /// BlueROV2 when `P` has small eigenvalues).
    fn predicted(
        &self,
        u: &SVector<f64, NU>,
    ) -> Result<(SVector<f64, NA>, SMatrix<f64, NA, NA>), EstimationError> {
        let h = self.config.dt / self.config.substeps as f64;
        let (mut xa, mut p) = (self.xa, self.p);
        let q = SMatrix::<f64, NA, NA>::from_diagonal(&self.q);
        for _ in 0..self.config.substeps {
            let phi0 = SMatrix::<f64, NA, NA>::identity();
            let (k1x, k1p) = self.derivative(&xa, &phi0, u);
            let (k2x, k2p) = self.derivative(&(xa + k1x * (0.5 * h)), &(phi0 + k1p * (0.5 * h)), u);
            let (k3x, k3p) = self.derivative(&(xa + k2x * (0.5 * h)), &(phi0 + k2p * (0.5 * h)), u);
            let (k4x, k4p) = self.derivative(&(xa + k3x * h), &(phi0 + k3p * h), u);
            xa += (k1x + (k2x + k3x) * 2.0 + k4x) * (h / 6.0);
            let phi = phi0 + (k1p + (k2p + k3p) * 2.0 + k4p) * (h / 6.0);
            p = phi * p * phi.transpose() + (phi * q * phi.transpose() + q) * (0.5 * h);
        }
        self.condition(&mut p);
        if !(xa.iter().all(|a| a.is_finite()) && p.iter().all(|a| a.is_finite())) {
            return Err(EstimationError::Diverged);
        }
        Ok((xa, p))
    }

    /// The measurement update (eq. 19, Joseph form) applied to `(xa, p)`, behind the innovation
    /// gate: a rejected measurement leaves `xa` as it is and `p` as it is (or inflated, once
    /// `recover_after` rejections are in a row); `stats` counts either outcome.
    fn corrected(
        &self,
        xa: &mut SVector<f64, NA>,
        p: &mut SMatrix<f64, NA, NA>,
        z: &SVector<f64, NZ>,
        innovation: &mut SVector<f64, NZ>,
        stats: &mut EaobStats,
    ) -> Result<(), EstimationError> {
        let m = &self.config.measured;
        let mut y = SVector::<f64, NZ>::zeros();
        for i in 0..NZ {
            y[i] = z[i] - xa[m[i]];
            if self.config.wrap_angle[i] {
                y[i] = wrap_pi(y[i]);
            }
        }
        // P H' (NA × NZ) and S = H P H' + R.
        let pht = SMatrix::<f64, NA, NZ>::from_fn(|r, c| p[(r, m[c])]);
        let s = SMatrix::<f64, NZ, NZ>::from_fn(|r, c| p[(m[r], m[c])] + self.config.r[(r, c)]);
        // R is positive definite (checked by `new`) and H P H' positive semi-definite, so S can
        // only fail to factor when P has lost its meaning numerically (a prediction through the
        // model's singularity, e.g. pitch at ±90°): that is a divergence, not bad input.
        let chol = s.cholesky().ok_or(EstimationError::Diverged)?;
        // The gate: d² = y' S⁻¹ y against the χ² threshold.
        let nis = y.dot(&chol.solve(&y));
        stats.last_nis = nis;
        if !(nis <= self.config.gate) {
            stats.rejected += 1;
            stats.consecutive_rejections += 1;
            if stats.consecutive_rejections >= self.config.recover_after {
                // Each variance grows by `inflation` (to at most `max_variance`): a diagonal
                // matrix added to P, which keeps it positive definite and improves its
                // conditioning (scaling all of P would keep its rounding at the scale of P).
                let mut grown = false;
                for i in 0..NA {
                    let v = p[(i, i)];
                    let target = (v * self.config.inflation).min(self.config.max_variance);
                    if target > v {
                        p[(i, i)] = target;
                        grown = true;
                    }
                }
                if grown {
                    stats.inflations += 1;
                }
            }
            return Ok(());
        }
        let k: SMatrix<f64, NA, NZ> = chol.solve(&pht.transpose()).transpose();
        *xa += k * y;
        // Joseph form: (I − K H) P (I − K H)' + K R K'.
        let mut a = SMatrix::<f64, NA, NA>::identity();
        for c in 0..NZ {
            for r in 0..NA {
                a[(r, m[c])] -= k[(r, c)];
            }
        }
        *p = a * *p * a.transpose() + k * self.config.r * k.transpose();
        self.condition(p);
        if !(xa.iter().all(|v| v.is_finite()) && p.iter().all(|v| v.is_finite())) {
            return Err(EstimationError::Diverged);
        }
        *innovation = y;
        stats.accepted += 1;
        stats.consecutive_rejections = 0;
        Ok(())
    }

    /// Symmetrises `p` and floors its diagonal.
    fn condition(&self, p: &mut SMatrix<f64, NA, NA>) {
        *p = (*p + p.transpose()) * 0.5;
        for i in 0..NA {
            if p[(i, i)] < self.config.min_variance {
                p[(i, i)] = self.config.min_variance;
            }
        }
    }

    /// The estimated states `x̂`.
    pub fn state(&self) -> SVector<f64, NX> {
        SVector::from_fn(|i, _| self.xa[i])
    }

    /// The estimated disturbance `ŵ` (in the order of `disturbance_slots`).
    pub fn disturbance(&self) -> SVector<f64, NW> {
        SVector::from_fn(|i, _| self.xa[NX + i])
    }

    /// The augmented estimate `[x̂; ŵ]`.
    pub fn augmented(&self) -> &SVector<f64, NA> {
        &self.xa
    }

    /// The error covariance `P` of `[x; w]`.
    pub fn covariance(&self) -> &SMatrix<f64, NA, NA> {
        &self.p
    }

    /// The observer's parameter vector: zeroed slots 0, disturbance slots `ŵ`, others as
    /// configured. This is the `p` at which the identification regressors are evaluated.
    pub fn params(&self) -> SVector<f64, NP> {
        self.params_of(&self.xa)
    }

    /// The innovation `z − h(x̂_{k|k−1})` of the last update.
    pub fn innovation(&self) -> &SVector<f64, NZ> {
        &self.innovation
    }

    /// Counts of accepted and rejected measurements, and the last normalised innovation.
    pub fn stats(&self) -> &EaobStats {
        &self.stats
    }

    /// The configuration.
    pub fn config(&self) -> &EaobConfig<NX, NP, NW, NZ> {
        &self.config
    }
}

/// `a` wrapped to `(−π, π]`.
fn wrap_pi(a: f64) -> f64 {
    use core::f64::consts::PI;
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w <= -PI {
        w + 2.0 * PI
    } else {
        w
    }
}
