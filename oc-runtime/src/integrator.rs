//! The discrete model: explicit RK4 over a shooting interval and its exact Jacobians.
//!
//! For a model [`Dynamics`] `x_dot = f(x, u, p)` and an interval `dt` split into `m` substeps of
//! `h = dt/m`, one RK4 substep is
//!
//! ```text
//! k1 = f(x, u, p),  k2 = f(x + h/2 k1, u, p),  k3 = f(x + h/2 k2, u, p),  k4 = f(x + h k3, u, p)
//! x+ = x + h/6 (k1 + 2 k2 + 2 k3 + k4)
//! ```
//!
//! with `u` and `p` held constant (zero-order hold). The Jacobians of the map `F(x, u, p)` are
//! computed exactly, by differentiating the RK4 evaluation itself with forward-mode dual numbers.
//!
//! Seeding, measured (`cargo bench --bench model`, BlueROV2, RK4 + A + B, medians):
//! 16 scalar [`Dual64`] sweeps 11.3 µs; vector duals `DualSVec64<W>` in chunks of W directions:
//! W = 4 8.5 µs, W = 8 4.8 µs, W = 16 (one sweep) 3.25 µs. The model's real-part work (its
//! trigonometry) is done once per sweep and num-dual branches on every operand of every
//! operation, so fewer, wider sweeps win: [`rk4_linearise`] seeds all `NX + NU` directions in one
//! sweep of the narrowest width of 4, 8 and 16 that holds them (16 for the BlueROV2; no heap: the
//! derivative parts are fixed-size). `∂F/∂p` and the continuous Jacobians use scalar sweeps.

// Matrix code indexes as the formulas it implements (and as the compiler unrolls it).
#![allow(clippy::needless_range_loop)]

use nalgebra::{SMatrix, SVector};
use num_dual::Dual64;

pub use crate::adjoint::Tape;
use crate::adjoint::{width_for, Adj, WideTape};
use crate::model::{lift, Dynamics, LeastSquares, Scalar};

/// One RK4 map over `dt` with `substeps` equal substeps, in any scalar.
#[inline(always)]
pub fn rk4<M, S, const NX: usize, const NU: usize, const NP: usize>(
    x: &[S; NX],
    u: &[S; NU],
    p: &[S; NP],
    dt: f64,
    substeps: usize,
) -> [S; NX]
where
    M: Dynamics<NX, NU, NP>,
    S: Scalar,
{
    let m = substeps.max(1);
    let h = dt / m as f64;
    let mut x = *x;
    for _ in 0..m {
        let k1 = M::rhs(&x, u, p);
        let k2 = M::rhs(&axpy(&x, 0.5 * h, &k1), u, p);
        let k3 = M::rhs(&axpy(&x, 0.5 * h, &k2), u, p);
        let k4 = M::rhs(&axpy(&x, h, &k3), u, p);
        for i in 0..NX {
            x[i] += (k1[i] + (k2[i] + k3[i]) * 2.0 + k4[i]) * (h / 6.0);
        }
    }
    if M::HOLDS_LAST_INPUT {
        // The input-rate augmentation: the held states take this interval's input.
        for j in 0..NU {
            x[NX - NU + j] = u[j];
        }
    }
    x
}

#[inline(always)]
fn axpy<S: Scalar, const N: usize>(x: &[S; N], a: f64, y: &[S; N]) -> [S; N] {
    core::array::from_fn(|i| x[i] + y[i] * a)
}

/// Converts a fixed-size vector to an array.
#[inline(always)]
pub fn to_array<const N: usize>(v: &SVector<f64, N>) -> [f64; N] {
    core::array::from_fn(|i| v[i])
}

/// Converts an array to a fixed-size vector.
#[inline(always)]
pub fn to_vector<const N: usize>(a: &[f64; N]) -> SVector<f64, N> {
    SVector::from_fn(|i, _| a[i])
}

/// `a` as dual numbers whose derivative part is 1 in component `seed` and 0 elsewhere.
#[inline(always)]
fn seeded<const N: usize>(a: &[f64; N], seed: usize) -> [Dual64; N] {
    core::array::from_fn(|i| Dual64::new(a[i], if i == seed { 1.0 } else { 0.0 }))
}

