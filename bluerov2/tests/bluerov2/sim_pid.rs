//! The PID baseline in the closed loop with the simulated BlueROV2, and the loop's metrics.

use oc_bluerov2::bluerov2_plant::{self as plant_model, Model};
use oc_bluerov2::{
    run, ClosedLoopConfig, Controller, Lemniscate, Metrics, Pid, PidConfig, Plant, PlantConfig,
    ReferencePoint, SimLog, Trajectory, PLANT_NX,
};

/// A constant setpoint.
struct Hold(ReferencePoint, f64);

impl Trajectory for Hold {
    fn name(&self) -> &str {
        "hold"
    }
    fn duration(&self) -> f64 {
        self.1
    }
    fn sample(&self, _t: f64) -> ReferencePoint {
        self.0
    }
}

fn setpoint(x: f64, y: f64, z: f64, psi: f64, seconds: f64) -> Hold {
    Hold(
        ReferencePoint {
            position: [x, y, z],
            psi,
            ..ReferencePoint::default()
        },
        seconds,
    )
}

fn plant_at(x0: [f64; PLANT_NX]) -> Plant<Model> {
    Plant::new(PlantConfig::default(), &x0).unwrap()
}

#[test]
fn pid_holds_a_setpoint_and_its_p_part_balances_the_buoyancy() {
    // P only in heave: at rest the heave error is exactly (B − W) / Kp (the vehicle is buoyant,
    // sits above the setpoint, and the P term pushes down with the net buoyancy).
    let mut config = PidConfig::default();
    config.ki[2] = 0.0;
    let mut pid = Pid::new(config).unwrap();
    let mut x0 = [0.0; PLANT_NX];
    (x0[0], x0[1], x0[2], x0[5]) = (0.5, -0.3, 1.0, 0.3);
    let mut plant = plant_at(x0);
    let reference = setpoint(0.0, 0.0, 1.0, 0.0, 80.0);
    let out = run(
        &mut pid,
        &mut plant,
        &reference,
        &ClosedLoopConfig::default(),
    )
    .unwrap();
    let x = plant.state();
    let ez = 1.0 - x[2];
    let expected = (plant_model::B - plant_model::W) / 5.0;
    println!(
        "hold: x {:.4} y {:.4} psi {:.5} heave error {ez:.5} (analytic {expected:.5}), {} saturated periods",
        x[0], x[1], x[5], out.metrics.saturated_periods
    );
    assert!((ez - expected).abs() < 2e-3, "{ez} vs {expected}");
    assert!(x[0].abs() < 0.02 && x[1].abs() < 0.02 && x[5].abs() < 0.005);

    // With the integrator (Table III), the heave error is below the P-only offset and shrinking.
    let mut pid = Pid::new(PidConfig::default()).unwrap();
    let mut plant = plant_at(x0);
    let out = run(
        &mut pid,
        &mut plant,
        &reference,
        &ClosedLoopConfig::default(),
    )
    .unwrap();
    let log = &out.log;
    let ez_end = 1.0 - log.state[log.len() - 1][2];
    let ez_mid = 1.0 - log.state[log.len() / 2][2];
    println!("with Ki: heave error {ez_mid:.5} at 40 s, {ez_end:.5} at 80 s");
    assert!(ez_end > 0.0 && ez_end < ez_mid && ez_end < expected);
}

#[test]
fn pid_tracks_the_lemniscate_with_a_lag() {
    let lem = Lemniscate::default();
    let mut pid = Pid::new(PidConfig::default()).unwrap();
    let mut plant = plant_at(lem.initial_state());
    let out = run(&mut pid, &mut plant, &lem, &ClosedLoopConfig::default()).unwrap();
    let m = out.metrics;
    let max_tilt = out
        .log
        .state
        .iter()
        .map(|x| x[3].abs().max(x[4].abs()))
        .fold(0.0, f64::max);
    println!(
        "PID lemniscate, no disturbance: RMSE {:.3} m, yaw RMSE {:.4} rad, max {:.3} m, {} saturated, max |roll|,|pitch| {max_tilt:.3} rad",
        m.rmse_position_m, m.rmse_yaw_rad, m.max_position_error_m, m.saturated_periods
    );
    assert_eq!(out.log.len(), 1200);
    // Table III gains are soft (Kp = 5 N/m against 11.7 N s/m of surge damping): the PID lags
    // the 1.4 m/s peaks of the figure eight by metres, but stays bounded and on course.
    assert!(m.rmse_position_m < 2.0 && m.max_position_error_m < 3.0);
    assert!(m.rmse_yaw_rad < 0.05);
    assert!(m.solve_ms_median.is_none());
}

