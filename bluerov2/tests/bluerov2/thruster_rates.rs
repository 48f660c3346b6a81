//! Per-thruster rate limits, the real limit of a thruster's slew: `|T_k − T_{k−1}| ≤ δ` with
//! `T = A⁺τ`, as linear rows on the BlueROV2's `RateModel` (its state carries the wrench applied
//! last, so a row is `A⁺_i (u_k − u_prev,k)`: coefficients on both the state and the input).

use nalgebra::{SMatrix, SVector};
use oc_bluerov2::bluerov2::{RateModel, RateSolver, NU, NX, NX_RATES, NYN, NY_RATES};
use oc_bluerov2::Allocator;
use oc_runtime::qp::{QpRow, SlackPenalty};
use oc_runtime::sqp::{ConstraintSet, LinearConstraint, SolverConfig, SqpStatus};

/// The full SQP with every thruster's change per 50 ms within `delta` (N), hard or soft at L1
/// 1000 (above every multiplier: the same solution where the hard problem is feasible), from
/// the wrench `u_prev` applied last, towards a pose 1 m ahead and 0.5 m down.
fn solve(delta: f64, soft: bool, u_prev: SVector<f64, NU>) -> (RateSolver, SqpStatus) {
    let mut s = RateSolver::new(SolverConfig::new(20, 0.05)).unwrap();
    let mut w = SVector::<f64, NY_RATES>::zeros();
    for i in 0..NY_RATES {
        w[i] = if i < NX { 10.0 } else { 0.01 };
    }
    s.set_weight_all(&SMatrix::from_diagonal(&w)).unwrap();
    s.set_terminal_weight(&SMatrix::<f64, NYN, NYN>::from_diagonal_element(10.0))
        .unwrap();
    let mut y = SVector::<f64, NY_RATES>::zeros();
    y[0] = 1.0;
    y[2] = 0.5;
    s.set_reference_all(&y).unwrap();
    s.set_terminal_reference(&y.fixed_rows::<NYN>(0).into_owned())
        .unwrap();
    let m = Allocator::bluerov2().thrust_map4();
    let rows: Vec<LinearConstraint<NX_RATES, NU>> = (0..m.nrows())
        .map(|i| {
            let d = SVector::<f64, NU>::from_fn(|j, _| m[(i, j)]);
            let c = SVector::<f64, NX_RATES>::from_fn(|j, _| if j < NX { 0.0 } else { -d[j - NX] });
            let mut row = QpRow::new(c, d, -delta, delta);
            if soft {
                row = row.soft(SlackPenalty::new(1000.0, 0.0));
            }
            LinearConstraint::new(format!("thruster_{i}_rate"), row)
        })
        .collect();
    s.set_constraints(ConstraintSet::Path, &rows).unwrap();
    s.set_x0(&RateModel::state(&SVector::<f64, NX>::zeros(), &u_prev))
        .unwrap();
    let status = s.solve().status;
    (s, status)
}

#[test]
fn per_thruster_rate_limits_hold_hard_and_equal_the_exact_penalty_solution() {
    let (delta, u_prev) = (1.0, SVector::<f64, NU>::from([4.0, -4.0, 3.0, 0.5]));
    let (hard, status) = solve(delta, false, u_prev);
    assert_eq!(status, SqpStatus::Converged, "{:?}", hard.stats());
    let (soft, status) = solve(delta, true, u_prev);
    assert_eq!(status, SqpStatus::Converged, "{:?}", soft.stats());
    let m = Allocator::bluerov2().thrust_map4();
    let mut before = u_prev;
    let mut active = 0;
    for (uh, us) in hard.controls().iter().zip(soft.controls()) {
        let rates = m * (uh - before);
        for r in rates.iter() {
            assert!(r.abs() <= delta + 1e-7, "a thruster's rate {r}");
            active += usize::from(r.abs() > delta - 1e-6);
        }
        assert!((uh - us).amax() < 1e-6, "hard {uh} and soft {us} differ");
        before = *uh;
    }
    assert!(
        active > 0,
        "no limit active: the test would not see one broken"
    );
    assert!(
        (hard.cost() - soft.cost()).abs() <= 1e-8 * hard.cost(),
        "{} vs {}",
        hard.cost(),
        soft.cost()
    );
}
