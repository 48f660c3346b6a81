//! Globalisation of the full SQP: a filter line search (Fletcher & Leyffer 2002, in the form of
//! IPOPT, Wächter & Biegler 2006, §2.3–2.4, without the barrier) on the pair
//!
//! ```text
//! θ(z) = ‖x̂_0 − x_0‖₁ + Σ_k ‖F(x_k, u_k) − x_{k+1}‖₁      (infeasibility; the bounds hold exactly)
//! f(z) = the cost
//! ```
//!
//! A trial point `z + α d` along the QP step `d` is acceptable when it is not dominated by an
//! entry of the filter and
//!
//! - if the step is an *f-step* — `∇f'd < 0`, `α (−∇f'd)^{s_f} > δ θ^{s_θ}` and `θ ≤ θ_min` — it
//!   satisfies the Armijo condition `f(z + α d) ≤ f(z) + η α ∇f'd` (the filter is not changed);
//! - otherwise it decreases `θ` or `f` sufficiently: `θ_t ≤ (1 − γ_θ) θ` or
//!   `f_t ≤ f − γ_f θ`, and the filter is augmented with `((1 − γ_θ) θ, f − γ_f θ)`.
//!
//! Points with `θ > θ_max = max(1, θ_0)` are never accepted (see [`THETA_MAX_FACTOR`]), nor
//! points more than [`THETA_GROWTH`] times as infeasible as the current one (unless `θ_t ≤ 1`).
//! Unlike an ℓ1 merit function, the filter needs no
//! penalty parameter, whose size (it must exceed the multipliers, which reach 1e3 on the
//! BlueROV2 problems) made steps that raise the defects slightly by the dynamics' curvature
//! unacceptable, and the search crawled with steps of 1e-2 far from the solution.
//!
//! When the full step is rejected, a **second-order correction** is tried first (Nocedal &
//! Wright §18.5, IPOPT): the QP is solved again with the dynamics offsets `c_k + c_k(z + d)`, the
//! defect the full step leaves, and `z + d_soc` is tested by the same rules; so full steps are
//! accepted near the solution (no Maratos effect). A step is never taken without acceptance:
//! when `α` falls below [`super::SqpSettings::min_step`], the solve stops with
//! `LineSearchFailed` at the last accepted iterate.

use crate::qp::{OcpQp, QpSolution};

/// `∇f'd` and the ℓ1 norm of the defects (with the initial-state embedding) of the QP step `d`
/// at the point where `qp` was built.
pub(crate) fn directional_terms<const NX: usize, const NU: usize>(
    qp: &OcpQp<NX, NU>,
    d: &QpSolution<NX, NU>,
) -> (f64, f64) {
    let mut grad_d = 0.0;
    let mut defects = qp.x0.lp_norm(1);
    for (k, st) in qp.stages.iter().enumerate() {
        grad_d += st.qv.dot(&d.x[k]) + st.rv.dot(&d.u[k]);
        defects += st.c.lp_norm(1);
    }
    let n = qp.stages.len();
    grad_d += qp.terminal.qv.dot(&d.x[n]);
    (grad_d, defects)
}

/// IPOPT's constants (Wächter & Biegler 2006, §3.2, and IPOPT's options of the same names).
const GAMMA_THETA: f64 = 1e-5;
const GAMMA_F: f64 = 1e-8;
const DELTA: f64 = 1.0;
const S_THETA: f64 = 1.1;
const S_F: f64 = 2.3;
/// Entries kept; when full, the oldest is dropped (allocation free).
const CAPACITY: usize = 64;
/// `θ_max = THETA_MAX_FACTOR · max(1, θ_0)`: no accepted point is more infeasible than the
/// start (or than 1). IPOPT's 1e4 let the BlueROV2 iterates wander into the region where RK4 is
/// unstable at dt = 0.05 (yaw rates above ~5 rad/s, issue 12); measured on 300 random problems
/// (`oc bench robustness --count 300`): 1e4 → 87 %, 10 → 95 %, 1 → 98 %, 0.5 → 52 % converged.
const THETA_MAX_FACTOR: f64 = 1.0;

