//! Small dense kernels on fixed-size column-major matrices, written as column `axpy`s so that
//! the compiler unrolls and vectorises them along the (contiguous) columns.
//!
//! Every product whose natural form is a transpose (`X'Y`) is computed from a stored transpose,
//! so no kernel needs dot products (horizontal reductions). All take and return fixed-size
//! values and never allocate.

// Matrix code indexes as the formulas it implements (and as the compiler unrolls it).
#![allow(clippy::needless_range_loop)]

use nalgebra::SMatrix;

/// `a b + c`, fused where the target has FMA (x86-64-v3 and later, as this repository's
/// `.cargo/config.toml` selects). Without the target feature `f64::mul_add` is a call into a
/// software routine: built for plain x86-64, a program of RTI steps and full SQP solves spent
/// 39 % of its instructions in it (callgrind). There the product is rounded before
/// the sum.
#[inline(always)]
fn fma(a: f64, b: f64, c: f64) -> f64 {
    #[cfg(target_feature = "fma")]
    {
        a.mul_add(b, c)
    }
    #[cfg(not(target_feature = "fma"))]
    {
        a * b + c
    }
}

/// `C += A B`.
#[inline(always)]
pub(crate) fn gemm_acc<const M: usize, const K: usize, const N: usize>(
    c: &mut SMatrix<f64, M, N>,
    a: &SMatrix<f64, M, K>,
    b: &SMatrix<f64, K, N>,
) {
    let (a, b) = (&a.data.0, &b.data.0);
    for (cj, bj) in c.data.0.iter_mut().zip(b.iter()) {
        let mut col = *cj;
        for (al, &s) in a.iter().zip(bj.iter()) {
            for (ci, &ai) in col.iter_mut().zip(al.iter()) {
                *ci = fma(ai, s, *ci);
            }
        }
        *cj = col;
    }
}

/// `C += A' (P B)` with `A'` given: one column of `P B` at a time, so that no `P B` temporary
/// is formed (for `12 × 12` it was returned through a 1152-byte `memcpy`). The sums run in the
/// order of `gemm_acc(c, at, &gemm(p, b))`, with the same result.
#[inline(always)]
pub(crate) fn gemm_acc_congruence<const M: usize, const K: usize, const N: usize>(
    c: &mut SMatrix<f64, M, N>,
    at: &SMatrix<f64, M, K>,
    p: &SMatrix<f64, K, K>,
    b: &SMatrix<f64, K, N>,
) {
    let (at, p, b) = (&at.data.0, &p.data.0, &b.data.0);
    for (cj, bj) in c.data.0.iter_mut().zip(b.iter()) {
        let mut t = [0.0; K];
        for (pl, &s) in p.iter().zip(bj.iter()) {
            for (ti, &pi) in t.iter_mut().zip(pl.iter()) {
                *ti = fma(pi, s, *ti);
            }
        }
        let mut col = *cj;
        for (al, &s) in at.iter().zip(t.iter()) {
            for (ci, &ai) in col.iter_mut().zip(al.iter()) {
                *ci = fma(ai, s, *ci);
            }
        }
        *cj = col;
    }
}

/// `C -= A B`.
#[inline(always)]
pub(crate) fn gemm_sub<const M: usize, const K: usize, const N: usize>(
    c: &mut SMatrix<f64, M, N>,
    a: &SMatrix<f64, M, K>,
    b: &SMatrix<f64, K, N>,
) {
    let (a, b) = (&a.data.0, &b.data.0);
    for (cj, bj) in c.data.0.iter_mut().zip(b.iter()) {
        let mut col = *cj;
        for (al, &s) in a.iter().zip(bj.iter()) {
            for (ci, &ai) in col.iter_mut().zip(al.iter()) {
                *ci = fma(-ai, s, *ci);
            }
        }
        *cj = col;
    }
}