/// The RK4 map linearised at a point: `F(x̄ + dx, ū + du) ≈ x_next + A dx + B du`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Linearisation<const NX: usize, const NU: usize> {
    /// `F(x̄, ū, p)`.
    pub x_next: SVector<f64, NX>,
    /// `∂F/∂x`.
    pub a: SMatrix<f64, NX, NX>,
    /// `∂F/∂u`.
    pub b: SMatrix<f64, NX, NU>,
}

impl<const NX: usize, const NU: usize> Default for Linearisation<NX, NU> {
    fn default() -> Self {
        Self {
            x_next: SVector::zeros(),
            a: SMatrix::zeros(),
            b: SMatrix::zeros(),
        }
    }
}

/// RK4 in `f64`.
pub fn rk4_step<M, const NX: usize, const NU: usize, const NP: usize>(
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    p: &SVector<f64, NP>,
    dt: f64,
    substeps: usize,
) -> SVector<f64, NX>
where
    M: Dynamics<NX, NU, NP>,
{
    to_vector(&rk4::<M, f64, NX, NU, NP>(
        &to_array(x),
        &to_array(u),
        &to_array(p),
        dt,
        substeps,
    ))
}

/// The RK4 map and its exact Jacobians `A = ∂F/∂x`, `B = ∂F/∂u`, written into `out`: vector-dual
/// sweeps of the narrowest of 4, 8 and 16 directions that holds the model's `NX + NU` (16, in
/// several sweeps, beyond). Allocation free.
pub fn rk4_linearise<M, const NX: usize, const NU: usize, const NP: usize>(
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    p: &SVector<f64, NP>,
    dt: f64,
    substeps: usize,
    out: &mut Linearisation<NX, NU>,
) where
    M: Dynamics<NX, NU, NP>,
{
    match width_for(seeded_states::<M, NX, NU, NP>() + NU) {
        4 => rk4_linearise_chunked::<M, NX, NU, NP, 4>(x, u, p, dt, substeps, out),
        8 => rk4_linearise_chunked::<M, NX, NU, NP, 8>(x, u, p, dt, substeps, out),
        _ => rk4_linearise_chunked::<M, NX, NU, NP, 16>(x, u, p, dt, substeps, out),
    }
}

/// [`rk4_linearise`] with one scalar [`Dual64`] sweep per direction (`NX + NU` sweeps); kept as
/// the benchmark's baseline and for very small models.
pub fn rk4_linearise_scalar<M, const NX: usize, const NU: usize, const NP: usize>(
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    p: &SVector<f64, NP>,
    dt: f64,
    substeps: usize,
    out: &mut Linearisation<NX, NU>,
) where
    M: Dynamics<NX, NU, NP>,
{
    let (xa, ua, pa) = (to_array(x), to_array(u), to_array(p));
    let ud: [Dual64; NU] = lift(&ua);
    let pd: [Dual64; NP] = lift(&pa);
    for j in 0..NX {
        let r = rk4::<M, Dual64, NX, NU, NP>(&seeded(&xa, j), &ud, &pd, dt, substeps);
        for i in 0..NX {
            out.a[(i, j)] = r[i].eps;
        }
        if j == 0 {
            for i in 0..NX {
                out.x_next[i] = r[i].re;
            }
        }
    }
    let xd: [Dual64; NX] = lift(&xa);
    for j in 0..NU {
        let r = rk4::<M, Dual64, NX, NU, NP>(&xd, &seeded(&ua, j), &pd, dt, substeps);
        for i in 0..NX {
            out.b[(i, j)] = r[i].eps;
        }
    }
}

/// The exact sensitivity `∂F/∂p` of the RK4 map to the parameter slots (`NP` dual sweeps).
pub fn rk4_param_jacobian<M, const NX: usize, const NU: usize, const NP: usize>(
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    p: &SVector<f64, NP>,
    dt: f64,
    substeps: usize,
) -> SMatrix<f64, NX, NP>
where
    M: Dynamics<NX, NU, NP>,
{
    let (xa, ua, pa) = (to_array(x), to_array(u), to_array(p));
    let xd: [Dual64; NX] = lift(&xa);
    let ud: [Dual64; NU] = lift(&ua);
    let mut jac = SMatrix::<f64, NX, NP>::zeros();
    for j in 0..NP {
        let r = rk4::<M, Dual64, NX, NU, NP>(&xd, &ud, &seeded(&pa, j), dt, substeps);
        for i in 0..NX {
            jac[(i, j)] = r[i].eps;
        }
    }
    jac
}

