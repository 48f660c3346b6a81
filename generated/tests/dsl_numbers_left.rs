//! Numbers on the left of a model variable (`2.0 * x`, `1.0 - x`, `0.5 / x`, `-3.0 + x`) work in
//! the model's functions, give the same values and derivatives as the scalar on the left, and leave
//! `f64` arithmetic and method arguments as they are.
#![deny(warnings)]

/// One state per form of a number on the left.
#[oc::model]
pub mod numbers {
    use oc::Scalar;

    /// A plain `f64` constant.
    pub const K: f64 = 4.0;

    /// One state per operator.
    #[states]
    pub struct State<S> {
        /// `2.0 * a`.
        pub a: S,
        /// `1.0 - b`.
        pub b: S,
        /// `0.5 / c`.
        pub c: S,
        /// `-3.0 + d`.
        pub d: S,
    }

    /// A control.
    #[controls]
    pub struct Control<S> {
        /// Input.
        pub w: S,
    }

    /// A parameter.
    #[params]
    pub struct Params<S> {
        /// Gain.
        #[default(1.5)]
        pub k: S,
    }

    /// `-0.5 * v`, written with the number on the left.
    pub fn damp<S: Scalar>(v: S) -> S {
        -0.5 * v
    }

    /// Every form, with `f64` arithmetic (`2.0 * K`) and a method argument (`powf(2.0 * 0.5)`).
    pub fn dynamics<S: Scalar>(x: &State<S>, u: &Control<S>, p: &Params<S>) -> State<S> {
        let twice_k = 2.0 * K;
        State {
            a: 2.0 * x.a * p.k + u.w,
            b: 1.0 - x.b.powf(2.0 * 0.5),
            c: 0.5 / x.c + damp(x.c) * twice_k,
            d: -3.0 + x.d * x.d,
        }
    }
}

#[test]
fn numbers_on_the_left_evaluate_as_written() {
    use numbers::{Control, Model, Params, State};
    use oc::model::Dynamics;
    let x = [0.3, 0.7, 2.0, -1.1];
    let (u, p) = ([0.2], [1.5]);
    let f = Model::rhs(&x, &u, &p);
    let expected = [
        2.0 * x[0] * 1.5 + 0.2,
        1.0 - x[1],
        0.5 / x[2] - 0.5 * x[2] * 8.0,
        -3.0 + x[3] * x[3],
    ];
    assert_eq!(f, expected);
    // The Jacobian (dual numbers) of the same code: B and the derivative of `0.5 / c`.
    let lin = Model::linearise(
        &State::from_array(x),
        &Control::from_array(u),
        &Params::from_array(p),
        1e-3,
    );
    assert!(lin.b[(0, 0)] > 0.0);
    let dc = (-0.5 / (x[2] * x[2]) - 4.0) * 1e-3;
    assert!(
        (lin.a[(2, 2)] - (1.0 + dc)).abs() < 1e-5,
        "{}",
        lin.a[(2, 2)]
    );
}
