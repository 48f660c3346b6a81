//! Globalisation of the full SQP: a filter line search (Fletcher & Leyffer 2002, in the form of
//! IPOPT, Wächter & Biegler 2006, §2.3–2.4, without the barrier) on the pair
//!
//! ```text
//! θ(z) = ‖x̂_0 − x_0‖₁ + Σ_k ‖F(x_k, u_k) − x_{k+1}‖₁ + Σ hard violations of the rows
//! f(z) = the cost + Σ penalties of the soft rows' violations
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
//! Points with `θ > θ_max = theta_max_factor · max(1, θ_0)` are never accepted, nor points more
//! than `theta_growth` times as infeasible as the current one (unless `θ_t ≤ 1`)
//! ([`FilterSettings`]). Unlike an ℓ1 merit function, the filter needs no penalty parameter,
//! whose size (it must exceed the multipliers, which reach 1e3 on the BlueROV2 problems) makes
//! steps that raise the defects slightly by the dynamics' curvature unacceptable.
//!
//! When the full step is rejected, a **second-order correction** is tried first (Nocedal &
//! Wright §18.5, IPOPT): the QP is solved again with the dynamics offsets `c_k + c_k(z + d)`, the
//! defect the full step leaves, and `z + d_soc` is tested by the same rules; so full steps are
//! accepted near the solution (no Maratos effect). A step is never taken without acceptance:
//! when `α` falls below [`SqpSettings::min_step`](crate::sqp::SqpSettings::min_step), the search
//! fails and the driver's recovery decides.

use nalgebra::SVector;

use super::super::constraints::qp_constraint_terms;
use super::super::core::Core;
use super::super::linearise::cost_and_defects;
use super::super::settings::FilterSettings;
use super::super::statistics::{SolveStats, SqpStatus};
use super::super::termination::Clock;
use crate::model::LeastSquares;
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
    if qp.has_rows() {
        let t = qp_constraint_terms(qp, Some(d));
        grad_d += t.slope;
        defects += t.violation;
    }
    (grad_d, defects)
}

/// The ℓ1 norm of the defects (with the initial-state embedding) at the point where `qp` was
/// built: `θ` there.
pub(crate) fn infeasibility<const NX: usize, const NU: usize>(qp: &OcpQp<NX, NU>) -> f64 {
    let mut defects = qp.x0.lp_norm(1);
    for st in &qp.stages {
        defects += st.c.lp_norm(1);
    }
    if qp.has_rows() {
        defects += qp_constraint_terms(qp, None).violation;
    }
    defects
}

/// Entries kept; when full, the oldest is dropped (allocation free).
const CAPACITY: usize = 64;
/// The filter of one solve: the `(θ, f)` pairs a trial point must not be dominated by.
#[derive(Debug, Clone)]
pub(crate) struct Filter {
    entries: [(f64, f64); CAPACITY],
    len: usize,
    next: usize,
    theta_min: f64,
    theta_max: f64,
    settings: FilterSettings,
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
            settings: FilterSettings::default(),
        }
    }

    /// Empties the filter for a solve starting at infeasibility `theta0` with `settings`:
    /// `θ_min = theta_min_factor · max(1, θ_0)`, `θ_max = theta_max_factor · max(1, θ_0)`.
    pub fn reset(&mut self, theta0: f64, settings: &FilterSettings) {
        self.len = 0;
        self.next = 0;
        self.settings = *settings;
        self.theta_min = settings.theta_min_factor * theta0.max(1.0);
        self.theta_max = settings.theta_max_factor * theta0.max(1.0);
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
        roundoff: f64,
    ) -> bool {
        let s = self.settings;
        if !(theta_t.is_finite() && f_t.is_finite())
            || theta_t > self.theta_max
            || theta_t > (s.theta_growth * c.theta).max(1.0)
        {
            return false;
        }
        if self.dominated(theta_t, f_t - roundoff) {
            return false;
        }
        let f_step = c.slope < 0.0
            && alpha * (-c.slope).powf(s.s_f) > s.delta * c.theta.powf(s.s_theta)
            && c.theta <= self.theta_min;
        if f_step {
            f_t <= c.f + s.armijo * alpha * c.slope + roundoff
        } else {
            let ok = theta_t <= (1.0 - s.gamma_theta) * c.theta
                || f_t <= c.f - s.gamma_f * c.theta + roundoff;
            if ok {
                self.push((1.0 - s.gamma_theta) * c.theta, c.f - s.gamma_f * c.theta);
            }
            ok
        }
    }
}

/// How a line search ended.
pub(crate) enum Search {
    /// Sufficient decrease with step length `α` along the QP step (or, `corrected`, along the
    /// second-order correction's step, left in [`LineSearch::correction`]).
    Accepted { alpha: f64, corrected: bool },
    /// No step length down to the minimum gave sufficient decrease.
    Failed,
    /// The time budget ran out during the search.
    OutOfTime,
    /// The second-order correction's QP failed with something other than a QP failure.
    QpFailed(SqpStatus),
}