/// The continuous right-hand side linearised at a point (for the observer's `F = ∂f/∂[x; w]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RhsLinearisation<const NX: usize, const NU: usize, const NP: usize> {
    /// `f(x̄, ū, p̄)`.
    pub f: SVector<f64, NX>,
    /// `∂f/∂x`.
    pub dfdx: SMatrix<f64, NX, NX>,
    /// `∂f/∂u`.
    pub dfdu: SMatrix<f64, NX, NU>,
    /// `∂f/∂p`.
    pub dfdp: SMatrix<f64, NX, NP>,
}

/// `f` and its exact Jacobians with respect to `x`, `u` and `p` (`NX + NU + NP` dual sweeps).
pub fn rhs_linearise<M, const NX: usize, const NU: usize, const NP: usize>(
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    p: &SVector<f64, NP>,
) -> RhsLinearisation<NX, NU, NP>
where
    M: Dynamics<NX, NU, NP>,
{
    let (xa, ua, pa) = (to_array(x), to_array(u), to_array(p));
    let (xd, ud, pd): ([Dual64; NX], [Dual64; NU], [Dual64; NP]) =
        (lift(&xa), lift(&ua), lift(&pa));
    let mut out = RhsLinearisation {
        f: to_vector(&M::rhs(&xa, &ua, &pa)),
        dfdx: SMatrix::zeros(),
        dfdu: SMatrix::zeros(),
        dfdp: SMatrix::zeros(),
    };
    for j in 0..NX {
        let r = M::rhs(&seeded(&xa, j), &ud, &pd);
        for i in 0..NX {
            out.dfdx[(i, j)] = r[i].eps;
        }
    }
    for j in 0..NU {
        let r = M::rhs(&xd, &seeded(&ua, j), &pd);
        for i in 0..NX {
            out.dfdu[(i, j)] = r[i].eps;
        }
    }
    for j in 0..NP {
        let r = M::rhs(&xd, &ud, &seeded(&pa, j));
        for i in 0..NX {
            out.dfdp[(i, j)] = r[i].eps;
        }
    }
    out
}

/// The least-squares stage output linearised at a point: `y ≈ y + Cx dx + Cu du`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutputLinearisation<const NX: usize, const NU: usize, const NY: usize> {
    /// `y(x̄, ū, p)`.
    pub y: SVector<f64, NY>,
    /// `∂y/∂x`.
    pub dydx: SMatrix<f64, NY, NX>,
    /// `∂y/∂u`.
    pub dydu: SMatrix<f64, NY, NU>,
}

impl<const NX: usize, const NU: usize, const NY: usize> Default
    for OutputLinearisation<NX, NU, NY>
{
    fn default() -> Self {
        Self {
            y: SVector::zeros(),
            dydx: SMatrix::zeros(),
            dydu: SMatrix::zeros(),
        }
    }
}

/// The stage output `y(x, u, p)` and its exact Jacobians, written into `out`. Allocation free.
pub fn output_linearise<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NYN: usize,
>(
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    p: &SVector<f64, NP>,
    out: &mut OutputLinearisation<NX, NU, NY>,
) where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    let (xa, ua, pa) = (to_array(x), to_array(u), to_array(p));
    let (xd, ud, pd): ([Dual64; NX], [Dual64; NU], [Dual64; NP]) =
        (lift(&xa), lift(&ua), lift(&pa));
    out.y = to_vector(&M::output(&xa, &ua, &pa));
    for j in 0..NX {
        let r = M::output(&seeded(&xa, j), &ud, &pd);
        for i in 0..NY {
            out.dydx[(i, j)] = r[i].eps;
        }
    }
    for j in 0..NU {
        let r = M::output(&xd, &seeded(&ua, j), &pd);
        for i in 0..NY {
            out.dydu[(i, j)] = r[i].eps;
        }
    }
}

/// The terminal output `y_N(x, p)` and its exact Jacobian `∂y_N/∂x`. Allocation free.
pub fn terminal_output_linearise<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NYN: usize,
>(
    x: &SVector<f64, NX>,
    p: &SVector<f64, NP>,
    y: &mut SVector<f64, NYN>,
    dydx: &mut SMatrix<f64, NYN, NX>,
) where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    let (xa, pa) = (to_array(x), to_array(p));
    let pd: [Dual64; NP] = lift(&pa);
    *y = to_vector(&M::terminal_output(&xa, &pa));
    for j in 0..NX {
        let r = M::terminal_output(&seeded(&xa, j), &pd);
        for i in 0..NYN {
            dydx[(i, j)] = r[i].eps;
        }
    }
}

