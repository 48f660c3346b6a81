/// The BlueROV2 controller model of the paper (Fossen, eqs. 2–9), in NED/FRD.
///
/// States `[x, y, z, phi, theta, psi, u, v, w, p, q, r]`: NED position (m), Z-Y-X Euler angles
/// (rad), body-fixed linear (m/s) and angular (rad/s) velocities. Controls: the body wrench
/// `[fx, fy, fz, mz]` (N, N, N, N m) of the four actuated DOF surge, sway, heave and yaw (the
/// paper's X, Y, Z, N). Hydrodynamic coefficients follow Fossen's sign convention: added mass and
/// damping coefficients are negative (`Xud = -5.5` adds 5.5 kg of inertia; `Xu = -4.03` damps).
/// The first 16 parameter slots are, per actuated DOF, added mass, linear damping, quadratic
/// damping and an external force; the identifier of the adaptive MPC writes its estimates into
/// them. Six more place two vertical cylinders (obstacles) for the path constraints
/// `clearance_1`, `clearance_2`: the horizontal distance from the vehicle's origin to each
/// cylinder's surface (m). They are off (unbounded) by default; `oc sim obstacles` and
/// `oc_bluerov2::constraints::obstacle_clearance` bound them below.
/// Defaults: Wu (2018), BlueROV2. Roll and pitch are passive; their coefficients are constants.
#[oc::model]
pub mod bluerov2 {
    use oc::Scalar;

    /// Mass (kg).
    pub const M: f64 = 11.5;
    /// Weight (N).
    pub const W: f64 = 112.8;
    /// Buoyancy (N).
    pub const B: f64 = 114.8;
    /// Moment of inertia about x (kg m²).
    pub const IX: f64 = 0.16;
    /// Moment of inertia about y (kg m²).
    pub const IY: f64 = 0.16;
    /// Moment of inertia about z (kg m²).
    pub const IZ: f64 = 0.16;
    /// Vertical distance of the centre of gravity below the body origin (m).
    pub const ZG: f64 = 0.02;
    /// Roll added mass `K_pdot` (kg m²).
    pub const K_PDOT: f64 = -0.12;
    /// Pitch added mass `M_qdot` (kg m²).
    pub const M_QDOT: f64 = -0.12;
    /// Roll linear damping `K_p` (N m s).
    pub const K_P: f64 = -0.07;
    /// Pitch linear damping `M_q` (N m s).
    pub const M_Q: f64 = -0.07;
    /// Roll quadratic damping `K_p|p|` (N m s²).
    pub const K_PP: f64 = -1.55;
    /// Pitch quadratic damping `M_q|q|` (N m s²).
    pub const M_QQ: f64 = -1.55;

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

    /// Body wrench of the actuated DOF; the bounds are the OCP's default box constraints.
    #[controls]
    pub struct Control<S> {
        /// Surge force X (N).
        #[bounds(-40.0, 40.0)]
        pub fx: S,
        /// Sway force Y (N).
        #[bounds(-40.0, 40.0)]
        pub fy: S,
        /// Heave force Z (N).
        #[bounds(-40.0, 40.0)]
        pub fz: S,
        /// Yaw moment N (N m).
        #[bounds(-10.0, 10.0)]
        pub mz: S,
    }

    /// Per actuated DOF: added mass, linear damping, quadratic damping, external force/moment.
    #[params]
    pub struct Params<S> {
        /// Surge added mass X_udot (kg).
        #[default(-5.5)]
        pub x_udot: S,
        /// Surge linear damping X_u (N s/m).
        #[default(-4.03)]
        pub x_u: S,
        /// Surge quadratic damping X_u|u| (N s²/m²).
        #[default(-18.18)]
        pub x_uu: S,
        /// Surge external force X_ext in the body frame (N).
        #[default(0.0)]
        pub x_ext: S,
        /// Sway added mass Y_vdot (kg).
        #[default(-12.7)]
        pub y_vdot: S,
        /// Sway linear damping Y_v (N s/m).
        #[default(-6.22)]
        pub y_v: S,
        /// Sway quadratic damping Y_v|v| (N s²/m²).
        #[default(-21.66)]
        pub y_vv: S,
        /// Sway external force Y_ext in the body frame (N).
        #[default(0.0)]
        pub y_ext: S,
        /// Heave added mass Z_wdot (kg).
        #[default(-14.57)]
        pub z_wdot: S,
        /// Heave linear damping Z_w (N s/m).
        #[default(-5.18)]
        pub z_w: S,
        /// Heave quadratic damping Z_w|w| (N s²/m²).
        #[default(-36.99)]
        pub z_ww: S,
        /// Heave external force Z_ext in the body frame (N).
        #[default(0.0)]
        pub z_ext: S,
        /// Yaw added inertia N_rdot (kg m²).
        #[default(-0.12)]
        pub n_rdot: S,
        /// Yaw linear damping N_r (N m s).
        #[default(-0.07)]
        pub n_r: S,
        /// Yaw quadratic damping N_r|r| (N m s²).
        #[default(-1.55)]
        pub n_rr: S,
        /// Yaw external moment N_ext (N m).
        #[default(0.0)]
        pub n_ext: S,
        /// North of the first cylinder's axis (m).
        #[default(0.0)]
        pub obstacle_1_x: S,
        /// East of the first cylinder's axis (m).
        #[default(0.0)]
        pub obstacle_1_y: S,
        /// Radius of the first cylinder, with the vehicle's own and any margin (m).
        #[default(0.0)]
        pub obstacle_1_r: S,
        /// North of the second cylinder's axis (m).
        #[default(0.0)]
        pub obstacle_2_x: S,
        /// East of the second cylinder's axis (m).
        #[default(0.0)]
        pub obstacle_2_y: S,
        /// Radius of the second cylinder, with the vehicle's own and any margin (m).
        #[default(0.0)]
        pub obstacle_2_r: S,
    }

