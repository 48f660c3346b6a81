//! The derivatives of a model's declared constraints ([`Constraints`]): the values and exact
//! Jacobians of `h(x, u, p)` and `h_N(x, p)` by vector dual numbers (one sweep per `W` of the
//! `NX + NU` directions, as [`crate::integrator::rk4_linearise`]), and the curvature
//! `∇²(μ'h)` of the multiplier-weighted rows on the second-order tape (as the outputs').
//!
//! Nothing here allocates: the model hands each row to a callback, and the callers write the
//! values and Jacobian entries where they keep them.

use nalgebra::{SMatrix, SVector};
use num_dual::DualSVec64;

use crate::adjoint::{width_for, Adj, Tape, WideTape};
use crate::integrator::{
    second_order_sweep, seed, symmetrise_curvature, to_array, write_hessian, Curvature,
};
use crate::model::Constraints;

/// What the linearisation hands out for row `i`: its value, or one Jacobian entry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RowEntry {
    /// `h_i` at the point.
    Value(f64),
    /// `∂h_i/∂z_column` with `z = (x, u)` (`column < NX` a state, else control `column − NX`).
    Derivative {
        /// The column of `z`.
        column: usize,
        /// The derivative.
        value: f64,
    },
}

/// Row `i`'s value (on the first sweep) and its `cols` Jacobian columns from `start`.
#[inline(always)]
fn emit<const W: usize>(
    i: usize,
    h: &DualSVec64<W>,
    start: usize,
    cols: usize,
    entry: &mut impl FnMut(usize, RowEntry),
) {
    if start == 0 {
        entry(i, RowEntry::Value(h.re));
    }
    let eps = h.eps.0.unwrap_or_else(SVector::zeros);
    for w in 0..cols {
        let (column, value) = (start + w, eps[w]);
        entry(i, RowEntry::Derivative { column, value });
    }
}

/// Every path row's value and Jacobian entries at `(x, u, p)`, as `entry(i, …)`.
pub fn path_constraints_linearise<M, const NX: usize, const NU: usize, const NP: usize>(
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    p: &SVector<f64, NP>,
    entry: impl FnMut(usize, RowEntry),
) where
    M: Constraints<NX, NU, NP>,
{
    if M::PATH_CONSTRAINTS.is_empty() {
        return;
    }
    match width_for(NX + NU) {
        4 => path_linearise_w::<M, NX, NU, NP, 4>(x, u, p, entry),
        8 => path_linearise_w::<M, NX, NU, NP, 8>(x, u, p, entry),
        _ => path_linearise_w::<M, NX, NU, NP, 16>(x, u, p, entry),
    }
}

fn path_linearise_w<M, const NX: usize, const NU: usize, const NP: usize, const W: usize>(
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    p: &SVector<f64, NP>,
    mut entry: impl FnMut(usize, RowEntry),
) where
    M: Constraints<NX, NU, NP>,
{
    let (xa, ua, pa) = (to_array(x), to_array(u), to_array(p));
    let pd: [DualSVec64<W>; NP] = core::array::from_fn(|i| DualSVec64::<W>::from(pa[i]));
    let mut start = 0;
    while start < NX + NU {
        let xd: [DualSVec64<W>; NX] = core::array::from_fn(|i| seed(xa[i], i, start));
        let ud: [DualSVec64<W>; NU] = core::array::from_fn(|j| seed(ua[j], NX + j, start));
        let cols = W.min(NX + NU - start);
        M::path_constraints(&xd, &ud, &pd, &mut |i, h: DualSVec64<W>| {
            emit(i, &h, start, cols, &mut entry);
        });
        start += W;
    }
}

/// Every terminal row's value and Jacobian entries (columns of `x`) at `(x, p)`.
pub fn terminal_constraints_linearise<M, const NX: usize, const NU: usize, const NP: usize>(
    x: &SVector<f64, NX>,
    p: &SVector<f64, NP>,
    entry: impl FnMut(usize, RowEntry),
) where
    M: Constraints<NX, NU, NP>,
{
    if M::TERMINAL_CONSTRAINTS.is_empty() {
        return;
    }
    match width_for(NX) {
        4 => terminal_linearise_w::<M, NX, NU, NP, 4>(x, p, entry),
        8 => terminal_linearise_w::<M, NX, NU, NP, 8>(x, p, entry),
        _ => terminal_linearise_w::<M, NX, NU, NP, 16>(x, p, entry),
    }
}

fn terminal_linearise_w<M, const NX: usize, const NU: usize, const NP: usize, const W: usize>(
    x: &SVector<f64, NX>,
    p: &SVector<f64, NP>,
    mut entry: impl FnMut(usize, RowEntry),
) where
    M: Constraints<NX, NU, NP>,
{
    let (xa, pa) = (to_array(x), to_array(p));
    let pd: [DualSVec64<W>; NP] = core::array::from_fn(|i| DualSVec64::<W>::from(pa[i]));
    let mut start = 0;
    while start < NX {
        let xd: [DualSVec64<W>; NX] = core::array::from_fn(|i| seed(xa[i], i, start));
        let cols = W.min(NX - start);
        M::terminal_constraints(&xd, &pd, &mut |i, h: DualSVec64<W>| {
            emit(i, &h, start, cols, &mut entry);
        });
        start += W;
    }
}

