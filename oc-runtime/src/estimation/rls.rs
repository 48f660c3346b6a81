//! Recursive least squares with a constant (RLS-FF) or a variable forgetting factor (RLS-VFF).
//!
//! Both share one update (eq. 29): for a regressor `Φ_k` (K entries) and an observation `y_k`,
//!
//! ```text
//! e_k = y_k − Θ_{k−1}' Φ_k                                   (eq. 26, the prediction error)
//! K_k = P_{k−1} Φ_k / (λ_k + Φ_k' P_{k−1} Φ_k)
//! Θ_k = Θ_{k−1} + K_k e_k
//! P_k = (P_{k−1} − K_k Φ_k' P_{k−1}) / λ_k                   (eq. 29)
//! ```
//!
//! initialised with `Θ_0 = 0`, `P_0 = I/λ_0` (eq. 28) unless a custom `Θ_0`, `P_0` is given.
//!
//! # The variable forgetting factor (eqs. 25, 27)
//!
//! The last `d` prediction errors are kept in a ring buffer of fixed capacity `CAP` (a const
//! generic, `n < d <= CAP`, no allocation in [`Rls::update`]). The F statistic compares the
//! variance of the short window (the last `n` errors, each window about its own mean, divided by
//! its length as in eq. 25) with that of the long window (the last `d`):
//! `F_k = σ²_n / σ²_d`, and `λ_k = λ_{k−1} + Δλ` if `F_k < γ`, `λ_{k−1} − Δλ` otherwise, clamped
//! to `[λ_min, λ_max]` (the up and down steps may differ: `step`, `step_down`).
//!
//! Guards for what the paper leaves open:
//! - **start-up**: until `d` errors have been seen, λ is held at `λ_0` and no F statistic is
//!   reported;
//! - **zero long-window variance** (`σ²_d <= variance_floor`, default `1e-18`: errors at
//!   rounding level count as zero): then `σ²_n` is zero too (the short
//!   window is part of the long one), nothing has changed, and `F = 0` (λ steps up);
//! - **covariance wind-up** (λ < 1 with poor excitation makes `P` grow like `λ^-k` in the
//!   unexcited directions): after each update `P` is symmetrised and, if its trace exceeds
//!   `max_trace`, scaled down to that trace.
//!
//! # The threshold γ
//!
//! With stationary white prediction errors, `σ²_n / σ²_d` fluctuates around 1 (its mean is
//! slightly below 1 because of the `1/n` normalisation; with `n = 10`, `d = 50` it exceeds 0.8
//! most of the time). The paper's `γ = 0.8` therefore lowers λ whenever the errors are at a
//! stationary noise floor, and raises it only while the errors shrink (converging estimate,
//! `σ²_n < 0.8 σ²_d`): this is the behaviour of the paper's Fig. 3 for a noise-free,
//! converging regression, but with noisy data λ drifts to `λ_min`. A threshold above the
//! fluctuation range of F under the null hypothesis keeps λ at its maximum at a stationary noise
//! floor; but the F test detects a *change* of the error variance, and once the long window is
//! full of the larger errors after a change F returns to ≈ 1, so with a symmetric `Δλ` of 0.01 λ
//! only dips by ≈ `n Δλ` = 0.1 and the re-convergence is slow. Measured on a step of Θ
//! (`estimation_rls.rs`, 6 seeds, noise 0.1): `γ = 1.5` with `Δλ = 0.01` both ways was at best as
//! fast as RLS-FF(0.99); lower γ or larger down-steps made false alarms feed themselves (lower λ →
//! noisier Θ → larger errors → more alarms). What worked on every seed: a high threshold, rare
//! false alarms, and a large down-step, so one alarm burst lowers λ enough to forget: `γ = 3`,
//! `Δλ_down = 0.1`, `Δλ_up = 0.01`. The upper bound matters as much: with `λ_max = 1` the memory
//! becomes infinite at a stationary floor and no burst can discount it (measured: no
//! re-convergence within 1500 samples); `λ_max = 0.999` (memory ≈ 1000 samples) tracks.
//! All of these are settings: [`VffSettings::default`] is the paper's (`γ = 0.8`,
//! `Δλ = 0.01` both ways, `λ ∈ [0.5, 1]`); [`VffSettings::noise_robust`] is `γ = 3`,
//! `Δλ_up = 0.01`, `Δλ_down = 0.1`, `λ ∈ [0.5, 0.999]`. The tests in
//! `oc-runtime/tests/runtime/estimation_rls.rs` measure both.
//!
//! # Robustness (the sample gate, [`RlsGate`])
//!
//! Every finite sample passes three checks before it changes anything; a rejected sample leaves
//! `Θ`, `P`, λ and the error window as they were and is counted ([`Rls::stats`],
//! [`Rls::last_outcome`]); only a NaN/inf is an error ([`EstimationError::NonFinite`]).
//!
//! 1. **Hard range** (`max_abs`, default 1e12): `|y|`, `|e|` and every `|Φ_i|` must not exceed
//!    it. No force, moment or regressor of the BlueROV2 comes within nine orders of magnitude of
//!    it, and squares of such numbers are far from overflow, so `Θ` and `P` stay finite.
//! 2. **Relative gates**, after `warmup` (10) accepted samples: `‖Φ‖∞` must not exceed
//!    `regressor_gate` (100) times the running mean of the accepted `‖Φ‖∞`, and the error
//!    normalised by its predicted spread, `r = e² λ / (λ + Φ' P Φ)`, must not exceed
//!    `error_gate²` (10²) times the running mean of the accepted `r`, floored at `min_scale`
//!    (1e-6, so a fit at rounding level does not reject its own rounding; the running means are
//!    plain means over the first 50 accepted samples, then exponential with weight 1/50).
//!    After `recover_after` (5) relative rejections in a row, the next sample in the hard range
//!    is accepted and the running scales restart from it: a lasting change of the data (a new
//!    vehicle, a new manoeuvre) costs five samples, a short burst of outliers is ignored by
//!    `Θ` and `P`. The error of a sample rejected for its error still enters the F test's
//!    window (RLS-VFF), clipped to the gate's bound, so λ reacts at once to errors that grew
//!    (the change of variance the F test exists to detect) while `Θ` and `P` wait.
//!    During the warm-up only the hard range and the positive-definiteness check apply: a
//!    fresh estimator has no scale to compare with, and a large sample in its first ten is
//!    taken (and forgotten at the rate λ sets).
//! 3. **Positive definiteness**: `P` is updated in Joseph form
//!    `((I − K Φ') P (I − K Φ')' + λ K K') / λ`, symmetrised, its trace bounded by `max_trace`,
//!    and the result must factor (Cholesky); if it does not, or `Θ` would not be finite, the
//!    sample is rejected (`IllConditioned`). So `P` is symmetric positive definite after every
//!    call, whatever the input.

