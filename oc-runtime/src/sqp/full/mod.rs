//! The full SQP (as acados' `ocp_nlp_sqp`): from the current guess to the KKT tolerances, the
//! iteration limit or the time budget. One iteration, as [`FullSqp::solve`] reads:
//!
//! 1. linearise and build the QP with the Hessian the policy chooses ([`hessian`]);
//! 2. test termination on the scaled KKT residuals ([`super::termination`]);
//! 3. complete the Hessian (deferred curvature, `Auto`'s switch) and convexify it ([`convexify`]);
//! 4. solve the QP (an exact-Hessian QP that fails is retried once with Gauss–Newton);
//! 5. globalise: the filter line search ([`globalisation`]), with a Gauss–Newton retry of a
//!    failed exact-Hessian search, and take the step;
//! 6. when nothing can be taken, recover ([`recovery`]): step back or restore by rollout.
//!
//! Every decision is an [`Next`] value, every policy a part with its own settings.

pub(crate) mod convexify;
pub(crate) mod globalisation;
pub(crate) mod hessian;
pub(crate) mod recovery;

use self::convexify::{Convexify, ConvexifySettings};
use self::globalisation::{infeasibility, LineSearch, Search};
use self::hessian::HessianPolicy;
use self::recovery::Recovery;
use super::core::Core;
use super::log::{Counters, IterationLog, IterationRecord, Policy};
use super::settings::{Globalisation, Hessian, SqpSettings};
use super::statistics::{SolveStats, SqpStatus};
use super::termination::{Clock, Residuals};
use crate::kkt::KktResiduals;
use crate::model::LeastSquares;

/// What follows a step of the loop.
enum Next {
    /// The next iteration.
    Iterate,
    /// The solve ends with this status.
    Stop(SqpStatus),
}

/// The full SQP's settings and the memory of its parts.
#[derive(Debug, Clone)]
pub(crate) struct FullSqp<const NX: usize, const NU: usize> {
    pub settings: SqpSettings,
    convexify: Convexify<NX, NU>,
    search: LineSearch<NX, NU>,
    recovery: Recovery<NX, NU>,
    /// The iterations of the last solve, if [`SqpSettings::log_iterations`].
    pub log: IterationLog,
}

impl<const NX: usize, const NU: usize> FullSqp<NX, NU> {
    /// Memory for horizon `n`.
    pub fn new(n: usize, settings: SqpSettings) -> Self {
        Self {
            settings,
            convexify: Convexify::new(n),
            search: LineSearch::new(n),
            recovery: Recovery::new(n),
            log: IterationLog::new(settings.log_iterations, settings.max_iter),
        }
    }

    /// New settings, with the log's memory for them.
    pub fn set_settings(&mut self, settings: SqpSettings) {
        if (settings.log_iterations, settings.max_iter)
            != (self.settings.log_iterations, self.settings.max_iter)
        {
            self.log
                .configure(settings.log_iterations, settings.max_iter);
        }
        self.settings = settings;
    }

    /// Shapes the driver's copies of the multipliers and the step (the line search's
    /// correction, the recovery's step back) for the rows of `qp`, so that the loop does not
    /// size them.
    pub fn fit_rows(&mut self, qp: &crate::qp::OcpQp<NX, NU>) {
        self.search.correction.fit_rows(qp);
        self.recovery.fit_rows(qp);
    }

    /// Forgets what the last problem taught (its last convexifying shift).
    pub fn reset(&mut self) {
        self.convexify.reset();
    }

    /// The QP back end's tolerances and warm start for this driver.
    fn qp_policy<M, const NP: usize, const NY: usize, const NYN: usize>(
        &self,
        core: &mut Core<M, NX, NU, NP, NY, NYN>,
    ) where
        M: LeastSquares<NX, NU, NP, NY, NYN>,
    {
        let s = &self.settings;
        let tol = core.qp_tol.min(s.tol.scaled(s.qp_tol_fraction));
        core.set_qp_policy(tol, s.qp_warm_start, s.qp_active_set_guess);
    }

