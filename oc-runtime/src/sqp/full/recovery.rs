//! What the full SQP does when no step can be taken from the iterate ([`RecoverySettings`]):
//!
//! - **Step back**: the QP at the new iterate failed, or nothing along its step was acceptable,
//!   so the last step went too far (e.g. into the region where RK4 is unstable). It is replaced
//!   by a fraction of itself, from the iterate before it.
//! - **Restoration by rollout**: the states are replaced by the single-shooting trajectory of
//!   the current controls from `x̂_0` (no dynamics defects; the multipliers are kept) and the
//!   filter is cleared. With input boxes as the only inequalities the rollout is feasible by
//!   construction: IPOPT's restoration phase reduced to what multiple shooting makes free. At
//!   most one restoration between two accepted steps of length at least
//!   [`RecoverySettings::short_step`]; a run of [`RecoverySettings::short_steps`] shorter ones
//!   (an iterate crawling off the dynamics) triggers one too.

use nalgebra::SVector;

use super::super::core::Core;
use super::super::linearise::rollout;
use super::super::settings::RecoverySettings;
use crate::model::LeastSquares;
use crate::qp::QpSolution;

/// The recovery's memory: the iterate before the last step, the step and its length, and the
/// restoration's state.
#[derive(Debug, Clone)]
pub(crate) struct Recovery<const NX: usize, const NU: usize> {
    back_xs: Vec<SVector<f64, NX>>,
    back_us: Vec<SVector<f64, NU>>,
    back_mult: QpSolution<NX, NU>,
    back_step: QpSolution<NX, NU>,
    /// The length of the last step (0: none to step back on).
    back_alpha: f64,
    /// The rollout's trajectory.
    rolled: Vec<SVector<f64, NX>>,
    /// A restoration since the last accepted step of at least `short_step`.
    restored: bool,
    /// Accepted steps shorter than `short_step` in a row.
    short_steps: usize,
}

impl<const NX: usize, const NU: usize> Recovery<NX, NU> {
    /// Memory for horizon `n`.
    pub fn new(n: usize) -> Self {
        Self {
            back_xs: vec![SVector::zeros(); n + 1],
            back_us: vec![SVector::zeros(); n],
            back_mult: QpSolution::new(n),
            back_step: QpSolution::new(n),
            back_alpha: 0.0,
            rolled: vec![SVector::zeros(); n + 1],
            restored: false,
            short_steps: 0,
        }
    }

    /// Shapes the copies of the multipliers and the step for the rows of `qp`.
    pub fn fit_rows(&mut self, qp: &crate::qp::OcpQp<NX, NU>) {
        self.back_mult.fit_rows(qp);
        self.back_step.fit_rows(qp);
    }

    /// A new solve: no step to go back on, no restoration yet.
    pub fn start(&mut self) {
        self.back_alpha = 0.0;
        self.restored = false;
        self.short_steps = 0;
    }

    /// Takes the accepted step of length `alpha` (in `core.qp_sol`), remembering where it
    /// started. Returns whether a run of short steps now asks for a restoration.
    pub fn take<M, const NP: usize, const NY: usize, const NYN: usize>(
        &mut self,
        core: &mut Core<M, NX, NU, NP, NY, NYN>,
        alpha: f64,
        s: &RecoverySettings,
    ) -> bool
    where
        M: LeastSquares<NX, NU, NP, NY, NYN>,
    {
        self.back_xs.copy_from_slice(&core.xs);
        self.back_us.copy_from_slice(&core.us);
        self.back_mult.copy_from(&core.mult);
        self.back_step.copy_from(&core.qp_sol);
        self.back_alpha = alpha;
        core.take_step(alpha);
        if alpha >= s.short_step {
            (self.restored, self.short_steps) = (false, 0);
        } else {
            self.short_steps += 1;
        }
        s.short_steps > 0 && self.short_steps >= s.short_steps && !self.restored
    }

    /// Replaces the last step by `s.step_back` of it, from the iterate before it; `false`
    /// (nothing changed) if there is no last step or the new one is below `min_step`.
    pub fn step_back<M, const NP: usize, const NY: usize, const NYN: usize>(
        &mut self,
        core: &mut Core<M, NX, NU, NP, NY, NYN>,
        s: &RecoverySettings,
        min_step: f64,
    ) -> bool
    where
        M: LeastSquares<NX, NU, NP, NY, NYN>,
    {
        let alpha = s.step_back * self.back_alpha;
        if !(alpha >= min_step) {
            return false;
        }
        core.xs.copy_from_slice(&self.back_xs);
        core.us.copy_from_slice(&self.back_us);
        core.mult.copy_from(&self.back_mult);
        core.qp_sol.copy_from(&self.back_step);
        core.take_step(alpha);
        self.back_alpha = alpha;
        true
    }