/// `∇²_{(x,u)}(μ'h(x, u, p))` into `curv` (overwritten). Allocation free once `tape` has held
/// one evaluation.
pub fn path_constraints_hessian<M, const NX: usize, const NU: usize, const NP: usize>(
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    p: &SVector<f64, NP>,
    mu: &[f64],
    tape: &mut Tape,
    curv: &mut Curvature<NX, NU>,
) where
    M: Constraints<NX, NU, NP>,
{
    match width_for(NX + NU) {
        4 => path_hessian_w::<M, NX, NU, NP, 4>(x, u, p, mu, tape.at(), curv),
        8 => path_hessian_w::<M, NX, NU, NP, 8>(x, u, p, mu, tape.at(), curv),
        _ => path_hessian_w::<M, NX, NU, NP, 16>(x, u, p, mu, tape.at(), curv),
    }
}

fn path_hessian_w<M, const NX: usize, const NU: usize, const NP: usize, const W: usize>(
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    p: &SVector<f64, NP>,
    mu: &[f64],
    tape: &mut WideTape<W>,
    curv: &mut Curvature<NX, NU>,
) where
    M: Constraints<NX, NU, NP>,
{
    let one = SVector::<f64, 1>::repeat(1.0);
    let mut start = 0;
    while start < NX + NU {
        second_order_sweep::<NX, NU, 1, W>(
            x,
            u,
            &one,
            start,
            tape,
            |xs, us| {
                let ps: [Adj<W>; NP] = core::array::from_fn(|i| Adj::constant(p[i]));
                let mut sum = Adj::constant(0.0);
                M::path_constraints(xs, us, &ps, &mut |i, h| add_weighted(&mut sum, mu, i, h));
                [sum]
            },
            |_, _, _| {},
            |j, col, v| write_hessian(curv, j, col, v),
        );
        start += W;
    }
    symmetrise_curvature(curv);
}

/// `∇²_x(μ'h_N(x, p))`.
pub fn terminal_constraints_hessian<M, const NX: usize, const NU: usize, const NP: usize>(
    x: &SVector<f64, NX>,
    p: &SVector<f64, NP>,
    mu: &[f64],
    tape: &mut Tape,
) -> SMatrix<f64, NX, NX>
where
    M: Constraints<NX, NU, NP>,
{
    // The stages' width (of `NX + NU`), so that one tape, warmed by the stages, serves both.
    match width_for(NX + NU) {
        4 => terminal_hessian_w::<M, NX, NU, NP, 4>(x, p, mu, tape.at()),
        8 => terminal_hessian_w::<M, NX, NU, NP, 8>(x, p, mu, tape.at()),
        _ => terminal_hessian_w::<M, NX, NU, NP, 16>(x, p, mu, tape.at()),
    }
}

fn terminal_hessian_w<M, const NX: usize, const NU: usize, const NP: usize, const W: usize>(
    x: &SVector<f64, NX>,
    p: &SVector<f64, NP>,
    mu: &[f64],
    tape: &mut WideTape<W>,
) -> SMatrix<f64, NX, NX>
where
    M: Constraints<NX, NU, NP>,
{
    let mut h = SMatrix::<f64, NX, NX>::zeros();
    let none = SVector::<f64, 0>::zeros();
    let one = SVector::<f64, 1>::repeat(1.0);
    let mut start = 0;
    while start < NX {
        second_order_sweep::<NX, 0, 1, W>(
            x,
            &none,
            &one,
            start,
            tape,
            |xs, _| {
                let ps: [Adj<W>; NP] = core::array::from_fn(|i| Adj::constant(p[i]));
                let mut sum = Adj::constant(0.0);
                M::terminal_constraints(xs, &ps, &mut |i, h| add_weighted(&mut sum, mu, i, h));
                [sum]
            },
            |_, _, _| {},
            |j, col, v| h[(j, col)] = v,
        );
        start += W;
    }
    (h + h.transpose()) * 0.5
}

/// Whether the model declares constraints of its own.
pub(crate) fn declares_constraints<M, const NX: usize, const NU: usize, const NP: usize>() -> bool
where
    M: Constraints<NX, NU, NP>,
{
    !(M::PATH_CONSTRAINTS.is_empty() && M::TERMINAL_CONSTRAINTS.is_empty())
}