    /// Full SQP from the iterate in `core` to the KKT tolerances. Ends with a status that says
    /// what the iterate is; the iterate is always the last accepted one, and finite.
    pub fn solve<M, const NP: usize, const NY: usize, const NYN: usize>(
        &mut self,
        core: &mut Core<M, NX, NU, NP, NY, NYN>,
    ) -> SolveStats
    where
        M: LeastSquares<NX, NU, NP, NY, NYN>,
    {
        let s = self.settings;
        let mut clock = Clock::start(s.max_time);
        let mut stats = SolveStats::default();
        self.qp_policy(core);
        let mut hessian = HessianPolicy::start(s.hessian, s.hessian_policy, s.tol);
        self.convexify.start();
        self.recovery.start();
        self.log.clear();
        let status = loop {
            let build = hessian.next_build();
            // Before the first iteration no iteration's length is known: the linearisation
            // itself watches the budget (with a large `N` it alone can exceed it).
            let deadline = (stats.iterations == 0).then(|| clock.deadline()).flatten();
            let Some(cost) = core.build_timed_until(build.first(), deadline, &mut stats) else {
                // Nothing was evaluated at the iterate: no cost, no residuals.
                stats.cost = f64::NAN;
                stats.kkt = KktResiduals::NAN;
                stats.kkt_scaled = KktResiduals::NAN;
                break SqpStatus::TimeLimit;
            };
            let res = core.residuals();
            (stats.cost, stats.kkt, stats.kkt_scaled) = (cost, res.raw, res.scaled);
            if stats.iterations == 0 {
                self.search.filter.reset(infeasibility(&core.qp), &s.filter);
            }
            let mut record = IterationRecord {
                iteration: stats.iterations,
                cost,
                kkt: res.raw,
                kkt_scaled: res.scaled,
                step: 0.0,
                qp_iterations: 0,
                exact_hessian: false,
                regularisation: stats.regularisation,
                policy: Policy::Stop,
            };
            if let Some(status) = self.terminated(cost, &res, &stats, &mut clock) {
                self.log.push(record);
                break status;
            }
            let counters = Counters::of(&stats);
            hessian.complete(core, build, &res, &mut stats);
            if hessian.is_exact() {
                let c = ConvexifySettings {
                    kind: s.convexification,
                    inertia: s.inertia,
                    fallback: s.convex_fallback,
                };
                self.convexify.apply(core, &c, &mut stats);
            }
            let next = match self.qp_step(core, hessian.is_exact(), &mut stats) {
                Ok(()) => {
                    stats.iterations += 1;
                    self.globalise(core, cost, &res, &mut hessian, &clock, &mut stats)
                }
                Err(status) => self.recover_from_qp(core, status, &mut stats),
            };
            if self.log.enabled() {
                let (qp_iterations, policy) = counters.since(&stats);
                record.qp_iterations = qp_iterations;
                record.exact_hessian = hessian.is_exact();
                record.regularisation = stats.regularisation;
                record.policy = if matches!(next, Next::Stop(_)) {
                    Policy::Stop
                } else {
                    policy
                };
                if matches!(
                    policy,
                    Policy::Step | Policy::CorrectedStep | Policy::GaussNewton
                ) {
                    record.step = stats.step;
                }
                self.log.push(record);
            }
            if let Next::Stop(status) = next {
                break status;
            }
        };
        stats.status = status;
        stats.time_total = clock.elapsed();
        stats
    }

    /// The termination test at an iterate with cost `cost` and residuals `res`: a non-finite
    /// iterate, convergence, the iteration limit, or no time for one more iteration.
    fn terminated(
        &self,
        cost: f64,
        res: &Residuals,
        stats: &SolveStats,
        clock: &mut Clock,
    ) -> Option<SqpStatus> {
        let s = &self.settings;
        if !cost.is_finite() || !res.raw.is_finite() {
            return Some(SqpStatus::NonFiniteIterate);
        }
        if res.scaled.within(&s.tol) {
            return Some(SqpStatus::Converged);
        }
        if stats.iterations == s.max_iter {
            return Some(if res.scaled.within(&s.acceptable_tol) {
                SqpStatus::Acceptable
            } else {
                SqpStatus::MaxIterations
            });
        }
        (!clock.next_iteration_fits(stats.iterations == 0)).then_some(SqpStatus::TimeLimit)
    }

