/// A cart-pole (inverted pendulum on a cart), the second model: other dimensions (4 states,
/// 1 control, 3 parameter slots), an explicit output for the cost and RK4 substeps, so the macro is
/// shown not to be written around the BlueROV2.
///
/// `theta = 0` is the pole upright; positions in m, angles in rad, force in N. Equations as in
/// acados' pendulum-on-cart example (point mass at the tip of a massless rod of length `l`).
#[oc::model(substeps = 2)]
pub mod cart_pole {
    use oc::Scalar;

    /// Gravity (m/s²).
    pub const G: f64 = 9.81;

    /// Cart position and pole angle with their rates.
    #[states]
    pub struct State<S> {
        /// Cart position (m).
        pub pos: S,
        /// Pole angle from upright (rad).
        #[angle]
        pub theta: S,
        /// Cart velocity (m/s).
        pub vel: S,
        /// Pole angular rate (rad/s).
        pub omega: S,
    }

    /// Horizontal force on the cart.
    #[controls]
    pub struct Control<S> {
        /// Force (N).
        #[bounds(-80.0, 80.0)]
        pub force: S,
    }

    /// Masses and pole length.
    #[params]
    pub struct Params<S> {
        /// Cart mass (kg).
        #[default(1.0)]
        pub m_cart: S,
        /// Pole tip mass (kg).
        #[default(0.1)]
        pub m_pole: S,
        /// Pole length (m).
        #[default(0.8)]
        pub length: S,
    }

    /// The least-squares output: the state and the force.
    #[output]
    pub struct Output<S> {
        /// Cart position (m).
        pub pos: S,
        /// Pole angle (rad).
        pub theta: S,
        /// Cart velocity (m/s).
        pub vel: S,
        /// Pole angular rate (rad/s).
        pub omega: S,
        /// Force (N).
        pub force: S,
    }

    /// Equations of motion of the cart-pole.
    pub fn dynamics<S: Scalar>(x: &State<S>, u: &Control<S>, p: &Params<S>) -> State<S> {
        let (s, c) = x.theta.sin_cos();
        let (mc, mp, l) = (p.m_cart, p.m_pole, p.length);
        let denominator = mc + mp - mp * c * c;
        let w2 = x.omega.powi(2);
        let vel_dot = (-(mp * l * s * w2) + mp * c * s * G + u.force) / denominator;
        let omega_dot =
            (-(mp * l * c * s * w2) + u.force * c + (mc + mp) * s * G) / (l * denominator);
        State {
            pos: x.vel,
            theta: x.omega,
            vel: vel_dot,
            omega: omega_dot,
        }
    }

    /// `y = [x; F]`.
    pub fn output<S: Scalar>(x: &State<S>, u: &Control<S>, _p: &Params<S>) -> Output<S> {
        Output {
            pos: x.pos,
            theta: x.theta,
            vel: x.vel,
            omega: x.omega,
            force: u.force,
        }
    }

    /// `y_N = x`.
    pub fn terminal_output<S: Scalar>(x: &State<S>, _p: &Params<S>) -> State<S> {
        *x
    }
}