/// `sum += μ_i h_i` (a row with `μ_i = 0` adds nothing to the tape).
#[inline(always)]
fn add_weighted<const W: usize>(sum: &mut Adj<W>, mu: &[f64], i: usize, h: Adj<W>) {
    let m = mu.get(i).copied().unwrap_or(0.0);
    if m != 0.0 {
        *sum += h * m;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_model::{UnicycleObstacle as M, NP, NU, NX};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const NZ: usize = NX + NU;

    fn split(z: &SVector<f64, NZ>) -> (SVector<f64, NX>, SVector<f64, NU>) {
        (z.fixed_rows::<NX>(0).into(), z.fixed_rows::<NU>(NX).into())
    }

    /// The path rows' values and Jacobian by `path_constraints_linearise`.
    fn linearised(z: &SVector<f64, NZ>, p: &SVector<f64, NP>) -> ([f64; 2], SMatrix<f64, 2, NZ>) {
        let (x, u) = split(z);
        let (mut h, mut j) = ([f64::NAN; 2], SMatrix::<f64, 2, NZ>::repeat(f64::NAN));
        path_constraints_linearise::<M, NX, NU, NP>(&x, &u, p, |i, e| match e {
            RowEntry::Value(v) => h[i] = v,
            RowEntry::Derivative { column, value } => j[(i, column)] = value,
        });
        (h, j)
    }

    fn values(z: &SVector<f64, NZ>, p: &SVector<f64, NP>) -> [f64; 2] {
        let (x, u) = split(z);
        let mut h = [0.0; 2];
        M::path_constraints(&to_array(&x), &to_array(&u), &to_array(p), &mut |i, v| {
            h[i] = v
        });
        h
    }

    #[test]
    fn path_jacobian_and_curvature_match_central_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut tape = Tape::with_capacity(0);
        for _ in 0..20 {
            let z = SVector::<f64, NZ>::from_fn(|_, _| rng.random_range(-2.0..2.0));
            let p = SVector::<f64, NP>::repeat(rng.random_range(0.0..1.0));
            let mu = [rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0)];
            let (h, j) = linearised(&z, &p);
            assert_eq!(h, values(&z, &p));
            let eps = 1e-6;
            let mut hess = SMatrix::<f64, NZ, NZ>::zeros();
            for c in 0..NZ {
                let mut zp = z;
                zp[c] += eps;
                let mut zm = z;
                zm[c] -= eps;
                let (hp, hm) = (values(&zp, &p), values(&zm, &p));
                for i in 0..2 {
                    let fd = (hp[i] - hm[i]) / (2.0 * eps);
                    assert!(
                        (fd - j[(i, c)]).abs() < 1e-7,
                        "∂h{i}/∂z{c}: {fd} vs {}",
                        j[(i, c)]
                    );
                }
                // Column c of ∇²(μ'h): the central difference of the exact gradient μ'J.
                let (jp, jm) = (linearised(&zp, &p).1, linearised(&zm, &p).1);
                let g = |j: &SMatrix<f64, 2, NZ>| j.row(0) * mu[0] + j.row(1) * mu[1];
                hess.set_column(c, &((g(&jp) - g(&jm)).transpose() / (2.0 * eps)));
            }
            let (x, u) = split(&z);
            let mut curv = Curvature::<NX, NU>::default();
            path_constraints_hessian::<M, NX, NU, NP>(&x, &u, &p, &mu, &mut tape, &mut curv);
            let got = |r: usize, c: usize| match (r < NX, c < NX) {
                (true, true) => curv.xx[(r, c)],
                (false, true) => curv.ux[(r - NX, c)],
                (true, false) => curv.ux[(c - NX, r)],
                (false, false) => curv.uu[(r - NX, c - NX)],
            };
            for r in 0..NZ {
                for c in 0..NZ {
                    assert!((got(r, c) - hess[(r, c)]).abs() < 1e-6, "({r},{c})");
                }
            }
        }
    }

    #[test]
    fn terminal_jacobian_and_curvature_match_central_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let mut tape = Tape::with_capacity(0);
        let p = SVector::<f64, NP>::repeat(0.3);
        let values = |x: &SVector<f64, NX>| {
            let mut h = [0.0; 2];
            M::terminal_constraints(&to_array(x), &to_array(&p), &mut |i, v| h[i] = v);
            h
        };
        let jacobian = |x: &SVector<f64, NX>| {
            let mut j = SMatrix::<f64, 2, NX>::repeat(f64::NAN);
            terminal_constraints_linearise::<M, NX, NU, NP>(x, &p, |i, e| {
                if let RowEntry::Derivative { column, value } = e {
                    j[(i, column)] = value;
                }
            });
            j
        };
        for _ in 0..20 {
            let x = SVector::<f64, NX>::from_fn(|_, _| rng.random_range(-2.0..2.0));
            let mu = [rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0)];
            let j = jacobian(&x);
            let h = terminal_constraints_hessian::<M, NX, NU, NP>(&x, &p, &mu, &mut tape);
            let eps = 1e-6;
            for c in 0..NX {
                let mut xp = x;
                xp[c] += eps;
                let mut xm = x;
                xm[c] -= eps;
                let (hp, hm) = (values(&xp), values(&xm));
                let (jp, jm) = (jacobian(&xp), jacobian(&xm));
                for i in 0..2 {
                    let fd = (hp[i] - hm[i]) / (2.0 * eps);
                    assert!((fd - j[(i, c)]).abs() < 1e-7);
                }
                for r in 0..NX {
                    let fd = (mu[0] * (jp[(0, r)] - jm[(0, r)])
                        + mu[1] * (jp[(1, r)] - jm[(1, r)]))
                        / (2.0 * eps);
                    assert!((fd - h[(r, c)]).abs() < 1e-6, "({r},{c})");
                }
            }
        }
    }
}
