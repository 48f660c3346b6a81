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

use nalgebra::{SMatrix, SVector};

use super::kernels::{
    chol_in_place, gemm, gemm_acc, gemm_acc_congruence, gemm_nt_sub, gemm_sub, gemv_t_acc,
    symmetrise, trsm_right_lt, trsv_l, trsv_lt,
};
use super::rows::add_hessian;
use crate::qp::{OcpQp, QpRow};

/// Transposes of one stage's data, formed once per solve so that every product in the
/// recursion is a column `axpy` (see `kernels.rs`).
#[derive(Debug, Clone, Copy)]
pub(crate) struct StageData<const NX: usize, const NU: usize> {
    /// `A_k'`.
    pub at: SMatrix<f64, NX, NX>,
    /// `B_k'`.
    pub bt: SMatrix<f64, NU, NX>,
    /// `S_k'`.
    pub st: SMatrix<f64, NX, NU>,
}

impl<const NX: usize, const NU: usize> StageData<NX, NU> {
    /// All zero.
    pub fn zeros() -> Self {
        Self {
            at: SMatrix::zeros(),
            bt: SMatrix::zeros(),
            st: SMatrix::zeros(),
        }
    }
}

/// Forms the transposes of every stage of `qp` into `data` (`N` entries).
pub(crate) fn setup<const NX: usize, const NU: usize>(
    qp: &OcpQp<NX, NU>,
    data: &mut [StageData<NX, NU>],
) {
    for (d, st) in data.iter_mut().zip(&qp.stages) {
        d.at = st.a.transpose();
        d.bt = st.b.transpose();
        d.st = st.s.transpose();
    }
}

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
    /// Dynamics offset `c_k` (the dynamics residual itself).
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

/// Inputs held at a value (a bound of the guessed active set) in an equality-constrained
/// solve: with `u = (u_f, u_a)` and `u_a = δ_a` fixed, the recursion runs on the free inputs
/// only, `Huu_ff`, `Hux_f`, and the fixed ones enter the gradients as `Huu_fa δ_a` and
/// `Hxu_a δ_a`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FixedInputs<const NU: usize> {
    /// 1 where the input is fixed, else 0.
    pub mask: SVector<f64, NU>,
    /// The fixed values `δ_a` (0 for free inputs).
    pub value: SVector<f64, NU>,
    /// Whether any input of the stage is fixed.
    pub any: bool,
}

impl<const NU: usize> FixedInputs<NU> {
    /// Nothing fixed.
    pub fn none() -> Self {
        Self {
            mask: SVector::zeros(),
            value: SVector::zeros(),
            any: false,
        }
    }

    /// Holds input `i` at `value`.
    pub fn fix(&mut self, i: usize, value: f64) {
        self.mask[i] = 1.0;
        self.value[i] = value;
        self.any = true;
    }

    /// Frees input `i`.
    pub fn release(&mut self, i: usize) {
        self.mask[i] = 0.0;
        self.value[i] = 0.0;
        self.any = self.mask.iter().any(|&m| m > 0.0);
    }

    /// `1 − mask`.
    pub fn free(&self) -> SVector<f64, NU> {
        SVector::repeat(1.0) - self.mask
    }
}

