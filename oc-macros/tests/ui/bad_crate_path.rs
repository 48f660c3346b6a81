extern crate oc_macros as oc;

#[oc::model(crate = "my reexport::oc")]
mod toy {
    use oc::Scalar;

    #[states]
    pub struct State<S> {
        pub pos: S,
        pub vel: S,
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
        State { pos: x.vel, vel: u.force / p.mass }
    }
}

fn main() {}