use nalgebra::{SMatrix, SVector};

use super::{check_finite, EstimationError};

/// Settings of the variable forgetting factor (eqs. 25, 27).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct VffSettings {
    /// Short window `n` (samples).
    pub short_window: usize,
    /// Long window `d` (samples), `n < d <= CAP`.
    pub long_window: usize,
    /// Threshold `γ` of the F test.
    pub gamma: f64,
    /// Step `Δλ` of the forgetting factor when `F < γ` (λ up).
    pub step: f64,
    /// Step of the forgetting factor when `F >= γ` (λ down); the paper uses one `Δλ` for both.
    pub step_down: f64,
    /// Lower bound of λ.
    pub lambda_min: f64,
    /// Upper bound of λ.
    pub lambda_max: f64,
    /// Initial λ (held during start-up; also `P_0 = I/λ_0`).
    pub lambda_initial: f64,
    /// A long-window variance at or below this counts as zero.
    pub variance_floor: f64,
}

impl Default for VffSettings {
    /// The paper's values: `n = 10`, `d = 50`, `γ = 0.8`; `Δλ = 0.01`, `λ ∈ [0.5, 1]`,
    /// `λ_0 = 0.98`.
    fn default() -> Self {
        Self {
            short_window: 10,
            long_window: 50,
            gamma: 0.8,
            step: 0.01,
            step_down: 0.01,
            lambda_min: 0.5,
            lambda_max: 1.0,
            lambda_initial: 0.98,
            variance_floor: 1e-18,
        }
    }
}

