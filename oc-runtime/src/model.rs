//! The contract between generated model code and the runtime.
//!
//! A model written with `#[oc::model]` is a zero-sized type that implements [`Dynamics`] (the
//! continuous-time right-hand side `x_dot = f(x, u, p)`, names, bounds and parameter defaults) and
//! [`LeastSquares`] (the output `y(x, u, p)` of the stage cost and `y_N(x, p)` of the terminal
//! cost). Everything that is not model specific — RK4, the dual-number Jacobians, the solvers —
//! is generic runtime code over these traits, so the generated code stays small.
//!
//! A model's nonlinear constraints are a third trait, [`Constraints`], a supertrait of
//! [`LeastSquares`] whose items all default to "none".
//!
//! Dimensions are const generics (`NX` states, `NU` controls, `NP` parameter slots, `NY` stage
//! outputs, `NYN` terminal outputs); the macro fills them in.

use num_dual::DualNum;

/// The scalar a model's functions are written against: `f64` in simulation and the solver's
/// function evaluations, num-dual's dual numbers for exact derivatives.
///
/// It provides ordinary arithmetic (with `f64` on the right-hand side too: `x * 2.0`), and the
/// intrinsics `sin`, `cos`, `tan`, `abs`, `sqrt`, `powi`, `exp`, … as methods (`x.sin()`), and
/// `max`, `min` (`a.max(b)`).
/// Constants enter with `S::from(2.0)`. Note two rules of dual arithmetic: `abs` differentiates by
/// the sign of the argument (so `x.abs() * x` is smooth at 0), and `sqrt(0)` has an infinite
/// derivative — write `sqrt(x² + ε)` where the argument can vanish.
pub trait Scalar: DualNum<Primitive = f64> + Copy + nalgebra::Scalar {
    /// The larger of `self` and `other` by value; the derivatives are those of the one taken
    /// (as `abs`, a kink where they are equal).
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        if self.re() >= other.re() {
            self
        } else {
            other
        }
    }

    /// The smaller of `self` and `other` by value (derivatives as [`Scalar::max`]).
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        if self.re() <= other.re() {
            self
        } else {
            other
        }
    }
}

impl<T: DualNum<Primitive = f64> + Copy + nalgebra::Scalar> Scalar for T {}

