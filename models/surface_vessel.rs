/// A 3-DOF surface vessel (horizontal plane), the third model: a coupled sway–yaw mass matrix,
/// Coriolis and centripetal terms, and linear plus quadratic (and in surge cubic) damping, so the
/// solvers are tried on a vehicle with couplings the BlueROV2 model does not have.
///
/// Fossen's manoeuvring model (Fossen 2011, *Handbook of Marine Craft Hydrodynamics and Motion
/// Control*, ch. 6–7): `eta_dot = R(psi) nu`, `M nu_dot + C(nu) nu + D(nu) nu = tau + tau_ext`,
/// with the coefficients of CyberShip II, a 1:70 model of a supply ship (Skjetne, Smogeli and
/// Fossen 2004, "A nonlinear ship manoeuvering model: identification and adaptive control with
/// experiments for a model ship", *Modeling, Identification and Control* 25(1)); the values are
/// the commonly quoted table of that paper.
///
/// States `[n, e, psi, u, v, r]`: North and East position (m), heading (rad), body-fixed surge and
/// sway velocity (m/s) and yaw rate (rad/s), in NED/FRD as the BlueROV2. Controls: the body force
/// and moment `[fx, fy, mz]` (N, N, N m). Coefficients follow Fossen's sign convention (added mass
/// and damping coefficients negative). The parameter slots are, per DOF, added mass, linear
/// damping, quadratic damping and an external force/moment in the body frame, as the BlueROV2's.
#[oc::model]
pub mod surface_vessel {
    use oc::Scalar;

    /// Mass (kg).
    pub const M: f64 = 23.8;
    /// Moment of inertia about z (kg m²).
    pub const IZ: f64 = 1.76;
    /// Longitudinal position of the centre of gravity ahead of the body origin (m).
    pub const XG: f64 = 0.046;
    /// Sway added mass due to yaw acceleration `Y_rdot` (kg m).
    pub const Y_RDOT: f64 = 0.0;
    /// Yaw added mass due to sway acceleration `N_vdot` (kg m).
    pub const N_VDOT: f64 = 0.0;
    /// Cubic surge damping `X_uuu` (N s³/m³).
    pub const X_UUU: f64 = -5.86643;
    /// Sway damping due to yaw rate `Y_r` (N s).
    pub const Y_R: f64 = 0.1079;
    /// Sway damping `Y_|r|v` (N s²/m).
    pub const Y_RV: f64 = -0.805;
    /// Sway damping `Y_|v|r` (N s²/m).
    pub const Y_VR: f64 = -0.845;
    /// Sway damping `Y_|r|r` (N s²).
    pub const Y_RR: f64 = -3.45;
    /// Yaw damping due to sway `N_v` (N s).
    pub const N_V: f64 = 0.0313;
    /// Yaw damping `N_|v|v` (N s²/m).
    pub const N_VV: f64 = 3.95645;
    /// Yaw damping `N_|r|v` (N s²).
    pub const N_RV: f64 = 0.13;
    /// Yaw damping `N_|v|r` (N s²).
    pub const N_VR: f64 = 0.08;

    /// Pose in the horizontal plane (NED) and body velocity (FRD).
    #[states]
    pub struct State<S> {
        /// North (m).
        pub n: S,
        /// East (m).
        pub e: S,
        /// Heading (rad).
        #[angle]
        pub psi: S,
        /// Surge velocity (m/s).
        pub u: S,
        /// Sway velocity (m/s).
        pub v: S,
        /// Yaw rate (rad/s).
        pub r: S,
    }

    /// Body force and moment; the bounds are the OCP's default box constraints.
    #[controls]
    pub struct Control<S> {
        /// Surge force X (N).
        #[bounds(-2.0, 2.0)]
        pub fx: S,
        /// Sway force Y (N).
        #[bounds(-2.0, 2.0)]
        pub fy: S,
        /// Yaw moment N (N m).
        #[bounds(-1.5, 1.5)]
        pub mz: S,
    }

