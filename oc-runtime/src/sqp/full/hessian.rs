//! Which Hessian the full SQP builds at each iteration, and when it keeps the last curvature.
//!
//! [`Hessian::Auto`] starts with Gauss–Newton and switches to the exact Hessian for the rest of
//! the solve at the first iteration whose scaled stationarity is above
//! [`HessianSettings::auto_contraction`] times the previous one's. With the exact Hessian two
//! savings apply near the solution, where Newton's residuals square from one iterate to the
//! next:
//!
//! - **Lazy curvature**: after a full step from within the square roots of the tolerances the
//!   iterate likely converges, so the Jacobians and gradients are built first and the curvature
//!   (most of an exact build) only if the termination test fails.
//! - **Reuse** (Shamanskii's method): after a full step (no second-order correction) from an
//!   iterate whose scaled stationarity and dynamics residual were within
//!   [`HessianSettings::reuse_tol`], the next iteration may keep the previous curvature with new
//!   Jacobians, if that step is predicted to end the solve: with the residual ratios (largest
//!   residual over its tolerance) `e_{k−1}`, `e_k`, Newton's `e_k ≈ C e_{k−1}²` gives the old
//!   Hessian's `e_{k+1} ≈ e_k² / e_{k−1}`, which must be ≤ 1.

use super::super::core::Core;
use super::super::settings::{Hessian, HessianSettings};
use super::super::statistics::SolveStats;
use super::super::termination::Residuals;
use crate::kkt::{KktResiduals, KktTolerances};
use crate::model::LeastSquares;

/// What one iteration builds before its termination test.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Build {
    /// The QP with this Hessian.
    Now(Hessian),
    /// The Gauss–Newton QP now and the curvature after the termination test, or (with `reuse`)
    /// the previous iteration's curvature if the prediction allows it.
    Deferred { reuse: bool },
}

impl Build {
    /// The Hessian of the build before the termination test.
    pub fn first(self) -> Hessian {
        match self {
            Build::Now(h) => h,
            Build::Deferred { .. } => Hessian::GaussNewton,
        }
    }
}

/// The Hessian policy's state over one solve.
#[derive(Debug, Clone, Copy)]
pub(crate) struct HessianPolicy {
    requested: Hessian,
    settings: HessianSettings,
    tol: KktTolerances,
    /// The square roots of `tol`: within them, a full step likely ends the solve.
    near: KktTolerances,
    /// This iteration's Hessian (`Auto` resolved).
    current: Hessian,
    /// Scaled stationarity and residual ratio of the last iterate.
    last_stat: f64,
    last_ratio: f64,
    /// The last step was a full one from within `near`.
    near_solution: bool,
    /// The last iteration built the curvature and took a full step from within `reuse_tol`.
    reuse_next: bool,
    /// This iteration built the curvature.
    built: bool,
}

/// The largest residual over its tolerance (the residuals are finite here: a non-finite one
/// has ended the solve).
pub(crate) fn ratio_to(r: &KktResiduals, tol: &KktTolerances) -> f64 {
    (r.stat / tol.stat)
        .max(r.eq / tol.eq)
        .max(r.ineq / tol.ineq)
        .max(r.comp / tol.comp)
}

fn square_roots(tol: &KktTolerances) -> KktTolerances {
    KktTolerances {
        stat: tol.stat.sqrt(),
        eq: tol.eq.sqrt(),
        ineq: tol.ineq.sqrt(),
        comp: tol.comp.sqrt(),
    }
}

impl HessianPolicy {
    /// The policy at the start of a solve (`Auto` starts with Gauss–Newton).
    pub fn start(requested: Hessian, settings: HessianSettings, tol: KktTolerances) -> Self {
        Self {
            requested,
            settings,
            tol,
            near: square_roots(&tol),
            current: match requested {
                Hessian::Auto => Hessian::GaussNewton,
                h => h,
            },
            last_stat: f64::INFINITY,
            last_ratio: f64::INFINITY,
            near_solution: false,
            reuse_next: false,
            built: false,
        }
    }

