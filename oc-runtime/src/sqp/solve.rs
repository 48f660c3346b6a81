//! The full SQP: iterate linearise → convexify → QP → line search until the scaled KKT
//! residuals are below tolerance, the iteration limit, or the time budget.

use std::time::Instant;

use super::globalisation::{directional_terms, Current};
use super::linearise::{cost_and_defects, rollout};
use super::regularise::Pins;
use super::settings::{Hessian, AUTO_CONTRACTION};
use super::solver::Solver;
use super::statistics::{SolveStats, SqpStatus};
use crate::kkt::KktTolerances;
use crate::model::LeastSquares;

/// How a line search ended.
enum Search {
    /// Sufficient decrease with step length `α` along the QP step (or the corrected step).
    Accepted { alpha: f64, corrected: bool },
    /// No step length down to the minimum gave sufficient decrease.
    Failed,
    /// The time budget ran out during the search.
    OutOfTime,
    /// The second-order correction's QP failed.
    QpFailed(SqpStatus),
}

/// The square roots of the tolerances `tol`: after a full step from residuals within them, the
/// next iterate's residuals are likely within `tol` (Newton's quadratic convergence).
fn near_tolerances(tol: &KktTolerances) -> KktTolerances {
    KktTolerances {
        stat: tol.stat.sqrt(),
        eq: tol.eq.sqrt(),
        ineq: tol.ineq.sqrt(),
        comp: tol.comp.sqrt(),
    }
}

/// After a full step (no second-order correction) from an iterate whose scaled stationarity
/// and dynamics residual were both within this, the next iteration may keep the curvature the
/// previous one built and rebuild only the Jacobians and gradients: a Newton step with a
/// Hessian one iteration old (Shamanskii's method). It does so only if that step is predicted to
/// end within the tolerances: with residual ratios (residual over tolerance, the largest of
/// the four) `e_{k-1}`, `e_k`, Newton's `e_k ≈ C e_{k-1}²` gives `C`, and the old Hessian's
/// `e_{k+1} ≈ C e_k e_{k-1} = e_k² / e_{k-1}` must be ≤ 1. So the reuse saves the curvature of
/// the last step without adding an iteration. On the first 100 cold problems of `oc bench
/// robustness` (callgrind): 3.366 → 3.268 G instructions at the same iteration counts; without
/// the prediction 3.258 G but one iteration more in the median, and looser thresholds lose
/// warm-started problems (docs/solver.md).
const REUSE_TOL: f64 = 0.1;

/// The largest residual over its tolerance (the residuals are finite here: a non-finite one
/// has ended the solve).
fn ratio_to(r: &crate::kkt::KktResiduals, tol: &KktTolerances) -> f64 {
    (r.stat / tol.stat)
        .max(r.eq / tol.eq)
        .max(r.ineq / tol.ineq)
        .max(r.comp / tol.comp)
}

/// After this many iterations in a row whose exact Hessian was not convex with the inputs *at*
/// their bounds shifted, the next such iteration first tries the shift at every input the last
/// QP held at a bound, wherever the iterate is ([`Pins::Held`]: after a cut step it lies short
/// of the bound the QP sent it to), before the fractions of the curvature. Long horizons spend
/// most of their iterations in that non-convex phase: on the first 500 problems of `oc bench
/// robustness --horizon 60` (cold / warm) 82.0 / 83.4 % → 88.4 / 86.6 % converged, at N = 40
/// 96.0 / 92.6 → 97.2 / 94.0 %. From the first such iteration instead (0) the long horizons gain
/// as much but the 10 000 of N = 20 lost more warm starts (seed 12: 6 → 11 not converged);
/// with 2 the four runs of 10 000 at N = 20 (seeds 12 and 7, cold and warm) leave 16 instead of
/// 22 problems unconverged, and the costs against IPOPT's are unchanged (docs/solver.md).
const HELD_PINS_AFTER: usize = 2;

/// Accepted steps shorter than this count as short ...
const SHORT_STEP: f64 = 1e-2;
/// ... and this many in a row trigger a restoration.
const SHORT_STEPS: usize = 3;
/// The fractions of the dynamics' curvature tried, largest first, when the exact Hessian is not
/// convex ([`Solver::damped_curvature`]). Down to 1/32 instead of 1/8 (2026-12-22): `oc bench
/// robustness --count 10000 --qp riccati --hessian auto --max-time 1000`, not converged cold /
/// warm, seed 12: 7 / 9 → 2 / 6, seed 7: 5 / 9 → 6 / 8; `--hessian exact`, seed 12: 5 / 9 → 5 /
/// 8. 3.045 → 3.065 G instructions on the first 100 cold problems (the extra tests).
const CURVATURE_FRACTIONS: [f64; 5] = [0.5, 0.25, 0.125, 0.0625, 0.03125];

