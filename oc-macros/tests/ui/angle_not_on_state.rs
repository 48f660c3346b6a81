extern crate oc_macros as oc;

#[oc::model]
mod toy {
    use oc::Scalar;

    #[states]
    pub struct State<S> {
        #[angle]
        pub heading: S,
        #[angle(pi)]
        pub rate: S,
    }

    #[controls]
    pub struct Control<S> {
        #[angle]
        pub torque: S,
    }

    #[params]
    pub struct Params<S> {
        #[default(1.0)]
        pub inertia: S,
    }

    pub fn dynamics<S: Scalar>(x: &State<S>, u: &Control<S>, p: &Params<S>) -> State<S> {
        State { heading: x.rate, rate: u.torque / p.inertia }
    }
}

fn main() {}
