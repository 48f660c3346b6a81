//! Thrusters, allocation, disturbances, sensors and references of `oc_bluerov2`,
//! against values computed by hand (with the table's four digits, 0.7071).
#![allow(clippy::approx_constant, clippy::needless_range_loop)]

use oc_bluerov2::thrusters::BLUEROV2_ALLOCATION;
use oc_bluerov2::{
    AllocationMode, Allocator, Disturbance, DisturbanceConfig, GaussMarkovCurrent, Lemniscate,
    PeriodicForce, SensorConfig, Sensors, ThrusterConfig, Thrusters, TrainingTrajectory,
    Trajectory,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const LO: f64 = -39.9;
const HI: f64 = 51.5;

/// `B t` computed directly from the table (not through the crate's matrix).
fn wrench_of(t: &[f64; 6]) -> [f64; 6] {
    core::array::from_fn(|i| (0..6).map(|j| BLUEROV2_ALLOCATION[i][j] * t[j]).sum())
}

fn within_limits(t: &[f64; 6]) -> bool {
    t.iter().all(|&v| (LO - 1e-12..=HI + 1e-12).contains(&v))
}

#[test]
fn the_allocator_reproduces_a_wrench_within_the_limits() {
    let alloc = Allocator::bluerov2();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut worst: f64 = 0.0;
    for _ in 0..1000 {
        let tau = [
            rng.random_range(-40.0..40.0),
            rng.random_range(-40.0..40.0),
            rng.random_range(-40.0..40.0),
            rng.random_range(-5.0..5.0),
        ];
        let a = alloc.allocate4(&tau).unwrap();
        let w = wrench_of(&a.thrust);
        assert!(within_limits(&a.thrust), "{:?}", a.thrust);
        if a.saturated {
            continue;
        }
        for (k, &row) in [0usize, 1, 2, 5].iter().enumerate() {
            worst = worst.max((w[row] - tau[k]).abs());
        }
        assert_eq!(a.scale, 1.0);
    }
    println!("largest wrench error of unsaturated allocations: {worst:.2e}");
    assert!(worst < 1e-9);

    // Six DOF: B has rank 5, its pitch row is (0.0513 / 0.7071) X − 0.0025 Z; a wrench in the
    // range of B is reproduced exactly.
    let alloc6 = Allocator::new(ThrusterConfig::bluerov2(), AllocationMode::Dof6).unwrap();
    let (x, z) = (5.0, 8.0);
    let tau = [x, -3.0, z, 0.2, 0.0513 / 0.7071 * x - 0.0025 * z, 1.0];
    let a = alloc6.allocate(&tau).unwrap();
    assert!(!a.saturated && within_limits(&a.thrust));
    let w = wrench_of(&a.thrust);
    for i in 0..6 {
        assert!(
            (w[i] - tau[i]).abs() < 1e-9,
            "row {i}: {} vs {}",
            w[i],
            tau[i]
        );
    }
}

#[test]
fn five_dof_allocation_holds_roll_and_leaves_the_pitch_of_the_frame() {
    // Dof5 reproduces X, Y, Z, N with K = 0; the pitch moment is the frame's, by hand from the
    // table: M = (0.0513 / 0.7071) X − 0.0025 Z.
    let alloc = Allocator::new(ThrusterConfig::bluerov2(), AllocationMode::Dof5).unwrap();
    let tau = [12.0, -20.0, 6.0, 1.5];
    let a = alloc.allocate4(&tau).unwrap();
    assert!(!a.saturated && within_limits(&a.thrust));
    let w = wrench_of(&a.thrust);
    for (k, &row) in [0usize, 1, 2, 5].iter().enumerate() {
        assert!(
            (w[row] - tau[k]).abs() < 1e-9,
            "row {row}: {} vs {}",
            w[row],
            tau[k]
        );
    }
    assert!(w[3].abs() < 1e-9, "roll moment {}", w[3]);
    let pitch = 0.0513 / 0.7071 * tau[0] - 0.0025 * tau[2];
    assert!(
        (w[4] - pitch).abs() < 1e-9,
        "pitch moment {} vs {pitch}",
        w[4]
    );
    // Four DOF leaves the roll moment of the sway force, −(0.0513 / 0.7071) Y.
    let a4 = Allocator::bluerov2().allocate4(&tau).unwrap();
    let w4 = wrench_of(&a4.thrust);
    assert!(
        (w4[3] - (-(0.0513 / 0.7071) * tau[1])).abs() < 0.05,
        "roll {}",
        w4[3]
    );
}

#[test]
fn the_allocator_saturates_gracefully_keeping_the_direction() {
    let alloc = Allocator::bluerov2();
    // Pure surge of 200 N. By hand: t* = ±X/(4·0.7071) on T0..T3, the null-space base is the
    // box centre 5.8 N on T0..T3, so the limit is 5.8 + α X/2.8284 = 51.5 (and −39.9 on the
    // reversed pair, the same α): X_max = 45.7 · 4 · 0.7071 = 129.258 N.
    let a = alloc.allocate4(&[200.0, 0.0, 0.0, 0.0]).unwrap();
    let w = wrench_of(&a.thrust);
    println!(
        "200 N surge: scale {:.5}, achieved X = {:.4} N",
        a.scale, w[0]
    );
    assert!(a.saturated);
    assert!((w[0] - 45.7 * 4.0 * 0.7071).abs() < 1e-9);
    assert!(w[1].abs() < 1e-9 && w[2].abs() < 1e-9 && w[5].abs() < 1e-9);

    // Random large wrenches: limits hold, the produced wrench is α τ (direction kept) and at
    // least one thruster is at a limit (α is the largest feasible).
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut min_scale: f64 = 1.0;
    for _ in 0..1000 {
        let tau = [
            rng.random_range(-300.0..300.0),
            rng.random_range(-300.0..300.0),
            rng.random_range(-200.0..200.0),
            rng.random_range(-40.0..40.0),
        ];
        let a = alloc.allocate4(&tau).unwrap();
        assert!(within_limits(&a.thrust));
        let w = wrench_of(&a.thrust);
        for (k, &row) in [0usize, 1, 2, 5].iter().enumerate() {
            assert!((w[row] - a.scale * tau[k]).abs() < 1e-9);
        }
        if a.saturated {
            let at_limit = a
                .thrust
                .iter()
                .any(|&t| (t - HI).abs() < 1e-9 || (t - LO).abs() < 1e-9);
            assert!(at_limit, "{:?}", a.thrust);
        }
        min_scale = min_scale.min(a.scale);
    }
    println!("smallest scale over the random large wrenches: {min_scale:.4}");
    assert!(min_scale > 0.0);
    assert!(alloc.allocate4(&[f64::NAN, 0.0, 0.0, 0.0]).is_err());
}

#[test]
fn the_thruster_lag_is_the_exact_first_order_response() {
    let mut th = Thrusters::new(ThrusterConfig::bluerov2()).unwrap();
    let h = 0.001;
    let cmd = [10.0, -10.0, 100.0, -100.0, 0.0, 5.0];
    let mut worst: f64 = 0.0;
    for n in 1..=1000 {
        th.step(&cmd, h);
        let decay = (-(n as f64) * h / 0.2).exp();
        // Commands beyond the limits are clamped first.
        let target = [10.0, -10.0, HI, LO, 0.0, 5.0];
        for i in 0..6 {
            worst = worst.max((th.thrust()[i] - target[i] * (1.0 - decay)).abs());
        }
    }
    println!("lag: largest deviation from c (1 − e^(−t/0.2)) over 1 s: {worst:.2e}");
    assert!(worst < 1e-12);
    // One time constant: 63.2 %.
    let mut th = Thrusters::new(ThrusterConfig::bluerov2()).unwrap();
    th.step(&[10.0; 6], 0.2);
    assert!((th.thrust()[0] - 10.0 * (1.0 - (-1.0f64).exp())).abs() < 1e-12);
}

#[test]
fn disturbances_are_reproducible_and_have_their_statistics() {
    let config = DisturbanceConfig {
        constant_force: [10.0, 10.0, 10.0],
        periodic: Some(PeriodicForce {
            amplitude: [2.0, 0.0, 0.0],
            omega: 1.0,
            phase: [0.0; 3],
        }),
        current: Some(GaussMarkovCurrent {
            initial: [0.0; 3],
            mu: 1.0,
            sigma: [0.1, 0.1, 0.1],
            max_speed: 10.0,
        }),
        step: None,
        seed: 7,
    };
    let run = |seed: u64| {
        let mut d = Disturbance::new(DisturbanceConfig { seed, ..config }).unwrap();
        (0..200_000)
            .map(|_| {
                d.step(0.01);
                d.current_ned()
            })
            .collect::<Vec<_>>()
    };
    let a = run(7);
    assert_eq!(a, run(7));
    assert_ne!(a, run(8));
    // Stationary standard deviation σ / √(2μ) = 0.0707 m/s.
    let n = a.len() as f64;
    let var = a.iter().map(|c| c[0] * c[0]).sum::<f64>() / n;
    println!("current std {:.4} m/s (theory 0.0707)", var.sqrt());
    assert!((var.sqrt() - 0.1 / 2f64.sqrt()).abs() < 0.005);

    // Inertial force in the body frame: heading east, north force = −y body; periodic part.
    let d = Disturbance::new(DisturbanceConfig {
        current: None,
        ..config
    })
    .unwrap();
    let mut x = [0.0; 12];
    x[5] = core::f64::consts::FRAC_PI_2;
    let t = 0.5;
    let p = d.params(t, &x);
    let fx = 10.0 + 2.0 * t.sin();
    assert!((p[0] - 10.0).abs() < 1e-12, "{p:?}"); // east force → body x
    assert!((p[1] + fx).abs() < 1e-12);
    assert!((p[2] - 10.0).abs() < 1e-12);
}

#[test]
fn sensors_are_reproducible_at_their_rates() {
    let x: [f64; 12] = core::array::from_fn(|i| i as f64 * 0.1);
    let mut ideal = Sensors::new(SensorConfig::ideal()).unwrap();
    assert_eq!(ideal.measure(0.0, &x), x);

    let measure_all = |seed: u64| {
        let mut s = Sensors::new(SensorConfig::realistic(seed)).unwrap();
        (0..2000)
            .map(|k| s.measure(k as f64 * 0.05, &x))
            .collect::<Vec<_>>()
    };
    let a = measure_all(3);
    assert_eq!(a, measure_all(3));
    assert_ne!(a, measure_all(4));
    // Pose at 10 Hz when measured at 20 Hz: every second sample is held.
    for k in (0..a.len() - 1).step_by(2) {
        assert_eq!(a[k][..6], a[k + 1][..6]);
        assert_ne!(a[k][6..], a[k + 1][6..]);
    }
    // Noise level of the position: σ = 2 cm.
    let n = (a.len() / 2) as f64;
    let var = a
        .iter()
        .step_by(2)
        .map(|m| (m[0] - x[0]).powi(2))
        .sum::<f64>()
        / n;
    println!("position noise std {:.4} m (configured 0.02)", var.sqrt());
    assert!((var.sqrt() - 0.02).abs() < 0.003);
}

#[test]
fn references_have_consistent_derivatives() {
    let lem = Lemniscate::default();
    let r0 = lem.sample(0.0);
    assert_eq!(r0.position, [2.0, 0.0, 1.0]);
    let tr = TrainingTrajectory::default();
    assert_eq!(tr.duration(), 40.0);
    let h = 1e-5;
    for traj in [&lem as &dyn Trajectory, &tr] {
        for k in 0..400 {
            let t = 0.1 * k as f64 + 0.013;
            let (a, b) = (traj.sample(t - h), traj.sample(t + h));
            let r = traj.sample(t);
            for i in 0..3 {
                let v = (b.position[i] - a.position[i]) / (2.0 * h);
                let acc = (b.velocity[i] - a.velocity[i]) / (2.0 * h);
                assert!((v - r.velocity[i]).abs() < 1e-6, "{} t={t}", traj.name());
                assert!(
                    (acc - r.acceleration[i]).abs() < 1e-5,
                    "{} t={t}",
                    traj.name()
                );
            }
            assert!(((b.psi - a.psi) / (2.0 * h) - r.psi_rate).abs() < 1e-6);
        }
    }
    // One DOF at a time, continuous at the window edges.
    for t in [0.0, 10.0, 20.0, 30.0, 40.0] {
        let r = tr.sample(t);
        assert!((r.position[0]).abs() < 1e-12 && r.position[1].abs() < 1e-12);
        assert!((r.position[2] - 1.0).abs() < 1e-12 && r.psi.abs() < 1e-12);
        assert!(r.velocity.iter().all(|v| v.abs() < 1e-12) && r.psi_rate.abs() < 1e-12);
    }
    let r = tr.sample(15.0);
    assert_eq!(tr.active_dof(15.0), Some(1));
    assert!(r.position[0] == 0.0 && r.position[1] != 0.0 && r.psi == 0.0);
}

/// A failed thruster produces nothing whatever it is commanded; an allocator that knows of it
/// reproduces the wrench with the other five and commands it zero.
#[test]
fn a_failed_thruster_is_dead_and_the_informed_allocator_works_around_it() {
    let cfg = ThrusterConfig::bluerov2();
    let mut th = Thrusters::new(cfg).unwrap();
    th.step(&[10.0; 6], 1.0);
    th.fail(0);
    th.step(&[30.0; 6], 1.0);
    assert_eq!(th.thrust()[0], 0.0);
    assert!(th.thrust()[1] > 20.0);
    let a = Allocator::without_thruster(cfg, AllocationMode::Dof5, 0).unwrap();
    let tau = [12.0, -8.0, 5.0, 1.5];
    let out = a.allocate4(&tau).unwrap();
    assert_eq!(out.thrust[0], 0.0);
    assert_eq!(out.scale, 1.0);
    // The five live thrusters, through the full matrix, give the commanded wrench.
    let w = wrench_of(&out.thrust);
    for (i, r) in [0, 1, 2, 5].into_iter().enumerate() {
        assert!(
            (w[r] - tau[i]).abs() < 1e-9,
            "row {r}: {} vs {}",
            w[r],
            tau[i]
        );
    }
    assert!(w[3].abs() < 1e-9, "roll moment {}", w[3]);
    // A vertical thruster cannot be allocated around in Dof5 (Z and K need both).
    assert!(Allocator::without_thruster(cfg, AllocationMode::Dof5, 4).is_err());
}
