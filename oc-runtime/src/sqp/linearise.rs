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
use crate::model::LeastSquares;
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
    let n = us.len();
    let mut lin = Linearisation::<NX, NU>::default();
    let mut out = OutputLinearisation::<NX, NU, NY>::default();
    let mut cost = 0.0;
    for k in 0..n {
        let (x, u, p) = (&xs[k], &us[k], &ocp.p[k]);
        rk4_linearise::<M, NX, NU, NP>(x, u, p, dt, substeps, &mut lin);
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