/// The Riccati factorisation of one stage, and the vector part of the last [`solve`].
///
/// With the stage Hessian `H = [Huu Hux; Hxu Hxx] = [R S; S' Q] + [B A]'P_{k+1}[B A]` (plus the
/// bound diagonals), the partial Cholesky factorisation in the order `[u; x]` gives
/// `Luu Luu' = Huu`, `Lux = Luu^{-1} Hux` and `P_k = Hxx − Lux'Lux`; the feedback is
/// `u = −Luu^{-T}(Lux x + y)` with `y = Luu^{-1} hu`. Only `Lxu = Lux'` is stored; the
/// products with `Lux` read it transposed.
#[derive(Debug, Clone)]
pub(crate) struct StageFactor<const NX: usize, const NU: usize> {
    /// Cost-to-go Hessian `P_k`.
    pub p: SMatrix<f64, NX, NX>,
    /// Cholesky factor `Luu` of `R + Du + B'P_{k+1}B` (+ regularisation).
    pub luu: SMatrix<f64, NU, NU>,
    /// `Lxu = Lux' = Hxu Luu^{-T}`.
    pub lxu: SMatrix<f64, NX, NU>,
    /// Cost-to-go gradient `p_k`.
    pub pv: SVector<f64, NX>,
    /// `1 / diag(Luu)`.
    pub luu_inv_diag: SVector<f64, NU>,
    /// `y_k = Luu^{-1} hu_k`.
    pub y: SVector<f64, NU>,
    /// Whether inputs are fixed at this stage ([`FixedInputs`]); then `Luu` is the factor of
    /// `Huu_ff` bordered by the identity and `Lxu` has zero columns for the fixed inputs.
    pub fixed: bool,
    /// `1 − mask` of the fixed inputs.
    pub free: SVector<f64, NU>,
    /// What the fixed inputs add to `hu`: `Huu_fa δ_a` in the free rows, `−δ_a` in the fixed
    /// ones (so that `u_a = δ_a` comes out of the rollout).
    pub fix_u: SVector<f64, NU>,
    /// What the fixed inputs add to `hx`: `Hxu_a δ_a`.
    pub fix_x: SVector<f64, NX>,
    /// The regularisation added to this stage's `R + B'PB`.
    pub reg: f64,
}

impl<const NX: usize, const NU: usize> StageFactor<NX, NU> {
    /// Empty factor.
    pub fn new() -> Self {
        Self {
            p: SMatrix::zeros(),
            luu: SMatrix::identity(),
            lxu: SMatrix::zeros(),
            pv: SVector::zeros(),
            luu_inv_diag: SVector::repeat(1.0),
            y: SVector::zeros(),
            fixed: false,
            free: SVector::repeat(1.0),
            fix_u: SVector::zeros(),
            fix_x: SVector::zeros(),
            reg: 0.0,
        }
    }
}

/// Backward Riccati factorisation. `reg` is added to the diagonal of every `R + B'PB`; if a
/// Cholesky factorisation still fails, the regularisation is raised (×100 per retry, at most
/// five retries) up to `reg_max_rel · (1 + max diag)`. With `fixed`, the inputs it marks are
/// held at its values ([`FixedInputs`]); with `rows`, the general constraints with these weights
/// (per stage, per row) are added ([`add_hessian`]). Returns the largest regularisation used, or `Err(k)`
/// with the stage where the reduced Hessian is not positive definite or not finite (a pivot
/// that overflowed from finite data never loops: it fails at once).
///
/// `changed` is the last stage whose data, `rhs` diagonal, `fixed` inputs or `reg` differ from
/// the previous successful call on `fac` ([`ALL`]: every stage and the terminal one). Stage `k`
/// depends only on `P_{k+1}` and its own data, so the stages after `changed` keep their factors,
/// and the result is the full factorisation's, bit for bit. The active-set rounds pass the last
/// stage whose held inputs changed: on the random problems of `oc bench robustness` their changes
/// are spread over the horizon, and this spares about a sixth of their factorisation work.
#[inline(never)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn factorize<const NX: usize, const NU: usize>(
    qp: &OcpQp<NX, NU>,
    data: &[StageData<NX, NU>],
    rhs: &[NewtonStage<NX, NU>],
    reg: f64,
    reg_max_rel: f64,
    fixed: Option<&[FixedInputs<NU>]>,
    rows: Option<RowsAndWeights<'_, NX, NU>>,
    fac: &mut [StageFactor<NX, NU>],
    changed: usize,
) -> Result<f64, usize> {
    let n = qp.horizon();
    let rows_at = |k: usize| {
        rows.map(|(r, w)| (&r[k][..], &w[k][..]))
            .filter(|(r, _)| !r.is_empty())
    };
    if changed >= n {
        let mut pn = qp.terminal.q;
        for i in 0..NX {
            pn[(i, i)] += rhs[n].dx[i];
        }
        if let Some((r, w)) = rows_at(n) {
            add_hessian(r, w, None, None, Some(&mut pn));
        }
        symmetrise(&mut pn);
        fac[n].p = pn;
    }
    for k in (0..n.min(changed.saturating_add(1))).rev() {
        let st = &qp.stages[k];
        let d = &data[k];
        let (head, tail) = fac.split_at_mut(k + 1);
        let p = &tail[0].p;
        let cur = &mut head[k];
        let pb = gemm(p, &st.b);
        let mut huu = st.r;
        for i in 0..NU {
            huu[(i, i)] += rhs[k].du[i];
        }
        gemm_acc(&mut huu, &d.bt, &pb);
        let mut lxu = d.st;
        gemm_acc(&mut lxu, &d.at, &pb);
        if let Some((r, w)) = rows_at(k) {
            add_hessian(r, w, Some(&mut huu), Some(&mut lxu), None);
        }
        cur.fixed = false;
        if let Some(f) = fixed.map(|f| &f[k]).filter(|f| f.any) {
            fix_inputs(f, &mut huu, &mut lxu, cur);
        }
        let scale = 1.0 + (0..NU).fold(0.0_f64, |m, i| m.max(huu[(i, i)].abs()));
        if !scale.is_finite() {
            return Err(k);
        }
        let mut r = reg.max(0.0);
        let mut retries = 0;
        let luu = loop {
            let mut h = huu;
            for i in 0..NU {
                h[(i, i)] += r;
            }
            if chol_in_place(&mut h) {
                break h;
            }
            r = if r <= 0.0 { 1e-12 * scale } else { r * 100.0 };
            retries += 1;
            if !r.is_finite() || r > reg_max_rel * scale || retries > 5 {
                return Err(k);
            }
        };
        cur.reg = r;
        trsm_right_lt(&mut lxu, &luu);
        if k > 0 {
            // Formed in place: a 12×12 `P` is 1152 bytes, and a local copy costs a `memcpy`.
            let pk = &mut cur.p;
            *pk = st.q;
            for i in 0..NX {
                pk[(i, i)] += rhs[k].dx[i];
            }
            if let Some((r, w)) = rows_at(k) {
                add_hessian(r, w, None, None, Some(pk));
            }
            gemm_acc_congruence(pk, &d.at, p, &st.a);
            gemm_nt_sub(pk, &lxu, &lxu);
            symmetrise(pk);
        }
        cur.luu_inv_diag = SVector::from_fn(|i, _| 1.0 / luu[(i, i)]);
        cur.luu = luu;
        cur.lxu = lxu;
    }
    Ok(fac[..n].iter().fold(reg, |m, f| m.max(f.reg)))
}

