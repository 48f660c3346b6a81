//! KKT residuals of the interior-point iterate (signs as in the [`qp`](crate::qp) module docs).

use nalgebra::SVector;

use super::factor::StageData;
use super::kernels::{amax, fmax, gemm_acc};
use super::rows::Rows;
use super::variables::{BoxData, StageVars};
use crate::kkt::KktTolerances;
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
    /// Largest dynamics multiplier.
    pub pi_max: f64,
}

impl ResNorms {
    /// Whether the residuals meet `tol`, each relative to the size of the terms it sums
    /// (OSQP's and IPOPT's rule; `data` from [`DataScale::of`]):
    ///
    /// ```text
    /// stat ≤ tol.stat · max(1, |q, r|, |π|, |λ|),   eq   ≤ tol.eq   · max(1, |c|, |x, u|),
    /// ineq ≤ tol.ineq · max(1, |bounds|, |x, u|),   comp ≤ tol.comp · max(1, |λ|),
    /// ```
    ///
    /// all infinity norms. An absolute tolerance is out of reach in floating point once the
    /// terms are large: stationarity sums `B'π` and bound forces of `1e9` on badly scaled MPC
    /// QPs, and cancels them to a rounding error of about `1e-16 · 1e9`.
    pub fn meet(&self, tol: &KktTolerances, data: &DataScale) -> bool {
        let z = self.z_max;
        self.stat <= tol.stat * data.grad.max(self.pi_max).max(self.lam_max).max(1.0)
            && self.eq <= tol.eq * data.offset.max(z).max(1.0)
            && self.ineq <= tol.ineq * data.bound.max(z).max(1.0)
            && self.comp_max <= tol.comp * self.lam_max.max(1.0)
    }

    /// The largest residual relative to its absolute tolerance (`≤ 1`: all four met as
    /// absolute tolerances; NaN if a residual is).
    pub fn absolute_ratio(&self, tol: &KktTolerances) -> f64 {
        let r = [
            self.stat / tol.stat,
            self.eq / tol.eq,
            self.ineq / tol.ineq,
            self.comp_max / tol.comp,
        ];
        if r.iter().any(|x| x.is_nan()) {
            return f64::NAN;
        }
        r.iter().fold(0.0, |m, &x| m.max(x))
    }

    /// Whether the primal residuals meet `tol` (as in [`ResNorms::meet`]).
    pub fn primal_meet(&self, tol: &KktTolerances, data: &DataScale) -> bool {
        let z = self.z_max;
        self.eq <= tol.eq * data.offset.max(z).max(1.0)
            && self.ineq <= tol.ineq * data.bound.max(z).max(1.0)
    }
}

/// Sizes of a QP's data that scale its residuals' tolerances (infinity norms).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct DataScale {
    /// Of the gradients `q, r`.
    pub grad: f64,
    /// Of the dynamics offsets `c`.
    pub offset: f64,
    /// Of the finite bounds.
    pub bound: f64,
    /// Of the Hessian blocks `Q, S, R`.
    pub hess: f64,
}

impl DataScale {
    /// The sizes of `qp`'s data, with the finite bounds as set in `bx`, `bu`.
    pub fn of<const NX: usize, const NU: usize>(
        qp: &OcpQp<NX, NU>,
        bx: &[BoxData<NX>],
        bu: &[BoxData<NU>],
    ) -> Self {
        let mut d = Self::default();
        for st in &qp.stages {
            d.grad = amax(&st.qv, amax(&st.rv, d.grad));
            d.offset = amax(&st.c, d.offset);
            d.hess = fmax(st.q.amax(), fmax(st.r.amax(), fmax(st.s.amax(), d.hess)));
        }
        d.grad = amax(&qp.terminal.qv, d.grad);
        for b in bx {
            d.bound = fmax(b.bound_max(), d.bound);
        }
        for b in bu {
            d.bound = fmax(b.bound_max(), d.bound);
        }
        d
    }
}

/// Computes the residuals of `it` into `res` and returns their norms. `m` is the number of
/// finite bounds. Does not allocate.
#[inline(never)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn compute<const NX: usize, const NU: usize>(
    qp: &OcpQp<NX, NU>,
    data: &[StageData<NX, NU>],
    bx: &[BoxData<NX>],
    bu: &[BoxData<NU>],
    it: &[StageVars<NX, NU>],
    res: &mut [StageRes<NX, NU>],
    qrows: &[Vec<crate::qp::QpRow<NX, NU>>],
    rows: &mut Rows,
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
            let d = &data[k];
            let mut su = st.rv + v.bu.lam_net();
            gemm_acc(&mut su, &st.r, &v.u);
            gemm_acc(&mut su, &st.s, &v.x);
            gemm_acc(&mut su, &d.bt, &v.pi);
            r.stat_u = su;
            r.stat_x = if k == 0 {
                SVector::zeros()
            } else {
                let mut sx = st.qv - it[k - 1].pi + v.bx.lam_net();
                gemm_acc(&mut sx, &st.q, &v.x);
                gemm_acc(&mut sx, &d.st, &v.u);
                gemm_acc(&mut sx, &d.at, &v.pi);
                sx
            };
            let mut eq = st.c - it[k + 1].x;
            gemm_acc(&mut eq, &st.a, &v.x);
            gemm_acc(&mut eq, &st.b, &v.u);
            r.eq = eq;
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
        if !qrows[k].is_empty() {
            let (sx, su) = (&mut r.stat_x, &mut r.stat_u);
            let rn = rows.stage_residual(k, &qrows[k], v, sx, su, k > 0, k < n);
            nr.stat = fmax(rn.stat, nr.stat);
            nr.ineq = fmax(rn.ineq, nr.ineq);
            comp_sum += rn.comp_sum;
            nr.comp_max = fmax(rn.comp_max, nr.comp_max);
            nr.lam_max = fmax(rn.lam_max, nr.lam_max);
        }

        nr.stat = amax(&r.stat_u, amax(&r.stat_x, nr.stat));
        nr.eq = amax(&r.eq, nr.eq);
        let ineq_x = amax(&r.rx_ub, amax(&r.rx_lb, 0.0));
        nr.ineq = amax(&r.ru_ub, amax(&r.ru_lb, fmax(ineq_x, nr.ineq)));
        for (sum, max, lmax) in [v.bx.comp_stats(&bx[k]), v.bu.comp_stats(&bu[k])] {
            comp_sum += sum;
            nr.comp_max = fmax(max, nr.comp_max);
            nr.lam_max = fmax(lmax, nr.lam_max);
        }
        nr.z_max = amax(&v.u, amax(&v.x, nr.z_max));
        if k < n {
            nr.pi_max = amax(&v.pi, nr.pi_max);
        }
    }
    nr.mu = if m > 0 { comp_sum / m as f64 } else { 0.0 };
    nr
}
