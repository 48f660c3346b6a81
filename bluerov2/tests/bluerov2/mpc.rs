//! The BlueROV2's MPC controller (`oc_bluerov2::mpc`) on the simulated vehicle: through a
//! solver outage (the shifted plan, then zero thrust, then the solver back), and without a
//! measurement (its own prediction, not the held sample).

use nalgebra::{SMatrix, SVector};
use oc_bluerov2::bluerov2::{Solver, NY, NYN};
use oc_bluerov2::mpc::{MpcController, PeriodOptions};
use oc_bluerov2::{
    AllocationMode, Allocator, Controller, Lemniscate, Plant, PlantConfig, ThrusterConfig,
    Trajectory, SAFE_WRENCH,
};
use oc_runtime::adaptive::SolveMode;
use oc_runtime::sqp::SolverConfig;

const DT: f64 = 0.05;

/// An RTI MPC with horizon `n` (its plan lasts `n − 1` periods): Table II's state weights, small
/// input weights.
fn controller(n: usize) -> MpcController {
    let mut s = Solver::new(SolverConfig::new(n, DT)).unwrap();
    let q = [
        300.0, 300.0, 150.0, 10.0, 10.0, 150.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0,
    ];
    let r = [1e-4, 1e-4, 2e-4, 7.5e-4];
    let w = SVector::<f64, NY>::from_fn(|i, _| if i < 12 { q[i] } else { r[i - 12] });
    s.set_weight_all(&SMatrix::from_diagonal(&w)).unwrap();
    s.set_terminal_weight(&SMatrix::<f64, NYN, NYN>::from_diagonal(
        &SVector::from_column_slice(&q),
    ))
    .unwrap();
    MpcController::standard("mpc", s, SolveMode::Rti)
}

/// The lemniscate's plant and the allocator.
fn vehicle(reference: &Lemniscate) -> (Plant<oc_bluerov2::bluerov2_plant::Model>, Allocator) {
    let plant = Plant::new(PlantConfig::default(), &reference.initial_state()).unwrap();
    let allocator = Allocator::new(ThrusterConfig::bluerov2(), AllocationMode::Dof5).unwrap();
    (plant, allocator)
}

/// The allocated wrench `[X, Y, Z, N]` of `wrench`, and the thrusts.
fn allocate(allocator: &Allocator, wrench: &[f64; 4]) -> ([f64; 4], [f64; 6]) {
    let a = allocator.allocate4(wrench).unwrap();
    (
        [a.wrench[0], a.wrench[1], a.wrench[2], a.wrench[5]],
        a.thrust,
    )
}

#[test]
fn a_failed_solve_applies_the_shifted_plan_then_zero_thrust_and_the_solver_comes_back() {
    // Horizon 10: the plan lasts 9 periods; the outage of 15 periods from period 20 outlasts it.
    let reference = Lemniscate::default();
    let (mut plant, allocator) = vehicle(&reference);
    let mut c = controller(10);
    let mut plan = Vec::new();
    let mut wrenches = Vec::new();
    for k in 0..60 {
        if k == 20 {
            // The last usable solve's plan, shifted to the coming periods.
            plan = c.solver().controls().to_vec();
        }
        let (t, x) = (plant.time(), *plant.state());
        let options = PeriodOptions {
            skip_solve: (20..35).contains(&k),
            ..PeriodOptions::default()
        };
        let out = c.period(t, Some(&x), &x, &reference, options);
        assert_eq!(
            out.output.solver_failed,
            (20..35).contains(&k),
            "period {k}"
        );
        let (applied, thrust) = allocate(&allocator, &out.output.wrench);
        c.applied(&applied);
        wrenches.push(out.output.wrench);
        plant.step(&thrust).unwrap();
    }
    for j in 0..9 {
        let u = plan[j];
        assert_eq!(wrenches[20 + j], [u[0], u[1], u[2], u[3]], "stage {j}");
    }
    assert!(wrenches[29..35].iter().all(|w| *w == SAFE_WRENCH));
    let f = *c.fallbacks();
    assert_eq!((f.shifted_plan, f.safe_input, f.longest_outage), (9, 6, 15));
    // The cold restart after the outage: the solver is back, the commands finite throughout.
    assert!(wrenches[35..].iter().all(|w| *w != SAFE_WRENCH));
    assert!(wrenches.iter().flatten().all(|v| v.is_finite()));
}

#[test]
fn without_a_measurement_the_mpc_starts_from_its_prediction_not_from_the_held_sample() {
    // Three twins driven alike (bitwise the same) up to period 40; then `a` gets the
    // measurement, `b` none (a dropout, the held sample of period 39), `c` the held sample as
    // if it were new. The prediction is closer to the vehicle than the 50 ms old sample, so
    // `b`'s command is closer to `a`'s than `c`'s is (measured: squared distances 26 and 128).
    let reference = Lemniscate::default();
    let (mut plant, allocator) = vehicle(&reference);
    let [mut a, mut b, mut c] = [controller(20), controller(20), controller(20)];
    let mut held = *plant.state();
    for k in 0..=40 {
        let (t, x) = (plant.time(), *plant.state());
        let wa = a.control(t, &x, &reference).unwrap().wrench;
        let (wb, wc) = if k < 40 {
            let wb = b.control(t, &x, &reference).unwrap().wrench;
            (wb, c.control(t, &x, &reference).unwrap().wrench)
        } else {
            let wb = b.control_without_measurement(t, &held, &reference).unwrap();
            assert!(!wb.solver_failed);
            (wb.wrench, c.control(t, &held, &reference).unwrap().wrench)
        };
        if k < 40 {
            assert_eq!((wa, wa), (wb, wc), "period {k}: the twins run alike");
        } else {
            let distance = |w: &[f64; 4]| (0..4).map(|i| (w[i] - wa[i]).powi(2)).sum::<f64>();
            assert!(
                distance(&wb) < 0.5 * distance(&wc),
                "prediction {wb:?}, held sample {wc:?}, measurement {wa:?}"
            );
        }
        let (applied, thrust) = allocate(&allocator, &wa);
        for m in [&mut a, &mut b, &mut c] {
            m.applied(&applied);
        }
        held = x;
        plant.step(&thrust).unwrap();
    }
}
