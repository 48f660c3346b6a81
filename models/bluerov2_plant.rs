/// The simulated BlueROV2 ("truth" plant of `oc sim`): the full 6-DOF Fossen model of the standard
/// (six-thruster) vehicle as simulated in the paper's Gazebo setup (uuv_simulator BlueROV2
/// description), deliberately richer than the controller model `bluerov2`:
///
/// ```text
/// M ν̇ + C_RB(ν) ν + C_A(ν_r) ν_r + D(ν_r) ν_r + g(η) = τ + τ_ext,      η̇ = J(η) ν
/// ```
///
/// - `M = M_RB + M_A`, both diagonal: the centre of gravity is the body origin (`r_g = 0`, as in
///   the description), so `M_RB = diag(m, m, m, I_x, I_y, I_z)` has no `m z_g` couplings, and
///   `ν̇ = M⁻¹ f` is a division per DOF.
/// - `C_RB` and `C_A` are the Coriolis–centripetal matrices of Fossen's Theorem 3.2 for `M_RB`
///   and `M_A`; `C_A` (with the Munk moments) and the damping act on the velocity relative to the
///   water `ν_r = ν − [ν_c; 0]` (irrotational current `ν_c` given in the body frame).
/// - `D(ν_r) = −diag(X_u, …, N_r) − diag(X_u|u|, …, N_r|r|) |ν_r|`, linear and quadratic.
/// - `g(η)` (Fossen 2011, eq. 4.6) from the weight `W = m g` at the origin and the buoyancy
///   `B = ρ V g` at `r_b = [0, 0, −Z_B]` (FRD: `Z_B` above the origin):
///   `g = [(W − B) sθ, −(W − B) cθ sφ, −(W − B) cθ cφ, Z_B B cθ sφ, Z_B B sθ, 0]`. The restoring
///   stiffness of roll and pitch is `RESTORING_STIFFNESS = Z_B B` = 43.2 N m/rad.
///
/// States `[x, y, z, phi, theta, psi, u, v, w, p, q, r]` as in `bluerov2` (NED position, Z-Y-X
/// Euler angles, FRD body velocities). Controls: the full body wrench `[X, Y, Z, K, M, N]` (named
/// `fx, fy, fz, mx, my, mz`), unbounded (the thrusters limit it). Parameter slots: an external
/// body-frame wrench (disturbances enter here) and the body-frame current velocity, all zero by
/// default.
///
/// Truth values (uuv_simulator's BlueROV2 description, as used by the paper's Gazebo setup):
/// m = 11.26 kg, inertia about the centre of gravity (= origin) I_x, I_y, I_z = 0.30, 0.63,
/// 0.58 kg m², ρ = 1028 kg/m³, V = 0.011054 m³, g = 9.81 m/s² (B = 111.48 N, W = 110.46 N: the
/// vehicle is 1.015 N buoyant), centre of buoyancy 0.3872 m above the origin. Coefficients in
/// Fossen's convention (negative numbers; conventions.md). FLU → FRD: the description is in FLU;
/// the transformation `T = diag(1, −1, −1, 1, −1, −1)` leaves every diagonal matrix (added mass,
/// damping, inertia) unchanged (`T D T = D`), so the diagonal coefficients carry over as they
/// are; what changes sign is the z axis: the centre of buoyancy at `z = +0.3872` m in FLU is
/// `z = −0.3872` m in FRD, and the thruster allocation is given in FRD
/// (`oc_runtime::sim::thrusters`).
#[oc::model]
pub mod bluerov2_plant {
    use oc::Scalar;

    /// Mass (kg).
    pub const M: f64 = 11.26;
    /// Gravitational acceleration (m/s²).
    pub const G: f64 = 9.81;
    /// Density of the water (kg/m³).
    pub const RHO: f64 = 1028.0;
    /// Displaced volume (m³).
    pub const VOLUME: f64 = 0.011054;
    /// Weight `m g` (N): 110.46.
    pub const W: f64 = M * G;
    /// Buoyancy `ρ V g` (N): 111.48, so the vehicle is 1.015 N buoyant.
    pub const B: f64 = RHO * VOLUME * G;
    /// Height of the centre of buoyancy above the body origin (= centre of gravity) (m); in FRD
    /// the centre of buoyancy is `r_b = [0, 0, −Z_B]`.
    pub const Z_B: f64 = 0.3872;
    /// Roll and pitch restoring stiffness `Z_B B` (N m/rad): the moment `−Z_B B sin θ` about the
    /// centre of gravity.
    pub const RESTORING_STIFFNESS: f64 = Z_B * B;
    /// Roll inertia about the body origin = centre of gravity (kg m²).
    pub const IX: f64 = 0.30;
    /// Pitch inertia (kg m²).
    pub const IY: f64 = 0.63;
    /// Yaw inertia (kg m²).
    pub const IZ: f64 = 0.58;