impl<M, const NX: usize, const NU: usize, const NP: usize, const NY: usize, const NYN: usize>
    Solver<M, NX, NU, NP, NY, NYN>
where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    /// Full SQP from the current guess to the KKT tolerances, starting from `x̂_0` as set by
    /// [`Solver::set_x0`]. Ends with a status that says what the iterate is
    /// ([`SqpStatus`]); the iterate is always the last accepted one, and finite.
    pub fn solve(&mut self) -> SolveStats {
        let start = Instant::now();
        let mut stats = SolveStats::new();
        self.prepared = false;
        // The Hessian of this iteration (`Auto` starts with Gauss–Newton).
        let mut hessian = match self.settings.hessian {
            Hessian::Auto => Hessian::GaussNewton,
            h => h,
        };
        let mut last_stat = f64::INFINITY;
        // An iteration is started only if one more of the length of the longest so far fits in
        // the budget (a QP solve cannot be interrupted), so a solve ends before `max_time`
        // unless one iteration takes longer than all before it.
        let mut last_iteration = 0.0_f64;
        let mut iteration_start = start.elapsed().as_secs_f64();
        let out_of_time = |start: &Instant, max: f64, last: f64| {
            max.is_finite() && start.elapsed().as_secs_f64() + last >= max
        };
        let mut it = 0;
        // A restoration since the last accepted step (at most one between two).
        let mut restored = false;
        // Accepted steps shorter than `SHORT_STEP` in a row.
        let mut short_steps = 0;
        self.back_alpha = 0.0;
        // The last step was a full one from an iterate within the square roots of the
        // tolerances: this iterate likely passes the termination test (see `lazy` below).
        let mut near_solution = false;
        let near = near_tolerances(&self.settings.tol);
        // The last iteration built the curvature and took a full step from within `REUSE_TOL`:
        // this one may keep that curvature. `built` below says whether an iteration built it.
        let mut reuse_next = false;
        // The residual ratio of the last iterate (`REUSE_TOL`'s prediction).
        let mut last_ratio = f64::INFINITY;
        // Iterations in a row whose exact Hessian failed the convexity test (`HELD_PINS_AFTER`).
        let mut non_convex = 0;
        loop {
            let reuse = hessian == Hessian::Exact && reuse_next;
            reuse_next = false;
            let t = Instant::now();
            // In Newton's local phase the residuals square from one iterate to the next, so
            // after a full step from within `near` this iterate likely converges, and the test
            // needs only the gradients and Jacobians: the curvature (most of an exact build) is
            // computed after the test, if the solve goes on. On the first 100 cold problems of
            // `oc bench robustness`: 3.49 → 3.37 G instructions, the same iterations.
            let lazy = hessian == Hessian::Exact && (near_solution || reuse);
            near_solution = false;
            let mut built = hessian == Hessian::Exact && !lazy;
            let cost = self.build(if lazy { Hessian::GaussNewton } else { hessian });
            stats.time_linearise += t.elapsed().as_secs_f64();
            let res = self.residuals();
            let ratio = ratio_to(&res.scaled, &self.settings.tol);
            stats.cost = cost;
            stats.kkt = res.raw;
            stats.kkt_scaled = res.scaled;
            if it == 0 {
                self.filter
                    .reset(directional_terms(&self.qp, &self.qp_sol).1);
            }
            if !cost.is_finite() || !res.raw.is_finite() {
                stats.status = SqpStatus::NonFiniteIterate;
                break;
            }
            if res.scaled.within(&self.settings.tol) {
                stats.status = SqpStatus::Converged;
                break;
            }
            if it == self.settings.max_iter {
                stats.status = if res.scaled.within(&self.settings.acceptable_tol) {
                    SqpStatus::Acceptable
                } else {
                    SqpStatus::MaxIterations
                };
                break;
            }
            let now = start.elapsed().as_secs_f64();
            if it > 0 {
                last_iteration = last_iteration.max(now - iteration_start);
            }
            iteration_start = now;
            if out_of_time(&start, self.settings.max_time, last_iteration) {
                stats.status = SqpStatus::TimeLimit;
                break;
            }
            if lazy {
                let t = Instant::now();
                if reuse
                    && ratio * ratio <= last_ratio
                    && self.lin.cache.add_previous_curvature(&mut self.qp)
                {
                    stats.curvature_reuses += 1;
                } else {
                    self.build(Hessian::Exact);
                    built = true;
                }
                stats.time_linearise += t.elapsed().as_secs_f64();
            }
            if self.settings.hessian == Hessian::Auto
                && hessian == Hessian::GaussNewton
                && res.scaled.stat > AUTO_CONTRACTION * last_stat
            {
                // Gauss–Newton converges slowly here: exact from now on.
                hessian = Hessian::Exact;
                self.build(hessian);
                built = true;
            }
            last_stat = res.scaled.stat;
            last_ratio = ratio;
            if hessian == Hessian::Exact {
                let mut convex = self.convexify(0.0);
                non_convex = if convex.is_some() { 0 } else { non_convex + 1 };
                if convex.is_none() && non_convex > HELD_PINS_AFTER {
                    convex = self.convexify_pinning(0.0, Pins::Held);
                }
                match convex {
                    Some(delta) => stats.regularisation = stats.regularisation.max(delta),
                    // Not convex with the inputs at (or held at) their bounds shifted: this
                    // iteration takes the Gauss–Newton Hessian plus a fraction of the
                    // curvature (positive semidefinite by construction when the fraction is 0).
                    None => {
                        stats.gauss_newton_steps += 1;
                        self.damped_curvature();
                    }
                }
            }
            if let Err(status) = self.qp_solve(&mut stats, false, false) {
                // The exact Hessian's QP failed: try the iteration once more with Gauss–Newton.
                let retried =
                    hessian == Hessian::Exact && matches!(status, SqpStatus::QpFailure(_)) && {
                        stats.gauss_newton_steps += 1;
                        self.build(Hessian::GaussNewton);
                        self.qp_solve(&mut stats, false, false).is_ok()
                    };
                if !retried {
                    if matches!(status, SqpStatus::QpFailure(_)) {
                        // The QP fails at this iterate: the last step went too far (e.g. into
                        // the region where RK4 is unstable). Step back to a quarter of it.
                        if self.step_back() {
                            stats.step_backs += 1;
                            stats.iterations += 1;
                            it += 1;
                            continue;
                        }
                        // No step to go back on (the guess itself, e.g. another problem's
                        // solution shifted, with yaw rates near 5 rad/s): restore by the
                        // rollout of its controls, once until a step of `SHORT_STEP` is taken.
                        if !restored && self.restore_by_rollout(&mut stats) {
                            restored = true;
                            stats.iterations += 1;
                            it += 1;
                            continue;
                        }
                    }
                    stats.status = status;
                    break;
                }
            }
            stats.iterations += 1;
            it += 1;
            let mut search = if self.settings.line_search {
                self.line_search(cost, &mut stats, &start)
            } else {
                Search::Accepted {
                    alpha: 1.0,
                    corrected: false,
                }
            };
            if matches!(search, Search::Failed) && hessian == Hessian::Exact {
                // No acceptable point along the exact-Hessian step: try the Gauss–Newton one.
                stats.gauss_newton_steps += 1;
                self.build(Hessian::GaussNewton);
                search = match self.qp_solve(&mut stats, false, false) {
                    Ok(()) => self.line_search(cost, &mut stats, &start),
                    Err(_) => Search::Failed,
                };
            }
            match search {
                Search::Accepted { alpha, corrected } => {
                    if corrected {
                        std::mem::swap(&mut self.qp_sol, &mut self.soc_sol);
                    }
                    stats.step = alpha;
                    near_solution = alpha == 1.0 && res.scaled.within(&near);
                    reuse_next = built
                        && alpha == 1.0
                        && !corrected
                        && res.scaled.stat <= REUSE_TOL
                        && res.scaled.eq <= REUSE_TOL;
                    self.remember(alpha);
                    self.take_step(alpha);
                    if alpha >= SHORT_STEP {
                        (restored, short_steps) = (false, 0);
                    } else {
                        short_steps += 1;
                    }
                    // Crawling along short steps: the iterate is stuck off the dynamics (the
                    // filter accepts tiny decreases). Restore as after a failed search.
                    if short_steps >= SHORT_STEPS
                        && !restored
                        && self.restore_by_rollout(&mut stats)
                    {
                        (restored, short_steps) = (true, 0);
                    }
                }
                Search::Failed => {
                    // Nothing acceptable from here: the iterate is somewhere the local models
                    // do not help (typically states far off the dynamics, where RK4 is
                    // unstable). Restore feasibility by the rollout of the controls (once until
                    // a step of at least `SHORT_STEP` is accepted); else step back to a quarter
                    // of the last step.
                    if !restored && self.restore_by_rollout(&mut stats) {
                        restored = true;
                        continue;
                    }
                    if self.step_back() {
                        stats.step_backs += 1;
                        self.filter.clear();
                        continue;
                    }
                    stats.status = SqpStatus::LineSearchFailed;
                    break;
                }
                Search::OutOfTime => {
                    stats.status = SqpStatus::TimeLimit;
                    break;
                }
                Search::QpFailed(status) => {
                    stats.status = status;
                    break;
                }
            }
        }
        stats.time_total = start.elapsed().as_secs_f64();
        self.stats = stats;
        stats
    }

    /// The Gauss–Newton Hessian plus the largest fraction `t` of [`CURVATURE_FRACTIONS`] of the
    /// dynamics' curvature that keeps the QP convex (with the inputs at their bounds shifted,
    /// [`super::regularise`]); plain Gauss–Newton if none does. Models with outputs other than
    /// `y = [x; u]` take plain Gauss–Newton (their output curvature is not cached).
    fn damped_curvature(&mut self) {
        self.build(Hessian::GaussNewton);
        if !(M::IDENTITY_OUTPUT && M::IDENTITY_TERMINAL_OUTPUT) {
            return;
        }
        for t in CURVATURE_FRACTIONS {
            if !self.lin.cache.add_curvature(&mut self.qp, t) {
                return;
            }
            if self.convexify(0.0).is_some() {
                return;
            }
            // `convexify` leaves the Hessian as it was when it fails: take the fraction out.
            self.lin.cache.add_curvature(&mut self.qp, -t);
        }
    }

    /// Replaces the states by the rollout of the current controls from `x̂_0` (the multipliers
    /// kept), clears the filter and counts the restoration; `false`, with nothing changed, if
    /// the rollout is not finite. No step to step back to afterwards: the rollout is the new
    /// reference point.
    fn restore_by_rollout(&mut self, stats: &mut SolveStats) -> bool {
        if !rollout::<M, NX, NU, NP, NY, NYN>(
            &self.ocp,
            &self.x0,
            &mut self.xs_trial,
            &self.us,
            self.dt,
            self.substeps,
        ) {
            return false;
        }
        self.xs.copy_from_slice(&self.xs_trial);
        self.back_alpha = 0.0;
        self.filter.clear();
        stats.restorations += 1;
        true
    }

    /// The cost and the infeasibility `θ` at `z + α d` (into the trial buffers), with the
    /// defects of every interval into `defects_trial`.
    fn trial_point(&mut self, alpha: f64, corrected: bool) -> (f64, f64) {
        let d = if corrected {
            &self.soc_sol
        } else {
            &self.qp_sol
        };
        for k in 0..self.xs.len() {
            self.xs_trial[k] = self.xs[k] + d.x[k] * alpha;
        }
        for k in 0..self.us.len() {
            self.us_trial[k] = self.us[k] + d.u[k] * alpha;
        }
        cost_and_defects::<M, NX, NU, NP, NY, NYN>(
            &self.ocp,
            &self.x0,
            &self.xs_trial,
            &self.us_trial,
            self.dt,
            self.substeps,
            Some(&mut self.defects_trial),
        )
    }

    /// Backtracking filter line search with one second-order correction at the full step
    /// ([`super::globalisation`]).
    fn line_search(&mut self, cost: f64, stats: &mut SolveStats, start: &Instant) -> Search {
        let (slope, theta) = directional_terms(&self.qp, &self.qp_sol);
        let current = Current {
            theta,
            f: cost,
            slope,
        };
        // Near the solution the decrease is at rounding level: allow for it.
        let roundoff = 16.0 * f64::EPSILON * cost.abs();
        let (armijo, max_time) = (self.settings.armijo, self.settings.max_time);
        let mut alpha = 1.0;
        loop {
            if max_time.is_finite() && start.elapsed().as_secs_f64() >= max_time {
                return Search::OutOfTime;
            }
            let (f_t, theta_t) = self.trial_point(alpha, false);
            if self
                .filter
                .acceptable(current, alpha, theta_t, f_t, armijo, roundoff)
            {
                return Search::Accepted {
                    alpha,
                    corrected: false,
                };
            }
            // The full step raised the infeasibility: correct it before backtracking.
            if alpha == 1.0 && theta_t.is_finite() && theta_t >= theta && theta_t > 0.0 {
                match self.second_order_correction(stats) {
                    Ok(()) => {
                        let (f_c, theta_c) = self.trial_point(1.0, true);
                        if self
                            .filter
                            .acceptable(current, 1.0, theta_c, f_c, armijo, roundoff)
                        {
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
            if alpha < self.settings.min_step {
                return Search::Failed;
            }
        }
    }

    /// Solves the QP again with the dynamics offsets `c_k + c_k(z + d)` (the defects of the
    /// full step, in `defects_trial`) into `soc_sol`, warm started from the step; the QP's
    /// offsets are restored afterwards.
    fn second_order_correction(&mut self, stats: &mut SolveStats) -> Result<(), SqpStatus> {
        stats.soc_steps += 1;
        for (st, d) in self.qp.stages.iter_mut().zip(&self.defects_trial) {
            st.c += d;
        }
        self.soc_sol.copy_from(&self.qp_sol);
        let result = self.qp_solve(stats, false, true);
        for (st, d) in self.qp.stages.iter_mut().zip(&self.defects_trial) {
            st.c -= d;
        }
        result
    }
}
