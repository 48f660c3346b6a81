//! The vehicle's real limits as general constraints of the controller's OCP
//! (docs/constraints.md): per-thruster limits on the wrench the model takes, a depth band
//! between the surface and the seabed, and the clearance from vertical cylinders (piles,
//! another vehicle's tether) through the model's own nonlinear rows.
//!
//! The controller model's inputs are the body wrench `τ = [X, Y, Z, N]`; its ±40 N box is a
//! stand-in for what the thrusters can do. The real limit is on each thruster: with the
//! allocator's minimum-norm thrusts `t = B_c⁺ τ` ([`Allocator::thrust_map4`]), thruster `i`
//! gives `t_i = m_i'τ`, which must lie in `[−39.9, 51.5]` N (T200 at 16 V). Six rows on the
//! inputs say that exactly; they allow the full 2 × 0.7071 × 51.5 N ≈ 72.8 N of surge when
//! nothing else is asked, and less when yaw is.

use nalgebra::SVector;
use oc_runtime::model::Dynamics;
use oc_runtime::qp::{QpRow, SlackPenalty};
use oc_runtime::sqp::{ConstraintSet, LinearConstraint, SqpError};

use super::bluerov2::{Model, Solver, NP, NU, NX};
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

/// A vertical cylinder in the horizontal plane (NED north `x`, east `y`, metres).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Cylinder {
    /// North of its axis (m).
    pub x: f64,
    /// East of its axis (m).
    pub y: f64,
    /// Radius (m).
    pub radius: f64,
}

impl Cylinder {
    /// The horizontal distance of `(x, y)` from its surface (m; negative inside).
    pub fn clearance(&self, x: f64, y: f64) -> f64 {
        (x - self.x).hypot(y - self.y) - self.radius
    }
}

/// Two cylinders the controller must keep clear of by `margin` (the vehicle's half-width and a
/// safety distance): the model's rows `clearance_1`, `clearance_2`
/// (`‖(x, y) − c_i‖ − (r_i + margin) ≥ 0`), soft with the model's default weights or hard.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Obstacles {
    /// The cylinders.
    pub cylinders: [Cylinder; 2],
    /// Clearance the rows keep beyond each radius (m).
    pub margin: f64,
    /// Hard rows (an infeasible QP where a disturbance pushes the vehicle in) instead of soft.
    pub hard: bool,
}

/// The first parameter slot of the obstacles (`obstacle_1_x`).
fn first_obstacle_slot() -> usize {
    Model::PARAM_NAMES
        .iter()
        .position(|n| *n == "obstacle_1_x")
        .unwrap_or(NP - 6)
}

impl Obstacles {
    /// Writes the cylinders (with the margin on their radii) into the obstacle slots of `p`.
    pub fn write_slots(&self, p: &mut SVector<f64, NP>) {
        let s = first_obstacle_slot();
        for (i, c) in self.cylinders.iter().enumerate() {
            p[s + 3 * i] = c.x;
            p[s + 3 * i + 1] = c.y;
            p[s + 3 * i + 2] = c.radius + self.margin;
        }
    }

    /// The smallest clearance of `(x, y)` from the cylinders' surfaces, margin not counted (m).
    pub fn clearance(&self, x: f64, y: f64) -> f64 {
        self.cylinders
            .iter()
            .map(|c| c.clearance(x, y))
            .fold(f64::INFINITY, f64::min)
    }

    /// Switches the solver's clearance rows on: the cylinders into the slots of every stage
    /// (`p`: the other slots' values), the rows bounded below by 0 at every stage, and hard if
    /// asked. On `Err` the solver may hold some of it: a configuration call.
    pub fn apply(&self, solver: &mut Solver, p: &SVector<f64, NP>) -> Result<(), SqpError> {
        let mut p = *p;
        self.write_slots(&mut p);
        solver.set_params_all(&p)?;
        for index in 0..2 {
            solver.set_constraint_bounds(ConstraintSet::Path, None, index, 0.0, f64::INFINITY)?;
            if self.hard {
                solver.set_constraint_softness(ConstraintSet::Path, None, index, None, None)?;
            }
        }
        Ok(())
    }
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
    fn the_clearance_rows_are_the_distance_to_each_cylinders_surface() {
        use oc_runtime::model::Constraints;
        // The model's rows against the plain geometry of `Cylinder::clearance`.
        let obstacles = Obstacles {
            cylinders: [
                Cylinder {
                    x: 1.0,
                    y: -2.0,
                    radius: 0.3,
                },
                Cylinder {
                    x: -0.5,
                    y: 0.7,
                    radius: 0.6,
                },
            ],
            margin: 0.2,
            hard: false,
        };
        let mut p = SVector::<f64, NP>::from_column_slice(&Model::PARAM_DEFAULTS);
        obstacles.write_slots(&mut p);
        let u = [0.0; NU];
        for (x, y) in [(0.0, 0.0), (1.0, -1.0), (3.0, 2.5), (-0.5, 0.71)] {
            let mut state = [0.0; NX];
            (state[0], state[1]) = (x, y);
            let mut h = [f64::NAN; 2];
            Model::path_constraints(&state, &u, &p.into(), &mut |i, v| h[i] = v);
            for (i, c) in obstacles.cylinders.iter().enumerate() {
                let expected = c.clearance(x, y) - obstacles.margin;
                assert!((h[i] - expected).abs() < 1e-6, "({x}, {y}) row {i}");
            }
        }
        // Off by default: unbounded, so a default solver never imposes them.
        let declared = <Model as Constraints<NX, NU, NP>>::PATH_CONSTRAINTS;
        assert_eq!(declared.len(), 2);
        assert!(declared
            .iter()
            .all(|d| d.lower == f64::NEG_INFINITY && d.upper == f64::INFINITY));
        const { assert!(<Model as Constraints<NX, NU, NP>>::STATE_PATH_ROWS == 2) };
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