impl VffSettings {
    /// The paper's windows with `γ = 3`, `Δλ_up = 0.01`, `Δλ_down = 0.1`, `λ_max = 0.999`: λ
    /// stays at its maximum when the prediction errors are stationary noise, drops fast when
    /// their variance jumps, and the memory stays finite (see the module docs).
    pub fn noise_robust() -> Self {
        Self {
            gamma: 3.0,
            step_down: 0.1,
            lambda_max: 0.999,
            ..Self::default()
        }
    }
}

/// Constant or variable forgetting factor.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Forgetting {
    /// RLS-FF: constant λ (the paper's baseline: 0.98).
    Constant(f64),
    /// RLS-VFF: λ stepped by the F test.
    Variable(VffSettings),
}

/// The sample gate of an [`Rls`] (see the module docs, "Robustness").
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RlsGate {
    /// Hard range: a sample with `|y|`, `|e|` or any `|Φ_i|` above it is always rejected
    /// (default 1e12; squares and products of such numbers stay far from overflow).
    pub max_abs: f64,
    /// A sample whose normalised error `e / sqrt(1 + Φ' P Φ / λ)` exceeds `error_gate` running
    /// RMS values of the accepted ones is rejected (default 10).
    pub error_gate: f64,
    /// A sample whose `‖Φ‖∞` exceeds `regressor_gate` times the running mean of the accepted
    /// ones is rejected (default 100).
    pub regressor_gate: f64,
    /// Floor of the running mean square of the normalised errors (default 1e-6, in the
    /// observation's units squared): errors below `error_gate · sqrt(min_scale)` always pass,
    /// so a regression fitted to rounding level does not reject its own rounding.
    pub min_scale: f64,
    /// Accepted samples before the relative gates apply (default 10).
    pub warmup: usize,
    /// After this many relative rejections in a row the next sample within the hard range is
    /// accepted and the running scales restart from it (default 5): a lasting change of the
    /// data is followed, not rejected for ever.
    pub recover_after: usize,
}

impl Default for RlsGate {
    fn default() -> Self {
        Self {
            max_abs: 1e12,
            error_gate: 10.0,
            regressor_gate: 100.0,
            min_scale: 1e-6,
            warmup: 10,
            recover_after: 5,
        }
    }
}

impl RlsGate {
    /// Only the hard range (1e12) and the positive definiteness check: no relative gate.
    pub fn off() -> Self {
        Self {
            error_gate: f64::INFINITY,
            regressor_gate: f64::INFINITY,
            ..Self::default()
        }
    }
}

/// Settings of an [`Rls`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RlsSettings {
    /// The forgetting factor.
    pub forgetting: Forgetting,
    /// Upper bound of `trace(P)` (anti wind-up); `P` is scaled down when it exceeds it.
    pub max_trace: f64,
    /// Which samples are accepted.
    #[cfg_attr(feature = "serde", serde(default))]
    pub gate: RlsGate,
}

impl RlsSettings {
    /// RLS-FF with constant `lambda`.
    pub fn constant(lambda: f64) -> Self {
        Self {
            forgetting: Forgetting::Constant(lambda),
            max_trace: 1e8,
            gate: RlsGate::default(),
        }
    }

    /// RLS-VFF with `vff`.
    pub fn variable(vff: VffSettings) -> Self {
        Self {
            forgetting: Forgetting::Variable(vff),
            max_trace: 1e8,
            gate: RlsGate::default(),
        }
    }
}

/// Why the last sample was not used ([`Rls::last_outcome`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub enum SampleOutcome {
    /// The sample updated `Θ` and `P`.
    Accepted,
    /// `|y|`, `|e|` or a `|Φ_i|` beyond the hard range.
    OutOfRange,
    /// The normalised error beyond `error_gate` running RMS values.
    ErrorOutlier,
    /// `‖Φ‖∞` beyond `regressor_gate` times its running mean.
    RegressorOutlier,
    /// The update would have left `P` not positive definite (it did not factor).
    IllConditioned,
}

