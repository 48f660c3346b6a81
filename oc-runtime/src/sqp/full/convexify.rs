//! How the full SQP makes an exact-Hessian QP convex (`sqp::regularise` holds the inertia
//! correction itself):
//!
//! 1. shift the inputs at their bounds and held there ([`Pins::AtBound`]);
//! 2. in a run of non-convex iterations longer than
//!    [`ConvexFallbackSettings::held_pins_after`], also every input the last QP held at a bound,
//!    wherever the iterate is ([`Pins::Held`]);
//! 3. otherwise take the Gauss–Newton Hessian plus the largest fraction `1/2, 1/4, …` (down to
//!    [`ConvexFallbackSettings::min_curvature_fraction`]) of the dynamics' curvature that passes
//!    the test, or plain Gauss–Newton (positive semidefinite by construction).
//!
//! The full SQP never shifts the whole Hessian: a shift large enough to hide the curvature of a
//! saturated input slows every later step.

use super::super::core::Core;
use super::super::regularise::{InertiaCorrection, Pins};
use super::super::settings::{ConvexFallbackSettings, Convexification, Hessian, InertiaSettings};
use super::super::statistics::SolveStats;
use crate::model::LeastSquares;
use crate::qp::QpSolver;

/// The full SQP's convexification and its state over one solve.
#[derive(Debug, Clone)]
pub(crate) struct Convexify<const NX: usize, const NU: usize> {
    inertia: InertiaCorrection<NX, NU>,
    /// Iterations in a row whose exact Hessian failed the test with the held inputs shifted.
    non_convex: usize,
}

/// The settings the convexification reads.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ConvexifySettings {
    pub kind: Convexification,
    pub inertia: InertiaSettings,
    pub fallback: ConvexFallbackSettings,
}

impl<const NX: usize, const NU: usize> Convexify<NX, NU> {
    /// Workspace for horizon `n`.
    pub fn new(n: usize) -> Self {
        Self {
            inertia: InertiaCorrection::new(n),
            non_convex: 0,
        }
    }

    /// Forgets the last shift (a new problem).
    pub fn reset(&mut self) {
        self.inertia.reset();
    }

    /// A new solve.
    pub fn start(&mut self) {
        self.non_convex = 0;
    }

    /// Makes the exact-Hessian QP built in `core` convex (steps 1–3 of the module docs).
    pub fn apply<M, const NP: usize, const NY: usize, const NYN: usize>(
        &mut self,
        core: &mut Core<M, NX, NU, NP, NY, NYN>,
        s: &ConvexifySettings,
        stats: &mut SolveStats,
    ) where
        M: LeastSquares<NX, NU, NP, NY, NYN>,
    {
        if s.kind == Convexification::None {
            return;
        }
        let mut convex = self.shift_held(core, s, Pins::AtBound);
        self.non_convex = if convex.is_some() {
            0
        } else {
            self.non_convex + 1
        };
        if convex.is_none() && self.non_convex > s.fallback.held_pins_after {
            convex = self.shift_held(core, s, Pins::Held);
        }
        match convex {
            Some(delta) => stats.regularisation = stats.regularisation.max(delta),
            None => {
                stats.gauss_newton_steps += 1;
                self.damped_curvature(core, s);
            }
        }
    }

    /// The inertia correction at the held inputs `pins` selects, without a whole-Hessian shift.
    fn shift_held<M, const NP: usize, const NY: usize, const NYN: usize>(
        &mut self,
        core: &mut Core<M, NX, NU, NP, NY, NYN>,
        s: &ConvexifySettings,
        pins: Pins,
    ) -> Option<f64>
    where
        M: LeastSquares<NX, NU, NP, NY, NYN>,
    {
        let convexity = core.backend.convexity();
        self.inertia
            .refuse_largest_shift(core.ocp.model_rows_bounded());
        self.inertia
            .apply(&mut core.qp, &core.mult, convexity, &s.inertia, false, pins)
    }

