//! Whether the QP's Hessian is positive definite on the null space of its dynamics: the test of
//! the SQP's inertia correction.
//!
//! With `x_0` fixed and `x_{k+1} = A_k x_k + B_k u_k + c_k`, the controls are the free
//! variables, and the QP's Hessian reduced to them is positive definite exactly when every
//! pivot `R_k + B_k'P_{k+1}B_k` of the backward Riccati recursion is (the recursion is a block
//! `LDLᵀ` factorisation of the reduced Hessian). Inputs that sit at one of their bounds at the
//! linearisation point (within [`ACTIVE_TOL`] of the bound's width) are held fixed in the test:
//! second-order sufficiency asks for positive curvature only on the directions the active
//! bounds leave free, and a minimum with saturated inputs often has negative curvature along
//! them (the cost would decrease beyond the bound).

use super::factor::{self, FixedInputs, NewtonStage, StageData, StageFactor};
use crate::qp::OcpQp;

/// Relative regularisation the test tolerates in a pivot (rounding, not curvature).
const PIVOT_REG_REL: f64 = 1e-12;

/// An input within `ACTIVE_TOL · max(1, ub − lb)` of a bound counts as at the bound.
pub const ACTIVE_TOL: f64 = 1e-6;

/// The workspace of the test for horizon `N`, sized once.
#[derive(Debug, Clone)]
pub struct ReducedHessianCheck<const NX: usize, const NU: usize> {
    data: Vec<StageData<NX, NU>>,
    rhs: Vec<NewtonStage<NX, NU>>,
    fac: Vec<StageFactor<NX, NU>>,
    fixed: Vec<FixedInputs<NU>>,
}

impl<const NX: usize, const NU: usize> ReducedHessianCheck<NX, NU> {
    /// The workspace for horizon `n`.
    pub fn new(n: usize) -> Self {
        Self {
            data: vec![StageData::zeros(); n],
            rhs: vec![NewtonStage::zeros(); n + 1],
            fac: vec![StageFactor::new(); n + 1],
            fixed: vec![FixedInputs::none(); n],
        }
    }

    /// Whether the reduced Hessian of `qp` (of the horizon this check was built for) is
    /// positive definite; `false` also for non-finite Hessian data.
    pub fn positive_definite(&mut self, qp: &OcpQp<NX, NU>) -> bool {
        if qp.horizon() + 1 != self.fac.len() {
            return false;
        }
        factor::setup(qp, &mut self.data);
        for (f, st) in self.fixed.iter_mut().zip(&qp.stages) {
            *f = FixedInputs::none();
            for i in 0..NU {
                // Shifted bounds: lb = lower − u ≤ 0 ≤ ub = upper − u.
                let (lb, ub) = (st.u_lb[i], st.u_ub[i]);
                let tol = ACTIVE_TOL * (ub - lb).min(1e300).max(1.0);
                if lb >= -tol || ub <= tol {
                    f.fix(i, 0.0);
                }
            }
        }
        factor::factorize(
            qp,
            &self.data,
            &self.rhs,
            0.0,
            PIVOT_REG_REL,
            Some(&self.fixed),
            &mut self.fac,
        )
        .is_ok()
    }
}