/// Counts of an [`Rls`]'s samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct RlsStats {
    /// Samples that updated the estimate.
    pub accepted: usize,
    /// Samples rejected (any reason but a non-finite input, which is an error).
    pub rejected: usize,
    /// Relative rejections in a row up to now.
    pub consecutive_rejections: usize,
    /// Times the running scales restarted after `recover_after` rejections in a row.
    pub recoveries: usize,
}

/// Recursive least squares for `K` parameters; `CAP` is the capacity of the error window
/// (used by RLS-VFF, must be at least the long window `d`).
#[derive(Debug, Clone)]
pub struct Rls<const K: usize, const CAP: usize = 64> {
    settings: RlsSettings,
    theta: SVector<f64, K>,
    p: SMatrix<f64, K, K>,
    lambda: f64,
    last_error: f64,
    f_statistic: Option<f64>,
    errors: [f64; CAP],
    head: usize,
    seen: usize,
    /// Running mean square of the accepted normalised errors.
    error_scale: f64,
    /// Running mean of the accepted `‖Φ‖∞`.
    regressor_scale: f64,
    stats: RlsStats,
    outcome: SampleOutcome,
}

impl<const K: usize, const CAP: usize> Rls<K, CAP> {
    /// An estimator initialised as in eq. 28: `Θ = 0`, `P = I/λ_0`.
    pub fn new(settings: RlsSettings) -> Result<Self, EstimationError> {
        let lambda0 = validate::<CAP>(&settings)?;
        Self::with_initial(settings, SVector::zeros(), SMatrix::identity() / lambda0)
    }

    /// An estimator with a custom initial estimate `theta0` and covariance `p0` (symmetric
    /// positive definite).
    pub fn with_initial(
        settings: RlsSettings,
        theta0: SVector<f64, K>,
        p0: SMatrix<f64, K, K>,
    ) -> Result<Self, EstimationError> {
        let lambda = validate::<CAP>(&settings)?;
        check_finite(theta0.as_slice(), "initial theta")?;
        check_finite(p0.as_slice(), "initial covariance")?;
        let p = (p0 + p0.transpose()) * 0.5;
        if p.cholesky().is_none() {
            return Err(EstimationError::NotPositiveDefinite(
                "initial RLS covariance",
            ));
        }
        Ok(Self {
            settings,
            theta: theta0,
            p,
            lambda,
            last_error: 0.0,
            f_statistic: None,
            errors: [0.0; CAP],
            head: 0,
            seen: 0,
            error_scale: 0.0,
            regressor_scale: 0.0,
            stats: RlsStats::default(),
            outcome: SampleOutcome::Accepted,
        })
    }

