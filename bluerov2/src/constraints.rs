//! The vehicle's real limits as general constraints of the controller's OCP
//! (docs/constraints.md): per-thruster limits on the wrench the model takes, and a depth band
//! between the surface and the seabed.
//!
//! The controller model's inputs are the body wrench `τ = [X, Y, Z, N]`; its ±40 N box is a
//! stand-in for what the thrusters can do. The real limit is on each thruster: with the
//! allocator's minimum-norm thrusts `t = B_c⁺ τ` ([`Allocator::thrust_map4`]), thruster `i`
//! gives `t_i = m_i'τ`, which must lie in `[−39.9, 51.5]` N (T200 at 16 V). Six rows on the
//! inputs say that exactly; they allow the full 2 × 0.7071 × 51.5 N ≈ 72.8 N of surge when
//! nothing else is asked, and less when yaw is.

use nalgebra::SVector;
use oc_runtime::qp::{QpRow, SlackPenalty};
use oc_runtime::sqp::LinearConstraint;

use super::bluerov2::{NU, NX};
use super::thrusters::Allocator;

/// The state index of the depth `z` (NED, positive down).
pub const DEPTH: usize = 2;

/// One row per thruster, `−max_reverse ≤ m_i'τ ≤ max_forward`, named `thruster_0` …; soft with
/// `penalty` if given (a soft thrust limit lets a disturbance be answered by a brief overload
/// in the plan rather than an infeasible QP; the allocator still clips the real thrust).
pub fn thruster_limits(
    allocator: &Allocator,
    penalty: Option<SlackPenalty>,
) -> Vec<LinearConstraint<NX, NU>> {
    let m = allocator.thrust_map4();
    let cfg = allocator.config();
    (0..m.nrows())
        .map(|i| {
            let d = SVector::<f64, NU>::from_fn(|j, _| m[(i, j)]);
            let mut row = QpRow::new(SVector::zeros(), d, -cfg.max_reverse, cfg.max_forward);
            if let Some(p) = penalty {
                row = row.soft(p);
            }
            LinearConstraint::new(format!("thruster_{i}"), row)
        })
        .collect()
}

/// The depth band `surface ≤ z ≤ seabed` (metres, NED: `z` positive down), soft with
/// `penalty`: a wave or a current that pushes the vehicle across is answered, not an
/// infeasible QP.
pub fn depth_band(surface: f64, seabed: f64, penalty: SlackPenalty) -> LinearConstraint<NX, NU> {
    LinearConstraint::new("depth", QpRow::state(DEPTH, surface, seabed).soft(penalty))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::thrusters::AllocationMode;

    #[test]
    fn the_rows_are_the_thrusts_the_allocator_gives() {
        // Against the allocator itself, an independent path (its pseudo-inverse, its wrench
        // check): within the limits, the rows' values are its thrusts, and they reproduce the
        // wrench through the allocation matrix.
        for mode in [AllocationMode::Dof4, AllocationMode::Dof5] {
            let a = Allocator::new(crate::ThrusterConfig::bluerov2(), mode).unwrap();
            let rows = thruster_limits(&a, None);
            assert_eq!(rows.len(), 6);
            for tau in [
                [10.0, -5.0, 3.0, 1.0],
                [-20.0, 15.0, -8.0, -2.0],
                [0.0, 0.0, 30.0, 0.0],
            ] {
                let alloc = a.allocate4(&tau).unwrap();
                assert!(!alloc.saturated);
                let u = SVector::<f64, NU>::from_column_slice(&tau);
                for (i, r) in rows.iter().enumerate() {
                    let t = r.row.value(&SVector::zeros(), &u);
                    assert!((t - alloc.thrust[i]).abs() < 1e-12, "{mode:?} T{i}");
                }
                for (j, &dof) in [0usize, 1, 2, 5].iter().enumerate() {
                    assert!((alloc.wrench[dof] - tau[j]).abs() < 1e-9);
                }
            }
        }
    }

    #[test]
    fn a_wrench_beyond_one_thruster_violates_its_row_only_where_the_allocator_saturates() {
        let a = Allocator::bluerov2();
        let rows = thruster_limits(&a, None);
        let inside = |tau: [f64; 4]| {
            let u = SVector::<f64, NU>::from_column_slice(&tau);
            rows.iter().all(|r| {
                let t = r.row.value(&SVector::zeros(), &u);
                t >= r.row.lb && t <= r.row.ub
            })
        };
        // 60 N of surge fits four horizontal thrusters (60 / (4 × 0.7071) = 21 N each)...
        assert!(inside([60.0, 0.0, 0.0, 0.0]));
        assert!(!a.allocate4(&[60.0, 0.0, 0.0, 0.0]).unwrap().saturated);
        // ...90 N of heave does not fit two vertical ones (45 N each, > 39.9 reverse).
        assert!(!inside([0.0, 0.0, 90.0, 0.0]));
        assert!(a.allocate4(&[0.0, 0.0, 90.0, 0.0]).unwrap().saturated);
    }
}