#[test]
fn anti_windup_keeps_the_integral_bounded_under_saturation() {
    // A setpoint 100 m deeper: the heave output saturates (Kp · 100 ≫ 40 N) for the whole run.
    // (Heave, because the vertical thrusters produce almost no roll/pitch moment.)
    let reference = setpoint(0.0, 0.0, 100.0, 0.0, 20.0);
    let mut pid = Pid::new(PidConfig::default()).unwrap();
    let mut plant = plant_at([0.0; PLANT_NX]);
    let out = run(
        &mut pid,
        &mut plant,
        &reference,
        &ClosedLoopConfig::default(),
    )
    .unwrap();
    let without_anti_windup: f64 = out.log.state.iter().map(|x| (100.0 - x[2]) * 0.05).sum();
    println!(
        "PID saturation: heave integral {:.4} m s (plain integration: {without_anti_windup:.1}), command {:.1} N",
        pid.integral()[2],
        out.log.wrench_cmd.last().unwrap()[2]
    );
    assert_eq!(pid.integral()[2], 0.0);
    assert!(out.log.wrench_cmd.iter().all(|w| w[2] == 40.0));

    // Thruster saturation instead (PID limits far above the thrusters' 2 × 39.9 N downwards):
    // the allocator scales the command, the PID is told, and the integrator still stays put.
    let config = PidConfig {
        output_limit: [1e4; 4],
        ..PidConfig::default()
    };
    let mut pid = Pid::new(config).unwrap();
    let mut plant = plant_at([0.0; PLANT_NX]);
    let out = run(
        &mut pid,
        &mut plant,
        &reference,
        &ClosedLoopConfig::default(),
    )
    .unwrap();
    println!(
        "thruster saturation: heave integral {:.4} m s, {} of {} periods saturated, Z {:.2} N",
        pid.integral()[2],
        out.metrics.saturated_periods,
        out.log.len(),
        out.log.wrench_alloc.last().unwrap()[2]
    );
    assert!(out.metrics.saturated_periods == out.log.len());
    assert_eq!(pid.integral()[2], 0.0);
    assert!(pid.name() == "pid");
}

#[test]
fn metrics_of_a_known_log() {
    // Errors 3 m (a 3-4-5 triangle: 0, 0, 3 → |e| = 3) and 4 m, yaw errors 0.1 and −0.3 rad.
    let mut log = SimLog::with_capacity(2);
    for (k, (dz, dpsi, ms)) in [(3.0, 0.1, 1.0), (4.0, -0.3, 3.0)].into_iter().enumerate() {
        log.t.push(k as f64 * 0.05);
        let mut x = [0.0; PLANT_NX];
        x[2] = dz;
        x[5] = dpsi + 2.0 * core::f64::consts::PI; // wrapped
        log.state.push(x);
        log.reference.push(ReferencePoint::default());
        log.solve_ms.push(ms);
        log.solver_failed.push(k == 1);
        log.alloc_scale.push(1.0);
    }
    let m = Metrics::of(&log, 0.0);
    assert!((m.rmse_position_m - (12.5f64).sqrt()).abs() < 1e-12);
    assert!((m.rmse_yaw_rad - (0.05f64).sqrt()).abs() < 1e-12);
    assert_eq!(m.max_position_error_m, 4.0);
    assert_eq!(
        (m.solve_ms_median, m.solve_ms_p99, m.solve_ms_max),
        (Some(1.0), Some(3.0), Some(3.0))
    );
    assert_eq!(m.solver_failures, 1);
}
