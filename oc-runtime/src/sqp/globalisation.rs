//! Globalisation of the full SQP: backtracking on the ℓ1 merit function
//! `φ(z) = f(z) + μ Σ_k ‖F(x_k, u_k) − x_{k+1}‖₁`, with the Armijo condition
//! `φ(z + α d) ≤ φ(z) + η α D`, `D = ∇f'd − μ Σ_k ‖c_k‖₁` the directional derivative along the QP
//! step (which satisfies the linearised dynamics). The penalty `μ` is kept above the largest
//! dynamics multiplier, `μ ≥ 1.1 ‖π‖_∞`, which makes `d` a descent direction of `φ`.

use nalgebra::SVector;

use crate::qp::{OcpQp, QpSolution};

/// `∇f'd` and `Σ_k ‖c_k‖₁` of the QP step `d` at the point where `qp` was built.
pub fn directional_terms<const NX: usize, const NU: usize>(
    qp: &OcpQp<NX, NU>,
    d: &QpSolution<NX, NU>,
) -> (f64, f64) {
    let mut grad_d = 0.0;
    let mut defects = 0.0;
    for (k, st) in qp.stages.iter().enumerate() {
        grad_d += st.qv.dot(&d.x[k]) + st.rv.dot(&d.u[k]);
        defects += st.c.lp_norm(1);
    }
    let n = qp.stages.len();
    grad_d += qp.terminal.qv.dot(&d.x[n]);
    (grad_d, defects)
}

/// The penalty for the new multipliers: never decreasing, at least 1.1 ‖π‖_∞.
pub fn update_penalty<const NX: usize>(mu: f64, pi: &[SVector<f64, NX>]) -> f64 {
    let max_pi = pi.iter().fold(0.0_f64, |m, p| m.max(p.amax()));
    mu.max(1.1 * max_pi + 1e-8)
}