    /// Whether this iteration's Hessian is the exact one.
    pub fn is_exact(&self) -> bool {
        self.current == Hessian::Exact
    }

    /// What the next iteration builds before its termination test.
    pub fn next_build(&mut self) -> Build {
        // Both flags describe the step that led here; no step (a step back, a restoration)
        // leaves them unset.
        let (reuse_next, near_solution) = (
            std::mem::take(&mut self.reuse_next),
            std::mem::take(&mut self.near_solution),
        );
        let exact = self.is_exact();
        let reuse = exact && reuse_next;
        let lazy = exact && ((near_solution && self.settings.lazy_curvature) || reuse);
        self.built = exact && !lazy;
        if lazy {
            Build::Deferred { reuse }
        } else {
            Build::Now(self.current)
        }
    }

    /// After a termination test that did not end the solve: completes a deferred build (the
    /// curvature, or the previous curvature with this iteration's Jacobians), and under `Auto`
    /// switches to the exact Hessian if Gauss–Newton contracted too little.
    pub fn complete<
        M,
        const NX: usize,
        const NU: usize,
        const NP: usize,
        const NY: usize,
        const NYN: usize,
    >(
        &mut self,
        core: &mut Core<M, NX, NU, NP, NY, NYN>,
        build: Build,
        res: &Residuals,
        stats: &mut SolveStats,
    ) where
        M: LeastSquares<NX, NU, NP, NY, NYN>,
    {
        let ratio = ratio_to(&res.scaled, &self.tol);
        if let Build::Deferred { reuse } = build {
            let t = std::time::Instant::now();
            // The cache keeps the dynamics' curvature only: a model whose own rows are on
            // builds their curvature afresh.
            if reuse
                && !core.ocp.model_rows_bounded()
                && ratio * ratio <= self.last_ratio
                && core.lin.cache.add_previous_curvature(&mut core.qp)
            {
                stats.curvature_reuses += 1;
            } else {
                core.build(Hessian::Exact);
                self.built = true;
            }
            stats.time_linearise += t.elapsed().as_secs_f64();
        }
        if self.requested == Hessian::Auto
            && self.current == Hessian::GaussNewton
            && res.scaled.stat > self.settings.auto_contraction * self.last_stat
        {
            // Gauss–Newton converges slowly here: exact from now on.
            self.current = Hessian::Exact;
            core.build_timed(Hessian::Exact, stats);
            self.built = true;
        }
        self.last_stat = res.scaled.stat;
        self.last_ratio = ratio;
    }

    /// After an accepted step of length `alpha` from the iterate with residuals `res`.
    pub fn accepted(&mut self, alpha: f64, corrected: bool, res: &Residuals) {
        self.near_solution = alpha == 1.0 && res.scaled.within(&self.near);
        let reuse_tol = self.settings.reuse_tol;
        self.reuse_next = self.built
            && alpha == 1.0
            && !corrected
            && res.scaled.stat <= reuse_tol
            && res.scaled.eq <= reuse_tol;
    }
}

#[cfg(test)]
mod tests {
    use super::super::super::test_problem::{core, stage_hessians};
    use super::*;

    fn residuals(stat: f64, eq: f64) -> Residuals {
        let r = KktResiduals {
            stat,
            eq,
            ..KktResiduals::default()
        };
        Residuals { raw: r, scaled: r }
    }

    const TOL: KktTolerances = KktTolerances {
        stat: 1e-8,
        eq: 1e-8,
        ineq: 1e-8,
        comp: 1e-8,
    };

    #[test]
    fn auto_switches_to_exact_when_gauss_newton_contracts_too_little() {
        let mut c = core();
        let mut stats = SolveStats::default();
        let mut h = HessianPolicy::start(Hessian::Auto, HessianSettings::default(), TOL);
        for (stat, exact_after) in [(1.0, false), (0.4, false), (0.3, true)] {
            // 0.4 < ½ · 1.0 keeps Gauss–Newton; 0.3 > ½ · 0.4 switches.
            let build = h.next_build();
            assert_eq!(build, Build::Now(Hessian::GaussNewton));
            c.build(build.first());
            h.complete(&mut c, build, &residuals(stat, 1.0), &mut stats);
            assert_eq!(h.is_exact(), exact_after, "after stationarity {stat}");
        }
        // The switch rebuilt the QP with the exact Hessian.
        let built = stage_hessians(&c.qp);
        c.build(Hessian::Exact);
        assert_eq!(built, stage_hessians(&c.qp));
        assert_eq!(h.next_build(), Build::Now(Hessian::Exact));
    }

