//! A model written without a single doc comment compiles in a crate that denies missing docs and
//! every warning: docs are the user's choice, and the expansion documents what it generates.
#![deny(missing_docs, warnings)]

#[oc::model]
pub mod plain {
    use oc::Scalar;

    pub const DRAG: f64 = 0.1;

    pub fn drag<S: Scalar>(v: S) -> S {
        v * v.abs() * DRAG
    }

    #[states]
    pub struct State<S> {
        pub pos: S,
        pub vel: S,
    }

    #[controls]
    pub struct Control<S> {
        #[bounds(-1.0, 1.0)]
        pub force: S,
    }

    #[params]
    pub struct Params<S> {
        #[default(1.0)]
        pub mass: S,
    }

    #[output]
    pub struct Output<S> {
        pub pos: S,
        pub force: S,
    }

    pub fn dynamics<S: Scalar>(x: &State<S>, u: &Control<S>, p: &Params<S>) -> State<S> {
        State {
            pos: x.vel,
            vel: (u.force - drag(x.vel)) / p.mass,
        }
    }

    pub fn output<S: Scalar>(x: &State<S>, u: &Control<S>, _p: &Params<S>) -> Output<S> {
        Output {
            pos: x.pos,
            force: u.force,
        }
    }

    pub fn terminal_output<S: Scalar>(x: &State<S>, _p: &Params<S>) -> State<S> {
        *x
    }
}

#[test]
fn an_undocumented_model_expands_and_integrates() {
    use plain::{Control, Model, Params, State};
    let x = State { pos: 0.0, vel: 0.0 };
    let u = Control { force: 1.0 };
    let next = Model::rk4(&x, &u, &Params::DEFAULTS, 0.1);
    assert!(next.vel > 0.0 && next.pos > 0.0);
    assert_eq!(Params::<f64>::DOCS, [""]);
}
