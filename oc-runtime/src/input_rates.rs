//! Input-rate limits and costs: the model with the input applied last as extra states.
//!
//! A rate `u_k − u_{k−1}` couples two stages, which a stage-wise QP (the Riccati recursion)
//! cannot take as it is. The standard remedy, which acados users write by hand, is to carry the
//! last input in the state: `x̃ = [x; v]` with `v_k = u_{k−1}` and the discrete map
//!
//! ```text
//! x̃_{k+1} = [F(x_k, u_k, p_k); u_k]
//! ```
//!
//! ([`crate::model::Dynamics::HOLDS_LAST_INPUT`]: the RK4 map sets `v` to `u`). Then the rate
//! `u_k − v_k` belongs to stage `k` alone:
//!
//! - the path rows `<control>_rate`, after the model's own: `δ_lo ≤ u_k − v_k ≤ δ_hi` per
//!   interval, in the control's units, off until bounded, hard or soft as any model row; at
//!   stage 0 the row bounds `u_0` around `v_0 = u_{−1}`, the input applied last;
//! - the stage outputs `<control>_rate`, after the model's own: `½‖u_k − v_k‖²_{W_Δ}` in the
//!   least-squares cost, weight zero until set.
//!
//! The controls stay the model's own, so their bounds, references and weights read as before;
//! the initial state is `[x̂_0; u_{−1}]` ([`WithInputRates::state`]). [`WithInputRates`] builds
//! the augmented model from any model; `#[oc::model]` emits what a generic type cannot build
//! (names and the list of rows, [`InputRateDeclarations`]) and the aliases `RateModel` and
//! `RateSolver`.
//!
//! Cost: the held states enter nothing but the rates, so the linearisation seeds no dual
//! direction for them (their columns of `∂F/∂x̃` are zero): the augmented RK4 linearisation
//! takes the model's own number of sweeps.

use core::marker::PhantomData;

use nalgebra::{SMatrix, SVector};

use crate::model::{Constraints, DeclaredConstraint, Dynamics, LeastSquares, Scalar};
use crate::sqp::{ConstraintSet, Solver, SqpError};

/// The names and rows of a model's input-rate augmentation (emitted by `#[oc::model]`): a
/// generic type cannot build names or concatenate the model's list of rows with its own.
pub trait InputRateDeclarations<const NU: usize> {
    /// The held states' names, `<control>_prev`.
    const PREVIOUS_CONTROL_NAMES: [&'static str; NU];
    /// The rate outputs' and rows' names, `<control>_rate`.
    const RATE_NAMES: [&'static str; NU];
    /// The model's own path rows followed by one off row `<control>_rate` per control.
    const PATH_CONSTRAINTS_WITH_RATES: &'static [DeclaredConstraint];
}

/// Model `M` (`NX` states, `NY` stage outputs) with the input applied last as `NU` more states
/// and the rates as `NU` more path rows and stage outputs; see the [module](self) docs.
pub struct WithInputRates<M, const NX: usize, const NY: usize>(PhantomData<fn() -> M>);

impl<M, const NX: usize, const NY: usize> Clone for WithInputRates<M, NX, NY> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<M, const NX: usize, const NY: usize> Copy for WithInputRates<M, NX, NY> {}

impl<M, const NX: usize, const NY: usize> Default for WithInputRates<M, NX, NY> {
    fn default() -> Self {
        Self(PhantomData)
    }
}

impl<M, const NX: usize, const NY: usize> core::fmt::Debug for WithInputRates<M, NX, NY> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("WithInputRates")
    }
}

impl<M, const NX: usize, const NY: usize> WithInputRates<M, NX, NY> {
    /// The augmented state `[x; u_prev]` (`u_prev` the input applied last).
    pub fn state<const NU: usize, const NXR: usize>(
        x: &SVector<f64, NX>,
        u_prev: &SVector<f64, NU>,
    ) -> SVector<f64, NXR> {
        const { assert!(NXR == NX + NU, "the augmented state has NX + NU entries") };
        SVector::from_fn(|i, _| if i < NX { x[i] } else { u_prev[i - NX] })
    }
}

/// `[a; b]` as one array (`C = A + B`), in a constant.
const fn join<T: Copy, const A: usize, const B: usize, const C: usize>(
    a: [T; A],
    b: [T; B],
    fill: T,
) -> [T; C] {
    assert!(C == A + B, "the augmented dimension is the sum of the two");
    let mut out = [fill; C];
    let mut i = 0;
    while i < A {
        out[i] = a[i];
        i += 1;
    }
    while i < C {
        out[i] = b[i - A];
        i += 1;
    }
    out
}