/// A trial point with `θ_t > max(1, THETA_GROWTH · θ)` is rejected whatever its cost. Without
/// this, the exact-Hessian SQP started far off the dynamics (a warm start from another
/// problem's solution, `θ_0` ≈ 50) cycled between near-feasible points of high cost and points
/// of lower cost 10–40× more infeasible, each accepted by the filter (whose entries only forbid
/// points worse in both) and under `θ_max`. A bound that only narrows with the best `θ` reached
/// (a funnel) did as well on the BlueROV2 set but stopped the cart-pole swing-up of
/// `generated/tests/sqp_robust.rs`, which has to pass through points a few times more
/// infeasible than the best on its way to the swing-up minimum. Measured on 2000 random problems,
/// cold / warm converged (`oc bench robustness --count 2000 --qp riccati --hessian auto
/// --max-time 1000 [--seed 7]`):
///
/// | rule | seed 12 | seed 7 |
/// |---|---|---|
/// | none | 99.75 / 99.30 % | 99.60 / 99.35 % |
/// | `THETA_GROWTH` 2 | 99.90 / 99.90 % | 99.90 / 99.75 % |
/// | `THETA_GROWTH` 3 | 99.90 / 99.95 % | 99.90 / 99.75 % |
/// | funnel `θ_max ← min(θ_max, max(1, 2θ))` | 99.90 / 99.95 % | 99.90 / 99.75 % |
///
/// With `--hessian exact`: 99.50 / 99.35 % → 99.80 / 99.80 %; Gauss–Newton unchanged (42 %).
const THETA_GROWTH: f64 = 3.0;

/// The filter of one solve: the `(θ, f)` pairs a trial point must not be dominated by.
#[derive(Debug, Clone)]
pub(crate) struct Filter {
    entries: [(f64, f64); CAPACITY],
    len: usize,
    next: usize,
    theta_min: f64,
    theta_max: f64,
}

/// The current point and the step's slope, for [`Filter::acceptable`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Current {
    /// Infeasibility `θ`.
    pub theta: f64,
    /// Cost `f`.
    pub f: f64,
    /// `∇f'd`.
    pub slope: f64,
}

impl Filter {
    /// An empty filter.
    pub fn new() -> Self {
        Self {
            entries: [(0.0, 0.0); CAPACITY],
            len: 0,
            next: 0,
            theta_min: 0.0,
            theta_max: f64::INFINITY,
        }
    }

    /// Empties the filter for a solve starting at infeasibility `theta0`:
    /// `θ_min = 1e-4 max(1, θ_0)`, `θ_max = 1e4 max(1, θ_0)` (IPOPT).
    pub fn reset(&mut self, theta0: f64) {
        self.len = 0;
        self.next = 0;
        self.theta_min = 1e-4 * theta0.max(1.0);
        self.theta_max = THETA_MAX_FACTOR * theta0.max(1.0);
    }

    /// Forgets the entries, keeping `θ_min` and `θ_max` (after a step back).
    pub fn clear(&mut self) {
        self.len = 0;
        self.next = 0;
    }

    fn dominated(&self, theta: f64, f: f64) -> bool {
        self.entries[..self.len]
            .iter()
            .any(|&(t, g)| theta >= t && f >= g)
    }

    fn push(&mut self, theta: f64, f: f64) {
        self.entries[self.next] = (theta, f);
        self.next = (self.next + 1) % CAPACITY;
        self.len = (self.len + 1).min(CAPACITY);
    }