/// `C -= A B'` (`B` is `N × K`): the `B'` entries are read as scalars, so no transpose is
/// formed.
#[inline(always)]
pub(crate) fn gemm_nt_sub<const M: usize, const K: usize, const N: usize>(
    c: &mut SMatrix<f64, M, N>,
    a: &SMatrix<f64, M, K>,
    b: &SMatrix<f64, N, K>,
) {
    let (a, b) = (&a.data.0, &b.data.0);
    for (j, cj) in c.data.0.iter_mut().enumerate() {
        let mut col = *cj;
        for (al, bl) in a.iter().zip(b.iter()) {
            let s = bl[j];
            for (ci, &ai) in col.iter_mut().zip(al.iter()) {
                *ci = fma(-ai, s, *ci);
            }
        }
        *cj = col;
    }
}

/// `y += A' x`: one dot product per column of `A`, each summed in [`LANES`] independent lanes.
#[inline(always)]
pub(crate) fn gemv_t_acc<const M: usize, const N: usize>(
    y: &mut SMatrix<f64, N, 1>,
    a: &SMatrix<f64, M, N>,
    x: &SMatrix<f64, M, 1>,
) {
    let x = &x.data.0[0];
    for (yi, ai) in y.data.0[0].iter_mut().zip(a.data.0.iter()) {
        let mut acc = [0.0; LANES];
        for (r, (&av, &xv)) in ai.iter().zip(x.iter()).enumerate() {
            acc[r % LANES] = fma(av, xv, acc[r % LANES]);
        }
        *yi += (acc[0] + acc[1]) + (acc[2] + acc[3]);
    }
}

/// `A B`.
#[inline(always)]
pub(crate) fn gemm<const M: usize, const K: usize, const N: usize>(
    a: &SMatrix<f64, M, K>,
    b: &SMatrix<f64, K, N>,
) -> SMatrix<f64, M, N> {
    let mut c = SMatrix::<f64, M, N>::zeros();
    gemm_acc(&mut c, a, b);
    c
}