/// The model's own states of an augmented state.
#[inline(always)]
fn own<S: Copy, const NX: usize, const NXR: usize>(x: &[S; NXR]) -> [S; NX] {
    core::array::from_fn(|i| x[i])
}

impl<M, const NX: usize, const NY: usize, const NXR: usize, const NU: usize, const NP: usize>
    Dynamics<NXR, NU, NP> for WithInputRates<M, NX, NY>
where
    M: Dynamics<NX, NU, NP> + InputRateDeclarations<NU>,
{
    const NAME: &'static str = M::NAME;
    const STATE_NAMES: [&'static str; NXR] = join(M::STATE_NAMES, M::PREVIOUS_CONTROL_NAMES, "");
    const CONTROL_NAMES: [&'static str; NU] = M::CONTROL_NAMES;
    const PARAM_NAMES: [&'static str; NP] = M::PARAM_NAMES;
    const PARAM_DOCS: [&'static str; NP] = M::PARAM_DOCS;
    const PARAM_DEFAULTS: [f64; NP] = M::PARAM_DEFAULTS;
    const CONTROL_LOWER: [f64; NU] = M::CONTROL_LOWER;
    const CONTROL_UPPER: [f64; NU] = M::CONTROL_UPPER;
    const SUBSTEPS: usize = M::SUBSTEPS;
    const ANGLE_STATES: [bool; NXR] = join(M::ANGLE_STATES, [false; NU], false);
    const HOLDS_LAST_INPUT: bool = true;

    /// `[f(x, u, p); 0]`: the held input changes only at the end of an interval.
    #[inline(always)]
    fn rhs<S: Scalar>(x: &[S; NXR], u: &[S; NU], p: &[S; NP]) -> [S; NXR] {
        const { assert!(NXR == NX + NU, "the augmented state has NX + NU entries") };
        let f = M::rhs(&own::<S, NX, NXR>(x), u, p);
        core::array::from_fn(|i| if i < NX { f[i] } else { S::from(0.0) })
    }
}

impl<M, const NX: usize, const NY: usize, const NXR: usize, const NU: usize, const NP: usize>
    Constraints<NXR, NU, NP> for WithInputRates<M, NX, NY>
where
    M: Constraints<NX, NU, NP> + InputRateDeclarations<NU>,
{
    const PATH_CONSTRAINTS: &'static [DeclaredConstraint] = M::PATH_CONSTRAINTS_WITH_RATES;
    const TERMINAL_CONSTRAINTS: &'static [DeclaredConstraint] = M::TERMINAL_CONSTRAINTS;
    const STATE_PATH_ROWS: usize = M::STATE_PATH_ROWS;

    /// The model's rows, then `u_i − v_i` for each control.
    #[inline(always)]
    fn path_constraints<S: Scalar>(
        x: &[S; NXR],
        u: &[S; NU],
        p: &[S; NP],
        out: &mut impl FnMut(usize, S),
    ) {
        M::path_constraints(&own::<S, NX, NXR>(x), u, p, out);
        let m = M::PATH_CONSTRAINTS.len();
        for i in 0..NU {
            out(m + i, u[i] - x[NX + i]);
        }
    }

    #[inline(always)]
    fn terminal_constraints<S: Scalar>(x: &[S; NXR], p: &[S; NP], out: &mut impl FnMut(usize, S)) {
        M::terminal_constraints(&own::<S, NX, NXR>(x), p, out);
    }
}

impl<
        M,
        const NX: usize,
        const NY: usize,
        const NXR: usize,
        const NU: usize,
        const NP: usize,
        const NYR: usize,
        const NYN: usize,
    > LeastSquares<NXR, NU, NP, NYR, NYN> for WithInputRates<M, NX, NY>
where
    M: LeastSquares<NX, NU, NP, NY, NYN> + InputRateDeclarations<NU>,
{
    const OUTPUT_NAMES: [&'static str; NYR] = join(M::OUTPUT_NAMES, M::RATE_NAMES, "");
    const TERMINAL_OUTPUT_NAMES: [&'static str; NYN] = M::TERMINAL_OUTPUT_NAMES;

    /// `[y(x, u, p); u − v]`.
    #[inline(always)]
    fn output<S: Scalar>(x: &[S; NXR], u: &[S; NU], p: &[S; NP]) -> [S; NYR] {
        const { assert!(NYR == NY + NU, "the augmented output has NY + NU entries") };
        let y = M::output(&own::<S, NX, NXR>(x), u, p);
        core::array::from_fn(|i| {
            if i < NY {
                y[i]
            } else {
                u[i - NY] - x[NX + i - NY]
            }
        })
    }

    #[inline(always)]
    fn terminal_output<S: Scalar>(x: &[S; NXR], p: &[S; NP]) -> [S; NYN] {
        M::terminal_output(&own::<S, NX, NXR>(x), p)
    }
}

/// The rate setters of a solver of an augmented model. Each validates every control's entry
/// before it writes any (a rejected call changes nothing) and allocates nothing.
impl<
        M,
        const NX0: usize,
        const NY0: usize,
        const NX: usize,
        const NU: usize,
        const NP: usize,
        const NY: usize,
        const NYN: usize,
    > Solver<WithInputRates<M, NX0, NY0>, NX, NU, NP, NY, NYN>
where
    M: LeastSquares<NX0, NU, NP, NY0, NYN> + InputRateDeclarations<NU>,
    WithInputRates<M, NX0, NY0>: LeastSquares<NX, NU, NP, NY, NYN>,
{
    /// The index of control `i`'s rate row in the path set.
    pub fn rate_row(i: usize) -> usize {
        M::PATH_CONSTRAINTS.len() + i
    }

    /// Bounds `lower ≤ u_k − u_{k−1} ≤ upper` per interval (in the controls' units; ±inf or a
    /// magnitude of at least 1e19 for none) at `stage`, or at every stage with `None`.
    pub fn set_rate_bounds(
        &mut self,
        stage: Option<usize>,
        lower: &SVector<f64, NU>,
        upper: &SVector<f64, NU>,
    ) -> Result<(), SqpError> {
        for i in 0..NU {
            let k = stage.unwrap_or(0);
            crate::sqp::row_bounds(lower[i], upper[i], k, Self::rate_row(i))?;
        }
        // Checks the stage (the same for every row) before anything is written.
        self.set_constraint_bounds(
            ConstraintSet::Path,
            stage,
            Self::rate_row(0),
            lower[0],
            upper[0],
        )?;
        for i in 1..NU {
            self.set_constraint_bounds(
                ConstraintSet::Path,
                stage,
                Self::rate_row(i),
                lower[i],
                upper[i],
            )?;
        }
        Ok(())
    }

    /// Makes both sides of every rate row soft with `penalty` (or hard with `None`) at
    /// `stage`, or at every stage with `None`.
    pub fn set_rate_softness(
        &mut self,
        stage: Option<usize>,
        penalty: Option<crate::qp::SlackPenalty>,
    ) -> Result<(), SqpError> {
        for i in 0..NU {
            self.set_constraint_softness(
                ConstraintSet::Path,
                stage,
                Self::rate_row(i),
                penalty,
                penalty,
            )?;
        }
        Ok(())
    }

    /// The weight `W_Δ = diag(w)` of `½‖u_k − u_{k−1}‖²_{W_Δ}` in the stage cost at `stage`,
    /// or at every stage with `None`: the rate block of `W_k`, and its coupling to the model's
    /// outputs zeroed (the rest of `W_k` stays as set). Entries finite and non-negative.
    pub fn set_rate_weight(
        &mut self,
        stage: Option<usize>,
        w: &SVector<f64, NU>,
    ) -> Result<(), SqpError> {
        let n = self.horizon();
        let last = n.saturating_sub(1);
        if let Some(k) = stage.filter(|&k| k > last) {
            return Err(SqpError::StageOutOfRange {
                what: "rate weight",
                stage: k,
                last,
            });
        }
        if !w.iter().all(|v| v.is_finite() && *v >= 0.0) {
            return Err(SqpError::InvalidWeight {
                stage: stage.unwrap_or(0),
            });
        }
        let stages = stage.map_or(0..n, |k| k..k + 1);
        for k in stages {
            let mut wk: SMatrix<f64, NY, NY> = self.ocp().w[k];
            for i in NY0..NY {
                for j in 0..NY {
                    wk[(i, j)] = 0.0;
                    wk[(j, i)] = 0.0;
                }
                wk[(i, i)] = w[i - NY0];
            }
            self.set_weight(k, &wk)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{SMatrix, SVector};

    use super::WithInputRates;
    use crate::sqp::{ConstraintSet, SolverConfig};
    use crate::test_model::{Unicycle, NP, NU, NX};

    type Rates = WithInputRates<Unicycle, NX, 6>;
    type Solver = crate::sqp::Solver<Rates, 6, NU, NP, 8, 4>;

    /// From rest to `(2, 1)`, the input applied last `u_prev`.
    fn solver(u_prev: [f64; 2]) -> Solver {
        let mut s = Solver::new(SolverConfig::new(30, 0.1)).expect("valid");
        let x0: SVector<f64, 6> = Rates::state(&SVector::zeros(), &SVector::from(u_prev));
        s.set_x0(&x0).expect("finite");
        s.set_reference_all(&SVector::from([2.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
            .expect("finite");
        let w = SVector::from([5.0, 5.0, 0.1, 0.1, 0.1, 0.1, 0.0, 0.0]);
        s.set_weight_all(&SMatrix::from_diagonal(&w)).expect("psd");
        s.set_terminal_reference(&SVector::from([2.0, 1.0, 0.0, 0.0]))
            .expect("finite");
        s.set_terminal_weight(&SMatrix::<f64, 4, 4>::identity().scale(10.0))
            .expect("psd");
        s
    }

    #[test]
    fn the_names_and_rows_follow_the_model() {
        use crate::model::{Dynamics, LeastSquares};
        assert_eq!(
            <Rates as Dynamics<6, NU, NP>>::STATE_NAMES,
            ["px", "py", "theta", "v", "a_prev", "omega_prev"]
        );
        assert_eq!(
            <Rates as LeastSquares<6, NU, NP, 8, 4>>::OUTPUT_NAMES[6..],
            ["a_rate", "omega_rate"]
        );
        let s = solver([0.0; 2]);
        assert_eq!(
            s.constraint_name(ConstraintSet::Path, Solver::rate_row(1)),
            Some("omega_rate")
        );
    }

    /// A rejected call changes nothing: a bad second entry leaves the first row's bounds.
    #[test]
    fn a_rejected_rate_setter_changes_nothing() {
        let mut s = solver([0.0; 2]);
        let before = s.ocp().clone();
        let lo = SVector::from([-0.1, f64::NAN]);
        assert!(s
            .set_rate_bounds(None, &lo, &SVector::from([0.1, 0.1]))
            .is_err());
        let lo = SVector::from([-0.1, 0.2]);
        assert!(s
            .set_rate_bounds(None, &lo, &SVector::from([0.1, 0.1]))
            .is_err());
        assert!(s
            .set_rate_bounds(Some(30), &SVector::repeat(-0.1), &SVector::repeat(0.1))
            .is_err());
        assert!(s
            .set_rate_weight(None, &SVector::from([1.0, -1.0]))
            .is_err());
        assert!(s
            .set_rate_weight(Some(30), &SVector::from([1.0, 1.0]))
            .is_err());
        let after = s.ocp();
        for k in 0..=30 {
            assert_eq!(before.rows[k], after.rows[k]);
        }
        assert_eq!(before.w, after.w);
        s.set_rate_weight(Some(3), &SVector::from([2.0, 3.0]))
            .expect("valid");
        let w = s.ocp().w[3];
        assert_eq!(
            (w[(6, 6)], w[(7, 7)], w[(0, 0)], w[(6, 7)]),
            (2.0, 3.0, 5.0, 0.0)
        );
    }

    /// The RTI loop with hard limits `|Δa|, |Δω| ≤ 0.05` per interval, from a last input far
    /// from what the plan wants: every input applied (the solver's first control, fed back
    /// with the unicycle's own RK4 as the plant) keeps its limit from the one before, the
    /// first from `u_prev`, while an unlimited loop jumps.
    #[test]
    fn the_rti_loop_keeps_the_rate_limits() {
        let run = |limited: bool| {
            let mut s = solver([-1.0, 1.0]);
            if limited {
                s.set_rate_bounds(None, &SVector::repeat(-0.05), &SVector::repeat(0.05))
                    .expect("valid");
            }
            let (mut x, mut u_prev) = (SVector::<f64, NX>::zeros(), SVector::from([-1.0, 1.0]));
            let mut largest: f64 = 0.0;
            for _ in 0..40 {
                s.prepare();
                let stats = s.feedback(&Rates::state(&x, &u_prev)).expect("finite");
                assert!(stats.status.is_usable(), "{:?}", stats.status);
                let u = *s.first_control();
                largest = largest.max((u - u_prev).amax());
                x = crate::integrator::rk4_step::<Unicycle, NX, NU, NP>(
                    &x,
                    &u,
                    &SVector::from([0.3]),
                    0.1,
                    1,
                );
                u_prev = u;
                s.shift();
            }
            largest
        };
        let limited = run(true);
        assert!(limited <= 0.05 + 1e-7, "largest rate {limited}");
        assert!(run(false) > 0.5, "the limit would not be seen broken");
    }
}