    /// Solves the built QP; an exact-Hessian QP that fails is retried once with Gauss–Newton.
    /// The error is the first QP's.
    fn qp_step<M, const NP: usize, const NY: usize, const NYN: usize>(
        &mut self,
        core: &mut Core<M, NX, NU, NP, NY, NYN>,
        exact: bool,
        stats: &mut SolveStats,
    ) -> Result<(), SqpStatus>
    where
        M: LeastSquares<NX, NU, NP, NY, NYN>,
    {
        let status = match core.solve_qp(stats) {
            Ok(()) => return Ok(()),
            Err(status) => status,
        };
        if exact && matches!(status, SqpStatus::QpFailure(_)) {
            stats.gauss_newton_steps += 1;
            core.build(Hessian::GaussNewton);
            if core.solve_qp(stats).is_ok() {
                return Ok(());
            }
        }
        Err(status)
    }

    /// After a QP that failed at the iterate: the last step went too far, so step back to a
    /// fraction of it; with none to step back on (the guess itself), restore by rollout.
    fn recover_from_qp<M, const NP: usize, const NY: usize, const NYN: usize>(
        &mut self,
        core: &mut Core<M, NX, NU, NP, NY, NYN>,
        status: SqpStatus,
        stats: &mut SolveStats,
    ) -> Next
    where
        M: LeastSquares<NX, NU, NP, NY, NYN>,
    {
        if !matches!(status, SqpStatus::QpFailure(_)) {
            return Next::Stop(status);
        }
        let r = self.settings.recovery;
        if self.recovery.step_back(core, &r, self.settings.min_step) {
            stats.step_backs += 1;
        } else if !self.restore(core, stats) {
            return Next::Stop(status);
        }
        stats.iterations += 1;
        Next::Iterate
    }

    /// Restoration by rollout if it is allowed now: `false` if not allowed or not finite.
    fn restore<M, const NP: usize, const NY: usize, const NYN: usize>(
        &mut self,
        core: &mut Core<M, NX, NU, NP, NY, NYN>,
        stats: &mut SolveStats,
    ) -> bool
    where
        M: LeastSquares<NX, NU, NP, NY, NYN>,
    {
        let restored =
            self.recovery.may_restore(&self.settings.recovery) && self.recovery.restore(core);
        if restored {
            self.search.filter.clear();
            stats.restorations += 1;
        }
        restored
    }

