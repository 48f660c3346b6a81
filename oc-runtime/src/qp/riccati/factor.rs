//! The Newton step as an equality-constrained LQ problem, solved by a backward Riccati
//! recursion and a forward rollout.
//!
//! After the bounds are condensed into the Hessian diagonal and the gradient, the Newton system
//! of the IPM is the KKT system of
//!
//! ```text
//! min Σ_k ½[dx;du]'[Q+Dx S';S R+Du][dx;du] + [gx;gu]'[dx;du] + ½ dx_N'(Q_N+Dx_N)dx_N + gx_N'dx_N
//! s.t. dx_{k+1} = A_k dx_k + B_k du_k + c_k,   dx_0 = 0.
//! ```
//!
//! [`factorize`] computes the matrix part of the recursion (`P_k`, `K_k` and the Cholesky factor
//! of `R + B'PB`); it depends only on the Hessian, so the predictor and the corrector share it.
//! [`solve`] runs the vector part and the rollout for a right-hand side. Both are
//! `O(N (nx+nu)^3)`, use fixed-size matrices only, and do not allocate.

use nalgebra::{Cholesky, Const, SMatrix, SVector};

use crate::qp::OcpQp;

/// Right-hand side and condensed Hessian diagonal of the Newton system at one stage.
#[derive(Debug, Clone, Copy)]
pub(crate) struct NewtonStage<const NX: usize, const NU: usize> {
    /// Hessian diagonal the state bounds add.
    pub dx: SVector<f64, NX>,
    /// Hessian diagonal the input bounds add.
    pub du: SVector<f64, NU>,
    /// Gradient for `dx_k`.
    pub gx: SVector<f64, NX>,
    /// Gradient for `du_k`.
    pub gu: SVector<f64, NU>,
    /// Dynamics offset `c_k` (the negated dynamics residual... i.e. the residual itself).
    pub c: SVector<f64, NX>,
}

impl<const NX: usize, const NU: usize> NewtonStage<NX, NU> {
    /// All zero.
    pub fn zeros() -> Self {
        Self {
            dx: SVector::zeros(),
            du: SVector::zeros(),
            gx: SVector::zeros(),
            gu: SVector::zeros(),
            c: SVector::zeros(),
        }
    }
}

/// The Riccati factorisation of one stage, and the vector part of the last [`solve`].
#[derive(Debug, Clone)]
pub(crate) struct StageFactor<const NX: usize, const NU: usize> {
    /// Cost-to-go Hessian `P_k`.
    pub p: SMatrix<f64, NX, NX>,
    /// Feedback gain `K_k`.
    pub k: SMatrix<f64, NU, NX>,
    /// Cholesky factor of `R + Du + B'P_{k+1}B` (+ regularisation).
    pub chol: Option<Cholesky<f64, Const<NU>>>,
    /// Cost-to-go gradient `p_k`.
    pub pv: SVector<f64, NX>,
    /// Feed-forward `k_k`.
    pub kff: SVector<f64, NU>,
}

impl<const NX: usize, const NU: usize> StageFactor<NX, NU> {
    /// Empty factor.
    pub fn new() -> Self {
        Self {
            p: SMatrix::zeros(),
            k: SMatrix::zeros(),
            chol: None,
            pv: SVector::zeros(),
            kff: SVector::zeros(),
        }
    }
}

/// Largest regularisation tried before giving up, relative to the matrix scale.
const REG_MAX_REL: f64 = 1e-4;

/// Backward Riccati factorisation. `reg` is added to the diagonal of every `R + B'PB`; if a
/// Cholesky factorisation still fails, the regularisation is raised (×100 per retry) up to
/// `1e-4 · (1 + max diag)`. Returns the largest regularisation used, or `Err(k)` with the stage
/// where the reduced Hessian is not positive definite.
pub(crate) fn factorize<const NX: usize, const NU: usize>(
    qp: &OcpQp<NX, NU>,
    rhs: &[NewtonStage<NX, NU>],
    reg: f64,
    fac: &mut [StageFactor<NX, NU>],
) -> Result<f64, usize> {
    let n = qp.horizon();
    let qn = &qp.terminal.q;
    fac[n].p = *qn + SMatrix::from_diagonal(&rhs[n].dx);
    fac[n].p = (fac[n].p + fac[n].p.transpose()) * 0.5;
    let mut reg_used = reg;
    for k in (0..n).rev() {
        let st = &qp.stages[k];
        let (head, tail) = fac.split_at_mut(k + 1);
        let next = &tail[0];
        let cur = &mut head[k];
        let pa = next.p * st.a;
        let pb = next.p * st.b;
        let mut huu = st.r + st.b.tr_mul(&pb) + SMatrix::from_diagonal(&rhs[k].du);
        huu = (huu + huu.transpose()) * 0.5;
        let hux = st.s + st.b.tr_mul(&pa);
        let scale = 1.0 + huu.diagonal().amax();
        let mut r = reg.max(0.0);
        let chol = loop {
            let mut h = huu;
            for i in 0..NU {
                h[(i, i)] += r;
            }
            if let Some(c) = h.cholesky() {
                break c;
            }
            r = if r <= 0.0 { 1e-12 * scale } else { r * 100.0 };
            if r.is_nan() || r > REG_MAX_REL * scale {
                return Err(k);
            }
        };
        reg_used = reg_used.max(r);
        let mut kk = -hux;
        chol.solve_mut(&mut kk);
        cur.k = kk;
        if k > 0 {
            let hxx = st.q + st.a.tr_mul(&pa) + SMatrix::from_diagonal(&rhs[k].dx);
            let p = hxx + hux.tr_mul(&kk);
            cur.p = (p + p.transpose()) * 0.5;
        }
        cur.chol = Some(chol);
    }
    Ok(reg_used)
}

/// Vector part of the recursion and the forward rollout for the right-hand side `rhs`, with the
/// factorisation `fac`. Writes `dx_k`, `du_k` and the dynamics multipliers `dpi_k` into `out`.
pub(crate) fn solve<const NX: usize, const NU: usize>(
    qp: &OcpQp<NX, NU>,
    rhs: &[NewtonStage<NX, NU>],
    fac: &mut [StageFactor<NX, NU>],
    out: &mut [super::variables::StageVars<NX, NU>],
) {
    let n = qp.horizon();
    fac[n].pv = rhs[n].gx;
    for k in (0..n).rev() {
        let st = &qp.stages[k];
        let (head, tail) = fac.split_at_mut(k + 1);
        let next = &tail[0];
        let cur = &mut head[k];
        let w = next.p * rhs[k].c + next.pv;
        let hu = rhs[k].gu + st.b.tr_mul(&w);
        let mut kff = -hu;
        if let Some(ch) = &cur.chol {
            ch.solve_mut(&mut kff);
        }
        cur.kff = kff;
        if k > 0 {
            cur.pv = rhs[k].gx + st.a.tr_mul(&w) + cur.k.tr_mul(&hu);
        }
    }
    out[0].x = SVector::zeros();
    for k in 0..n {
        let st = &qp.stages[k];
        let x = out[k].x;
        let u = fac[k].k * x + fac[k].kff;
        let xn = st.a * x + st.b * u + rhs[k].c;
        out[k].u = u;
        out[k].pi = fac[k + 1].p * xn + fac[k + 1].pv;
        out[k + 1].x = xn;
    }
    out[n].u = SVector::zeros();
    out[n].pi = SVector::zeros();
}
