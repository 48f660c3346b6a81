//! The check every large-residual test of the full SQP makes: it converges, and a solve restarted
//! at its own solution (with its multipliers) takes at most one iteration and does not move it
//! (Gauss–Newton steps that overshoot near the optimum must not drift away from it).

use nalgebra::SVector;
use oc_runtime::model::LeastSquares;
use oc_runtime::sqp::{SolveStats, Solver, SqpStatus};

/// Largest entry-wise difference between two trajectories.
pub fn max_diff<const D: usize>(a: &[SVector<f64, D>], b: &[SVector<f64, D>]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).amax())
        .fold(0.0, f64::max)
}

/// Solves from the solver's current guess, asserts `Converged`, solves again from the solution
/// and asserts `Converged` within one iteration with controls and states unchanged to 1e-8.
/// Returns the statistics of the first solve; `what` names the case in failure messages.
pub fn converges_and_stays_put<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NYN: usize,
>(
    s: &mut Solver<M, NX, NU, NP, NY, NYN>,
    what: &str,
) -> SolveStats
where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    let first = s.solve();
    assert_eq!(first.status, SqpStatus::Converged, "{what}: {first:?}");
    let (u, x) = (s.controls().to_vec(), s.states().to_vec());
    let again = s.solve();
    assert_eq!(again.status, SqpStatus::Converged, "{what}: {again:?}");
    assert!(
        again.iterations <= 1,
        "{what}: the restart took {} iterations",
        again.iterations
    );
    let (du, dx) = (max_diff(&u, s.controls()), max_diff(&x, s.states()));
    assert!(
        du < 1e-8 && dx < 1e-8,
        "{what}: the restart moved: du {du:e}, dx {dx:e}"
    );
    first
}
