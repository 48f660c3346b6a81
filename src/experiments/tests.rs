//! Checks of the experiments' glue against independent references: the truth mapping against
//! the plant's own equations, the delivered-wrench model against the simulated thrusters.

use oc_bluerov2::{bluerov2, bluerov2_plant as plant};
use oc_bluerov2::{ThrusterConfig, Thrusters};
use oc_runtime::model::Dynamics;
use oc_runtime::sim::{ned_to_body, rotation};

use super::truth;
use oc_bluerov2::mpc::DeliveredWrench;

const F_NED: [f64; 3] = [10.0, -7.0, 6.0];

/// The controller model with the truth slots, and the plant with the same disturbance, at the
/// state `x` under the wrench `tau = [X, Y, Z, N]`, plus the plant's roll and pitch moments
/// `k`, `m`.
fn both(x: &[f64; 12], tau: [f64; 4], k: f64, m: f64) -> ([f64; 12], [f64; 12]) {
    let slots: [f64; bluerov2::NP] = truth::slots(x, &F_NED).into();
    let ctrl = bluerov2::Model::rhs(x, &tau, &slots);
    let r = rotation(x[3], x[4], x[5]);
    let f = ned_to_body(&r, &F_NED);
    let env = [f[0], f[1], f[2], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let pl = plant::Model::rhs(x, &[tau[0], tau[1], tau[2], k, m, tau[3]], &env);
    (ctrl, pl)
}

fn state(dof: usize, speed: f64) -> [f64; 12] {
    let mut x = [0.0; 12];
    x[0] = 1.0;
    x[2] = 2.0;
    x[5] = 0.7; // any heading: the disturbance is rotated into the body frame
    x[dof] = speed;
    x
}

#[test]
fn the_truth_slots_make_the_controller_model_accelerate_like_the_plant() {
    let tau = [12.0, -9.0, 5.0, 1.5];
    // Both mass matrices are diagonal (the plant's centre of gravity is its origin), so in every
    // actuated DOF the controller model with the truth slots must accelerate as the plant does,
    // at any speed, heading and tilt, if the mapping of mass, damping, buoyancy and disturbance
    // is right.
    for (dof, speed) in [
        (6, 0.6),
        (6, -0.3),
        (7, 0.5),
        (7, -0.8),
        (8, 0.35),
        (8, -0.5),
        (11, 0.4),
        (11, -0.9),
    ] {
        for (phi, theta) in [(0.0, 0.0), (0.05, -0.08)] {
            let mut x = state(dof, speed);
            (x[3], x[4]) = (phi, theta);
            let (c, p) = both(&x, tau, 0.0, 0.0);
            assert!(
                (c[dof] - p[dof]).abs() < 1e-9 * p[dof].abs().max(1.0),
                "state {dof} at {speed}, tilt ({phi}, {theta}): controller {} plant {}",
                c[dof],
                p[dof]
            );
        }
    }
}

#[test]
fn the_delivered_wrench_is_the_mean_of_what_the_thrusters_produce() {
    // The plant's thrusters at 1 ms against the closed-form mean over each 50 ms period.
    let cfg = ThrusterConfig::bluerov2();
    let mut thrusters = Thrusters::new(cfg).unwrap();
    let mut model = DeliveredWrench::new(cfg.time_constant, 0.05);
    let alloc = oc_bluerov2::Allocator::bluerov2();
    let commands = [
        [20.0, -10.0, 5.0, 2.0],
        [20.0, -10.0, 5.0, 2.0],
        [-15.0, 8.0, 0.0, -1.0],
    ];
    for cmd in commands.iter().cycle().take(12) {
        let a = alloc.allocate4(cmd).unwrap();
        let mean = model.apply(&[a.wrench[0], a.wrench[1], a.wrench[2], a.wrench[5]]);
        let mut sum = [0.0; 6];
        for _ in 0..50 {
            // The plant integrates with the thrust at the end of each millisecond.
            let before = thrusters.wrench();
            thrusters.step(&a.thrust, 0.001);
            let after = thrusters.wrench();
            for i in 0..6 {
                sum[i] += 0.5 * (before[i] + after[i]) / 50.0;
            }
        }
        for (j, row) in [0usize, 1, 2, 5].iter().enumerate() {
            assert!(
                (mean[j] - sum[*row]).abs() < 1e-3 * (1.0 + sum[*row].abs()),
                "DOF {row}: model {} thrusters {}",
                mean[j],
                sum[*row]
            );
        }
    }
}

/// The controllers `oc` runs by default are built with Table II: read back from each controller,
/// not from the constants it was made of.
#[test]
fn the_default_controllers_are_built_with_table_ii() {
    use super::controllers::Kind;
    use super::cost::{PAPER_INPUT_SCALE, TABLE_II_HORIZON};
    let crate::commands::sim::Experiment::Lemniscate { common, .. } =
        crate::commands::sim::default_args().experiment
    else {
        panic!("the default is the lemniscate");
    };
    let scenario = common.scenario(10.0).unwrap();
    let reference = super::lemniscate::reference();
    let q = [
        300.0, 300.0, 150.0, 10.0, 10.0, 150.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0,
    ];
    let r_paper = [1.0, 1.0, 1.0, 0.5];
    for kind in Kind::ALL {
        let c = super::build(kind, &scenario, &reference).unwrap();
        let Some(s) = c.mpc_settings() else {
            assert!(kind.is_pid(), "{kind:?} has no MPC settings");
            continue;
        };
        assert_eq!(s.horizon, 60, "{kind:?}");
        assert_eq!(s.horizon, TABLE_II_HORIZON);
        assert_eq!(s.dt, 0.05, "{kind:?}");
        assert_eq!(s.cost.q, q, "{kind:?}");
        assert_eq!(s.cost.q_terminal, q, "{kind:?}");
        for i in 0..4 {
            // R on the wrench times k² is Table II's R on the paper's inputs.
            let back = s.cost.r[i] * PAPER_INPUT_SCALE[i].powi(2);
            assert!(
                (back - r_paper[i]).abs() < 1e-12,
                "{kind:?} R[{i}] = {back}"
            );
        }
    }
}

/// Every slot's truth lies strictly inside the identification's limits, at any attitude, under
/// the experiments' disturbances (10 N along NED x, y, z; the training's 5 N).
#[test]
fn every_true_slot_lies_strictly_inside_the_slot_limits() {
    let limits = super::controllers::slot_limits();
    let names = <bluerov2::Model as Dynamics<12, 4, { bluerov2::NP }>>::PARAM_NAMES;
    for force in [[10.0, 10.0, 10.0], [5.0, 5.0, 5.0], [-10.0, 10.0, -10.0]] {
        for (phi, theta, psi) in [(0.0, 0.0, 0.0), (0.1, -0.1, 2.0), (-0.1, 0.1, -2.5)] {
            let mut x = [0.0; 12];
            (x[3], x[4], x[5]) = (phi, theta, psi);
            let truth = truth::slots(&x, &force);
            // The hydrodynamic and external-force slots (the obstacles' are the scene's).
            for s in 0..oc_bluerov2::IDENTIFIED_SLOTS {
                assert!(
                    limits.lower[s] < truth[s] && truth[s] < limits.upper[s],
                    "{}: truth {} outside [{}, {}]",
                    names[s],
                    truth[s],
                    limits.lower[s],
                    limits.upper[s]
                );
            }
        }
    }
    // The prior lies inside too (the identification starts from zero, not from it, but a clamp
    // to the prior's side must not be empty).
    let prior = bluerov2::Model::PARAM_DEFAULTS;
    for s in 0..bluerov2::NP {
        assert!(
            limits.lower[s] <= prior[s] && prior[s] <= limits.upper[s],
            "{}",
            names[s]
        );
    }
}
