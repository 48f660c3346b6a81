//! `#[oc::model(crate = "…")]`: a crate that reaches oc only through a re-export of its own names
//! the path, and the expansion uses that path for every item of the runtime (its snapshot,
//! `oc_macros__tests__dsl_crate_path.snap`, shows no `::oc`).
#![deny(warnings)]

/// A crate's own re-export of oc, as a crate that wraps oc would offer it.
mod reexport {
    pub use oc as runtime;
}

#[crate::reexport::runtime::model(crate = "crate::reexport::runtime")]
pub mod drift {
    use crate::reexport::runtime::Scalar;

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
        #[default(2.0)]
        pub mass: S,
    }

    pub fn dynamics<S: Scalar>(x: &State<S>, u: &Control<S>, p: &Params<S>) -> State<S> {
        State {
            pos: x.vel,
            vel: u.force / p.mass - 0.5 * x.vel,
        }
    }
}

/// The model works through the re-exported runtime: RK4 matches the exact solution of the
/// linear dynamics to RK4's accuracy, and the solver builds and solves.
#[test]
fn model_behind_a_reexport_integrates_and_solves() {
    use drift::{Control, Model, Params, Solver, State};
    use reexport::runtime::sqp::{SolverConfig, SqpStatus};

    // v' = u/m - v/2 from v(0) = 0 with u = 1, m = 2: v(t) = 1 - exp(-t/2).
    let x = State { pos: 0.0, vel: 0.0 };
    let u = Control { force: 1.0 };
    let dt = 0.1;
    let next = Model::rk4(&x, &u, &Params::DEFAULTS, dt);
    let exact = 1.0 - (-dt / 2.0_f64).exp();
    assert!((next.vel - exact).abs() < 1e-8, "{} vs {exact}", next.vel);

    let mut solver = Solver::new(SolverConfig::new(10, dt)).expect("valid configuration");
    solver
        .set_x0(&State { pos: 1.0, vel: 0.0 }.to_vector())
        .expect("finite x0");
    let stats = solver.solve();
    assert_eq!(stats.status, SqpStatus::Converged, "{stats:?}");
    // The default reference is zero: the plan pushes the position back (force < 0).
    assert!(solver.first_control()[0] < 0.0);
}
