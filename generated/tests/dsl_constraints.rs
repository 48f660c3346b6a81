//! A model with constraints of its own (`#[path_constraints]`, `#[terminal_constraints]`): the
//! rows the macro declares, their exact Jacobians and curvature against central differences,
//! and a solve that meets them.
#![deny(warnings)]

use oc::constraint_derivatives::{
    path_constraints_hessian, path_constraints_linearise, terminal_constraints_hessian,
    terminal_constraints_linearise, RowEntry,
};
use oc::integrator::{Curvature, Tape};
use oc::model::{Constraints, DeclaredConstraint};
use oc::nalgebra::{SMatrix, SVector};
use oc::sqp::{ConstraintSet, Hessian, SolverConfig, SqpStatus};

/// A cart on a rail with a wall ahead: the power the motor may deliver, a soft gap to the wall,
/// and at the end a speed limit and a row that is off until bounded at run time.
#[oc::model]
pub mod cart {
    use oc::Scalar;

    /// Position and speed.
    #[states]
    pub struct State<S> {
        /// Position (m).
        pub pos: S,
        /// Speed (m/s).
        pub vel: S,
    }

    /// The motor's force.
    #[controls]
    pub struct Control<S> {
        /// Force (N).
        #[bounds(-5.0, 5.0)]
        pub force: S,
    }

    /// Mass and the wall's position.
    #[params]
    pub struct Params<S> {
        /// Mass (kg).
        #[default(1.0)]
        pub mass: S,
        /// Position of the wall (m).
        #[default(1.5)]
        pub wall: S,
    }

    /// Power and the gap to the wall.
    #[path_constraints]
    pub struct Path<S> {
        /// Mechanical power `force · vel` (W).
        #[bounds(-2.0, 2.0)]
        pub power: S,
        /// Gap to the wall (m), soft.
        #[lower(0.0)]
        #[soft(l1 = 50.0, l2 = 10.0)]
        pub gap: S,
    }

    /// Kinetic energy at the end, and a spare row.
    #[terminal_constraints]
    pub struct End<S> {
        /// Kinetic energy per unit mass `vel²/2` (J/kg).
        #[upper(0.005)]
        pub energy: S,
        /// Position, not imposed unless bounded.
        #[bounds(-inf, inf)]
        pub spare: S,
    }

    /// A frictionless cart with quadratic drag.
    pub fn dynamics<S: Scalar>(x: &State<S>, u: &Control<S>, p: &Params<S>) -> State<S> {
        State {
            pos: x.vel,
            vel: (u.force - x.vel * x.vel.abs() * 0.1) / p.mass,
        }
    }

    /// Power and gap.
    pub fn path_constraints<S: Scalar>(x: &State<S>, u: &Control<S>, p: &Params<S>) -> Path<S> {
        Path {
            power: u.force * x.vel,
            gap: p.wall - x.pos - x.vel * x.vel * 0.05,
        }
    }

    /// Energy and position.
    pub fn terminal_constraints<S: Scalar>(x: &State<S>, _p: &Params<S>) -> End<S> {
        End {
            energy: x.vel * x.vel * 0.5,
            spare: x.pos,
        }
    }
}

use cart::{Model, NP, NU, NX};
const NZ: usize = NX + NU;
const DEFAULTS: [f64; NP] = <Model as oc::model::Dynamics<NX, NU, NP>>::PARAM_DEFAULTS;

#[test]
fn the_macro_declares_the_rows_with_their_defaults() {
    let path = <Model as Constraints<NX, NU, NP>>::PATH_CONSTRAINTS;
    assert_eq!(
        path,
        &[
            DeclaredConstraint {
                name: "power",
                lower: -2.0,
                upper: 2.0,
                soft: None
            },
            DeclaredConstraint {
                name: "gap",
                lower: 0.0,
                upper: f64::INFINITY,
                soft: Some([50.0, 10.0])
            },
        ]
    );
    let end = <Model as Constraints<NX, NU, NP>>::TERMINAL_CONSTRAINTS;
    assert_eq!(end.len(), 2);
    assert_eq!(
        (end[1].lower, end[1].upper),
        (f64::NEG_INFINITY, f64::INFINITY)
    );
    const { assert!(<Model as Constraints<NX, NU, NP>>::STATE_PATH_ROWS == 0) };
}

/// `h` at `z = (x, u)` with the default slots, by the model's own function.
fn h(z: &SVector<f64, NZ>) -> [f64; 2] {
    let p = DEFAULTS;
    let mut out = [0.0; 2];
    Model::path_constraints(&[z[0], z[1]], &[z[2]], &p, &mut |i, v| out[i] = v);
    out
}

fn jacobian(z: &SVector<f64, NZ>) -> SMatrix<f64, 2, NZ> {
    let p = SVector::<f64, NP>::from(DEFAULTS);
    let mut j = SMatrix::<f64, 2, NZ>::repeat(f64::NAN);
    let (x, u) = (SVector::from([z[0], z[1]]), SVector::from([z[2]]));
    path_constraints_linearise::<Model, NX, NU, NP>(&x, &u, &p, |i, e| {
        if let RowEntry::Derivative { column, value } = e {
            j[(i, column)] = value;
        }
    });
    j
}