    /// Whether the trial point `(theta_t, f_t)` at step length `alpha` is accepted; augments the
    /// filter when the rules say so. `roundoff` is the cost change below rounding, which counts
    /// as no change.
    pub fn acceptable(
        &mut self,
        c: Current,
        alpha: f64,
        theta_t: f64,
        f_t: f64,
        armijo: f64,
        roundoff: f64,
    ) -> bool {
        if !(theta_t.is_finite() && f_t.is_finite())
            || theta_t > self.theta_max
            || theta_t > (THETA_GROWTH * c.theta).max(1.0)
        {
            return false;
        }
        if self.dominated(theta_t, f_t - roundoff) {
            return false;
        }
        let f_step = c.slope < 0.0
            && alpha * (-c.slope).powf(S_F) > DELTA * c.theta.powf(S_THETA)
            && c.theta <= self.theta_min;
        if f_step {
            f_t <= c.f + armijo * alpha * c.slope + roundoff
        } else {
            let ok = theta_t <= (1.0 - GAMMA_THETA) * c.theta
                || f_t <= c.f - GAMMA_F * c.theta + roundoff;
            if ok {
                self.push((1.0 - GAMMA_THETA) * c.theta, c.f - GAMMA_F * c.theta);
            }
            ok
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A current point far from the `f`-step regime (`θ > θ_min`), for the h-type rules.
    fn current(theta: f64, f: f64) -> Current {
        Current {
            theta,
            f,
            slope: -1.0,
        }
    }

    #[test]
    fn a_much_cheaper_point_far_more_infeasible_is_rejected() {
        // The cycle of issue 12's warm starts: θ 1.08 → 37 for a cost 1.36e4 → 1.06e4.
        let mut filter = Filter::new();
        filter.reset(52.0);
        let c = current(1.08, 1.36e4);
        assert!(!filter.acceptable(c, 1.0, 37.0, 1.06e4, 1e-4, 0.0));
        // Three times as infeasible is still allowed when the cost falls enough.
        assert!(filter.acceptable(c, 1.0, 3.2, 1.06e4, 1e-4, 0.0));
        // Below θ = 1 the growth is not limited (near-feasible points of a small θ).
        let c = current(1e-3, 1.36e4);
        assert!(filter.acceptable(c, 1.0, 0.9, 1.3e4, 1e-4, 0.0));
    }

    #[test]
    fn the_start_bounds_the_infeasibility() {
        let mut filter = Filter::new();
        filter.reset(2.0);
        // Under THETA_GROWTH · θ but above θ_max = max(1, θ_0) = 2.
        assert!(!filter.acceptable(current(1.5, 10.0), 1.0, 2.5, 1.0, 1e-4, 0.0));
        assert!(filter.acceptable(current(1.5, 10.0), 1.0, 1.9, 1.0, 1e-4, 0.0));
    }

    #[test]
    fn an_h_step_enters_the_filter_and_dominated_points_are_rejected() {
        let mut filter = Filter::new();
        filter.reset(10.0);
        let c = current(5.0, 100.0);
        // Sufficient decrease in θ: accepted, and (5(1 − γ_θ), 100 − γ_f 5) enters the filter.
        assert!(filter.acceptable(c, 1.0, 4.0, 101.0, 1e-4, 0.0));
        // Worse in both than that entry: dominated.
        assert!(!filter.acceptable(current(4.0, 101.0), 1.0, 6.0, 100.5, 1e-4, 0.0));
        // Neither θ nor f decreased sufficiently from the current point.
        assert!(!filter.acceptable(current(4.0, 101.0), 1.0, 4.0, 101.0, 1e-4, 0.0));
    }

    #[test]
    fn an_f_step_needs_armijo_decrease() {
        let mut filter = Filter::new();
        filter.reset(1.0);
        // θ ≤ θ_min = 1e-4 and a descent slope: an f-step, Armijo with η = 1e-4.
        let c = Current {
            theta: 1e-6,
            f: 10.0,
            slope: -2.0,
        };
        assert!(filter.acceptable(c, 0.5, 1e-6, 10.0 - 0.5 * 2.0 * 1e-4 - 1e-9, 1e-4, 0.0));
        assert!(!filter.acceptable(c, 0.5, 1e-6, 10.0 - 0.5 * 2.0 * 1e-4 + 1e-9, 1e-4, 0.0));
    }
}
