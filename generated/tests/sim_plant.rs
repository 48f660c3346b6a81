//! Open-loop responses of the simulated BlueROV2 (`models/bluerov2_plant.rs`) against values
//! computed by hand from its parameters: steady speeds where thrust equals damping
//! (`−X_u u − X_u|u| u² = F`), time constants `(m − X_udot)/|X_u|` for small forces, the rise
//! speed of the net buoyancy, drift with a current, and an inertial force in the body frame.

use generated::bluerov2_plant::{self as plant_model, Model};
use oc_runtime::sim::{
    DisturbanceConfig, GaussMarkovCurrent, Plant, PlantConfig, PLANT_NU, PLANT_NX,
};

/// Heave force that cancels the net buoyancy at level attitude (`B − W`, N).
const BUOYANCY: f64 = plant_model::B - plant_model::W;

/// The positive root of `lin v + quad v² = f` (lin, quad, f > 0).
fn steady_speed(lin: f64, quad: f64, f: f64) -> f64 {
    (-lin + (lin * lin + 4.0 * quad * f).sqrt()) / (2.0 * quad)
}

fn plant(control_dt: f64, disturbance: DisturbanceConfig) -> Plant<Model> {
    let config = PlantConfig {
        control_dt,
        inner_dt: 0.001,
        disturbance,
        ..PlantConfig::default()
    };
    Plant::new(config, &[0.0; PLANT_NX]).expect("valid plant")
}

/// Applies the wrench `tau` for `seconds` and returns the time series of state `index`.
fn response(tau: [f64; PLANT_NU], seconds: f64, control_dt: f64, index: usize) -> Vec<f64> {
    let mut p = plant(control_dt, DisturbanceConfig::none());
    let n = (seconds / control_dt).round() as usize;
    let mut out = Vec::with_capacity(n + 1);
    out.push(p.state()[index]);
    for _ in 0..n {
        p.step_wrench(&tau).expect("finite");
        out.push(p.state()[index]);
    }
    out
}

/// Time (s) at which the series first reaches `level` (linear interpolation between samples).
fn crossing(series: &[f64], dt: f64, level: f64) -> f64 {
    for k in 1..series.len() {
        if series[k] >= level {
            let f = (level - series[k - 1]) / (series[k] - series[k - 1]);
            return (k as f64 - 1.0 + f) * dt;
        }
    }
    panic!("level {level} not reached");
}

#[test]
fn surge_under_10_n_settles_where_thrust_equals_damping() {
    let series = response([10.0, 0.0, BUOYANCY, 0.0, 0.0, 0.0], 60.0, 0.05, 6);
    let u = *series.last().unwrap();
    let expected = steady_speed(11.7391, 18.18, 10.0);
    println!("surge 10 N: u = {u:.7} m/s, analytic {expected:.7}");
    assert!((expected - 0.48598).abs() < 1e-4);
    assert!((u - expected).abs() < 1e-5, "{u} vs {expected}");
}

#[test]
fn surge_time_constant_is_inertia_over_linear_damping() {
    // 0.01 N: the quadratic term changes the damping by 0.13 %.
    let f = 0.01;
    let dt = 0.001;
    let series = response([f, 0.0, BUOYANCY, 0.0, 0.0, 0.0], 8.0, dt, 6);
    let u_ss = steady_speed(11.7391, 18.18, f);
    let tau = crossing(&series, dt, (1.0 - (-1.0f64).exp()) * u_ss);
    let expected = (plant_model::M - plant_model::X_UDOT) / 11.7391;
    println!("surge time constant {tau:.4} s, analytic {expected:.4} s");
    assert!(
        (tau - expected).abs() / expected < 0.01,
        "{tau} vs {expected}"
    );
}

#[test]
fn heave_settles_and_rises_with_the_net_buoyancy() {
    let series = response([0.0, 0.0, 10.0 + BUOYANCY, 0.0, 0.0, 0.0], 20.0, 0.05, 8);
    let w = *series.last().unwrap();
    let expected = steady_speed(31.8678, 36.99, 10.0);
    println!("heave 10 N: w = {w:.7} m/s, analytic {expected:.7}");
    assert!((w - expected).abs() < 1e-6, "{w} vs {expected}");

    // Time constant for a small force.
    let dt = 0.001;
    let series = response([0.0, 0.0, 0.01 + BUOYANCY, 0.0, 0.0, 0.0], 4.0, dt, 8);
    let tau = crossing(
        &series,
        dt,
        (1.0 - (-1.0f64).exp()) * steady_speed(31.8678, 36.99, 0.01),
    );
    let expected = (plant_model::M - plant_model::Z_WDOT) / 31.8678;
    println!("heave time constant {tau:.4} s, analytic {expected:.4} s");
    assert!((tau - expected).abs() / expected < 0.01);

    // No input: the vehicle rises (−z) at the speed where damping equals the 0.66 N.
    let series = response([0.0; 6], 20.0, 0.05, 8);
    let w = *series.last().unwrap();
    let expected = -steady_speed(31.8678, 36.99, 0.66);
    println!("free rise: w = {w:.7} m/s, analytic {expected:.7}");
    assert!((w - expected).abs() < 1e-6, "{w} vs {expected}");
}

