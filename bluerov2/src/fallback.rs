//! What an MPC applies when its solve fails, and the count of every time it did.
//!
//! A solve is *usable* when its status is `Converged`, `Acceptable` or `RtiStep`
//! (`SqpStatus::is_usable`) and its first control is finite. Anything else — a time limit, a QP
//! failure, an iteration limit, a failed line search, a non-finite iterate, or an error
//! returned by the solver — is a failed solve, and the controller applies instead:
//!
//! 1. **the shifted previous plan**: the controls the last usable solve planned for the periods
//!    after its own, one stage per period, for as long as they last (`N − 1` periods: 2.95 s with
//!    the paper's `N = 60` at 0.05 s). The plan was optimal for the state predicted then; open
//!    loop for a few periods it is the best guess there is, and it keeps the vehicle on its way
//!    through a short outage instead of kicking it;
//! 2. then **the safe input [`SAFE_WRENCH`]: zero thrust**. The BlueROV2 is 1 N buoyant with a
//!    43 N m/rad roll and pitch restoring stiffness, so with the thrusters off it stays upright
//!    and drifts slowly to the surface, where it can be recovered: the standard fail-safe of an
//!    ROV. A "hover" wrench would need the net buoyancy and the disturbance the controller
//!    has just lost its grip on; a wrong one drives the vehicle away or down, zero does not.
//!
//! Each usable solve replaces the plan and ends the fallback. [`crate::mpc::MpcController`]
//! runs this policy; its counts are [`FallbackStats`]. Nothing here allocates after
//! construction.

use nalgebra::SVector;
use serde::Serialize;

/// The wrench `[X, Y, Z, N]` applied once the plan is used up: the thrusters off (module docs).
pub const SAFE_WRENCH: [f64; 4] = [0.0; 4];

/// How often a controller fell back, and to what.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct FallbackStats {
    /// Periods that applied the shifted previous plan.
    pub shifted_plan: usize,
    /// Periods that applied [`SAFE_WRENCH`] (no plan left).
    pub safe_input: usize,
    /// The longest run of consecutive failed solves (periods).
    pub longest_outage: usize,
}

impl FallbackStats {
    /// Every fallback period.
    pub fn total(&self) -> usize {
        self.shifted_plan + self.safe_input
    }
}

/// The plan of the last usable solve and the fallback counts, for `NU` controls.
#[derive(Debug, Clone)]
pub struct Fallback<const NU: usize> {
    /// The controls planned for the periods after the last usable solve.
    plan: Vec<SVector<f64, NU>>,
    /// How many of `plan` are valid.
    len: usize,
    /// The next one to apply.
    next: usize,
    outage: usize,
    stats: FallbackStats,
}

impl<const NU: usize> Fallback<NU> {
    /// Room for a plan of `horizon` controls (allocated here, once).
    pub fn new(horizon: usize) -> Self {
        Self {
            plan: vec![SVector::zeros(); horizon],
            len: 0,
            next: 0,
            outage: 0,
            stats: FallbackStats::default(),
        }
    }

    /// A usable solve: `future` are the controls it plans for the next periods (its stages 1,
    /// 2, …; extra ones beyond the room are dropped).
    pub fn accept(&mut self, future: &[SVector<f64, NU>]) {
        let n = future.len().min(self.plan.len());
        self.plan[..n].copy_from_slice(&future[..n]);
        self.len = n;
        self.next = 0;
        self.outage = 0;
    }

    /// A failed solve: the control to apply instead (module docs), counted.
    pub fn fall_back(&mut self) -> [f64; 4] {
        self.outage += 1;
        self.stats.longest_outage = self.stats.longest_outage.max(self.outage);
        if self.next < self.len {
            let u = self.plan[self.next];
            self.next += 1;
            self.stats.shifted_plan += 1;
            core::array::from_fn(|i| if i < NU { u[i] } else { 0.0 })
        } else {
            self.stats.safe_input += 1;
            SAFE_WRENCH
        }
    }

    /// The counts so far.
    pub fn stats(&self) -> &FallbackStats {
        &self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_plan_is_used_stage_by_stage_then_the_safe_input() {
        let mut f = Fallback::<4>::new(3);
        assert_eq!(f.fall_back(), SAFE_WRENCH, "no plan before the first solve");
        let plan: Vec<SVector<f64, 4>> = (1..=3).map(|k| SVector::repeat(k as f64)).collect();
        f.accept(&plan);
        assert_eq!(f.fall_back(), [1.0; 4]);
        assert_eq!(f.fall_back(), [2.0; 4]);
        f.accept(&plan[..2]);
        assert_eq!(f.fall_back(), [1.0; 4], "a new solve replaces the plan");
        assert_eq!(f.fall_back(), [2.0; 4]);
        assert_eq!(f.fall_back(), SAFE_WRENCH, "the plan is used up");
        let s = *f.stats();
        assert_eq!((s.shifted_plan, s.safe_input, s.longest_outage), (4, 2, 3));
        assert_eq!(s.total(), 6);
    }
}
