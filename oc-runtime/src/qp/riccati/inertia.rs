//! Whether the QP's Hessian is positive definite on the null space of its dynamics: the test of
//! the SQP's inertia correction.
//!
//! With `x_0` fixed and `x_{k+1} = A_k x_k + B_k u_k + c_k`, the controls are the free
//! variables, and the QP's Hessian reduced to them is positive definite exactly when every
//! pivot `R_k + B_k'P_{k+1}B_k` of the backward Riccati recursion is (the recursion is a block
//! `LDLᵀ` factorisation of the reduced Hessian). The bounds are left out: the test is that the
//! QP is strictly convex whatever its active set, which the interior-point back end needs. Of
//! the general constraints, what every Newton system of the back end holds is in: the weight
//! `1/δ` of a hard equality (with the default [`super::RiccatiSettings::equality_reg`]; any
//! large weight tests the curvature on the equality's null space) and the curvature `l2` of a
//! soft side violated where the QP was built (`rows::test_weights`).

use super::factor::{self, NewtonStage, StageData, StageFactor};
use crate::qp::OcpQp;

/// The workspace of the test for horizon `N`, sized once.
#[derive(Debug, Clone)]
pub struct ReducedHessianCheck<const NX: usize, const NU: usize> {
    data: Vec<StageData<NX, NU>>,
    rhs: Vec<NewtonStage<NX, NU>>,
    fac: Vec<StageFactor<NX, NU>>,
    /// Relative regularisation the test tolerates in a pivot (rounding, not curvature).
    pivot_tol: f64,
    /// The rows' curvature of the last test.
    row_w: Vec<Vec<f64>>,
}

impl<const NX: usize, const NU: usize> ReducedHessianCheck<NX, NU> {
    /// The workspace for horizon `n`.
    pub fn new(n: usize) -> Self {
        Self {
            data: vec![StageData::zeros(); n],
            rhs: vec![NewtonStage::zeros(); n + 1],
            fac: vec![StageFactor::new(); n + 1],
            pivot_tol: 1e-12,
            row_w: vec![Vec::new(); n + 1],
        }
    }

    /// Sets the relative regularisation a pivot may need and still pass (default 1e-12: the
    /// rounding of the recursion, not curvature).
    pub fn set_pivot_tol(&mut self, pivot_tol: f64) {
        self.pivot_tol = pivot_tol;
    }

    /// Whether the reduced Hessian of `qp` (of the horizon this check was built for) is
    /// positive definite; `false` also for non-finite Hessian data.
    pub fn positive_definite(&mut self, qp: &OcpQp<NX, NU>) -> bool {
        if qp.horizon() + 1 != self.fac.len() {
            return false;
        }
        factor::setup(qp, &mut self.data);
        self.factorise(qp)
    }

    /// [`ReducedHessianCheck::positive_definite`] of a `qp` whose `A_k`, `B_k` and `S_k` are
    /// those of the last call's (only `Q_k`, `R_k` and `Q_N` changed, as in a search for a
    /// shift): their transposes are kept.
    pub(crate) fn positive_definite_same_coupling(&mut self, qp: &OcpQp<NX, NU>) -> bool {
        qp.horizon() + 1 == self.fac.len() && self.factorise(qp)
    }

    fn factorise(&mut self, qp: &OcpQp<NX, NU>) -> bool {
        let rows = if qp.has_rows() && qp.rows.len() == self.row_w.len() {
            let eq_reg = super::RiccatiSettings::default().equality_reg;
            super::rows::test_weights(qp, eq_reg, &mut self.row_w);
            Some((&qp.rows[..], &self.row_w[..]))
        } else {
            None
        };
        factor::factorize(
            qp,
            &self.data,
            &self.rhs,
            0.0,
            self.pivot_tol,
            None,
            rows,
            &mut self.fac,
            factor::ALL,
        )
        .is_ok()
    }
}
