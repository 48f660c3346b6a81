//! Infeasibility of the Riccati back end's QP, reported only with a certificate: a Farkas ray
//! in the current multipliers (see [`RiccatiSolver::infeasible_or_failed`]).

use super::variables::{BoxData, BoxVars};
use super::RiccatiSolver;
use crate::qp::{OcpQp, QpStatus};

impl<const NX: usize, const NU: usize> RiccatiSolver<NX, NU> {
    /// Whether any state has a finite bound or any general constraint a hard side (without
    /// one, the QP is always feasible).
    pub(super) fn may_be_infeasible(&self) -> bool {
        self.bx[1..].iter().any(|b| b.active) || self.rows.any_hard()
    }

    /// [`QpStatus::PrimalInfeasible`] if the current multipliers, normalised, certify that the
    /// constraints are inconsistent; else [`QpStatus::NumericalFailure`].
    ///
    /// Farkas: the constraints are infeasible exactly when some `(π, λ ≥ 0)` makes the
    /// Lagrangian of the constraints alone independent of the free variables,
    ///
    /// ```text
    /// B_k'π_k + λu_ub − λu_lb = 0,   A_k'π_k − π_{k−1} + λx_ub − λx_lb = 0 (x_N: no A'π),
    /// ```
    ///
    /// with a positive value `Σ π_k'c_k + π_0'A_0 x0 + λ_lb'lb − λ_ub'ub > 0` (a ray along which
    /// the dual is unbounded). The general constraints add their forces `(λ_ub − λ_lb)[c; d]`
    /// and their bounds' terms; a soft side cannot carry a ray (its penalty's stationarity with
    /// the penalty removed is `λ + ν = 0`). Boxes with `lb ≤ ub` on the inputs alone never admit
    /// one, so a QP whose only inequalities are input boxes is never reported infeasible.
    #[allow(clippy::needless_range_loop)]
    pub(super) fn infeasible_or_failed(&self, qp: &OcpQp<NX, NU>) -> QpStatus {
        let n = self.n;
        if !self.may_be_infeasible() {
            return QpStatus::NumericalFailure;
        }
        let mut scale = 0.0_f64;
        for v in &self.it {
            for x in
                v.pi.iter()
                    .chain(v.bx.lam_lb.iter())
                    .chain(v.bx.lam_ub.iter())
            {
                scale = scale.max(x.abs());
            }
            for x in v.bu.lam_lb.iter().chain(v.bu.lam_ub.iter()) {
                scale = scale.max(x.abs());
            }
        }
        let qrows = super::rows_of(qp, &self.local_rows, self.use_local);
        for (k, rows) in qrows.iter().enumerate() {
            if !rows.is_empty() {
                scale = scale.max(self.rows.farkas(k, rows).4);
            }
        }
        if !(scale.is_finite() && scale > 0.0) {
            return QpStatus::NumericalFailure;
        }
        let (mut stat, mut data_scale, mut value) = (0.0_f64, 1.0_f64, 0.0);
        let box_value = |b: &BoxData<NX>, v: &BoxVars<NX>| -> f64 {
            (0..NX)
                .map(|i| b.m_lb[i] * v.lam_lb[i] * b.lb[i] - b.m_ub[i] * v.lam_ub[i] * b.ub[i])
                .sum()
        };
        let box_value_u = |b: &BoxData<NU>, v: &BoxVars<NU>| -> f64 {
            (0..NU)
                .map(|i| b.m_lb[i] * v.lam_lb[i] * b.lb[i] - b.m_ub[i] * v.lam_ub[i] * b.ub[i])
                .sum()
        };
        for k in 0..=n {
            let v = &self.it[k];
            let mut lam_x = v.bx.lam_ub.component_mul(&self.bx[k].m_ub)
                - v.bx.lam_lb.component_mul(&self.bx[k].m_lb);
            let mut lam_g_u = nalgebra::SVector::<f64, NU>::zeros();
            if !qrows[k].is_empty() {
                let (fx, fu, rv, soft_max, _) = self.rows.farkas(k, &qrows[k]);
                // At stage 0 the fixed `c'x_0` moves the bounds.
                value += rv + if k == 0 { fx.dot(&qp.x0) } else { 0.0 };
                lam_x += fx;
                lam_g_u = fu;
                stat = stat.max(soft_max);
            }
            if k < n {
                let st = &qp.stages[k];
                let lam_u = v.bu.lam_ub.component_mul(&self.bu[k].m_ub)
                    - v.bu.lam_lb.component_mul(&self.bu[k].m_lb)
                    + lam_g_u;
                stat = stat.max((st.b.tr_mul(&v.pi) + lam_u).amax());
                value += v.pi.dot(&st.c) + box_value_u(&self.bu[k], &v.bu);
                data_scale = data_scale
                    .max(st.a.amax())
                    .max(st.b.amax())
                    .max(st.c.amax());
                if k == 0 {
                    value += v.pi.dot(&(st.a * qp.x0));
                }
            }
            if k > 0 {
                let mut g = lam_x - self.it[k - 1].pi;
                if k < n {
                    g += qp.stages[k].a.tr_mul(&v.pi);
                }
                stat = stat.max(g.amax());
                value += box_value(&self.bx[k], &v.bx);
            }
        }
        let (stat, value) = (stat / scale, value / scale);
        if stat <= 1e-6 * data_scale && value > 1e-6 * data_scale {
            QpStatus::PrimalInfeasible
        } else {
            QpStatus::NumericalFailure
        }
    }
}