    /// Surge added mass `X_udot` (kg).
    pub const X_UDOT: f64 = -1.7182;
    /// Sway added mass `Y_vdot` (kg).
    pub const Y_VDOT: f64 = 0.0;
    /// Heave added mass `Z_wdot` (kg).
    pub const Z_WDOT: f64 = -5.468;
    /// Roll added inertia `K_pdot` (kg m²).
    pub const K_PDOT: f64 = 0.0;
    /// Pitch added inertia `M_qdot` (kg m²).
    pub const M_QDOT: f64 = -1.2481;
    /// Yaw added inertia `N_rdot` (kg m²).
    pub const N_RDOT: f64 = -0.4006;

    /// Linear damping `X_u, Y_v, Z_w, K_p, M_q, N_r` (N s/m, N m s).
    pub const D_LIN: [f64; 6] = [-11.7391, -20.0, -31.8678, -25.0, -44.9085, -5.0];
    /// Quadratic damping `X_u|u|, …, N_r|r|` (N s²/m², N m s²).
    pub const D_QUAD: [f64; 6] = [-18.18, -21.66, -36.99, -1.55, -1.55, -1.55];

    /// Diagonal of `M` (kg, kg m²): `M_RB + M_A`.
    pub const M_DIAG: [f64; 6] = [
        M - X_UDOT,
        M - Y_VDOT,
        M - Z_WDOT,
        IX - K_PDOT,
        IY - M_QDOT,
        IZ - N_RDOT,
    ];

    /// Pose `eta` in NED and body velocity `nu` in FRD.
    #[states]
    pub struct State<S> {
        /// North (m).
        pub x: S,
        /// East (m).
        pub y: S,
        /// Down (m).
        pub z: S,
        /// Roll (rad).
        #[angle]
        pub phi: S,
        /// Pitch (rad).
        #[angle]
        pub theta: S,
        /// Yaw (rad).
        #[angle]
        pub psi: S,
        /// Surge velocity (m/s).
        pub u: S,
        /// Sway velocity (m/s).
        pub v: S,
        /// Heave velocity (m/s).
        pub w: S,
        /// Roll rate (rad/s).
        pub p: S,
        /// Pitch rate (rad/s).
        pub q: S,
        /// Yaw rate (rad/s).
        pub r: S,
    }

    /// The body wrench of the thrusters (the allocation matrix times the thrusts).
    #[controls]
    pub struct Control<S> {
        /// Surge force X (N).
        pub fx: S,
        /// Sway force Y (N).
        pub fy: S,
        /// Heave force Z (N).
        pub fz: S,
        /// Roll moment K (N m).
        pub mx: S,
        /// Pitch moment M (N m).
        pub my: S,
        /// Yaw moment N (N m).
        pub mz: S,
    }

    /// Environment: external body-frame wrench and body-frame current velocity.
    #[params]
    pub struct Params<S> {
        /// External surge force in the body frame (N).
        #[default(0.0)]
        pub x_ext: S,
        /// External sway force in the body frame (N).
        #[default(0.0)]
        pub y_ext: S,
        /// External heave force in the body frame (N).
        #[default(0.0)]
        pub z_ext: S,
        /// External roll moment (N m).
        #[default(0.0)]
        pub k_ext: S,
        /// External pitch moment (N m).
        #[default(0.0)]
        pub m_ext: S,
        /// External yaw moment (N m).
        #[default(0.0)]
        pub n_ext: S,
        /// Current velocity along body x (m/s).
        #[default(0.0)]
        pub u_c: S,
        /// Current velocity along body y (m/s).
        #[default(0.0)]
        pub v_c: S,
        /// Current velocity along body z (m/s).
        #[default(0.0)]
        pub w_c: S,
    }

    /// `a × b`.
    fn cross<S: Scalar>(a: [S; 3], b: [S; 3]) -> [S; 3] {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    }