    /// Per DOF: added mass, linear damping, quadratic damping, external force/moment.
    #[params]
    pub struct Params<S> {
        /// Surge added mass X_udot (kg).
        #[default(-2.0)]
        pub x_udot: S,
        /// Surge linear damping X_u (N s/m).
        #[default(-0.72253)]
        pub x_u: S,
        /// Surge quadratic damping X_|u|u (N s²/m²).
        #[default(-1.32742)]
        pub x_uu: S,
        /// Surge external force in the body frame (N).
        #[default(0.0)]
        pub x_ext: S,
        /// Sway added mass Y_vdot (kg).
        #[default(-10.0)]
        pub y_vdot: S,
        /// Sway linear damping Y_v (N s/m).
        #[default(-0.88965)]
        pub y_v: S,
        /// Sway quadratic damping Y_|v|v (N s²/m²).
        #[default(-36.47287)]
        pub y_vv: S,
        /// Sway external force in the body frame (N).
        #[default(0.0)]
        pub y_ext: S,
        /// Yaw added inertia N_rdot (kg m²).
        #[default(-1.0)]
        pub n_rdot: S,
        /// Yaw linear damping N_r (N m s).
        #[default(-1.9)]
        pub n_r: S,
        /// Yaw quadratic damping N_|r|r (N m s²).
        #[default(-0.75)]
        pub n_rr: S,
        /// External yaw moment (N m).
        #[default(0.0)]
        pub n_ext: S,
    }

    /// `eta_dot = R(psi) nu` and `nu_dot = M⁻¹ (tau + tau_ext − C(nu) nu − D(nu) nu)`, with the
    /// sway–yaw block of `M` inverted in closed form.
    pub fn dynamics<S: Scalar>(x: &State<S>, u: &Control<S>, p: &Params<S>) -> State<S> {
        let (spsi, cpsi) = x.psi.sin_cos();
        let (uu, vv, rr) = (x.u, x.v, x.r);
        let (au, av, ar) = (uu.abs(), vv.abs(), rr.abs());

        // Rigid-body and added mass.
        let m11 = -p.x_udot + M;
        let m22 = -p.y_vdot + M;
        let m23 = S::from(M * XG - Y_RDOT);
        let m32 = S::from(M * XG - N_VDOT);
        let m33 = -p.n_rdot + IZ;

        // Coriolis and centripetal terms C = C_RB + C_A (Skjetne et al. 2004, eq. 6).
        let c13 = -(rr * XG + vv) * M + p.y_vdot * vv + rr * ((N_VDOT + Y_RDOT) * 0.5);
        let c23 = uu * M - p.x_udot * uu;

        // Damping D(nu) = D_L + D_NL(nu), every entry positive for a damped vessel.
        let d11 = -p.x_u - p.x_uu * au - uu * uu * X_UUU;
        let d22 = -p.y_v - p.y_vv * av - ar * Y_RV;
        let d23 = -(av * Y_VR) - ar * Y_RR - Y_R;
        let d32 = -(av * N_VV) - ar * N_RV - N_V;
        let d33 = -p.n_r - av * N_VR - p.n_rr * ar;

        // Right-hand side tau + tau_ext − C nu − D nu.
        let f1 = u.fx + p.x_ext - c13 * rr - d11 * uu;
        let f2 = u.fy + p.y_ext - c23 * rr - d22 * vv - d23 * rr;
        let f3 = u.mz + p.n_ext + c13 * uu + c23 * vv - d32 * vv - d33 * rr;

        let det = m22 * m33 - m23 * m32;
        State {
            n: cpsi * uu - spsi * vv,
            e: spsi * uu + cpsi * vv,
            psi: rr,
            u: f1 / m11,
            v: (m33 * f2 - m23 * f3) / det,
            r: (m22 * f3 - m32 * f2) / det,
        }
    }
}