    /// The Gauss–Newton Hessian plus the largest fraction of the dynamics' curvature that keeps
    /// the QP convex; plain Gauss–Newton if none does. Models with outputs other than
    /// `y = [x; u]` or with rows of their own switched on take plain Gauss–Newton (their output's
    /// and rows' curvature is not cached).
    fn damped_curvature<M, const NP: usize, const NY: usize, const NYN: usize>(
        &mut self,
        core: &mut Core<M, NX, NU, NP, NY, NYN>,
        s: &ConvexifySettings,
    ) where
        M: LeastSquares<NX, NU, NP, NY, NYN>,
    {
        core.build(Hessian::GaussNewton);
        if !(M::IDENTITY_OUTPUT && M::IDENTITY_TERMINAL_OUTPUT) || core.ocp.model_rows_bounded() {
            return;
        }
        let mut t = 0.5;
        while t >= s.fallback.min_curvature_fraction {
            if !core.lin.cache.add_curvature(&mut core.qp, t) {
                return;
            }
            if self.shift_held(core, s, Pins::AtBound).is_some() {
                return;
            }
            // A failed correction leaves the Hessian as it was: take the fraction out.
            core.lin.cache.add_curvature(&mut core.qp, -t);
            t *= 0.5;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::super::test_problem::{
        core_at, indefinite_multipliers, min_eigenvalue, reduced_hessian, some_controls,
        stage_hessians,
    };
    use super::*;

    fn settings(kind: Convexification) -> ConvexifySettings {
        ConvexifySettings {
            kind,
            inertia: InertiaSettings::default(),
            fallback: ConvexFallbackSettings::default(),
        }
    }

    #[test]
    fn a_convex_exact_hessian_is_left_alone() {
        // Zero multipliers: the exact Hessian is Gauss–Newton's, positive definite.
        let mut c = core_at(&some_controls());
        c.build(Hessian::Exact);
        let before = stage_hessians(&c.qp);
        assert!(min_eigenvalue(&reduced_hessian(&c.qp)) > 0.0);
        let mut stats = SolveStats::default();
        let mut conv = Convexify::new(c.horizon());
        conv.start();
        conv.apply(
            &mut c,
            &settings(Convexification::InertiaCorrection),
            &mut stats,
        );
        assert_eq!(before, stage_hessians(&c.qp));
        assert_eq!((stats.gauss_newton_steps, stats.regularisation), (0, 0.0));
    }

    #[test]
    fn an_indefinite_hessian_becomes_gauss_newton_plus_a_fraction_of_the_curvature() {
        // No input at a bound: no shift at held inputs applies, so the fallback decides. Its
        // result must be positive definite on the dynamics' null space (a dense eigenvalue
        // check) and equal to H_GN + t (H_exact − H_GN) for one t of 0, 1/32, …, 1/2.
        let mut c = core_at(&some_controls());
        indefinite_multipliers(&mut c);
        let exact = stage_hessians(&c.qp);
        assert!(
            min_eigenvalue(&reduced_hessian(&c.qp)) < 0.0,
            "test premise"
        );
        c.build(Hessian::GaussNewton);
        let gn = stage_hessians(&c.qp);
        c.build(Hessian::Exact);
        let mut stats = SolveStats::default();
        let mut conv = Convexify::new(c.horizon());
        conv.start();
        conv.apply(
            &mut c,
            &settings(Convexification::InertiaCorrection),
            &mut stats,
        );
        assert!(min_eigenvalue(&reduced_hessian(&c.qp)) > 0.0);
        assert_eq!(stats.gauss_newton_steps, 1);
        let got = stage_hessians(&c.qp);
        let fits = |t: f64| {
            got.iter()
                .zip(&gn)
                .zip(&exact)
                .all(|((g, n), e)| (g - (n + t * (e - n))).abs() <= 1e-9 * (1.0 + e.abs()))
        };
        let t = [0.5, 0.25, 0.125, 0.0625, 0.03125, 0.0]
            .into_iter()
            .find(|&t| fits(t));
        assert!(t.is_some(), "not a damped curvature");
        // The largest fraction that passes: twice it would fail.
        let t = t.unwrap_or_default();
        if t > 0.0 && t < 0.5 {
            c.build(Hessian::GaussNewton);
            assert!(c.lin.cache.add_curvature(&mut c.qp, 2.0 * t));
            assert!(min_eigenvalue(&reduced_hessian(&c.qp)) <= 0.0);
        }
    }

    #[test]
    fn none_keeps_the_indefinite_hessian() {
        let mut c = core_at(&some_controls());
        indefinite_multipliers(&mut c);
        let before = stage_hessians(&c.qp);
        let mut stats = SolveStats::default();
        let mut conv = Convexify::new(c.horizon());
        conv.apply(&mut c, &settings(Convexification::None), &mut stats);
        assert_eq!(before, stage_hessians(&c.qp));
    }
}
