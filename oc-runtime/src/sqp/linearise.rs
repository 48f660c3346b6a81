//! Building the QP of one SQP iteration: every interval linearised at the current iterate.
//!
//! With `r_k = y(x_k, u_k, p_k) − y_ref,k` and `J_k = [∂y/∂x, ∂y/∂u]`, the Gauss–Newton model of
//! the stage cost `dt·½‖r_k‖²_W` has Hessian `dt·J'WJ` and (exact) gradient `dt·J'W r`; the
//! dynamics `x_{k+1} = F(x_k, u_k)` linearise to `dx_{k+1} = A dx_k + B du_k + (F(x_k, u_k) − x_{k+1})`,
//! and the bounds shift to `lb − z ≤ dz ≤ ub − z`. For the default outputs `y = [x; u]`,
//! `y_N = x` (`LeastSquares::IDENTITY_OUTPUT`) `J = I`: the products are blocks of `W`.

use nalgebra::{SMatrix, SVector};

use super::ocp::Ocp;
use crate::integrator::{
    output_linearise, rk4, rk4_linearise, terminal_output_linearise, to_array, to_vector,
    Linearisation, OutputLinearisation,
};
use crate::model::{Dynamics, LeastSquares};
use crate::qp::OcpQp;

/// Fills `qp` with the linearisation at `(xs, us)` and returns the cost there.
#[allow(clippy::too_many_arguments)]
pub fn build_qp<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NYN: usize,
>(
    ocp: &Ocp<NX, NU, NP, NY, NYN>,
    xs: &[SVector<f64, NX>],
    us: &[SVector<f64, NU>],
    dt: f64,
    substeps: usize,
    qp: &mut OcpQp<NX, NU>,
) -> f64
where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    fill_qp::<M, NX, NU, NP, NY, NYN>(ocp, xs, us, dt, qp, |_, x, u, p, lin| {
        rk4_linearise::<M, NX, NU, NP>(x, u, p, dt, substeps, lin)
    })
}

/// [`build_qp`], taking each interval's linearisation from `cache` when its point
/// `(x_k, u_k, p_k)` is exactly the one the cached linearisation was taken at. The QP is
/// bitwise the one [`build_qp`] builds.
#[allow(clippy::too_many_arguments)]
pub fn build_qp_cached<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NYN: usize,
>(
    ocp: &Ocp<NX, NU, NP, NY, NYN>,
    xs: &[SVector<f64, NX>],
    us: &[SVector<f64, NU>],
    dt: f64,
    substeps: usize,
    cache: &mut LinearisationCache<NX, NU, NP>,
    qp: &mut OcpQp<NX, NU>,
) -> f64
where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    fill_qp::<M, NX, NU, NP, NY, NYN>(ocp, xs, us, dt, qp, |k, x, u, p, lin| {
        *lin = *cache.linearise::<M>(k, x, u, p, dt, substeps);
    })
}

/// The linearisation of every interval and the point it was taken at.
///
/// A full SQP ends by linearising at its solution only to check convergence; after
/// [`LinearisationCache::shift`] (with the solver's shift) intervals `0..N-1` of the next
/// problem sit exactly at points already linearised, so the next solve recomputes one interval
/// instead of `N`. Reuse needs bitwise equality of the state, the control and the parameter
/// slots (`dt` and the substeps are fixed per solver), so it never changes a result.
#[derive(Debug, Clone)]
pub struct LinearisationCache<const NX: usize, const NU: usize, const NP: usize> {
    entries: Vec<CachedInterval<NX, NU, NP>>,
    reused: usize,
}

#[derive(Debug, Clone, Copy)]
struct CachedInterval<const NX: usize, const NU: usize, const NP: usize> {
    x: SVector<f64, NX>,
    u: SVector<f64, NU>,
    p: SVector<f64, NP>,
    lin: Linearisation<NX, NU>,
    valid: bool,
}

/// Bitwise equality (NaN never matches, `-0.0` does not match `0.0`).
fn same<const D: usize>(a: &SVector<f64, D>, b: &SVector<f64, D>) -> bool {
    a.iter()
        .zip(b.iter())
        .all(|(p, q)| p.to_bits() == q.to_bits())
        && a.iter().all(|v| !v.is_nan())
}

impl<const NX: usize, const NU: usize, const NP: usize> LinearisationCache<NX, NU, NP> {
    /// An empty cache for `n` intervals.
    pub fn new(n: usize) -> Self {
        let empty = CachedInterval {
            x: SVector::zeros(),
            u: SVector::zeros(),
            p: SVector::zeros(),
            lin: Linearisation::default(),
            valid: false,
        };
        Self {
            entries: vec![empty; n],
            reused: 0,
        }
    }

    /// Moves every entry one interval forward (entry `k` takes entry `k+1`), as the solver's
    /// shift does with the trajectory; the last entry stays.
    pub fn shift(&mut self) {
        if self.entries.len() > 1 {
            self.entries.copy_within(1.., 0);
        }
    }

    /// How many interval linearisations were reused so far.
    pub fn reused(&self) -> usize {
        self.reused
    }

    /// The linearisation of interval `k` at `(x, u, p)`: the cached one if it was taken at
    /// exactly this point, else a fresh one (which replaces it).
    pub fn linearise<M: Dynamics<NX, NU, NP>>(
        &mut self,
        k: usize,
        x: &SVector<f64, NX>,
        u: &SVector<f64, NU>,
        p: &SVector<f64, NP>,
        dt: f64,
        substeps: usize,
    ) -> &Linearisation<NX, NU> {
        let e = &mut self.entries[k];
        if e.valid && same(&e.x, x) && same(&e.u, u) && same(&e.p, p) {
            self.reused += 1;
        } else {
            rk4_linearise::<M, NX, NU, NP>(x, u, p, dt, substeps, &mut e.lin);
            e.x = *x;
            e.u = *u;
            e.p = *p;
            e.valid = true;
        }
        &e.lin
    }
}