    /// Clearance from the two cylinders of the parameter slots. Unbounded by default (not
    /// imposed); soft when bounded, with weights that exceed the multipliers of the figure-eight
    /// under the 10 N disturbance (so that a feasible clearance is kept exactly).
    #[path_constraints]
    pub struct Clearance<S> {
        /// Distance from the first cylinder's surface in the horizontal plane (m).
        #[bounds(-inf, inf)]
        #[soft(l1 = 1000.0, l2 = 10000.0)]
        pub clearance_1: S,
        /// Distance from the second cylinder's surface in the horizontal plane (m).
        #[bounds(-inf, inf)]
        #[soft(l1 = 1000.0, l2 = 10000.0)]
        pub clearance_2: S,
    }

    /// `‖(x, y) − c_i‖ − r_i` for each cylinder (with `1e-9 m²` under the root, so that its
    /// derivative stays finite on an axis).
    pub fn path_constraints<S: Scalar>(x: &State<S>, _u: &Control<S>, p: &Params<S>) -> Clearance<S> {
        let distance = |cx: S, cy: S, r: S| {
            let (dx, dy) = (x.x - cx, x.y - cy);
            (dx * dx + dy * dy + 1e-9).sqrt() - r
        };
        Clearance {
            clearance_1: distance(p.obstacle_1_x, p.obstacle_1_y, p.obstacle_1_r),
            clearance_2: distance(p.obstacle_2_x, p.obstacle_2_y, p.obstacle_2_r),
        }
    }

    /// `eta_dot = J(eta) nu` (R_zyx, T(phi, theta)) and the force balances of eqs. 2–7.
    pub fn dynamics<S: Scalar>(x: &State<S>, u: &Control<S>, p: &Params<S>) -> State<S> {
        // One `sin_cos` per angle (a dual `sin` or `cos` alone evaluates both).
        let (sphi, cphi) = x.phi.sin_cos();
        let (sth, cth) = x.theta.sin_cos();
        let (spsi, cpsi) = x.psi.sin_cos();
        let tth = sth / cth;
        let (uu, vv, ww) = (x.u, x.v, x.w);
        let (pp, qq, rr) = (x.p, x.q, x.r);
        let m = M;
        let wb = W - B;

        // Linear velocity in NED: R_zyx(phi, theta, psi) nu_1.
        let x_dot = cpsi * cth * uu + (cpsi * sth * sphi - spsi * cphi) * vv
            + (cpsi * sth * cphi + spsi * sphi) * ww;
        let y_dot = spsi * cth * uu + (spsi * sth * sphi + cpsi * cphi) * vv
            + (spsi * sth * cphi - cpsi * sphi) * ww;
        let z_dot = -sth * uu + cth * sphi * vv + cth * cphi * ww;
        // Euler-angle rates: T(phi, theta) nu_2.
        let phi_dot = pp + sphi * tth * qq + cphi * tth * rr;
        let theta_dot = cphi * qq - sphi * rr;
        let psi_dot = (sphi * qq + cphi * rr) / cth;

        // Force balances (eqs. 2–7 with the applied wrench on the right-hand side).
        let u_dot = (u.fx + rr * vv * m - qq * ww * m + (p.x_u + p.x_uu * uu.abs()) * uu
            - sth * wb
            + p.x_ext)
            / (-p.x_udot + m);
        let v_dot = (u.fy - rr * uu * m + pp * ww * m + (p.y_v + p.y_vv * vv.abs()) * vv
            + cth * sphi * wb
            + p.y_ext)
            / (-p.y_vdot + m);
        let w_dot = (u.fz + qq * uu * m - pp * vv * m + (p.z_w + p.z_ww * ww.abs()) * ww
            + cth * cphi * wb
            + p.z_ext)
            / (-p.z_wdot + m);
        let p_dot = (-(qq * rr) * (IZ - IY) + (pp.abs() * K_PP + K_P) * pp
            - cth * sphi * (ZG * W))
            / (IX - K_PDOT);
        let q_dot =
            (-(pp * rr) * (IX - IZ) + (qq.abs() * M_QQ + M_Q) * qq - sth * (ZG * W)) / (IY - M_QDOT);
        let r_dot = (u.mz - (pp * qq) * (IY - IX) + (p.n_r + p.n_rr * rr.abs()) * rr + p.n_ext)
            / (-p.n_rdot + IZ);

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