    #[test]
    fn lazy_curvature_after_a_full_step_near_the_solution() {
        // Corrected steps (no reuse), so that only the lazy rule decides.
        let mut h = HessianPolicy::start(Hessian::Exact, HessianSettings::default(), TOL);
        assert_eq!(h.next_build(), Build::Now(Hessian::Exact));
        // A full step from within √tol = 1e-4: the next build defers the curvature.
        h.accepted(1.0, true, &residuals(5e-5, 5e-5));
        assert_eq!(h.next_build(), Build::Deferred { reuse: false });
        // A shortened step, or one from outside √tol, builds at once.
        h.accepted(0.5, true, &residuals(5e-5, 5e-5));
        assert_eq!(h.next_build(), Build::Now(Hessian::Exact));
        h.accepted(1.0, true, &residuals(2e-4, 5e-5));
        assert_eq!(h.next_build(), Build::Now(Hessian::Exact));
        let no_lazy = HessianSettings {
            lazy_curvature: false,
            ..HessianSettings::default()
        };
        let mut h = HessianPolicy::start(Hessian::Exact, no_lazy, TOL);
        h.next_build();
        h.accepted(1.0, true, &residuals(5e-5, 5e-5));
        assert_eq!(h.next_build(), Build::Now(Hessian::Exact));
    }

    #[test]
    fn reuse_only_after_a_full_uncorrected_step_from_within_reuse_tol() {
        let mut h = HessianPolicy::start(Hessian::Exact, HessianSettings::default(), TOL);
        h.next_build();
        h.accepted(1.0, false, &residuals(0.05, 0.05));
        assert_eq!(h.next_build(), Build::Deferred { reuse: true });
        // The deferred build did not build the curvature itself: no reuse of a reuse.
        h.accepted(1.0, false, &residuals(0.05, 0.05));
        assert_eq!(h.next_build(), Build::Now(Hessian::Exact));
        h.accepted(1.0, true, &residuals(0.05, 0.05));
        assert_eq!(h.next_build(), Build::Now(Hessian::Exact));
        h.accepted(1.0, false, &residuals(0.2, 0.05));
        assert_eq!(h.next_build(), Build::Now(Hessian::Exact));
        // Gauss–Newton never reuses or defers.
        let mut h = HessianPolicy::start(Hessian::GaussNewton, HessianSettings::default(), TOL);
        h.next_build();
        h.accepted(1.0, false, &residuals(1e-6, 1e-6));
        assert_eq!(h.next_build(), Build::Now(Hessian::GaussNewton));
    }

    #[test]
    fn reuse_needs_the_predicted_residual_within_tolerance() {
        // e_{k+1} ≈ e_k² / e_{k−1} ≤ 1 ⇔ e_k² ≤ e_{k−1}: residual ratios 1e4 then 1e2 allow it,
        // 1e4 then 1e3 do not (and the curvature is then built at the new point).
        for (second, reused) in [(1e2, true), (1e3, false)] {
            let mut c = core();
            let mut stats = SolveStats::default();
            let mut h = HessianPolicy::start(Hessian::Exact, HessianSettings::default(), TOL);
            let build = h.next_build();
            c.build(build.first());
            h.complete(&mut c, build, &residuals(1e4 * 1e-8, 1e-9), &mut stats);
            h.accepted(1.0, false, &residuals(1e-4, 1e-4));
            let build = h.next_build();
            assert_eq!(build, Build::Deferred { reuse: true });
            c.build(build.first());
            h.complete(&mut c, build, &residuals(second * 1e-8, 1e-9), &mut stats);
            assert_eq!(
                stats.curvature_reuses,
                usize::from(reused),
                "ratio {second}"
            );
        }
    }
}
