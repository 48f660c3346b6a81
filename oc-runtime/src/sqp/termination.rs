//! KKT residuals of the NLP at an iterate, from the QP data built there (`linearise::build_qp`):
//! the QP's gradients are the NLP's exact cost gradients, its `c_k` the dynamics defects and its
//! shifted bounds the slacks. Sign convention as in [`crate::qp`]:
//!
//! ```text
//! ∇_u_k L = r_k + B_k'π_k + λ^u_ub − λ^u_lb
//! ∇_x_k L = q_k + A_k'π_k − π_{k−1} + λ^x_ub − λ^x_lb      (k = 1..N−1; x_N without A'π)
//! ```

use nalgebra::SVector;

use super::statistics::KktResiduals;
use crate::qp::{OcpQp, QpSolution};

/// The residuals for multipliers `m` (π, λ) at the point where `qp` was built.
pub fn kkt_residuals<const NX: usize, const NU: usize>(
    qp: &OcpQp<NX, NU>,
    m: &QpSolution<NX, NU>,
) -> KktResiduals {
    let n = qp.stages.len();
    let mut res = KktResiduals::default();
    let bound = |lb: f64, ub: f64, l_lb: f64, l_ub: f64, res: &mut KktResiduals| {
        // lb, ub are the shifted bounds: lb = lower − z ≤ 0 and ub = upper − z ≥ 0 when feasible.
        if lb.is_finite() {
            res.ineq = res.ineq.max(lb);
            res.comp = res.comp.max((l_lb * lb).abs());
        }
        if ub.is_finite() {
            res.ineq = res.ineq.max(-ub);
            res.comp = res.comp.max((l_ub * ub).abs());
        }
    };
    for k in 0..n {
        let st = &qp.stages[k];
        res.eq = res.eq.max(st.c.amax());
        let gu = st.rv + st.b.tr_mul(&m.pi[k]) + m.lam_u_ub[k] - m.lam_u_lb[k];
        res.stat = res.stat.max(gu.amax());
        for i in 0..NU {
            bound(
                st.u_lb[i],
                st.u_ub[i],
                m.lam_u_lb[k][i],
                m.lam_u_ub[k][i],
                &mut res,
            );
        }
        if k > 0 {
            let gx = st.qv + st.a.tr_mul(&m.pi[k]) - m.pi[k - 1] + m.lam_x_ub[k] - m.lam_x_lb[k];
            res.stat = res.stat.max(gx.amax());
            for i in 0..NX {
                bound(
                    st.x_lb[i],
                    st.x_ub[i],
                    m.lam_x_lb[k][i],
                    m.lam_x_ub[k][i],
                    &mut res,
                );
            }
        }
    }
    let t = &qp.terminal;
    let prev = if n > 0 { m.pi[n - 1] } else { SVector::zeros() };
    let gx = t.qv - prev + m.lam_x_ub[n] - m.lam_x_lb[n];
    res.stat = res.stat.max(gx.amax());
    if n > 0 {
        for i in 0..NX {
            bound(
                t.x_lb[i],
                t.x_ub[i],
                m.lam_x_lb[n][i],
                m.lam_x_ub[n][i],
                &mut res,
            );
        }
    }
    res
}