/// The filter line search of the full SQP: the filter, the trial point's memory and the
/// second-order correction's step.
#[derive(Debug, Clone)]
pub(crate) struct LineSearch<const NX: usize, const NU: usize> {
    pub filter: Filter,
    xs_trial: Vec<SVector<f64, NX>>,
    us_trial: Vec<SVector<f64, NU>>,
    /// Dynamics defects at the trial point (the second-order correction's offsets).
    defects_trial: Vec<SVector<f64, NX>>,
    /// The second-order correction's step.
    pub correction: QpSolution<NX, NU>,
}

impl<const NX: usize, const NU: usize> LineSearch<NX, NU> {
    /// Memory for horizon `n`.
    pub fn new(n: usize) -> Self {
        Self {
            filter: Filter::new(),
            xs_trial: vec![SVector::zeros(); n + 1],
            us_trial: vec![SVector::zeros(); n],
            defects_trial: vec![SVector::zeros(); n],
            correction: QpSolution::new(n),
        }
    }

    /// Backtracking filter line search along the step in `core.qp_sol` from the iterate of
    /// cost `cost`, with one second-order correction at the full step.
    pub fn search<M, const NP: usize, const NY: usize, const NYN: usize>(
        &mut self,
        core: &mut Core<M, NX, NU, NP, NY, NYN>,
        cost: f64,
        min_step: f64,
        clock: &Clock,
        stats: &mut SolveStats,
    ) -> Search
    where
        M: LeastSquares<NX, NU, NP, NY, NYN>,
    {
        let (slope, theta) = directional_terms(&core.qp, &core.qp_sol);
        let current = Current {
            theta,
            f: cost,
            slope,
        };
        // Near the solution the decrease is at rounding level: allow for it.
        let roundoff = 16.0 * f64::EPSILON * cost.abs();
        let correct = self.filter.settings.second_order_correction;
        let mut alpha = 1.0;
        loop {
            if clock.expired() {
                return Search::OutOfTime;
            }
            let (f_t, theta_t) = self.trial_point(core, alpha, false);
            if self
                .filter
                .acceptable(current, alpha, theta_t, f_t, roundoff)
            {
                return Search::Accepted {
                    alpha,
                    corrected: false,
                };
            }
            // The full step raised the infeasibility: correct it before backtracking.
            if correct && alpha == 1.0 && theta_t.is_finite() && theta_t >= theta && theta_t > 0.0 {
                match self.second_order_correction(core, stats) {
                    Ok(()) => {
                        let (f_c, theta_c) = self.trial_point(core, 1.0, true);
                        if self.filter.acceptable(current, 1.0, theta_c, f_c, roundoff) {
                            return Search::Accepted {
                                alpha: 1.0,
                                corrected: true,
                            };
                        }
                    }
                    // A failed correction is not a failed iteration: backtrack along `d`.
                    Err(SqpStatus::QpFailure(_)) => {}
                    Err(status) => return Search::QpFailed(status),
                }
            }
            alpha *= 0.5;
            if alpha < min_step {
                return Search::Failed;
            }
        }
    }

    /// The cost and the infeasibility `θ` at `z + α d` (into the trial buffers), with the
    /// defects of every interval into `defects_trial`.
    fn trial_point<M, const NP: usize, const NY: usize, const NYN: usize>(
        &mut self,
        core: &Core<M, NX, NU, NP, NY, NYN>,
        alpha: f64,
        corrected: bool,
    ) -> (f64, f64)
    where
        M: LeastSquares<NX, NU, NP, NY, NYN>,
    {
        let d = if corrected {
            &self.correction
        } else {
            &core.qp_sol
        };
        for k in 0..core.xs.len() {
            self.xs_trial[k] = core.xs[k] + d.x[k] * alpha;
        }
        for k in 0..core.us.len() {
            self.us_trial[k] = core.us[k] + d.u[k] * alpha;
        }
        cost_and_defects::<M, NX, NU, NP, NY, NYN>(
            &core.ocp,
            &core.x0,
            &self.xs_trial,
            &self.us_trial,
            core.dt,
            core.substeps,
            Some(&mut self.defects_trial),
        )
    }

