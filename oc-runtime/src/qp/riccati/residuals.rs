//! KKT residuals of the interior-point iterate (signs as in the [`qp`](crate::qp) module docs).

use nalgebra::SVector;

use super::variables::{BoxData, StageVars};
use crate::qp::OcpQp;

/// Residuals of one stage `k = 0..=N`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct StageRes<const NX: usize, const NU: usize> {
    /// Stationarity with respect to `x_k` (zero at `k = 0`, where `x_0` is fixed).
    pub stat_x: SVector<f64, NX>,
    /// Stationarity with respect to `u_k` (unused at `k = N`).
    pub stat_u: SVector<f64, NU>,
    /// Dynamics `A x_k + B u_k + c_k − x_{k+1}` (unused at `k = N`).
    pub eq: SVector<f64, NX>,
    /// State lower-bound equation `lb − x + s`.
    pub rx_lb: SVector<f64, NX>,
    /// State upper-bound equation `x − ub + s`.
    pub rx_ub: SVector<f64, NX>,
    /// Input lower-bound equation.
    pub ru_lb: SVector<f64, NU>,
    /// Input upper-bound equation.
    pub ru_ub: SVector<f64, NU>,
}

impl<const NX: usize, const NU: usize> StageRes<NX, NU> {
    /// All zero.
    pub fn zeros() -> Self {
        Self {
            stat_x: SVector::zeros(),
            stat_u: SVector::zeros(),
            eq: SVector::zeros(),
            rx_lb: SVector::zeros(),
            rx_ub: SVector::zeros(),
            ru_lb: SVector::zeros(),
            ru_ub: SVector::zeros(),
        }
    }
}

/// Norms of the residuals and other scalar summaries of an iterate.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct ResNorms {
    /// Infinity norm of stationarity.
    pub stat: f64,
    /// Infinity norm of the dynamics residual.
    pub eq: f64,
    /// Infinity norm of the bound-equation residual.
    pub ineq: f64,
    /// Largest complementarity product.
    pub comp_max: f64,
    /// Mean complementarity `μ` (0 without bounds).
    pub mu: f64,
    /// Largest bound multiplier.
    pub lam_max: f64,
    /// Largest primal entry (for unboundedness detection).
    pub z_max: f64,
}

fn amax<const D: usize>(v: &SVector<f64, D>) -> f64 {
    v.iter().fold(0.0_f64, |m, a| m.max(a.abs()))
}

/// Computes the residuals of `it` into `res` and returns their norms. `m` is the number of
/// finite bounds. Does not allocate.
pub(crate) fn compute<const NX: usize, const NU: usize>(
    qp: &OcpQp<NX, NU>,
    bx: &[BoxData<NX>],
    bu: &[BoxData<NU>],
    it: &[StageVars<NX, NU>],
    res: &mut [StageRes<NX, NU>],
    m: usize,
) -> ResNorms {
    let n = qp.horizon();
    let mut nr = ResNorms::default();
    let mut comp_sum = 0.0;
    for k in 0..=n {
        let v = &it[k];
        let r = &mut res[k];
        if k < n {
            let st = &qp.stages[k];
            r.stat_u = st.r * v.u + st.s * v.x + st.rv + st.b.tr_mul(&v.pi) + v.bu.lam_net();
            r.stat_x = if k == 0 {
                SVector::zeros()
            } else {
                st.q * v.x + st.s.tr_mul(&v.u) + st.qv + st.a.tr_mul(&v.pi) - it[k - 1].pi
                    + v.bx.lam_net()
            };
            r.eq = st.a * v.x + st.b * v.u + st.c - it[k + 1].x;
            let (ru_lb, ru_ub) = v.bu.residual(&v.u, &bu[k]);
            r.ru_lb = ru_lb;
            r.ru_ub = ru_ub;
        } else {
            let t = &qp.terminal;
            // With N = 0 the terminal state is the fixed x_0: no stationarity condition.
            r.stat_x = if n > 0 {
                t.q * v.x + t.qv + v.bx.lam_net() - it[n - 1].pi
            } else {
                SVector::zeros()
            };
            r.stat_u = SVector::zeros();
            r.eq = SVector::zeros();
            r.ru_lb = SVector::zeros();
            r.ru_ub = SVector::zeros();
        }
        let (rx_lb, rx_ub) = v.bx.residual(&v.x, &bx[k]);
        r.rx_lb = rx_lb;
        r.rx_ub = rx_ub;

        nr.stat = nr.stat.max(amax(&r.stat_x)).max(amax(&r.stat_u));
        nr.eq = nr.eq.max(amax(&r.eq));
        nr.ineq = nr
            .ineq
            .max(amax(&r.rx_lb))
            .max(amax(&r.rx_ub))
            .max(amax(&r.ru_lb))
            .max(amax(&r.ru_ub));
        for (sum, max, lmax) in [v.bx.comp_stats(&bx[k]), v.bu.comp_stats(&bu[k])] {
            comp_sum += sum;
            nr.comp_max = nr.comp_max.max(max);
            nr.lam_max = nr.lam_max.max(lmax);
        }
        nr.z_max = nr.z_max.max(amax(&v.x)).max(amax(&v.u));
    }
    nr.mu = if m > 0 { comp_sum / m as f64 } else { 0.0 };
    nr
}