    /// Whether a restoration is allowed now (enabled, and none since the last accepted step of
    /// at least `short_step`).
    pub fn may_restore(&self, s: &RecoverySettings) -> bool {
        s.restoration && !self.restored
    }

    /// Replaces the states by the rollout of the current controls from `x̂_0` (the multipliers
    /// kept); `false`, with nothing changed, if the rollout is not finite. No step to step back
    /// to afterwards: the rollout is the new reference point. The caller clears the filter.
    pub fn restore<M, const NP: usize, const NY: usize, const NYN: usize>(
        &mut self,
        core: &mut Core<M, NX, NU, NP, NY, NYN>,
    ) -> bool
    where
        M: LeastSquares<NX, NU, NP, NY, NYN>,
    {
        if !rollout::<M, NX, NU, NP, NY, NYN>(
            &core.ocp,
            &core.x0,
            &mut self.rolled,
            &core.us,
            core.dt,
            core.substeps,
        ) {
            return false;
        }
        core.xs.copy_from_slice(&self.rolled);
        self.back_alpha = 0.0;
        (self.restored, self.short_steps) = (true, 0);
        true
    }
}

#[cfg(test)]
mod tests {
    use super::super::super::settings::Hessian;
    use super::super::super::statistics::SolveStats;
    use super::super::super::test_problem::{core, core_at, rollout, some_controls};
    use super::*;

    /// The core at the rollout of some controls with the QP's step solved there.
    fn stepped() -> super::super::super::test_problem::UnicycleCore {
        let mut c = core_at(&some_controls());
        c.build(Hessian::GaussNewton);
        c.solve_qp(&mut SolveStats::default())
            .expect("the QP solves");
        c
    }

    #[test]
    fn a_step_back_is_the_fraction_of_the_last_step_from_where_it_started() {
        let mut c = stepped();
        let (x_start, u_start) = (c.xs.clone(), c.us.clone());
        let (dx, du) = (c.qp_sol.x.clone(), c.qp_sol.u.clone());
        let s = RecoverySettings::default();
        let mut r = Recovery::new(c.horizon());
        r.start();
        // Nothing to step back on before a step.
        assert!(!r.step_back(&mut c, &s, 1e-8));
        assert!(!r.take(&mut c, 0.8, &s));
        assert!(r.step_back(&mut c, &s, 1e-8));
        let alpha = 0.8 * s.step_back;
        for k in 0..c.horizon() {
            assert!((c.us[k] - (u_start[k] + du[k] * alpha)).norm() <= 1e-14);
            assert!((c.xs[k] - (x_start[k] + dx[k] * alpha)).norm() <= 1e-14);
        }
        // Again: a quarter of that; below min_step, nothing changes.
        assert!(r.step_back(&mut c, &s, 1e-8));
        assert!((c.us[0] - (u_start[0] + du[0] * alpha * s.step_back)).norm() <= 1e-14);
        let us = c.us.clone();
        assert!(!r.step_back(&mut c, &s, 0.1));
        assert_eq!(us, c.us);
    }

    #[test]
    fn a_run_of_short_steps_asks_for_one_restoration() {
        let mut c = stepped();
        let s = RecoverySettings::default();
        let mut r = Recovery::new(c.horizon());
        r.start();
        let short = s.short_step / 2.0;
        let asks: Vec<bool> = (0..s.short_steps)
            .map(|_| r.take(&mut c, short, &s))
            .collect();
        assert_eq!(asks.last(), Some(&true));
        assert!(asks[..asks.len() - 1].iter().all(|a| !a));
        assert!(r.may_restore(&s) && r.restore(&mut c));
        // One restoration until a long step.
        assert!(!r.may_restore(&s));
        assert!(!r.take(&mut c, short, &s));
        r.take(&mut c, 1.0, &s);
        assert!(r.may_restore(&s));
        let off = RecoverySettings {
            restoration: false,
            ..s
        };
        assert!(!r.may_restore(&off));
    }

    #[test]
    fn restoration_leaves_no_dynamics_defects() {
        let mut c = core();
        c.x0 = SVector::<f64, 4>::new(0.3, -0.2, 0.5, 0.4);
        c.us.copy_from_slice(&some_controls());
        // States far off the dynamics.
        c.xs.iter_mut()
            .enumerate()
            .for_each(|(k, x)| *x = SVector::repeat(k as f64));
        let us = c.us.clone();
        let mut r = Recovery::new(c.horizon());
        r.start();
        assert!(r.restore(&mut c));
        assert_eq!(c.us, us);
        assert_eq!(c.xs, rollout(&c, &us));
        assert_eq!(c.xs[0], c.x0);
        // Nothing to step back on from the rollout.
        assert!(!r.step_back(&mut c, &RecoverySettings::default(), 1e-8));
    }
}
