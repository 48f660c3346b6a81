//! Open-loop responses of the simulated BlueROV2 (`models/bluerov2_plant.rs`) against values
//! computed by hand from its parameters: steady speeds where thrust equals damping
//! (`−X_u u − X_u|u| u² = F`), time constants `(m − X_udot)/|X_u|` for small forces, the rise
//! speed of the net buoyancy, drift with a current, an inertial force in the body frame, and the
//! restoring moment of the buoyancy 0.3872 m above the centre of gravity: the stiffness
//! `Z_B ρ V g`, the pitch time constant of `J θ̈ + |M_q| θ̇ + Z_B B θ = M`, and the steady pitch
//! `asin(M_thr / (Z_B B))` under the pitch moment the thrusters' surge force carries.

use oc_bluerov2::bluerov2_plant::{self as plant_model, Model};
use oc_bluerov2::{DisturbanceConfig, GaussMarkovCurrent, Plant, PlantConfig, PLANT_NU, PLANT_NX};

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

    // No input: the vehicle rises (−z) at the speed where damping equals the net buoyancy
    // ρ V g − m g = 1028 · 0.011054 · 9.81 − 11.26 · 9.81 = 1.0155 N.
    let net_buoyancy: f64 = 1028.0 * 0.011054 * 9.81 - 11.26 * 9.81;
    assert!((net_buoyancy - 1.0155).abs() < 1e-4);
    let series = response([0.0; 6], 20.0, 0.05, 8);
    let w = *series.last().unwrap();
    let expected = -steady_speed(31.8678, 36.99, net_buoyancy);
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
    // 30 s: many surge time constants (1.1 s).
    for _ in 0..600 {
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

/// Restoring stiffness of roll and pitch by hand: the buoyancy `ρ V g` (N) times the height of
/// the centre of buoyancy above the centre of gravity, 0.3872 m.
const STIFFNESS: f64 = 0.3872 * 1028.0 * 0.011054 * 9.81;

#[test]
fn a_constant_pitch_or_roll_moment_tilts_the_plant_by_its_restoring_stiffness() {
    assert!((STIFFNESS - 43.164).abs() < 1e-3, "{STIFFNESS}");
    for (moment, index, row) in [(2.0, 4, 4), (-5.0, 4, 4), (3.0, 3, 3)] {
        let mut tau = [0.0, 0.0, BUOYANCY, 0.0, 0.0, 0.0];
        tau[row] = moment;
        let series = response(tau, 20.0, 0.05, index);
        let angle = *series.last().unwrap();
        // Roll: φ is measured about x, the moment −Z_B B cos θ sin φ; pitch: −Z_B B sin θ.
        let stiffness = moment / angle.sin();
        println!(
            "moment {moment} N m on state {index}: angle {:.4}°, stiffness {stiffness:.4} N m/rad (by hand {STIFFNESS:.4})",
            angle.to_degrees()
        );
        assert!(
            (stiffness - STIFFNESS).abs() < 1e-3 * STIFFNESS,
            "{stiffness} vs {STIFFNESS}"
        );
    }
}

#[test]
fn pitch_returns_with_the_slow_time_constant_of_its_damped_restoring() {
    // Small angles: (I_y − M_qdot) θ̈ + |M_q| θ̇ + Z_B B θ = 0 (the quadratic damping changes
    // |M_q| by 1.55 |q| < 0.03 N m s here), overdamped; after the fast mode has gone, θ decays
    // as e^{−t/τ} with 1/τ the smaller root of J s² − |M_q| s + Z_B B.
    let inertia = 0.63 + 1.2481;
    let damping = 44.9085;
    let slow = (damping - (damping * damping - 4.0 * inertia * STIFFNESS).sqrt()) / (2.0 * inertia);
    let tau_expected = 1.0 / slow;
    let mut x0 = [0.0; PLANT_NX];
    x0[4] = 1f64.to_radians();
    let config = PlantConfig {
        control_dt: 0.01,
        ..PlantConfig::default()
    };
    let mut p = Plant::<Model>::new(config, &x0).unwrap();
    let mut theta = Vec::new();
    for _ in 0..400 {
        p.step_wrench(&[0.0, 0.0, BUOYANCY, 0.0, 0.0, 0.0]).unwrap();
        theta.push(p.state()[4]);
    }
    // θ at 2 s and 4 s (the fast mode, 1/22.9 s, is e^{−45} smaller by then).
    let (a, b) = (theta[199], theta[399]);
    let tau = 2.0 / (a / b).ln();
    println!("pitch time constant {tau:.4} s, analytic {tau_expected:.4} s");
    assert!((tau_expected - 0.9968).abs() < 1e-3, "{tau_expected}");
    assert!(
        (tau - tau_expected).abs() < 0.005 * tau_expected,
        "{tau} vs {tau_expected}"
    );
}

#[test]
fn constant_surge_forces_through_the_thrusters_pitch_the_plant_as_the_restoring_allows() {
    // The horizontal thrusters sit below the origin: the allocated wrench carries a pitch moment
    // M_thr (the allocation matrix's M row), balanced by the restoring moment Z_B B sin θ; the
    // tilted net buoyancy adds (B − W) sin θ to the surge force. (The Munk moment
    // u w (Z_wdot − X_udot) is below 1e-4 N m: w stays below 1e-5 m/s.) 10 N pitches by about 1°.
    let alloc = oc_bluerov2::Allocator::bluerov2();
    for surge in [10.0, 20.0, 40.0] {
        let a = alloc.allocate4(&[surge, 0.0, BUOYANCY, 0.0]).unwrap();
        assert!(!a.saturated);
        let mut p = plant(0.05, DisturbanceConfig::none());
        for _ in 0..600 {
            p.step(&a.thrust).unwrap();
        }
        let (u, theta) = (p.state()[6], p.state()[4]);
        let theta_expected = (a.wrench[4] / STIFFNESS).asin();
        let u_expected = steady_speed(11.7391, 18.18, surge + BUOYANCY * theta_expected.sin());
        println!(
            "surge {surge} N via thrusters: pitch moment {:.4} N m, pitch {:.4}° (analytic {:.4}°), u = {u:.6} m/s (analytic {u_expected:.6})",
            a.wrench[4],
            theta.to_degrees(),
            theta_expected.to_degrees()
        );
        assert!((theta - theta_expected).abs() < 1e-3 * theta_expected.abs());
        assert!((u - u_expected).abs() < 1e-4, "{u} vs {u_expected}");
    }
    // The 10 N case by hand: four horizontal thrusters of 10 / (4 · 0.7071) N at 0.0513 m lever,
    // the vertical ones holding the 1.0155 N of buoyancy at 0.0025 m.
    let m_thr = 4.0 * 0.0513 * 10.0 / (4.0 * std::f64::consts::FRAC_1_SQRT_2) - 0.0025 * BUOYANCY;
    let theta_10 = (m_thr / STIFFNESS).asin().to_degrees();
    println!("10 N by hand: pitch moment {m_thr:.4} N m, pitch {theta_10:.3}°");
    assert!((theta_10 - 0.957).abs() < 0.01, "{theta_10}");
}

/// A payload (`oc_bluerov2::Payload`): +50 % quadratic damping moves the steady
/// surge speed to the root of `−X_u u − 1.5 X_u|u| u² = F`, and a mass `m_p` slows the first
/// acceleration from rest by `(m − X_u̇) / (m − X_u̇ + m_p)`, for any mass: 2 kg, and masses
/// from the vehicle's own inertia to fifty times it.
#[test]
fn a_payload_adds_its_drag_and_its_inertia() {
    use oc_bluerov2::Payload;
    let payload = |mass: f64, drag: f64| Payload {
        start: 0.0,
        inertia: [mass, mass, mass, 0.0, 0.0, 0.0],
        quadratic_damping: plant_model::D_QUAD.map(|d| drag * d),
    };
    let run = |p: Option<Payload>, periods: usize| {
        let config = PlantConfig {
            payload: p,
            ..PlantConfig::default()
        };
        let mut plant = Plant::<Model>::new(config, &[0.0; PLANT_NX]).unwrap();
        for _ in 0..periods {
            plant
                .step_wrench(&[20.0, 0.0, BUOYANCY, 0.0, 0.0, 0.0])
                .unwrap();
        }
        plant.state()[6]
    };
    let expected = steady_speed(-plant_model::D_LIN[0], -1.5 * plant_model::D_QUAD[0], 20.0);
    let u = run(Some(payload(0.0, 0.5)), 1200);
    println!("steady surge speed with +50 % drag: {u:.6} m/s (analytic {expected:.6})");
    assert!((u - expected).abs() < 1e-4, "{u} vs {expected}");
    // One period from rest: u ≈ (F/m) t (1 − |X_u| t / 2m), so the speeds' ratio is the
    // inertias' with that damping correction (measured within 1e-3 of it for every mass; the
    // previous step's acceleration in place of the solve was 0.3 % off at 2 kg and diverged at
    // 12 kg).
    let (m, t, c) = (plant_model::M_DIAG[0], 0.05, -plant_model::D_LIN[0]);
    for mass in [2.0, 12.0, 50.0, 1000.0] {
        let ratio = run(Some(payload(mass, 0.0)), 1) / run(None, 1);
        let mp = m + mass;
        let expected = m / mp * (1.0 - c * t / (2.0 * mp)) / (1.0 - c * t / (2.0 * m));
        println!("{mass} kg: first-period speed ratio {ratio:.6} (expected {expected:.6})");
        assert!(
            (ratio - expected).abs() < 1e-3 * expected,
            "{mass} kg: {ratio} vs {expected}"
        );
    }
    // And the steady speed is the drag's alone, whatever the mass.
    let u = run(Some(payload(1000.0, 0.5)), 4000);
    assert!(u.is_finite() && u < expected, "{u}");
}
