//! The unit tests' problem for the SQP's parts: the unicycle of [`crate::test_model`] driven
//! from rest at the origin towards `(2, 1)` with heading 0, `N = 10`, `dt = 0.2`, and the dense
//! linear algebra the tests check the parts against (independently of the Riccati recursion).

use nalgebra::{DMatrix, SVector};

use super::core::Core;
use super::settings::{Hessian, SolverConfig};
use crate::integrator::rk4_step;
use crate::model::LeastSquares;
use crate::qp::OcpQp;
use crate::test_model::{Unicycle, NP, NU, NX};

pub(crate) const N: usize = 10;
pub(crate) const DT: f64 = 0.2;
pub(crate) type UnicycleCore = Core<Unicycle, NX, NU, NP, 6, 4>;

/// The tracking problem's configuration.
pub(crate) fn config() -> SolverConfig {
    SolverConfig::new(N, DT)
}

/// The problem's core at a cold start.
pub(crate) fn core() -> UnicycleCore {
    let mut core = UnicycleCore::new(&config()).expect("the unicycle declares no constraints");
    let y = SVector::<f64, 6>::from_column_slice(&[2.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
    core.ocp.y_ref.iter_mut().for_each(|r| *r = y);
    core.ocp.y_ref_n = y.fixed_rows::<4>(0).into_owned();
    let w = SVector::<f64, 6>::from_column_slice(&[10.0, 10.0, 1.0, 1.0, 0.1, 0.1]);
    core.ocp
        .w
        .iter_mut()
        .for_each(|m| *m = nalgebra::SMatrix::from_diagonal(&w));
    core.ocp.w_n = nalgebra::SMatrix::from_diagonal(&(w.fixed_rows::<4>(0) * 5.0));
    core.cold_start();
    core
}

/// The core with the given controls and their rollout from `x̂_0` as the iterate.
pub(crate) fn core_at(us: &[SVector<f64, NU>]) -> UnicycleCore {
    let mut c = core();
    c.us.copy_from_slice(us);
    c.xs = rollout(&c, us);
    c
}

/// Some controls inside the bounds that turn and accelerate.
pub(crate) fn some_controls() -> Vec<SVector<f64, NU>> {
    (0..N)
        .map(|k| SVector::<f64, NU>::new(1.0 - 0.15 * k as f64, 0.8 * (0.6 * k as f64).cos()))
        .collect()
}

/// The states of `us` from `x̂_0` by RK4, stage by stage.
pub(crate) fn rollout(core: &UnicycleCore, us: &[SVector<f64, NU>]) -> Vec<SVector<f64, NX>> {
    let mut xs = vec![core.x0];
    for (k, u) in us.iter().enumerate() {
        let x = rk4_step::<Unicycle, NX, NU, NP>(&xs[k], u, &core.ocp.p[k], core.dt, 1);
        xs.push(x);
    }
    xs
}

/// The objective of single shooting, `½ Σ dt ‖y_k − r_k‖²_W + ½ ‖y_N − r_N‖²_{W_N}`
/// (docs/solver.md's cost scaling), written out here rather than taken from the solver.
pub(crate) fn shooting_cost(core: &UnicycleCore, us: &[SVector<f64, NU>]) -> f64 {
    let xs = rollout(core, us);
    let p = [core.ocp.p[0][0]];
    let mut j = 0.0;
    for k in 0..us.len() {
        let y =
            <Unicycle as LeastSquares<NX, NU, NP, 6, 4>>::output(&xs[k].into(), &us[k].into(), &p);
        let r = SVector::<f64, 6>::from(y) - core.ocp.y_ref[k];
        j += 0.5 * core.dt * r.dot(&(core.ocp.w[k] * r));
    }
    let r = xs[us.len()] - core.ocp.y_ref_n;
    j + 0.5 * r.dot(&(core.ocp.w_n * r))
}

/// The Hessian of a QP on the null space of its linearised dynamics with `Δx_0 = 0`, as a dense
/// matrix in the controls: `Zᵀ H Z` with `Z` the dense map from the controls to all variables.
pub(crate) fn reduced_hessian(qp: &OcpQp<NX, NU>) -> DMatrix<f64> {
    let n = qp.stages.len();
    let nz = n * (NX + NU) + NX;
    let mut h = DMatrix::<f64>::zeros(nz, nz);
    for (k, st) in qp.stages.iter().enumerate() {
        let o = k * (NX + NU);
        h.view_mut((o, o), (NX, NX)).copy_from(&st.q);
        h.view_mut((o + NX, o), (NU, NX)).copy_from(&st.s);
        h.view_mut((o, o + NX), (NX, NU))
            .copy_from(&st.s.transpose());
        h.view_mut((o + NX, o + NX), (NU, NU)).copy_from(&st.r);
    }
    h.view_mut((n * (NX + NU), n * (NX + NU)), (NX, NX))
        .copy_from(&qp.terminal.q);
    let mut z = DMatrix::<f64>::zeros(nz, n * NU);
    for j in 0..n * NU {
        let mut dx = SVector::<f64, NX>::zeros();
        for (k, st) in qp.stages.iter().enumerate() {
            let mut du = SVector::<f64, NU>::zeros();
            if j / NU == k {
                du[j % NU] = 1.0;
            }
            let o = k * (NX + NU);
            z.view_mut((o, j), (NX, 1)).copy_from(&dx);
            z.view_mut((o + NX, j), (NU, 1)).copy_from(&du);
            dx = st.a * dx + st.b * du;
        }
        z.view_mut((n * (NX + NU), j), (NX, 1)).copy_from(&dx);
    }
    z.transpose() * h * z
}

/// The smallest eigenvalue of a symmetric matrix (symmetrised first).
pub(crate) fn min_eigenvalue(m: &DMatrix<f64>) -> f64 {
    let sym = (m + m.transpose()) * 0.5;
    sym.symmetric_eigen().eigenvalues.min()
}

/// The dense stage Hessians of `qp` stacked, to compare two builds.
pub(crate) fn stage_hessians(qp: &OcpQp<NX, NU>) -> Vec<f64> {
    let mut v = Vec::new();
    for st in &qp.stages {
        v.extend_from_slice(st.q.as_slice());
        v.extend_from_slice(st.s.as_slice());
        v.extend_from_slice(st.r.as_slice());
    }
    v.extend_from_slice(qp.terminal.q.as_slice());
    v
}

/// Multipliers of the dynamics large enough for the exact Hessian to be indefinite on the
/// controls: the core built with them has a negative reduced eigenvalue (the tests check).
pub(crate) fn indefinite_multipliers(core: &mut UnicycleCore) {
    for (k, pi) in core.mult.pi.iter_mut().enumerate() {
        let s = if k % 2 == 0 { 1.0 } else { -1.0 };
        *pi = SVector::<f64, NX>::new(40.0 * s, -40.0 * s, 60.0, -80.0 * s);
    }
    core.build(Hessian::Exact);
}