/// `v` seeded in direction `dir` if it falls in the sweep `start..start + W`, else a constant.
#[inline(always)]
pub(crate) fn seed<const W: usize>(v: f64, dir: usize, start: usize) -> num_dual::DualSVec64<W> {
    use num_dual::{Derivative, DualSVec64};
    if dir >= start && dir < start + W {
        let mut e = SVector::<f64, W>::zeros();
        e[dir - start] = 1.0;
        DualSVec64::<W>::new(v, Derivative::some(e))
    } else {
        DualSVec64::<W>::from(v)
    }
}

/// The states whose directions a linearisation seeds: all, but the held inputs of the
/// input-rate augmentation ([`Dynamics::HOLDS_LAST_INPUT`]), which enter nothing the map
/// returns but themselves, overwritten (their columns of `A` are zero).
const fn seeded_states<
    M: Dynamics<NX, NU, NP>,
    const NX: usize,
    const NU: usize,
    const NP: usize,
>() -> usize {
    if M::HOLDS_LAST_INPUT {
        NX - NU
    } else {
        NX
    }
}

/// [`rk4_linearise`] with vector duals of width `W`: `⌈(NX + NU)/W⌉` sweeps instead of
/// `NX + NU`, so the model's real-part work (its trigonometry) is shared by `W` directions.
pub fn rk4_linearise_chunked<M, const NX: usize, const NU: usize, const NP: usize, const W: usize>(
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    p: &SVector<f64, NP>,
    dt: f64,
    substeps: usize,
    out: &mut Linearisation<NX, NU>,
) where
    M: Dynamics<NX, NU, NP>,
{
    use num_dual::DualSVec64;
    let (xa, ua, pa) = (to_array(x), to_array(u), to_array(p));
    let pd: [DualSVec64<W>; NP] = core::array::from_fn(|i| DualSVec64::<W>::from(pa[i]));
    // Directions `0..ns` are the seeded states, `ns..ns + NU` the controls.
    let ns = seeded_states::<M, NX, NU, NP>();
    let mut start = 0;
    while start < ns + NU {
        let xd: [DualSVec64<W>; NX] = core::array::from_fn(|i| {
            if i < ns {
                seed(xa[i], i, start)
            } else {
                DualSVec64::<W>::from(xa[i])
            }
        });
        let ud: [DualSVec64<W>; NU] = core::array::from_fn(|j| seed(ua[j], ns + j, start));
        let r = rk4::<M, DualSVec64<W>, NX, NU, NP>(&xd, &ud, &pd, dt, substeps);
        for i in 0..NX {
            if start == 0 {
                out.x_next[i] = r[i].re;
                for j in ns..NX {
                    out.a[(i, j)] = 0.0;
                }
            }
            let eps = r[i].eps.0.unwrap_or_else(SVector::zeros);
            for w in 0..W {
                let dir = start + w;
                if dir < ns {
                    out.a[(i, dir)] = eps[w];
                } else if dir < ns + NU {
                    out.b[(i, dir - ns)] = eps[w];
                }
            }
        }
        start += W;
    }
}

/// The curvature of a weighted sum of outputs `λᵀF(x, u)` in the blocks of the QP's stage
/// Hessian: `∂²/∂x²`, `∂²/∂u∂x`, `∂²/∂u²`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Curvature<const NX: usize, const NU: usize> {
    /// `∂²(λᵀF)/∂x²`.
    pub xx: SMatrix<f64, NX, NX>,
    /// `∂²(λᵀF)/∂u∂x`.
    pub ux: SMatrix<f64, NU, NX>,
    /// `∂²(λᵀF)/∂u²`.
    pub uu: SMatrix<f64, NU, NU>,
}

impl<const NX: usize, const NU: usize> Default for Curvature<NX, NU> {
    fn default() -> Self {
        Self {
            xx: SMatrix::zeros(),
            ux: SMatrix::zeros(),
            uu: SMatrix::zeros(),
        }
    }
}

/// Records `f` on `tape` with the inputs `z = (x, u)` seeded for the Hessian columns
/// `start..start + W`, runs the reverse sweep from `λᵀ f(z)`, and writes the Jacobian
/// columns of `f` into `jac(i, j, value)` and the Hessian entries into `hess(j, col, value)`.
/// Returns `f(z)`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn second_order_sweep<
    const NX: usize,
    const NU: usize,
    const NO: usize,
    const W: usize,