/// The QP at `(xs, us)` with the dynamics linearisation of interval `k` from `linearise`.
fn fill_qp<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NYN: usize,
>(
    ocp: &Ocp<NX, NU, NP, NY, NYN>,
    xs: &[SVector<f64, NX>],
    us: &[SVector<f64, NU>],
    dt: f64,
    qp: &mut OcpQp<NX, NU>,
    mut linearise: impl FnMut(
        usize,
        &SVector<f64, NX>,
        &SVector<f64, NU>,
        &SVector<f64, NP>,
        &mut Linearisation<NX, NU>,
    ),
) -> f64
where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    let n = us.len();
    let mut lin = Linearisation::<NX, NU>::default();
    let mut out = OutputLinearisation::<NX, NU, NY>::default();
    let mut cost = 0.0;
    for k in 0..n {
        let (x, u, p) = (&xs[k], &us[k], &ocp.p[k]);
        linearise(k, x, u, p, &mut lin);
        let st = &mut qp.stages[k];
        st.a = lin.a;
        st.b = lin.b;
        st.c = lin.x_next - xs[k + 1];
        let w = &ocp.w[k];
        if M::IDENTITY_OUTPUT && NY == NX + NU {
            // y = [x; u], J = I: the Hessian is dt·W in blocks, the gradient dt·W r.
            let r = SVector::<f64, NY>::from_fn(|i, _| {
                (if i < NX { x[i] } else { u[i - NX] }) - ocp.y_ref[k][i]
            });
            let wr = w * r;
            cost += 0.5 * dt * r.dot(&wr);
            st.q = w.fixed_view::<NX, NX>(0, 0) * dt;
            st.s = w.fixed_view::<NU, NX>(NX, 0) * dt;
            st.r = w.fixed_view::<NU, NU>(NX, NX) * dt;
            st.qv = wr.fixed_rows::<NX>(0) * dt;
            st.rv = wr.fixed_rows::<NU>(NX) * dt;
        } else {
            output_linearise::<M, NX, NU, NP, NY, NYN>(x, u, p, &mut out);
            let r = out.y - ocp.y_ref[k];
            let wr = w * r;
            cost += 0.5 * dt * r.dot(&wr);
            let wcx: SMatrix<f64, NY, NX> = w * out.dydx;
            let wcu: SMatrix<f64, NY, NU> = w * out.dydu;
            st.q = out.dydx.tr_mul(&wcx) * dt;
            st.s = out.dydu.tr_mul(&wcx) * dt;
            st.r = out.dydu.tr_mul(&wcu) * dt;
            st.qv = out.dydx.tr_mul(&wr) * dt;
            st.rv = out.dydu.tr_mul(&wr) * dt;
        }
        st.u_lb = ocp.u_lb[k] - u;
        st.u_ub = ocp.u_ub[k] - u;
        st.x_lb = ocp.x_lb[k] - x;
        st.x_ub = ocp.x_ub[k] - x;
    }
    let (x, p) = (&xs[n], &ocp.p[n]);
    let t = &mut qp.terminal;
    if M::IDENTITY_TERMINAL_OUTPUT && NYN == NX {
        let rn = SVector::<f64, NYN>::from_fn(|i, _| x[i] - ocp.y_ref_n[i]);
        let wrn = ocp.w_n * rn;
        cost += 0.5 * rn.dot(&wrn);
        t.q = ocp.w_n.fixed_view::<NX, NX>(0, 0).into_owned();
        t.qv = wrn.fixed_rows::<NX>(0).into_owned();
    } else {
        let mut yn = SVector::<f64, NYN>::zeros();
        let mut cn = SMatrix::<f64, NYN, NX>::zeros();
        terminal_output_linearise::<M, NX, NU, NP, NY, NYN>(x, p, &mut yn, &mut cn);
        let rn = yn - ocp.y_ref_n;
        let wrn = ocp.w_n * rn;
        cost += 0.5 * rn.dot(&wrn);
        t.q = cn.tr_mul(&(ocp.w_n * cn));
        t.qv = cn.tr_mul(&wrn);
    }
    t.x_lb = ocp.x_lb[n] - x;
    t.x_ub = ocp.x_ub[n] - x;
    cost
}

/// Cost and ℓ1 norm of the dynamics defects at `(xs, us)`, without derivatives (line search).
pub fn cost_and_defects<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NYN: usize,
>(
    ocp: &Ocp<NX, NU, NP, NY, NYN>,
    xs: &[SVector<f64, NX>],
    us: &[SVector<f64, NU>],
    dt: f64,
    substeps: usize,
) -> (f64, f64)
where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    let n = us.len();
    let mut cost = 0.0;
    let mut defects = 0.0;
    for k in 0..n {
        let (xa, ua, pa) = (to_array(&xs[k]), to_array(&us[k]), to_array(&ocp.p[k]));
        let next = to_vector(&rk4::<M, f64, NX, NU, NP>(&xa, &ua, &pa, dt, substeps));
        defects += (next - xs[k + 1]).lp_norm(1);
        let r = to_vector(&M::output(&xa, &ua, &pa)) - ocp.y_ref[k];
        cost += 0.5 * dt * r.dot(&(ocp.w[k] * r));
    }
    let rn = to_vector(&M::terminal_output(&to_array(&xs[n]), &to_array(&ocp.p[n]))) - ocp.y_ref_n;
    cost += 0.5 * rn.dot(&(ocp.w_n * rn));
    (cost, defects)
}