/// Continuous-time dynamics `x_dot = f(x, u, p)` of a model, with its names, bounds and defaults.
pub trait Dynamics<const NX: usize, const NU: usize, const NP: usize>:
    Copy + Default + Send + Sync + 'static
{
    /// The model's name (the module name in `models/`).
    const NAME: &'static str;
    /// State names, in vector order.
    const STATE_NAMES: [&'static str; NX];
    /// Control names, in vector order.
    const CONTROL_NAMES: [&'static str; NU];
    /// Parameter-slot names, in vector order.
    const PARAM_NAMES: [&'static str; NP];
    /// The doc comment of each parameter slot (units, meaning).
    const PARAM_DOCS: [&'static str; NP];
    /// Default value of each parameter slot.
    const PARAM_DEFAULTS: [f64; NP];
    /// Lower bound of each control (the OCP's default box constraint; `-inf` for none).
    const CONTROL_LOWER: [f64; NU];
    /// Upper bound of each control (`+inf` for none).
    const CONTROL_UPPER: [f64; NU];
    /// Default number of RK4 substeps per shooting interval (`#[oc::model(substeps = n)]`).
    const SUBSTEPS: usize;
    /// Which states are angles (`#[angle]` in the model): the observer wraps their innovation to
    /// `(−π, π]`. None by default.
    const ANGLE_STATES: [bool; NX] = [false; NX];
    /// Whether the last `NU` states hold the input of the interval before (the input-rate
    /// augmentation, [`crate::input_rates`]): their right-hand side is zero and the discrete map
    /// sets them to `u` at the end of each interval. `false` for a model of its own.
    const HOLDS_LAST_INPUT: bool = false;

    /// The right-hand side `f(x, u, p)`, evaluated with any [`Scalar`].
    fn rhs<S: Scalar>(x: &[S; NX], u: &[S; NU], p: &[S; NP]) -> [S; NX];
}

/// The nonlinear least-squares cost of a model: stage output `y(x, u, p)` and terminal output
/// `y_N(x, p)`; the OCP penalises `½‖y − y_ref‖²_W` (see `docs/conventions.md` for the scaling).
pub trait LeastSquares<
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NYN: usize,
>: Constraints<NX, NU, NP>
{
    /// Names of the stage outputs, in vector order.
    const OUTPUT_NAMES: [&'static str; NY];
    /// Names of the terminal outputs, in vector order.
    const TERMINAL_OUTPUT_NAMES: [&'static str; NYN];
    /// Whether `y(x, u, p) = [x; u]` (the default output of `#[oc::model]`): the Gauss–Newton
    /// Hessian is then `dt·W` itself, split into blocks, and the output needs no derivatives.
    const IDENTITY_OUTPUT: bool = false;
    /// Whether `y_N(x, p) = x` (the default terminal output).
    const IDENTITY_TERMINAL_OUTPUT: bool = false;

    /// Stage output `y(x, u, p)`.
    fn output<S: Scalar>(x: &[S; NX], u: &[S; NU], p: &[S; NP]) -> [S; NY];
    /// Terminal output `y_N(x, p)`.
    fn terminal_output<S: Scalar>(x: &[S; NX], p: &[S; NP]) -> [S; NYN];
}

/// A constraint row a model declares: its name and its default bounds and softness (the
/// solver's setters change them per stage).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeclaredConstraint {
    /// The row's name (the field of the model's constraint struct).
    pub name: &'static str,
    /// Default lower bound (`-inf` for none).
    pub lower: f64,
    /// Default upper bound (`+inf` for none).
    pub upper: f64,
    /// Default slack penalty `[l1, l2]` of both sides, if the row is soft by default.
    pub soft: Option<[f64; 2]>,
}

/// The nonlinear constraints a model declares (`#[path_constraints]`,
/// `#[terminal_constraints]` in `#[oc::model]`): `lb ≤ h(x_k, u_k, p_k) ≤ ub` at the stages
/// `0..N-1` and `lb_N ≤ h_N(x_N, p_N) ≤ ub_N` at the last. Every item has a default (no rows),
/// so a model without constraints implements this trait with an empty `impl`.
///
/// The functions hand each row's value to `out(row, value)` rather than returning an array: the
/// runtime evaluates them with `f64`, with dual numbers for the Jacobians and on the
/// second-order tape for the curvature `∇²(μ'h)`, and the generated code keeps the values in
/// the model's own struct on the stack. At stage 0, where `x_0` is fixed, the path rows are
/// imposed only if they depend on the controls ([`Constraints::STATE_PATH_ROWS`]).
pub trait Constraints<const NX: usize, const NU: usize, const NP: usize>:
    Dynamics<NX, NU, NP>
{
    /// The path rows, in the order `path_constraints` hands them out.
    const PATH_CONSTRAINTS: &'static [DeclaredConstraint] = &[];
    /// The terminal rows, in the order `terminal_constraints` hands them out.
    const TERMINAL_CONSTRAINTS: &'static [DeclaredConstraint] = &[];
    /// How many of the path rows, the first ones, depend on the state alone: they are not
    /// imposed at stage 0, where `x_0` is fixed. The macro sets it to all of them when the
    /// function's control argument is `_` or starts with `_`, to none otherwise.
    const STATE_PATH_ROWS: usize = 0;

    /// `h(x, u, p)`: calls `out(i, h_i)` once for each path row `i`.
    fn path_constraints<S: Scalar>(
        _x: &[S; NX],
        _u: &[S; NU],
        _p: &[S; NP],
        _out: &mut impl FnMut(usize, S),
    ) {
    }

    /// `h_N(x, p)`: calls `out(i, h_N,i)` once for each terminal row `i`.
    fn terminal_constraints<S: Scalar>(
        _x: &[S; NX],
        _p: &[S; NP],
        _out: &mut impl FnMut(usize, S),
    ) {
    }
}

/// Lifts an `f64` array into any scalar type (constant, zero derivative).
#[inline(always)]
pub fn lift<S: Scalar, const N: usize>(v: &[f64; N]) -> [S; N] {
    core::array::from_fn(|i| S::from(v[i]))
}