#[test]
fn the_rows_jacobians_and_curvature_match_central_differences() {
    let p = SVector::<f64, NP>::from(DEFAULTS);
    let mut tape = Tape::with_capacity(0);
    let mu = [0.7, -1.3];
    for seed in 0..10 {
        let z = SVector::<f64, NZ>::from_fn(|i, _| ((seed * 7 + i * 3) % 11) as f64 / 5.0 - 1.0);
        let j = jacobian(&z);
        let eps = 1e-6;
        let mut curv = Curvature::<NX, NU>::default();
        let (x, u) = (SVector::from([z[0], z[1]]), SVector::from([z[2]]));
        path_constraints_hessian::<Model, NX, NU, NP>(&x, &u, &p, &mu, &mut tape, &mut curv);
        let exact = |r: usize, c: usize| match (r < NX, c < NX) {
            (true, true) => curv.xx[(r, c)],
            (false, true) => curv.ux[(r - NX, c)],
            (true, false) => curv.ux[(c - NX, r)],
            (false, false) => curv.uu[(r - NX, c - NX)],
        };
        for c in 0..NZ {
            let (mut zp, mut zm) = (z, z);
            zp[c] += eps;
            zm[c] -= eps;
            let (hp, hm) = (h(&zp), h(&zm));
            let (jp, jm) = (jacobian(&zp), jacobian(&zm));
            for i in 0..2 {
                let fd = (hp[i] - hm[i]) / (2.0 * eps);
                assert!((fd - j[(i, c)]).abs() < 1e-7, "dh{i}/dz{c}");
            }
            for r in 0..NZ {
                let fd = (mu[0] * (jp[(0, r)] - jm[(0, r)]) + mu[1] * (jp[(1, r)] - jm[(1, r)]))
                    / (2.0 * eps);
                assert!((fd - exact(r, c)).abs() < 1e-6, "curvature ({r},{c})");
            }
        }
        // Terminal: energy and position.
        let mut jn = SMatrix::<f64, 2, NX>::zeros();
        terminal_constraints_linearise::<Model, NX, NU, NP>(&x, &p, |i, e| {
            if let RowEntry::Derivative { column, value } = e {
                jn[(i, column)] = value;
            }
        });
        assert_eq!(jn, SMatrix::<f64, 2, NX>::new(0.0, x[1], 1.0, 0.0));
        let hn = terminal_constraints_hessian::<Model, NX, NU, NP>(&x, &p, &mu, &mut tape);
        assert_eq!(hn, SMatrix::<f64, NX, NX>::new(0.0, 0.0, 0.0, mu[0]));
    }
}

#[test]
fn a_solve_meets_the_models_rows() {
    for hessian in [Hessian::GaussNewton, Hessian::Exact] {
        let mut config = SolverConfig::new(30, 0.1);
        config.sqp.hessian = hessian;
        let mut s = cart::Solver::new(config).expect("valid");
        assert_eq!(s.constraint_name(ConstraintSet::Path, 1), Some("gap"));
        assert_eq!(
            s.constraint_name(ConstraintSet::Terminal, 0),
            Some("energy")
        );
        // Drive to the wall and beyond: the soft gap gives way only as much as it pays.
        s.set_reference_all(&SVector::from([2.0, 0.0, 0.0]))
            .expect("finite");
        s.set_weight_all(&SMatrix::from_diagonal(&SVector::from([10.0, 0.1, 0.01])))
            .expect("psd");
        s.set_terminal_reference(&SVector::from([2.0, 0.0]))
            .expect("finite");
        let stats = s.solve();
        assert_eq!(stats.status, SqpStatus::Converged, "{hessian:?}: {stats:?}");
        let (xs, us) = (s.states(), s.controls());
        for k in 0..30 {
            let power = us[k][0] * xs[k][1];
            assert!(power.abs() <= 2.0 + 1e-7, "stage {k}: power {power}");
        }
        assert!(0.5 * xs[30][1].powi(2) <= 0.005 + 1e-7);
        // The declared L1 weight is above the gap's multiplier: the soft gap holds exactly.
        let gap = |s: &cart::Solver| {
            (0..30)
                .map(|k| 1.5 - s.states()[k][0] - 0.05 * s.states()[k][1].powi(2))
                .fold(f64::INFINITY, f64::min)
        };
        assert!(gap(&s) >= -1e-7, "{hessian:?}: gap {}", gap(&s));
        assert!(stats.soft_violation.is_none(), "{:?}", stats.soft_violation);
        // A cheap slack gives way, and the statistics name the row.
        let cheap = Some(oc::qp::SlackPenalty { l1: 0.1, l2: 1.0 });
        s.set_constraint_softness(ConstraintSet::Path, None, 1, cheap, cheap)
            .expect("valid penalty");
        let stats = s.solve();
        assert_eq!(stats.status, SqpStatus::Converged, "{hessian:?}: {stats:?}");
        let worst = stats.soft_violation.expect("the gap gives way");
        assert_eq!((worst.set, worst.index), (ConstraintSet::Path, 1));
        assert!((worst.amount + gap(&s)).abs() < 1e-9, "{worst:?}");
        // The spare terminal row, bounded now, holds the end position.
        s.set_constraint_bounds(ConstraintSet::Terminal, None, 1, f64::NEG_INFINITY, 1.2)
            .expect("valid bounds");
        let stats = s.solve();
        assert_eq!(stats.status, SqpStatus::Converged, "{hessian:?}: {stats:?}");
        assert!(s.states()[30][0] <= 1.2 + 1e-7);
    }
}