    /// One step with regressor `phi` and observation `y`; returns the prediction error `e_k` of
    /// eq. 26. A non-finite input is an error and leaves the estimator unchanged; a finite sample
    /// outside the gate is rejected (returns `Ok(e)`, leaves `Θ` and `P` unchanged, and is
    /// counted: [`Rls::last_outcome`], [`Rls::stats`]; only the F test's window sees a clipped
    /// error, see the module docs).
    pub fn update(&mut self, phi: &SVector<f64, K>, y: f64) -> Result<f64, EstimationError> {
        check_finite(phi.as_slice(), "regressor")?;
        check_finite(&[y], "observation")?;
        let gate = self.settings.gate;
        let phi_max = phi.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let e = y - self.theta.dot(phi);
        if !(phi_max <= gate.max_abs && y.abs() <= gate.max_abs && e.abs() <= gate.max_abs) {
            return Ok(self.reject(e, SampleOutcome::OutOfRange, false));
        }
        let lambda_prev = self.lambda;
        let pphi = self.p * phi;
        let denom = lambda_prev + phi.dot(&pphi);
        // The error normalised by its predicted spread (P is the covariance over σ²).
        let r = e * e * lambda_prev / denom;
        let mut recovering = false;
        if self.stats.accepted >= gate.warmup {
            let outcome = if !(phi_max <= gate.regressor_gate * self.regressor_scale) {
                Some(SampleOutcome::RegressorOutlier)
            } else if !(r
                <= gate.error_gate * gate.error_gate * self.error_scale.max(gate.min_scale))
            {
                Some(SampleOutcome::ErrorOutlier)
            } else {
                None
            };
            if let Some(outcome) = outcome {
                if self.stats.consecutive_rejections < gate.recover_after {
                    if outcome == SampleOutcome::ErrorOutlier {
                        // The F test still sees that the errors grew, clipped at the gate.
                        let bound = gate.error_gate
                            * (self.error_scale.max(gate.min_scale) * denom / lambda_prev).sqrt();
                        self.lambda = self.vff_step(e.clamp(-bound, bound));
                    }
                    return Ok(self.reject(e, outcome, true));
                }
                recovering = true;
            }
        }
        // The forgetting factor of this sample (eqs. 25, 27), kept aside until P is known good.
        let saved = (
            self.errors[self.head],
            self.head,
            self.seen,
            self.f_statistic,
        );
        let lambda = self.vff_step(e);
        // Joseph form of eq. 29, `P = ((I − K Φ') P (I − K Φ')' + λ K K') / λ`: equal to
        // `(P − K Φ' P) / λ` in exact arithmetic, symmetric positive semi-definite under rounding.
        let k = pphi / (lambda + phi.dot(&pphi));
        let a = SMatrix::<f64, K, K>::identity() - k * phi.transpose();
        let mut p = (a * self.p * a.transpose() + k * k.transpose() * lambda) / lambda;
        p = (p + p.transpose()) * 0.5;
        let trace = p.trace();
        if trace > self.settings.max_trace {
            p *= self.settings.max_trace / trace;
        }
        let theta = self.theta + k * e;
        if !(theta.iter().all(|v| v.is_finite()) && p.cholesky().is_some()) {
            (self.errors[saved.1], self.head, self.seen, self.f_statistic) = saved;
            return Ok(self.reject(e, SampleOutcome::IllConditioned, false));
        }
        self.theta = theta;
        self.p = p;
        self.lambda = lambda;
        self.last_error = e;
        // Running scales: a plain mean over the first 50 samples, then exponential (1/50).
        let n = self.stats.accepted + 1;
        let alpha = (1.0 / n as f64).max(0.02);
        if recovering {
            self.error_scale = r;
            self.regressor_scale = phi_max;
            self.stats.recoveries += 1;
        } else {
            self.error_scale += alpha * (r - self.error_scale);
            self.regressor_scale += alpha * (phi_max - self.regressor_scale);
        }
        self.stats.accepted = n;
        self.stats.consecutive_rejections = 0;
        self.outcome = SampleOutcome::Accepted;
        Ok(e)
    }

    /// Pushes `e` into the error window and returns the forgetting factor the F test gives
    /// (eqs. 25, 27); λ itself is not changed. RLS-FF: the constant λ.
    fn vff_step(&mut self, e: f64) -> f64 {
        let mut lambda = self.lambda;
        if let Forgetting::Variable(vff) = self.settings.forgetting {
            self.errors[self.head] = e;
            self.head = (self.head + 1) % CAP;
            self.seen = self.seen.saturating_add(1);
            if self.seen >= vff.long_window {
                let var_n = self.window_variance(vff.short_window);
                let var_d = self.window_variance(vff.long_window);
                let f = if var_d > vff.variance_floor {
                    var_n / var_d
                } else {
                    0.0
                };
                self.f_statistic = Some(f);
                let stepped = if f < vff.gamma {
                    lambda + vff.step
                } else {
                    lambda - vff.step_down
                };
                lambda = stepped.clamp(vff.lambda_min, vff.lambda_max);
            }
        }
        lambda
    }

    /// Counts a rejected sample and returns its error.
    fn reject(&mut self, e: f64, outcome: SampleOutcome, relative: bool) -> f64 {
        self.stats.rejected += 1;
        if relative {
            self.stats.consecutive_rejections += 1;
        }
        self.outcome = outcome;
        e
    }

