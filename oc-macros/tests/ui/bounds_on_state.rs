extern crate oc_macros as oc;

#[oc::model]
mod toy {
    use oc::Scalar;

    #[states]
    pub struct State<S> {
        #[bounds(-1.0, 1.0)]
        pub position: S,
        pub velocity: S,
    }

    #[controls]
    pub struct Control<S> {
        pub force: S,
    }

    #[params]
    pub struct Params<S> {
        #[default(1.0)]
        pub mass: S,
    }

    pub fn dynamics<S: Scalar>(x: &State<S>, u: &Control<S>, p: &Params<S>) -> State<S> {
        State { position: x.velocity, velocity: u.force / p.mass }
    }
}

fn main() {}
