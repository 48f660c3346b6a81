//! Globalisation of the full SQP: a backtracking line search on the ℓ1 merit function
//!
//! ```text
//! φ(z) = f(z) + μ ( ‖x̂_0 − x_0‖₁ + Σ_k ‖F(x_k, u_k) − x_{k+1}‖₁ )
//! ```
//!
//! with the Armijo condition `φ(z + α d) ≤ φ(z) + η α D`, where `D = ∇f'd − μ ‖c‖₁` is the
//! directional derivative along the QP step `d` (which satisfies the linearised constraints).
//! The penalty is kept above the dynamics multipliers, `μ ≥ 1.1 ‖π‖_∞` (Nocedal & Wright,
//! Theorem 18.2): with a QP Hessian that is positive definite on the null space of the
//! linearised dynamics (the exact Hessian after inertia correction, or Gauss–Newton), `d` is then
//! a descent direction of `φ`.
//!
//! Near the solution the full Newton step can increase `φ` because the dynamics are nonlinear
//! (the Maratos effect) and the line search would cut the steps that give fast local
//! convergence. So when the full step is rejected, a **second-order correction** is tried first
//! (Nocedal & Wright §18.5, as in IPOPT): the QP is solved again with the dynamics offsets
//! `c_k + c_k(z + d)`, i.e. with the defect the full step leaves, and `z + d_soc` is tested
//! against the same Armijo condition. Only if that fails does the search backtrack along `d`.
//! A step is never taken without sufficient decrease: when `α` falls below
//! [`super::SqpSettings::min_step`], the solve stops with `LineSearchFailed` at the last
//! accepted iterate.

use nalgebra::SVector;

use crate::qp::{OcpQp, QpSolution};

/// `∇f'd` and the ℓ1 norm of the defects (with the initial-state embedding) of the QP step `d`
/// at the point where `qp` was built.
pub(crate) fn directional_terms<const NX: usize, const NU: usize>(
    qp: &OcpQp<NX, NU>,
    d: &QpSolution<NX, NU>,
) -> (f64, f64) {
    let mut grad_d = 0.0;
    let mut defects = qp.x0.lp_norm(1);
    for (k, st) in qp.stages.iter().enumerate() {
        grad_d += st.qv.dot(&d.x[k]) + st.rv.dot(&d.u[k]);
        defects += st.c.lp_norm(1);
    }
    let n = qp.stages.len();
    grad_d += qp.terminal.qv.dot(&d.x[n]);
    (grad_d, defects)
}

/// The penalty for the new multipliers: never decreasing within a solve, at least
/// `1.1 ‖π‖_∞`.
pub(crate) fn update_penalty<const NX: usize>(mu: f64, pi: &[SVector<f64, NX>]) -> f64 {
    let max_pi = pi.iter().fold(0.0_f64, |m, p| m.max(p.amax()));
    mu.max(1.1 * max_pi + 1e-8)
}
