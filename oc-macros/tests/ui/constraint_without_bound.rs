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
        pub force: S,
    }

    #[params]
    pub struct Params<S> {
        #[default(1.0)]
        pub mass: S,
    }

    #[path_constraints]
    pub struct Limits<S> {
        #[soft(l1 = -1.0, l2 = 0.0)]
        #[upper(2.0)]
        pub speed: S,
        pub power: S,
    }

    pub fn dynamics<S: Scalar>(x: &State<S>, u: &Control<S>, p: &Params<S>) -> State<S> {
        State { pos: x.vel, vel: u.force / p.mass }
    }

    pub fn path_constraints<S: Scalar>(x: &State<S>, u: &Control<S>, _p: &Params<S>) -> Limits<S> {
        Limits { speed: x.vel, power: x.vel * u.force }
    }
}

fn main() {}
