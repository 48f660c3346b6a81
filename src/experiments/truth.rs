//! The plant's truth written in the controller model's parameter slots: what the oracle MPC is
//! given and what the identification is scored against.
//!
//! The controller model (`models/bluerov2.rs`) and the plant (`models/bluerov2_plant.rs`) share
//! their form per DOF: `(m − X_u̇) u̇ = τ + (X_u + X_u|u| |u|) u + … + X_ext`. Its mass, yaw inertia
//! and net buoyancy are fixed constants that differ from the plant's, so the *effective* truth of
//! a slot absorbs the difference:
//!
//! - added mass: `X_u̇,eff = m_ctrl − (m − X_u̇)_plant` (so that the inertia `m_ctrl − X_u̇,eff`
//!   is the plant's; the sway value is positive, 0.24 kg, because the plant has no sway added
//!   mass and is lighter than the controller's prior);
//! - damping: the plant's coefficients as they are;
//! - external force: the disturbance in the body frame, `Rᵀ F_NED`, plus the difference of the
//!   restoring force, `((W − B)_plant − (W − B)_ctrl) · [−sin θ, cos θ sin φ, cos θ cos φ]`.
//!
//! What no slot can express stays a mismatch for every controller, the oracle included: the
//! plant's added-mass Coriolis terms, its roll and pitch dynamics (the controller model has its
//! own, with the prior's small restoring moment), the thrusters' lag and their pitch moment.
//! Both models have the centre of gravity on the body's z axis and diagonal mass matrices, so at
//! level attitude with no roll or pitch rate the mapping is exact in every actuated DOF.

use nalgebra::SVector;
use oc_bluerov2::{bluerov2, bluerov2_plant as plant};
use oc_runtime::model::Dynamics;
use oc_runtime::sim::{ned_to_body, rotation};

/// Number of the controller model's slots.
pub const NP: usize = bluerov2::NP;

/// Net weight `W − B` of the controller model (N).
const WB_CONTROLLER: f64 = bluerov2::W - bluerov2::B;
/// Net weight `W − B` of the plant (N).
const WB_PLANT: f64 = plant::W - plant::B;

/// The hydrodynamic slots' truth (the external-force slots zero): `[X_u̇, X_u, X_u|u|, 0, Y_v̇,
/// …, N_r|r|, 0]` in the order of `bluerov2::Params`; the obstacle slots after them keep the
/// model's defaults (no obstacle: they describe the scene, not the vehicle).
pub fn hydrodynamics() -> SVector<f64, NP> {
    let m = bluerov2::M;
    let d = plant::D_LIN;
    let q = plant::D_QUAD;
    let mut p = SVector::<f64, NP>::from_column_slice(&bluerov2::Model::PARAM_DEFAULTS);
    p.fixed_rows_mut::<{ oc_bluerov2::IDENTIFIED_SLOTS }>(0)
        .copy_from_slice(&[
            m - (plant::M - plant::X_UDOT),
            d[0],
            q[0],
            0.0,
            m - (plant::M - plant::Y_VDOT),
            d[1],
            q[1],
            0.0,
            m - (plant::M - plant::Z_WDOT),
            d[2],
            q[2],
            0.0,
            bluerov2::IZ - (plant::IZ - plant::N_RDOT),
            d[5],
            q[5],
            0.0,
        ]);
    p
}

/// The external-force slots' truth `[X_ext, Y_ext, Z_ext, N_ext]` at the state `x` under the
/// inertial force `force_ned`.
pub fn external(x: &[f64; 12], force_ned: &[f64; 3]) -> [f64; 4] {
    let r = rotation(x[3], x[4], x[5]);
    let f = ned_to_body(&r, force_ned);
    let dwb = WB_PLANT - WB_CONTROLLER;
    let (sphi, cphi) = x[3].sin_cos();
    let (sth, cth) = x[4].sin_cos();
    [
        f[0] - dwb * sth,
        f[1] + dwb * cth * sphi,
        f[2] + dwb * cth * cphi,
        0.0,
    ]
}

/// Every slot's truth at the state `x` under the inertial force `force_ned`.
pub fn slots(x: &[f64; 12], force_ned: &[f64; 3]) -> SVector<f64, NP> {
    slots_with_payload(x, force_ned, None)
}

/// [`slots`] of the plant carrying `payload` (if any): its inertia adds to the plant's, so the
/// effective added mass drops by it (`m_ctrl − (m − X_u̇ + M_Δ)_plant`), and its quadratic
/// damping adds to the plant's.
pub fn slots_with_payload(
    x: &[f64; 12],
    force_ned: &[f64; 3],
    payload: Option<&oc_bluerov2::Payload>,
) -> SVector<f64, NP> {
    let mut p = hydrodynamics();
    if let Some(pl) = payload {
        // Controller DOF surge, sway, heave, yaw are the plant's 0, 1, 2, 5.
        for (g, dof) in [0, 1, 2, 5].into_iter().enumerate() {
            p[4 * g] -= pl.inertia[dof];
            p[4 * g + 2] += pl.quadratic_damping[dof];
        }
    }
    let ext = external(x, force_ned);
    for (g, e) in ext.iter().enumerate() {
        p[4 * g + 3] = *e;
    }
    p
}