    /// `η̇ = J(η) ν` and `ν̇ = M⁻¹ (τ + τ_ext − C_RB ν − C_A(ν_r) ν_r − D(ν_r) ν_r − g(η))`.
    pub fn dynamics<S: Scalar>(x: &State<S>, u: &Control<S>, p: &Params<S>) -> State<S> {
        // One `sin_cos` per angle (a dual `sin` or `cos` alone evaluates both).
        let (sphi, cphi) = x.phi.sin_cos();
        let (sth, cth) = x.theta.sin_cos();
        let (spsi, cpsi) = x.psi.sin_cos();
        let tth = sth / cth;
        let (uu, vv, ww) = (x.u, x.v, x.w);
        let (pp, qq, rr) = (x.p, x.q, x.r);

        // Kinematics: R_zyx(phi, theta, psi) nu_1 and T(phi, theta) nu_2.
        let x_dot = cpsi * cth * uu
            + (cpsi * sth * sphi - spsi * cphi) * vv
            + (cpsi * sth * cphi + spsi * sphi) * ww;
        let y_dot = spsi * cth * uu
            + (spsi * sth * sphi + cpsi * cphi) * vv
            + (spsi * sth * cphi - cpsi * sphi) * ww;
        let z_dot = -sth * uu + cth * sphi * vv + cth * cphi * ww;
        let phi_dot = pp + sphi * tth * qq + cphi * tth * rr;
        let theta_dot = cphi * qq - sphi * rr;
        let psi_dot = (sphi * qq + cphi * rr) / cth;

        let nu2 = [pp, qq, rr];
        // Rigid body, Theorem 3.2 with r_g = 0: a1 = m ν1, a2 = I_o ν2.
        let a1 = [uu * M, vv * M, ww * M];
        let a2 = [pp * IX, qq * IY, rr * IZ];
        let c_rb_f = cross(nu2, a1);
        let c_rb_m2 = cross(nu2, a2);

        // Added mass on the relative velocity: a1 = M_A11 ν_r1, a2 = M_A22 ν2.
        let nr = [uu - p.u_c, vv - p.v_c, ww - p.w_c];
        let b1 = [nr[0] * -X_UDOT, nr[1] * -Y_VDOT, nr[2] * -Z_WDOT];
        let b2 = [pp * -K_PDOT, qq * -M_QDOT, rr * -N_RDOT];
        let c_a_f = cross(nu2, b1);
        let c_a_m1 = cross(nr, b1);
        let c_a_m2 = cross(nu2, b2);

        // Damping on the relative velocity (negative coefficients: the force opposes motion).
        let vr = [nr[0], nr[1], nr[2], pp, qq, rr];
        let damp: [S; 6] = core::array::from_fn(|i| vr[i] * (vr[i].abs() * D_QUAD[i] + D_LIN[i]));

        // Restoring forces −g(η): weight at the origin, buoyancy at r_b = [0, 0, −Z_B].
        let wb = W - B;
        let g_rhs = [
            -sth * wb,
            cth * sphi * wb,
            cth * cphi * wb,
            -cth * sphi * RESTORING_STIFFNESS,
            -sth * RESTORING_STIFFNESS,
            S::from(0.0),
        ];

        let tau = [u.fx, u.fy, u.fz, u.mx, u.my, u.mz];
        let ext = [p.x_ext, p.y_ext, p.z_ext, p.k_ext, p.m_ext, p.n_ext];
        let cor = [
            c_rb_f[0] + c_a_f[0],
            c_rb_f[1] + c_a_f[1],
            c_rb_f[2] + c_a_f[2],
            c_rb_m2[0] + c_a_m1[0] + c_a_m2[0],
            c_rb_m2[1] + c_a_m1[1] + c_a_m2[1],
            c_rb_m2[2] + c_a_m1[2] + c_a_m2[2],
        ];
        // C ν enters as −S(a) b = b × a on the left-hand side, hence − on the right.
        let f: [S; 6] = core::array::from_fn(|i| tau[i] + ext[i] - cor[i] + damp[i] + g_rhs[i]);

        // ν̇ = M⁻¹ f, M diagonal.
        let [u_dot, v_dot, w_dot, p_dot, q_dot, r_dot]: [S; 6] =
            core::array::from_fn(|i| f[i] / M_DIAG[i]);

        State {
            x: x_dot,
            y: y_dot,
            z: z_dot,
            phi: phi_dot,
            theta: theta_dot,
            psi: psi_dot,
            u: u_dot,
            v: v_dot,
            w: w_dot,
            p: p_dot,
            q: q_dot,
            r: r_dot,
        }
    }
}