    /// Finds an acceptable step along the QP's and takes it; a failed exact-Hessian search is
    /// retried along the Gauss–Newton step, then the recovery decides.
    #[allow(clippy::too_many_arguments)]
    fn globalise<M, const NP: usize, const NY: usize, const NYN: usize>(
        &mut self,
        core: &mut Core<M, NX, NU, NP, NY, NYN>,
        cost: f64,
        res: &Residuals,
        hessian: &mut HessianPolicy,
        clock: &Clock,
        stats: &mut SolveStats,
    ) -> Next
    where
        M: LeastSquares<NX, NU, NP, NY, NYN>,
    {
        let s = self.settings;
        let search =
            |this: &mut Self, core: &mut Core<M, NX, NU, NP, NY, NYN>, stats: &mut _| match s
                .globalisation
            {
                Globalisation::FilterLineSearch => {
                    this.search.search(core, cost, s.min_step, clock, stats)
                }
                Globalisation::FullSteps => Search::Accepted {
                    alpha: 1.0,
                    corrected: false,
                },
            };
        let mut result = search(self, core, stats);
        if matches!(result, Search::Failed) && hessian.is_exact() {
            stats.gauss_newton_steps += 1;
            core.build(Hessian::GaussNewton);
            result = match core.solve_qp(stats) {
                Ok(()) => search(self, core, stats),
                Err(_) => Search::Failed,
            };
        }
        match result {
            Search::Accepted { alpha, corrected } => {
                if corrected {
                    std::mem::swap(&mut core.qp_sol, &mut self.search.correction);
                }
                stats.step = alpha;
                hessian.accepted(alpha, corrected, res);
                if self.recovery.take(core, alpha, &s.recovery) {
                    self.restore(core, stats);
                }
                Next::Iterate
            }
            // Nothing acceptable from here (typically states far off the dynamics, where RK4 is
            // unstable): restore, else step back with an empty filter.
            Search::Failed => {
                if self.restore(core, stats) {
                    Next::Iterate
                } else if self.recovery.step_back(core, &s.recovery, s.min_step) {
                    stats.step_backs += 1;
                    self.search.filter.clear();
                    Next::Iterate
                } else {
                    Next::Stop(SqpStatus::LineSearchFailed)
                }
            }
            Search::OutOfTime => Next::Stop(SqpStatus::TimeLimit),
            Search::QpFailed(status) => Next::Stop(status),
        }
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::SVector;

    use super::super::test_problem::{config, core, shooting_cost};
    use super::*;

    /// The full SQP from a cold start, with every Hessian and globalisation.
    fn solved(
        hessian: Hessian,
        globalisation: Globalisation,
        tol: f64,
    ) -> (SolveStats, Vec<SVector<f64, 2>>) {
        let mut c = core();
        let mut settings = config().sqp;
        settings.hessian = hessian;
        settings.globalisation = globalisation;
        settings.tol = KktTolerances::uniform(tol);
        settings.max_iter = 200;
        let mut sqp = FullSqp::new(c.horizon(), settings);
        let stats = sqp.solve(&mut c);
        (stats, c.us.clone())
    }

    use crate::kkt::KktTolerances;

    #[test]
    fn a_budget_that_runs_out_in_the_first_linearisation_stops_it_there() {
        use super::super::settings::SolverConfig;
        use super::super::test_problem::{UnicycleCore, DT};
        let n = 4000;
        let mut c = UnicycleCore::new(&SolverConfig::new(n, DT)).expect("no constraints");
        let mut settings = config().sqp;
        settings.max_time = 1e-9;
        let mut sqp = FullSqp::new(n, settings);
        let stats = sqp.solve(&mut c);
        assert_eq!((stats.status, stats.iterations), (SqpStatus::TimeLimit, 0));
        assert!(stats.cost.is_nan() && !stats.kkt.is_finite() && !stats.kkt_scaled.is_finite());
        // Stopped at its first look at the clock: the last interval was never linearised.
        assert!(c.qp.stages[n - 1].b.iter().all(|&v| v == 0.0));
        // With time, the same solve builds every stage.
        settings.max_time = f64::INFINITY;
        settings.max_iter = 1;
        let stats = FullSqp::new(n, settings).solve(&mut c);
        assert!(stats.cost.is_finite(), "{stats:?}");
        assert!(c.qp.stages[n - 1].b.iter().any(|&v| v != 0.0));
    }

    #[test]
    fn converges_to_a_point_where_the_shooting_gradient_vanishes() {
        for hessian in [Hessian::Auto, Hessian::Exact] {
            for globalisation in [Globalisation::FilterLineSearch, Globalisation::FullSteps] {
                let (stats, us) = solved(hessian, globalisation, 1e-8);
                assert_eq!(
                    stats.status,
                    SqpStatus::Converged,
                    "{hessian:?} {globalisation:?}: {} iterations",
                    stats.iterations
                );
                // Central differences of the single-shooting objective (written out in the
                // test, not the solver's) at the inputs inside their bounds.
                let c = core();
                let (lb, ub) = (c.ocp.u_lb[0], c.ocp.u_ub[0]);
                let j0 = shooting_cost(&c, &us);
                let mut worst = 0.0_f64;
                for k in 0..us.len() {
                    for i in 0..2 {
                        if us[k][i] - lb[i] < 1e-4 || ub[i] - us[k][i] < 1e-4 {
                            continue;
                        }
                        let h = 1e-6;
                        let (mut up, mut dn) = (us.clone(), us.clone());
                        up[k][i] += h;
                        dn[k][i] -= h;
                        let g = (shooting_cost(&c, &up) - shooting_cost(&c, &dn)) / (2.0 * h);
                        worst = worst.max(g.abs());
                    }
                }
                assert!(
                    worst <= 1e-6 * (1.0 + j0),
                    "{hessian:?} {globalisation:?}: |∇J| {worst}"
                );
                assert!(
                    (stats.cost - j0).abs() <= 1e-8 * j0,
                    "the cost at the solution"
                );
            }
        }
    }

    #[test]
    fn the_exact_hessian_converges_in_fewer_iterations_than_gauss_newton_ends_with() {
        // Superlinear near the solution: at a tight tolerance the exact Hessian (and Auto,
        // which switches to it) needs fewer iterations than Gauss–Newton's linear rate.
        let (gn, _) = solved(Hessian::GaussNewton, Globalisation::FilterLineSearch, 1e-10);
        let (exact, _) = solved(Hessian::Exact, Globalisation::FilterLineSearch, 1e-10);
        let (auto, _) = solved(Hessian::Auto, Globalisation::FilterLineSearch, 1e-10);
        assert_eq!(exact.status, SqpStatus::Converged);
        assert_eq!(auto.status, SqpStatus::Converged);
        assert!(
            exact.iterations < gn.iterations,
            "{} vs {}",
            exact.iterations,
            gn.iterations
        );
        assert!(
            auto.iterations < gn.iterations,
            "{} vs {}",
            auto.iterations,
            gn.iterations
        );
    }

    #[test]
    fn gauss_newton_alone_stalls_on_this_large_residual_problem_but_stays_usable() {
        // The unicycle's heading makes the residuals large at the solution, where Gauss–Newton
        // converges linearly at best: full steps do not converge, the filter keeps the iterate
        // feasible and near-stationary (acceptable), which is why Auto exists.
        let (filter, _) = solved(Hessian::GaussNewton, Globalisation::FilterLineSearch, 1e-8);
        assert_eq!(filter.status, SqpStatus::Acceptable);
        assert!(
            filter.kkt.eq < 1e-8 && filter.kkt.stat < 1e-3,
            "{:?}",
            filter.kkt
        );
        let (full, _) = solved(Hessian::GaussNewton, Globalisation::FullSteps, 1e-8);
        assert_eq!(full.status, SqpStatus::MaxIterations);
    }

    #[test]
    fn the_iteration_limit_is_reported_as_such() {
        let mut c = core();
        let mut settings = config().sqp;
        settings.max_iter = 1;
        let mut sqp = FullSqp::new(c.horizon(), settings);
        let stats = sqp.solve(&mut c);
        assert_eq!(stats.status, SqpStatus::MaxIterations);
        assert_eq!(stats.iterations, 1);
    }

    #[test]
    fn the_log_has_one_record_per_iterate_and_says_what_acted() {
        let run = |log: bool| {
            let mut c = core();
            let mut settings = config().sqp;
            settings.hessian = Hessian::Exact;
            settings.max_iter = 200;
            settings.log_iterations = log;
            let mut sqp = FullSqp::new(c.horizon(), settings);
            let stats = sqp.solve(&mut c);
            (stats, sqp.log.records().to_vec())
        };
        let (quiet, none) = run(false);
        assert!(none.is_empty());
        let (stats, log) = run(true);
        // Logging changes nothing of the solve.
        assert_eq!(
            (stats.status, stats.iterations, stats.cost),
            (quiet.status, quiet.iterations, quiet.cost)
        );
        assert_eq!(log.len(), stats.iterations + 1);
        for (i, r) in log.iter().enumerate() {
            assert_eq!(r.iteration, i);
        }
        let last = log.last().unwrap();
        assert_eq!(last.policy, Policy::Stop);
        assert_eq!((last.cost, last.kkt_scaled), (stats.cost, stats.kkt_scaled));
        // The QP iterations of the records are the solve's, and every step taken is in (0, 1].
        let qp: usize = log.iter().map(|r| r.qp_iterations).sum();
        assert_eq!(qp, stats.qp_iterations);
        assert!(log[..log.len() - 1]
            .iter()
            .all(|r| r.policy != Policy::Step || (r.step > 0.0 && r.step <= 1.0)));
        // The first iterate is the guess, off the solution.
        assert!(log[0].kkt_scaled.stat > log[log.len() - 1].kkt_scaled.stat);
    }
}