    /// Variance about its own mean of the last `len` errors (divided by `len`, eq. 25).
    fn window_variance(&self, len: usize) -> f64 {
        let at = |i: usize| self.errors[(self.head + CAP - 1 - i) % CAP];
        let mean = (0..len).map(at).sum::<f64>() / len as f64;
        (0..len).map(|i| (at(i) - mean).powi(2)).sum::<f64>() / len as f64
    }

    /// The estimate `Θ`.
    pub fn theta(&self) -> &SVector<f64, K> {
        &self.theta
    }

    /// The covariance `P`.
    pub fn covariance(&self) -> &SMatrix<f64, K, K> {
        &self.p
    }

    /// The current forgetting factor λ.
    pub fn lambda(&self) -> f64 {
        self.lambda
    }

    /// The prediction error `e_k` of the last update.
    pub fn last_error(&self) -> f64 {
        self.last_error
    }

    /// The F statistic of the last update (`None` for RLS-FF and during start-up).
    pub fn f_statistic(&self) -> Option<f64> {
        self.f_statistic
    }

    /// Number of updates so far.
    pub fn samples(&self) -> usize {
        self.seen
    }

    /// Accepted and rejected samples.
    pub fn stats(&self) -> &RlsStats {
        &self.stats
    }

    /// What happened to the last sample.
    pub fn last_outcome(&self) -> SampleOutcome {
        self.outcome
    }

    /// The settings.
    pub fn settings(&self) -> &RlsSettings {
        &self.settings
    }
}

/// Checks the settings; returns the initial λ.
fn validate<const CAP: usize>(s: &RlsSettings) -> Result<f64, EstimationError> {
    if s.max_trace.is_nan() || s.max_trace <= 0.0 {
        return Err(EstimationError::InvalidSetting(
            "max_trace must be positive",
        ));
    }
    let g = &s.gate;
    if !(g.max_abs > 0.0 && g.max_abs <= 1e150)
        || g.error_gate.is_nan()
        || g.error_gate <= 0.0
        || g.regressor_gate.is_nan()
        || g.regressor_gate <= 0.0
        || !(g.min_scale >= 0.0 && g.min_scale.is_finite())
    {
        return Err(EstimationError::InvalidSetting(
            "the RLS gate needs 0 < max_abs <= 1e150 and positive relative gates",
        ));
    }
    match s.forgetting {
        Forgetting::Constant(l) => {
            if !(l > 0.0 && l <= 1.0) {
                return Err(EstimationError::InvalidSetting("λ must be in (0, 1]"));
            }
            Ok(l)
        }
        Forgetting::Variable(v) => {
            if !(v.short_window >= 1 && v.short_window < v.long_window) {
                return Err(EstimationError::InvalidSetting(
                    "windows must satisfy 1 <= n < d",
                ));
            }
            if v.long_window > CAP {
                return Err(EstimationError::InvalidSetting(
                    "long window d exceeds the capacity CAP",
                ));
            }
            if !(v.lambda_min > 0.0 && v.lambda_min <= v.lambda_max && v.lambda_max <= 1.0) {
                return Err(EstimationError::InvalidSetting(
                    "λ bounds must satisfy 0 < λ_min <= λ_max <= 1",
                ));
            }
            if !(v.lambda_initial >= v.lambda_min && v.lambda_initial <= v.lambda_max) {
                return Err(EstimationError::InvalidSetting(
                    "λ_0 must lie in [λ_min, λ_max]",
                ));
            }
            if !(v.step >= 0.0
                && v.step.is_finite()
                && v.step_down >= 0.0
                && v.step_down.is_finite()
                && v.gamma.is_finite())
            {
                return Err(EstimationError::InvalidSetting(
                    "Δλ and γ must be finite, Δλ >= 0",
                ));
            }
            if v.variance_floor.is_nan() || v.variance_floor < 0.0 {
                return Err(EstimationError::InvalidSetting(
                    "variance floor must be >= 0",
                ));
            }
            Ok(v.lambda_initial)
        }
    }
}
