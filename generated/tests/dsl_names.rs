//! Names of states, controls and parameter slots in any case (Fossen's `X`, `N`, `Xu`, …) give no
//! warning from the expansion: this crate denies every warning.
#![deny(warnings)]

/// Surge and yaw of a vessel, named as in Fossen.
#[oc::model]
pub mod fossen {
    use oc::Scalar;

    /// Surge position, surge speed and yaw rate.
    #[states]
    pub struct State<S> {
        /// Surge position (m).
        pub X: S,
        /// Surge speed (m/s).
        pub U: S,
        /// Yaw rate (rad/s).
        pub R: S,
    }

    /// Surge force and yaw moment.
    #[controls]
    pub struct Control<S> {
        /// Surge force (N).
        #[bounds(-10.0, 10.0)]
        pub Xf: S,
        /// Yaw moment (N m).
        pub N: S,
    }

    /// Damping and an environmental force.
    #[params]
    pub struct Params<S> {
        /// Linear surge damping (N s/m).
        #[default(-2.0)]
        pub Xu: S,
        /// Linear yaw damping (N m s).
        #[default(-1.0)]
        pub Nr: S,
        /// Environmental surge force (N).
        #[default(0.5)]
        pub Xenv: S,
    }

    /// Unit mass and inertia.
    pub fn dynamics<S: Scalar>(x: &State<S>, u: &Control<S>, p: &Params<S>) -> State<S> {
        State {
            X: x.U,
            U: p.Xu * x.U + u.Xf + p.Xenv,
            R: p.Nr * x.R + u.N,
        }
    }
}

#[test]
fn names_in_any_case_round_trip() {
    use fossen::{Control, Model, Params, State};
    let x = State::from_array([1.0, 2.0, 3.0]);
    assert_eq!((x.X, x.U, x.R), (1.0, 2.0, 3.0));
    assert_eq!(x.to_array(), [1.0, 2.0, 3.0]);
    assert_eq!(State::<f64>::NAMES, ["X", "U", "R"]);
    assert_eq!(Params::DEFAULTS.Xenv, 0.5);
    let u = Control { Xf: 0.0, N: 1.0 };
    let lin = Model::linearise(&x, &u, &Params::DEFAULTS, 0.1);
    assert!(lin.b[(2, 1)] > 0.0, "the yaw moment turns");
}
