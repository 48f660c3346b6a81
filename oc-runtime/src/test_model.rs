//! Small models for the crate's unit tests (the generated models live in `generated`, which
//! depends on this crate): a unicycle with quadratic drag, once with the default outputs
//! `y = [x; u]` and once with a nonlinear output, so that both paths of the QP construction
//! and the curvature of outputs are exercised.

use crate::model::{Constraints, DeclaredConstraint, Dynamics, LeastSquares, Scalar};

/// States `(px, py, θ, v)`, controls `(a, ω)`, one slot: the drag coefficient.
pub(crate) const NX: usize = 4;
pub(crate) const NU: usize = 2;
pub(crate) const NP: usize = 1;

fn unicycle<S: Scalar>(x: &[S; NX], u: &[S; NU], p: &[S; NP]) -> [S; NX] {
    let (th, v) = (x[2], x[3]);
    [v * th.cos(), v * th.sin(), u[1], u[0] - p[0] * v * v.abs()]
}

macro_rules! unicycle_dynamics {
    ($t:ident, $name:literal) => {
        impl Dynamics<NX, NU, NP> for $t {
            const NAME: &'static str = $name;
            const STATE_NAMES: [&'static str; NX] = ["px", "py", "theta", "v"];
            const CONTROL_NAMES: [&'static str; NU] = ["a", "omega"];
            const PARAM_NAMES: [&'static str; NP] = ["drag"];
            const PARAM_DOCS: [&'static str; NP] = ["quadratic drag (1/m)"];
            const PARAM_DEFAULTS: [f64; NP] = [0.3];
            const CONTROL_LOWER: [f64; NU] = [-2.0, -1.5];
            const CONTROL_UPPER: [f64; NU] = [2.0, 1.5];
            const SUBSTEPS: usize = 1;

            fn rhs<S: Scalar>(x: &[S; NX], u: &[S; NU], p: &[S; NP]) -> [S; NX] {
                unicycle(x, u, p)
            }
        }
    };
}

/// The unicycles without constraints of their own.
macro_rules! no_constraints {
    ($($t:ident),*) => {
        $(impl Constraints<NX, NU, NP> for $t {})*
    };
}
no_constraints!(Unicycle, UnicycleGeneralOutput, UnicycleHeading);

/// The unicycle with `y = [x; u]`, `y_N = x`, declared as such (`IDENTITY_OUTPUT`).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Unicycle;
unicycle_dynamics!(Unicycle, "unicycle");

impl LeastSquares<NX, NU, NP, 6, 4> for Unicycle {
    const OUTPUT_NAMES: [&'static str; 6] = ["px", "py", "theta", "v", "a", "omega"];
    const TERMINAL_OUTPUT_NAMES: [&'static str; 4] = ["px", "py", "theta", "v"];
    const IDENTITY_OUTPUT: bool = true;
    const IDENTITY_TERMINAL_OUTPUT: bool = true;

    fn output<S: Scalar>(x: &[S; NX], u: &[S; NU], _p: &[S; NP]) -> [S; 6] {
        [x[0], x[1], x[2], x[3], u[0], u[1]]
    }
    fn terminal_output<S: Scalar>(x: &[S; NX], _p: &[S; NP]) -> [S; 4] {
        *x
    }
}

/// The same outputs as [`Unicycle`], not declared as the identity: the general path.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct UnicycleGeneralOutput;
unicycle_dynamics!(UnicycleGeneralOutput, "unicycle_general_output");

impl LeastSquares<NX, NU, NP, 6, 4> for UnicycleGeneralOutput {
    const OUTPUT_NAMES: [&'static str; 6] = Unicycle::OUTPUT_NAMES;
    const TERMINAL_OUTPUT_NAMES: [&'static str; 4] = Unicycle::TERMINAL_OUTPUT_NAMES;

    fn output<S: Scalar>(x: &[S; NX], u: &[S; NU], p: &[S; NP]) -> [S; 6] {
        Unicycle::output(x, u, p)
    }
    fn terminal_output<S: Scalar>(x: &[S; NX], p: &[S; NP]) -> [S; 4] {
        Unicycle::terminal_output(x, p)
    }
}

/// The unicycle with a nonlinear output: the heading as `(cos θ, sin θ)` and the kinetic energy
/// `v²/2`; terminal output the position and heading vector.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct UnicycleHeading;
unicycle_dynamics!(UnicycleHeading, "unicycle_heading");

impl LeastSquares<NX, NU, NP, 7, 4> for UnicycleHeading {
    const OUTPUT_NAMES: [&'static str; 7] = ["px", "py", "cos", "sin", "energy", "a", "omega"];
    const TERMINAL_OUTPUT_NAMES: [&'static str; 4] = ["px", "py", "cos", "sin"];

    fn output<S: Scalar>(x: &[S; NX], u: &[S; NU], _p: &[S; NP]) -> [S; 7] {
        [
            x[0],
            x[1],
            x[2].cos(),
            x[2].sin(),
            x[3] * x[3] * 0.5,
            u[0],
            u[1] * x[3],
        ]
    }
    fn terminal_output<S: Scalar>(x: &[S; NX], _p: &[S; NP]) -> [S; 4] {
        [x[0], x[1] * x[1], x[2].cos(), x[2].sin()]
    }
}

/// The unicycle with constraints of its own: a clearance `(px − 1)² + (py − 0.2)² ≥ 0.3²` from a
/// round obstacle (states only), a lateral acceleration `v ω ∈ [−1, 1]` (states and controls),
/// and at the end a speed `v² ≤ 0.01` and a heading `sin θ` in `[−0.1, 0.1]`. The drag slot
/// enters the clearance so that the parameters reach the functions.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct UnicycleObstacle;
unicycle_dynamics!(UnicycleObstacle, "unicycle_obstacle");

impl LeastSquares<NX, NU, NP, 6, 4> for UnicycleObstacle {
    const OUTPUT_NAMES: [&'static str; 6] = Unicycle::OUTPUT_NAMES;
    const TERMINAL_OUTPUT_NAMES: [&'static str; 4] = Unicycle::TERMINAL_OUTPUT_NAMES;
    const IDENTITY_OUTPUT: bool = true;
    const IDENTITY_TERMINAL_OUTPUT: bool = true;

    fn output<S: Scalar>(x: &[S; NX], u: &[S; NU], p: &[S; NP]) -> [S; 6] {
        Unicycle::output(x, u, p)
    }
    fn terminal_output<S: Scalar>(x: &[S; NX], p: &[S; NP]) -> [S; 4] {
        Unicycle::terminal_output(x, p)
    }
}

impl Constraints<NX, NU, NP> for UnicycleObstacle {
    const PATH_CONSTRAINTS: &'static [DeclaredConstraint] = &[
        DeclaredConstraint {
            name: "clearance",
            lower: 0.09,
            upper: f64::INFINITY,
            soft: None,
        },
        DeclaredConstraint {
            name: "lateral_acceleration",
            lower: -1.0,
            upper: 1.0,
            soft: None,
        },
    ];
    const TERMINAL_CONSTRAINTS: &'static [DeclaredConstraint] = &[
        DeclaredConstraint {
            name: "speed",
            lower: f64::NEG_INFINITY,
            upper: 0.01,
            soft: None,
        },
        DeclaredConstraint {
            name: "heading",
            lower: -0.1,
            upper: 0.1,
            soft: None,
        },
    ];

    fn path_constraints<S: Scalar>(
        x: &[S; NX],
        u: &[S; NU],
        p: &[S; NP],
        out: &mut impl FnMut(usize, S),
    ) {
        let (dx, dy) = (x[0] - 1.0, x[1] - 0.2);
        out(0, dx * dx + dy * dy + (p[0] - 0.3) * dx);
        out(1, x[3] * u[1]);
    }

    fn terminal_constraints<S: Scalar>(x: &[S; NX], _p: &[S; NP], out: &mut impl FnMut(usize, S)) {
        out(0, x[3] * x[3]);
        out(1, x[2].sin());
    }
}

impl crate::input_rates::InputRateDeclarations<NU> for Unicycle {
    const PREVIOUS_CONTROL_NAMES: [&'static str; NU] = ["a_prev", "omega_prev"];
    const RATE_NAMES: [&'static str; NU] = ["a_rate", "omega_rate"];
    const PATH_CONSTRAINTS_WITH_RATES: &'static [DeclaredConstraint] = &[
        DeclaredConstraint {
            name: "a_rate",
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            soft: None,
        },
        DeclaredConstraint {
            name: "omega_rate",
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            soft: None,
        },
    ];
}