#[test]
fn yaw_under_1_n_m_settles_where_moment_equals_damping() {
    let series = response([0.0, 0.0, BUOYANCY, 0.0, 0.0, 1.0], 10.0, 0.05, 11);
    let r = *series.last().unwrap();
    let expected = steady_speed(5.0, 1.55, 1.0);
    println!("yaw 1 N m: r = {r:.7} rad/s, analytic {expected:.7}");
    assert!((r - expected).abs() < 1e-6, "{r} vs {expected}");

    let dt = 0.001;
    let series = response([0.0, 0.0, BUOYANCY, 0.0, 0.0, 0.001], 2.0, dt, 11);
    let tau = crossing(
        &series,
        dt,
        (1.0 - (-1.0f64).exp()) * steady_speed(5.0, 1.55, 0.001),
    );
    let expected = (plant_model::IZ - plant_model::N_RDOT) / 5.0;
    println!("yaw time constant {tau:.4} s, analytic {expected:.4} s");
    assert!((tau - expected).abs() / expected < 0.01);
}

#[test]
fn a_current_carries_the_vehicle_at_its_speed() {
    // Zero thrust (buoyancy cancelled), 0.2 m/s current to the north: the relative velocity
    // decays to zero, so the ground speed becomes the current's.
    let current = GaussMarkovCurrent {
        initial: [0.2, 0.0, 0.0],
        mu: 1e-12,
        sigma: [0.0; 3],
        max_speed: 1.0,
    };
    let mut p = plant(
        0.05,
        DisturbanceConfig {
            current: Some(current),
            ..DisturbanceConfig::none()
        },
    );
    // 120 s: the pitch mode excited by the surge–pitch coupling of M decays with
    // |M_q| / (zg W) ≈ 20 s.
    for _ in 0..2400 {
        p.step_wrench(&[0.0, 0.0, BUOYANCY, 0.0, 0.0, 0.0]).unwrap();
    }
    let x = p.state();
    println!("drift: u = {:.7} m/s", x[6]);
    assert!((x[6] - 0.2).abs() < 1e-5);
    assert!(x[7].abs() < 1e-9 && x[11].abs() < 1e-9);
}

#[test]
fn an_inertial_force_acts_in_the_body_frame_of_the_current_attitude() {
    // Heading east (ψ = 90°), a 10 N force to the north is a −10 N sway force in the body frame.
    let mut x0 = [0.0; PLANT_NX];
    x0[5] = core::f64::consts::FRAC_PI_2;
    let config = PlantConfig {
        disturbance: DisturbanceConfig {
            constant_force: [10.0, 0.0, 0.0],
            ..DisturbanceConfig::none()
        },
        ..PlantConfig::default()
    };
    let mut p = Plant::<Model>::new(config, &x0).unwrap();
    for _ in 0..800 {
        p.step_wrench(&[0.0, 0.0, BUOYANCY, 0.0, 0.0, 0.0]).unwrap();
    }
    let x = p.state();
    let expected = steady_speed(20.0, 21.66, 10.0);
    println!(
        "north force at heading east: v = {:.7} m/s (analytic −{expected:.7}), psi = {:.2e}",
        x[7],
        x[5] - x0[5]
    );
    assert!((x[7] + expected).abs() < 1e-5, "{} vs {}", x[7], -expected);
    assert!(x[6].abs() < 1e-6);
    assert!((x[5] - x0[5]).abs() < 1e-6);
}

#[test]
fn the_thrusters_drive_the_plant_through_the_allocation_and_lag() {
    // 10 N surge through the allocator and the 0.2 s lag. The horizontal thrusters sit below
    // the origin: the allocated wrench carries a pitch moment M_thr, balanced by the restoring
    // moment zg W sin θ, and the tilted weight/buoyancy adds (B − W) sin θ to the surge force.
    let alloc = oc_runtime::sim::Allocator::bluerov2();
    let a = alloc.allocate4(&[10.0, 0.0, BUOYANCY, 0.0]).unwrap();
    assert!(!a.saturated);
    let mut p = plant(0.05, DisturbanceConfig::none());
    for _ in 0..2400 {
        p.step(&a.thrust).unwrap();
    }
    let (u, theta) = (p.state()[6], p.state()[4]);
    let theta_expected = (a.wrench[4] / (plant_model::ZG * plant_model::W)).asin();
    let u_expected = steady_speed(11.7391, 18.18, 10.0 + BUOYANCY * theta_expected.sin());
    println!(
        "surge 10 N via thrusters: pitch moment {:.4} N m, pitch {theta:.4} rad (analytic {theta_expected:.4}), u = {u:.6} m/s (analytic {u_expected:.6})",
        a.wrench[4]
    );
    assert!((theta - theta_expected).abs() < 0.01 * theta_expected);
    assert!((u - u_expected).abs() < 1e-3, "{u} vs {u_expected}");
}
