extern crate oc_macros as oc;

#[oc::model]
mod toy {
    use oc::Scalar;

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

    pub fn dynamics<S: Scalar>(x: &State<S>, u: &Params<S>, p: &Params<S>) -> State<S> {
        State { pos: x.vel, vel: u.force / p.mass }
    }
}

fn main() {}