    /// Solves the QP again with the dynamics offsets `c_k + c_k(z + d)` (the defects of the
    /// full step, in `defects_trial`) into [`LineSearch::correction`], warm started from the
    /// step; the QP's offsets are restored afterwards.
    fn second_order_correction<M, const NP: usize, const NY: usize, const NYN: usize>(
        &mut self,
        core: &mut Core<M, NX, NU, NP, NY, NYN>,
        stats: &mut SolveStats,
    ) -> Result<(), SqpStatus>
    where
        M: LeastSquares<NX, NU, NP, NY, NYN>,
    {
        stats.soc_steps += 1;
        for (st, d) in core.qp.stages.iter_mut().zip(&self.defects_trial) {
            st.c += d;
        }
        self.correction.copy_from(&core.qp_sol);
        let result = core.solve_qp_into(&mut self.correction, stats);
        for (st, d) in core.qp.stages.iter_mut().zip(&self.defects_trial) {
            st.c -= d;
        }
        result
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
        // A cycle of warm starts from another problem's solution: θ 1.08 → 37 for a cost
        // 1.36e4 → 1.06e4.
        let mut filter = Filter::new();
        filter.reset(52.0, &FilterSettings::default());
        let c = current(1.08, 1.36e4);
        assert!(!filter.acceptable(c, 1.0, 37.0, 1.06e4, 0.0));
        // Three times as infeasible is still allowed when the cost falls enough.
        assert!(filter.acceptable(c, 1.0, 3.2, 1.06e4, 0.0));
        // Below θ = 1 the growth is not limited (near-feasible points of a small θ).
        let c = current(1e-3, 1.36e4);
        assert!(filter.acceptable(c, 1.0, 0.9, 1.3e4, 0.0));
    }

    #[test]
    fn the_start_bounds_the_infeasibility() {
        let mut filter = Filter::new();
        filter.reset(2.0, &FilterSettings::default());
        // Under THETA_GROWTH · θ but above θ_max = max(1, θ_0) = 2.
        assert!(!filter.acceptable(current(1.5, 10.0), 1.0, 2.5, 1.0, 0.0));
        assert!(filter.acceptable(current(1.5, 10.0), 1.0, 1.9, 1.0, 0.0));
    }

    #[test]
    fn an_h_step_enters_the_filter_and_dominated_points_are_rejected() {
        let mut filter = Filter::new();
        filter.reset(10.0, &FilterSettings::default());
        let c = current(5.0, 100.0);
        // Sufficient decrease in θ: accepted, and (5(1 − γ_θ), 100 − γ_f 5) enters the filter.
        assert!(filter.acceptable(c, 1.0, 4.0, 101.0, 0.0));
        // Worse in both than that entry: dominated.
        assert!(!filter.acceptable(current(4.0, 101.0), 1.0, 6.0, 100.5, 0.0));
        // Neither θ nor f decreased sufficiently from the current point.
        assert!(!filter.acceptable(current(4.0, 101.0), 1.0, 4.0, 101.0, 0.0));
    }

    #[test]
    fn an_f_step_needs_armijo_decrease() {
        let mut filter = Filter::new();
        filter.reset(1.0, &FilterSettings::default());
        // θ ≤ θ_min = 1e-4 and a descent slope: an f-step, Armijo with η = 1e-4.
        let c = Current {
            theta: 1e-6,
            f: 10.0,
            slope: -2.0,
        };
        assert!(filter.acceptable(c, 0.5, 1e-6, 10.0 - 0.5 * 2.0 * 1e-4 - 1e-9, 0.0));
        assert!(!filter.acceptable(c, 0.5, 1e-6, 10.0 - 0.5 * 2.0 * 1e-4 + 1e-9, 0.0));
    }
}

#[cfg(test)]
mod search_tests {
    use super::super::super::settings::Hessian;
    use super::super::super::test_problem::{core_at, some_controls};
    use super::*;

    #[test]
    fn an_accepted_step_lowers_the_cost_or_the_infeasibility() {
        // From states off the dynamics (the rollout perturbed), the Gauss–Newton step.
        let mut c = core_at(&some_controls());
        for (k, x) in c.xs.iter_mut().enumerate().skip(1) {
            x[0] += 0.3 * (k as f64).sin();
            x[3] -= 0.2;
        }
        let cost = c.build(Hessian::GaussNewton);
        let theta0 = infeasibility(&c.qp);
        assert!(theta0 > 0.1);
        let mut stats = SolveStats::default();
        c.solve_qp(&mut stats).expect("the QP solves");
        let mut search = LineSearch::new(c.horizon());
        search.filter.reset(theta0, &FilterSettings::default());
        let (xs, us) = (c.xs.clone(), c.us.clone());
        let clock = Clock::start(f64::INFINITY);
        let Search::Accepted { alpha, corrected } =
            search.search(&mut c, cost, 1e-8, &clock, &mut stats)
        else {
            panic!("no step accepted");
        };
        assert!(alpha > 0.0 && alpha <= 1.0);
        // The search leaves the iterate where it was; the step taken is α times the QP's
        // (or the correction's) step.
        assert_eq!((&c.xs, &c.us), (&xs, &us));
        if corrected {
            c.qp_sol.copy_from(&search.correction);
        }
        let trial: Vec<_> = us
            .iter()
            .zip(&c.qp_sol.u)
            .map(|(u, du)| u + du * alpha)
            .collect();
        c.take_step(alpha);
        assert_eq!(c.us, trial);
        let new_cost = c.build(Hessian::GaussNewton);
        let theta = infeasibility(&c.qp);
        assert!(
            theta < theta0 || new_cost < cost,
            "θ {theta0} → {theta}, f {cost} → {new_cost}"
        );
    }
}