>(
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    lambda: &SVector<f64, NO>,
    start: usize,
    tape: &mut WideTape<W>,
    f: impl FnOnce(&[Adj<W>; NX], &[Adj<W>; NU]) -> [Adj<W>; NO],
    mut jac: impl FnMut(usize, usize, f64),
    mut hess: impl FnMut(usize, usize, f64),
) -> SVector<f64, NO> {
    let dir = |i: usize| {
        if i >= start && i < start + W {
            i - start
        } else {
            W
        }
    };
    let (xs, us, out) = tape.record(|| {
        let xs: [Adj<W>; NX] = core::array::from_fn(|i| Adj::input(x[i], dir(i)));
        let us: [Adj<W>; NU] = core::array::from_fn(|j| Adj::input(u[j], dir(NX + j)));
        let out = f(&xs, &us);
        (xs, us, out)
    });
    let nz = NX + NU;
    let cols = W.min(nz - start);
    let mut value = SVector::<f64, NO>::zeros();
    for (i, o) in out.iter().enumerate() {
        let t = o.tangent();
        value[i] = t.re;
        if let Some(e) = t.eps.0 {
            for w in 0..cols {
                jac(i, start + w, e[w]);
            }
        } else {
            for w in 0..cols {
                jac(i, start + w, 0.0);
            }
        }
    }
    tape.reverse(out.iter().zip(lambda.iter()).map(|(o, l)| (o, *l)));
    for j in 0..nz {
        let a = tape.adjoint(if j < NX { &xs[j] } else { &us[j - NX] });
        for w in 0..cols {
            hess(j, start + w, a.eps.0.map_or(0.0, |e| e[w]));
        }
    }
    value
}

/// The RK4 map, its exact Jacobians `A`, `B` and the exact curvature `∇²_{(x,u)}(λᵀF)` of the
/// multiplier-weighted map (the dynamics' part of the Lagrangian's Hessian), by
/// forward-over-reverse differentiation of the RK4 evaluation itself (a tape of the evaluation in vector duals): one
/// recording per `W` Hessian columns (the dual width of the model's `NX + NU`). Allocation free once `tape` has held one
/// evaluation of this model.
#[allow(clippy::too_many_arguments)]
pub fn rk4_hessian<M, const NX: usize, const NU: usize, const NP: usize>(
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    p: &SVector<f64, NP>,
    dt: f64,
    substeps: usize,
    lambda: &SVector<f64, NX>,
    tape: &mut Tape,
    lin: &mut Linearisation<NX, NU>,
    curv: &mut Curvature<NX, NU>,
) where
    M: Dynamics<NX, NU, NP>,
{
    match width_for(NX + NU) {
        4 => rk4_hessian_w::<M, NX, NU, NP, 4>(x, u, p, dt, substeps, lambda, tape.at(), lin, curv),
        8 => rk4_hessian_w::<M, NX, NU, NP, 8>(x, u, p, dt, substeps, lambda, tape.at(), lin, curv),
        _ => {
            rk4_hessian_w::<M, NX, NU, NP, 16>(x, u, p, dt, substeps, lambda, tape.at(), lin, curv)
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn rk4_hessian_w<M, const NX: usize, const NU: usize, const NP: usize, const W: usize>(
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    p: &SVector<f64, NP>,
    dt: f64,
    substeps: usize,
    lambda: &SVector<f64, NX>,
    tape: &mut WideTape<W>,
    lin: &mut Linearisation<NX, NU>,
    curv: &mut Curvature<NX, NU>,
) where
    M: Dynamics<NX, NU, NP>,
{
    let mut start = 0;
    while start < NX + NU {
        lin.x_next = second_order_sweep::<NX, NU, NX, W>(
            x,
            u,
            lambda,
            start,
            tape,
            |xs, us| {
                let ps: [Adj<W>; NP] = core::array::from_fn(|i| Adj::constant(p[i]));
                rk4::<M, Adj<W>, NX, NU, NP>(xs, us, &ps, dt, substeps)
            },
            |i, j, v| {
                if j < NX {
                    lin.a[(i, j)] = v;
                } else {
                    lin.b[(i, j - NX)] = v;
                }
            },
            |j, col, v| write_hessian(curv, j, col, v),
        );
        start += W;
    }
    symmetrise_curvature(curv);
}

/// The curvature `∇²_{(x,u)}(wᵀ y(x, u, p))` of a weighted stage output (the cost's part of the
/// Lagrangian's Hessian beyond Gauss–Newton, with `w = dt·W r`). Allocation free once `tape`
/// has held one evaluation.
pub fn output_hessian<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NYN: usize,
>(
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    p: &SVector<f64, NP>,
    w: &SVector<f64, NY>,
    tape: &mut Tape,
    curv: &mut Curvature<NX, NU>,
) where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    match width_for(NX + NU) {
        4 => output_hessian_w::<M, NX, NU, NP, NY, NYN, 4>(x, u, p, w, tape.at(), curv),
        8 => output_hessian_w::<M, NX, NU, NP, NY, NYN, 8>(x, u, p, w, tape.at(), curv),
        _ => output_hessian_w::<M, NX, NU, NP, NY, NYN, 16>(x, u, p, w, tape.at(), curv),
    }
}

fn output_hessian_w<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NYN: usize,
    const W: usize,
>(
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    p: &SVector<f64, NP>,
    w: &SVector<f64, NY>,
    tape: &mut WideTape<W>,
    curv: &mut Curvature<NX, NU>,
) where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    let mut start = 0;
    while start < NX + NU {
        second_order_sweep::<NX, NU, NY, W>(
            x,
            u,
            w,
            start,
            tape,
            |xs, us| {
                let ps: [Adj<W>; NP] = core::array::from_fn(|i| Adj::constant(p[i]));
                M::output(xs, us, &ps)
            },
            |_, _, _| {},
            |j, col, v| write_hessian(curv, j, col, v),
        );
        start += W;
    }
    symmetrise_curvature(curv);
}

/// The curvature `∇²_x(wᵀ y_N(x, p))` of a weighted terminal output.
pub fn terminal_output_hessian<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NYN: usize,
>(
    x: &SVector<f64, NX>,
    p: &SVector<f64, NP>,
    w: &SVector<f64, NYN>,
    tape: &mut Tape,
) -> SMatrix<f64, NX, NX>
where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    // The stages' width (of `NX + NU`), so that one tape, warmed by the stages, serves both.
    match width_for(NX + NU) {
        4 => terminal_output_hessian_w::<M, NX, NU, NP, NY, NYN, 4>(x, p, w, tape.at()),
        8 => terminal_output_hessian_w::<M, NX, NU, NP, NY, NYN, 8>(x, p, w, tape.at()),
        _ => terminal_output_hessian_w::<M, NX, NU, NP, NY, NYN, 16>(x, p, w, tape.at()),
    }
}

