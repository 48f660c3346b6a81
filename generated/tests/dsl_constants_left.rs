//! A module's `f64` constant on the left of a model variable (`G * x`, `L - x`, `K / x`) and
//! `max` / `min` of two scalars work in the model's functions, and the derivatives follow the
//! code as written.
#![deny(warnings)]

/// A pendulum-like toy with every form.
#[oc::model]
pub mod constants {
    use oc::Scalar;

    /// Gravity (m/s²).
    pub const G: f64 = 9.81;
    /// A length (m).
    pub const L: f64 = 2.0;
    /// A gain.
    pub const K: f64 = 0.5;

    /// Two states.
    #[states]
    pub struct State<S> {
        /// Angle (rad).
        pub a: S,
        /// Rate (rad/s).
        pub b: S,
    }

    /// A torque.
    #[controls]
    pub struct Control<S> {
        /// Torque (N m).
        pub w: S,
    }

    /// A slot.
    #[params]
    pub struct Params<S> {
        /// Damping.
        #[default(0.1)]
        pub d: S,
    }

    /// Constants on the left, and a saturation written with `max` and `min`.
    pub fn dynamics<S: Scalar>(x: &State<S>, u: &Control<S>, p: &Params<S>) -> State<S> {
        let limited = u.w.max(S::from(-1.0)).min(S::from(1.0));
        State {
            a: x.b,
            b: G * x.a.sin() / (L - x.a * 0.0) + K / (S::from(1.0) + x.b * x.b) + limited
                - p.d * x.b,
        }
    }
}

#[test]
fn constants_on_the_left_and_max_min_evaluate_as_written() {
    use constants::{Control, Model, Params, State};
    use oc::model::Dynamics;
    let (x, p) = ([0.3, -0.4], [0.1]);
    for (w, limited) in [(0.4, 0.4), (3.0, 1.0), (-2.5, -1.0)] {
        let f = Model::rhs(&x, &[w], &p);
        let expected = 9.81 * 0.3_f64.sin() / 2.0 + 0.5 / (1.0 + 0.16) + limited - 0.1 * -0.4;
        assert!(
            (f[1] - expected).abs() < 1e-15,
            "{w}: {} vs {expected}",
            f[1]
        );
        // ∂b_dot/∂w by the dual numbers: 1 inside the saturation, 0 outside.
        let lin = Model::linearise(
            &State::from_array(x),
            &Control::from_array([w]),
            &Params::from_array(p),
            1e-6,
        );
        let inside = if w.abs() < 1.0 { 1.0 } else { 0.0 };
        assert!(
            (lin.b[(1, 0)] / 1e-6 - inside).abs() < 1e-3,
            "{w}: {}",
            lin.b[(1, 0)]
        );
    }
}