/// In-place lower Cholesky factorisation of a small symmetric matrix (only the lower triangle
/// is read; the strict upper triangle is zeroed). Returns `false` if a pivot is not positive
/// (or not finite).
#[inline(always)]
pub(crate) fn chol_in_place<const D: usize>(l: &mut SMatrix<f64, D, D>) -> bool {
    let m = &mut l.data.0;
    for j in 0..D {
        let mut d = m[j][j];
        for p in 0..j {
            d -= m[p][j] * m[p][j];
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        m[j][j] = d;
        let inv = 1.0 / d;
        for i in j + 1..D {
            let mut v = m[j][i];
            for p in 0..j {
                v -= m[p][i] * m[p][j];
            }
            m[j][i] = v * inv;
        }
        for i in 0..j {
            m[j][i] = 0.0;
        }
    }
    true
}

/// `X ← X L^{-T}` for a lower-triangular `L` (so that `X_new L' = X`): forward substitution over
/// the columns of `X`, vectorised along them.
#[inline(always)]
pub(crate) fn trsm_right_lt<const M: usize, const D: usize>(
    x: &mut SMatrix<f64, M, D>,
    l: &SMatrix<f64, D, D>,
) {
    let l = &l.data.0;
    let x = &mut x.data.0;
    for j in 0..D {
        let mut col = x[j];
        for p in 0..j {
            let s = l[p][j];
            let xp = x[p];
            for (ci, &v) in col.iter_mut().zip(xp.iter()) {
                *ci = fma(-v, s, *ci);
            }
        }
        let inv = 1.0 / l[j][j];
        for ci in &mut col {
            *ci *= inv;
        }
        x[j] = col;
    }
}

/// `v ← L^{-1} v` for a lower-triangular `L` with reciprocal diagonal `inv_diag`.
#[inline(always)]
pub(crate) fn trsv_l<const D: usize>(
    l: &SMatrix<f64, D, D>,
    inv_diag: &SMatrix<f64, D, 1>,
    v: &mut SMatrix<f64, D, 1>,
) {
    let l = &l.data.0;
    let inv = &inv_diag.data.0[0];
    let v = &mut v.data.0[0];
    for j in 0..D {
        let x = v[j] * inv[j];
        v[j] = x;
        for i in j + 1..D {
            v[i] -= l[j][i] * x;
        }
    }
}

/// `v ← L^{-T} v` for a lower-triangular `L` with reciprocal diagonal `inv_diag`.
#[inline(always)]
pub(crate) fn trsv_lt<const D: usize>(
    l: &SMatrix<f64, D, D>,
    inv_diag: &SMatrix<f64, D, 1>,
    v: &mut SMatrix<f64, D, 1>,
) {
    let l = &l.data.0;
    let inv = &inv_diag.data.0[0];
    let v = &mut v.data.0[0];
    for j in (0..D).rev() {
        let mut x = v[j];
        for i in j + 1..D {
            x -= l[j][i] * v[i];
        }
        v[j] = x * inv[j];
    }
}

/// `(M + M') / 2`, in place.
#[inline(always)]
pub(crate) fn symmetrise<const D: usize>(m: &mut SMatrix<f64, D, D>) {
    let a = &mut m.data.0;
    for j in 0..D {
        for i in j + 1..D {
            let v = 0.5 * (a[j][i] + a[i][j]);
            a[j][i] = v;
            a[i][j] = v;
        }
    }
}

/// `if a > b { a } else { b }`: one `maxpd` lane (a NaN in `a` is ignored). Unlike `f64::max`
/// it vectorises, and a reduction over it can be split into independent lanes.
#[inline(always)]
pub(crate) fn fmax(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

/// `if a < b { a } else { b }` (a NaN in `a` is ignored).
#[inline(always)]
pub(crate) fn fmin(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// Lanes of the reductions below: independent accumulators instead of one serial chain.
const LANES: usize = 4;

/// `max(init, max_i |v_i|)` (NaN entries ignored).
#[inline(always)]
pub(crate) fn amax<const D: usize>(v: &SMatrix<f64, D, 1>, init: f64) -> f64 {
    let mut acc = [init; LANES];
    for (i, a) in v.data.0[0].iter().enumerate() {
        acc[i % LANES] = fmax(a.abs(), acc[i % LANES]);
    }
    acc.iter().fold(init, |m, &a| fmax(a, m))
}

/// Largest `alpha <= init` with `v + alpha dv >= 0` over all pairs `(v, dv)`.
#[inline(always)]
pub(crate) fn max_step<const D: usize>(
    pairs: [(&SMatrix<f64, D, 1>, &SMatrix<f64, D, 1>); 4],
    init: f64,
) -> f64 {
    let mut acc = [init; D];
    for (v, dv) in pairs {
        for ((m, &vi), &di) in acc.iter_mut().zip(v.iter()).zip(dv.iter()) {
            let a = if di < 0.0 { -vi / di } else { f64::INFINITY };
            *m = fmin(a, *m);
        }
    }
    let mut lanes = [init; LANES];
    for (i, &a) in acc.iter().enumerate() {
        lanes[i % LANES] = fmin(a, lanes[i % LANES]);
    }
    lanes.iter().fold(init, |m, &a| fmin(a, m))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_congruence_is_the_two_products_bit_for_bit_and_nalgebras_to_rounding() {
        let f = |i: usize, j: usize, s: f64| ((i * 7 + j * 13) as f64 * s).sin();
        let at = SMatrix::<f64, 5, 4>::from_fn(|i, j| f(i, j, 0.37));
        let p = SMatrix::<f64, 4, 4>::from_fn(|i, j| f(i, j, 1.1) + f(j, i, 1.1));
        let b = SMatrix::<f64, 4, 3>::from_fn(|i, j| f(i, j, 2.3));
        let c0 = SMatrix::<f64, 5, 3>::from_fn(|i, j| f(i, j, 0.5));
        let mut c = c0;
        gemm_acc_congruence(&mut c, &at, &p, &b);
        let mut two = c0;
        gemm_acc(&mut two, &at, &gemm(&p, &b));
        assert_eq!(c, two);
        let reference = c0 + at * (p * b);
        assert!((c - reference).amax() < 1e-14, "{}", (c - reference).amax());
    }
}