fn terminal_output_hessian_w<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NYN: usize,
    const W: usize,
>(
    x: &SVector<f64, NX>,
    p: &SVector<f64, NP>,
    w: &SVector<f64, NYN>,
    tape: &mut WideTape<W>,
) -> SMatrix<f64, NX, NX>
where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    let mut h = SMatrix::<f64, NX, NX>::zeros();
    let none = SVector::<f64, 0>::zeros();
    let mut start = 0;
    while start < NX {
        second_order_sweep::<NX, 0, NYN, W>(
            x,
            &none,
            w,
            start,
            tape,
            |xs, _| {
                let ps: [Adj<W>; NP] = core::array::from_fn(|i| Adj::constant(p[i]));
                M::terminal_output(xs, &ps)
            },
            |_, _, _| {},
            |j, col, v| h[(j, col)] = v,
        );
        start += W;
    }
    (h + h.transpose()) * 0.5
}

/// Entry `(j, col)` of the `(x, u)` Hessian into its block. The mixed block is taken from the
/// `u` rows; the `x`-row, `u`-column entries are its transpose (equal to rounding) and skipped.
#[inline]
pub(crate) fn write_hessian<const NX: usize, const NU: usize>(
    curv: &mut Curvature<NX, NU>,
    j: usize,
    col: usize,
    v: f64,
) {
    match (j < NX, col < NX) {
        (true, true) => curv.xx[(j, col)] = v,
        (false, true) => curv.ux[(j - NX, col)] = v,
        (false, false) => curv.uu[(j - NX, col - NX)] = v,
        (true, false) => {}
    }
}

/// Averages the diagonal blocks with their transposes (the two halves agree to rounding).
pub(crate) fn symmetrise_curvature<const NX: usize, const NU: usize>(curv: &mut Curvature<NX, NU>) {
    curv.xx = (curv.xx + curv.xx.transpose()) * 0.5;
    curv.uu = (curv.uu + curv.uu.transpose()) * 0.5;
}