/// The general constraints of every stage and their condensed weights, for [`factorize`].
pub(crate) type RowsAndWeights<'a, const NX: usize, const NU: usize> =
    (&'a [Vec<QpRow<NX, NU>>], &'a [Vec<f64>]);

/// [`factorize`]'s `changed` for a factorisation from scratch.
pub(crate) const ALL: usize = usize::MAX;

/// Moves the fixed inputs of `f` out of `Huu` and `Hxu` into `cur`'s gradient terms.
fn fix_inputs<const NX: usize, const NU: usize>(
    f: &FixedInputs<NU>,
    huu: &mut SMatrix<f64, NU, NU>,
    hxu: &mut SMatrix<f64, NX, NU>,
    cur: &mut StageFactor<NX, NU>,
) {
    let free = f.free();
    cur.fix_u = (*huu * f.value).component_mul(&free) - f.value.component_mul(&f.mask);
    cur.fix_x = *hxu * f.value;
    for i in 0..NU {
        if f.mask[i] > 0.0 {
            huu.row_mut(i).fill(0.0);
            huu.column_mut(i).fill(0.0);
            huu[(i, i)] = 1.0;
            hxu.column_mut(i).fill(0.0);
        }
    }
    cur.free = free;
    cur.fixed = true;
}

/// Vector part of the recursion and the forward rollout for the right-hand side `rhs`, with the
/// factorisation `fac`. Writes `dx_k`, `du_k` and the dynamics multipliers `dpi_k` into `out`.
#[inline(never)]
pub(crate) fn solve<const NX: usize, const NU: usize>(
    qp: &OcpQp<NX, NU>,
    data: &[StageData<NX, NU>],
    rhs: &[NewtonStage<NX, NU>],
    fac: &mut [StageFactor<NX, NU>],
    out: &mut [super::variables::StageVars<NX, NU>],
) {
    let n = qp.horizon();
    fac[n].pv = rhs[n].gx;
    for k in (0..n).rev() {
        let d = &data[k];
        let (head, tail) = fac.split_at_mut(k + 1);
        let next = &tail[0];
        let cur = &mut head[k];
        let mut w = next.pv;
        gemm_acc(&mut w, &next.p, &rhs[k].c);
        let mut y = rhs[k].gu;
        gemm_acc(&mut y, &d.bt, &w);
        if cur.fixed {
            y = y.component_mul(&cur.free) + cur.fix_u;
        }
        trsv_l(&cur.luu, &cur.luu_inv_diag, &mut y);
        cur.y = y;
        if k > 0 {
            let mut pv = rhs[k].gx;
            gemm_acc(&mut pv, &d.at, &w);
            gemm_sub(&mut pv, &cur.lxu, &y);
            if cur.fixed {
                pv += cur.fix_x;
            }
            cur.pv = pv;
        }
    }
    out[0].x = SVector::zeros();
    for k in 0..n {
        let st = &qp.stages[k];
        let f = &fac[k];
        let x = out[k].x;
        let mut t = f.y;
        gemv_t_acc(&mut t, &f.lxu, &x);
        trsv_lt(&f.luu, &f.luu_inv_diag, &mut t);
        let u = -t;
        let mut xn = rhs[k].c;
        gemm_acc(&mut xn, &st.a, &x);
        gemm_acc(&mut xn, &st.b, &u);
        let mut pi = fac[k + 1].pv;
        gemm_acc(&mut pi, &fac[k + 1].p, &xn);
        out[k].u = u;
        out[k].pi = pi;
        out[k + 1].x = xn;
    }
    out[n].u = SVector::zeros();
    out[n].pi = SVector::zeros();
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A QP with deterministic pseudo-random data and convex stages.
    fn qp(n: usize) -> OcpQp<3, 2> {
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut qp = OcpQp::<3, 2>::new(n);
        for st in &mut qp.stages {
            st.a = SMatrix::from_fn(|i, j| f64::from(u8::from(i == j)) + 0.3 * next());
            st.b = SMatrix::from_fn(|_, _| next());
            let m = SMatrix::<f64, 5, 5>::from_fn(|_, _| next());
            let h = m * m.transpose() + SMatrix::<f64, 5, 5>::identity() * 0.1;
            st.q = h.fixed_view::<3, 3>(0, 0).into();
            st.s = h.fixed_view::<2, 3>(3, 0).into();
            st.r = h.fixed_view::<2, 2>(3, 3).into();
        }
        qp.terminal.q = SMatrix::identity();
        qp
    }

    #[test]
    fn refactorising_below_a_change_is_the_full_factorisation() {
        let n = 8;
        let qp = qp(n);
        let mut data = vec![StageData::zeros(); n];
        setup(&qp, &mut data);
        let rhs = vec![NewtonStage::zeros(); n + 1];
        let factorise = |fixed: &[FixedInputs<2>], fac: &mut [StageFactor<3, 2>], changed| {
            factorize(
                &qp,
                &data,
                &rhs,
                1e-10,
                1e-4,
                Some(fixed),
                None,
                fac,
                changed,
            )
            .expect("convex")
        };
        let mut fixed = vec![FixedInputs::none(); n];
        fixed[1].fix(0, 0.5);
        fixed[5].fix(1, -0.25);
        let mut fac = vec![StageFactor::new(); n + 1];
        factorise(&fixed, &mut fac, ALL);
        // An active-set round's changes: one input released, one held, at stages 5 and 3.
        fixed[5].release(1);
        fixed[3].fix(0, 1.0);
        let reg = factorise(&fixed, &mut fac, 5);
        let mut full = vec![StageFactor::new(); n + 1];
        assert_eq!(reg, factorise(&fixed, &mut full, ALL));
        for (k, (a, b)) in fac.iter().zip(&full).enumerate() {
            assert_eq!(a.p, b.p, "P_{k}");
            if k < n {
                assert_eq!(
                    (a.luu, a.lxu, a.fixed),
                    (b.luu, b.lxu, b.fixed),
                    "stage {k}"
                );
                if a.fixed {
                    // (Read only at stages with fixed inputs.)
                    assert_eq!((a.fix_u, a.fix_x), (b.fix_u, b.fix_x), "stage {k}");
                }
            }
        }
        // A change after `changed` is not seen: the caller names the last changed stage.
        fixed[6].fix(1, 0.1);
        factorise(&fixed, &mut fac, 2);
        factorise(&fixed, &mut full, ALL);
        assert_ne!(fac[2].p, full[2].p);
    }
}
