//! The closed loop under faults: every fault scenario completes for every controller, a failed
//! solve falls back to the shifted plan and then to the safe input (counted, without
//! allocating), a failed estimator degrades the adaptive MPC, and a failed thruster the
//! allocator knows of costs less than one it does not.

use oc_bluerov2::{
    AllocationMode, Allocator, Controller, Plant, ThrusterConfig, Trajectory, SAFE_WRENCH,
};
use oc_runtime::adaptive::Degradation;

use super::controllers::{AmpcStart, Kind, MpcController, MpcSettings, SolverOutage};
use super::faults::{self, Faults};
use super::{lemniscate, PlantModel, Scenario};
use crate::commands::bench::thread_allocations;

const DT: f64 = 0.05;

/// The lemniscate's scenario (10 N), `duration` s; the adaptive MPC starts cold (no training
/// run: these tests are about surviving faults, not about tracking).
fn scenario(duration: f64) -> Scenario {
    Scenario {
        disturbance: 10.0,
        periodic: 0.0,
        current: false,
        noise: false,
        seed: 1,
        mpc: MpcSettings {
            ampc_start: AmpcStart::Cold,
            ..MpcSettings::default()
        },
        duration: Some(duration),
        faults: Faults::none(),
    }
}

fn controller(kind: Kind, settings: MpcSettings, outage: Option<SolverOutage>) -> MpcController {
    let s = Scenario {
        mpc: settings,
        ..scenario(60.0)
    };
    MpcController::new(kind, settings, &s.plant_config().disturbance, 60.0)
        .unwrap()
        .with_solver_outage(outage)
}

/// Controller `kind` with horizon 10 (its plan lasts 9 periods) whose solver gets no time in
/// periods `from .. from + periods`.
fn short_horizon(kind: Kind, from: usize, periods: usize) -> MpcController {
    let settings = MpcSettings {
        horizon: 10,
        ..MpcSettings::default()
    };
    let outage = SolverOutage {
        start: from as f64 * DT,
        duration: periods as f64 * DT,
    };
    controller(kind, settings, Some(outage))
}

/// Runs `c` on the lemniscate's plant for `periods` periods; `before(k, c)` is called before
/// period `k`. Returns the commanded wrench of every period and the allocations made inside
/// the controller's calls from period `count_from` on.
fn drive(
    c: &mut MpcController,
    periods: usize,
    count_from: usize,
    mut before: impl FnMut(usize, &mut MpcController),
) -> (Vec<[f64; 4]>, usize) {
    let reference = lemniscate::reference();
    let mut plant =
        Plant::<PlantModel>::new(scenario(60.0).plant_config(), &reference.initial_state())
            .unwrap();
    let allocator = Allocator::new(ThrusterConfig::bluerov2(), AllocationMode::Dof5).unwrap();
    let mut wrenches = Vec::with_capacity(periods);
    let mut allocations = 0;
    for k in 0..periods {
        before(k, c);
        let (t, x) = (plant.time(), *plant.state());
        let a0 = thread_allocations();
        let out = c.control(t, &x, &reference).unwrap();
        let a = allocator.allocate4(&out.wrench).unwrap();
        c.applied(&[a.wrench[0], a.wrench[1], a.wrench[2], a.wrench[5]]);
        if k >= count_from {
            allocations += thread_allocations() - a0;
        }
        wrenches.push(out.wrench);
        plant.step(&a.thrust).unwrap();
    }
    (wrenches, allocations)
}

#[test]
fn a_forced_solver_failure_applies_the_shifted_plan_then_the_safe_input() {
    // The outage of 15 periods from t = 1 s outlasts the plan (9 periods).
    for kind in [Kind::Mpc, Kind::Ampc, Kind::MpcEaob, Kind::Oracle] {
        let mut c = short_horizon(kind, 20, 15);
        let mut plan = Vec::new();
        let (w, _) = drive(&mut c, 60, 0, |k, c| {
            if k == 20 {
                // The plan of the last solve before the outage, for the periods from now.
                plan = c.planned();
            }
        });
        for j in 0..9 {
            assert_eq!(
                w[20 + j],
                plan[j],
                "{kind:?}: outage period {j} is the plan's stage"
            );
        }
        for (j, wj) in w.iter().enumerate().take(35).skip(29) {
            assert_eq!(*wj, SAFE_WRENCH, "{kind:?}: period {j} after the plan");
        }
        let f = *c.fallbacks();
        assert_eq!(
            (f.shifted_plan, f.safe_input, f.longest_outage),
            (9, 6, 15),
            "{kind:?}: {f:?}"
        );
        // The solver is back after the outage, and the commands are finite throughout.
        assert!(w[40..].iter().all(|u| *u != SAFE_WRENCH), "{kind:?}");
        assert!(w.iter().flatten().all(|v| v.is_finite()));
    }
}

#[test]
fn the_controller_step_does_not_allocate_on_the_fallback_paths() {
    // Periods 30–49 fail: 9 of the shifted plan, 11 of the safe input, then the restart.
    for kind in [Kind::Mpc, Kind::Ampc, Kind::Oracle] {
        let mut c = short_horizon(kind, 30, 20);
        // Warm-up (the first period's full SQP, every status counted once) before counting.
        let (_, allocations) = drive(&mut c, 70, 5, |_, _| {});
        let f = *c.fallbacks();
        assert_eq!((f.shifted_plan, f.safe_input), (9, 11), "{kind:?}");
        assert_eq!(
            allocations, 0,
            "{kind:?}: allocations in the controller step"
        );
    }
    // The counter does see this thread's allocations.
    let a0 = thread_allocations();
    let v = std::hint::black_box(vec![0u8; 64]);
    assert!(thread_allocations() > a0 && v.len() == 64);
}

#[test]
fn a_failed_estimator_degrades_the_adaptive_mpc_and_the_run_goes_on() {
    let settings = MpcSettings::default();
    let mut c = controller(Kind::Ampc, settings, None);
    let (w, _) = drive(&mut c, 120, 0, |k, c| match k {
        30 => c.fail_estimator_once(Degradation::Identification),
        70 => c.fail_estimator_once(Degradation::Observer),
        _ => {}
    });
    let d = c.degradations();
    assert_eq!(d.len(), 2, "{d:?}");
    assert_eq!((d[0].lost, d[1].lost), ("identification", "observer"));
    assert!(
        (d[0].t - 1.5).abs() < 1e-9 && (d[1].t - 3.5).abs() < 1e-9,
        "{d:?}"
    );
    assert!(d[0].error.contains("diverged"), "{d:?}");
    assert_eq!(c.fallbacks().total(), 0, "the solves go on");
    assert!(w.iter().flatten().all(|v| v.is_finite()));

    // MPC + EAOB loses its observer and becomes standard MPC.
    let mut c = controller(Kind::MpcEaob, settings, None);
    drive(&mut c, 40, 0, |k, c| {
        if k == 10 {
            c.fail_estimator_once(Degradation::Observer);
        }
    });
    assert_eq!(c.degradations().len(), 1);
    assert_eq!(c.degradations()[0].lost, "observer");
}

#[test]
fn every_fault_scenario_completes_for_every_controller() {
    let names: Vec<String> = faults::SCENARIOS.map(String::from).to_vec();
    let base = scenario(4.0);
    let s = faults::run(&names, &Kind::ALL, &base, 1.0, |_, _, _| {}, |_, _| Ok(())).unwrap();
    assert_eq!(s.scenarios.len(), names.len());
    for sc in &s.scenarios {
        assert_eq!(sc.controllers.len(), Kind::ALL.len());
        for (name, c) in &sc.controllers {
            assert!(
                c.completed && c.finite_commands && c.rmse_position_m.is_finite(),
                "{} / {name}: {c:?}",
                sc.name
            );
        }
    }
    assert!(s.goals.all_completed);
    // The faults did happen: the solver outage fell back, the outliers were seen.
    let get = |sc: &str, c: &str| {
        &s.scenarios
            .iter()
            .find(|x| x.name == sc)
            .unwrap()
            .controllers[c]
    };
    assert!(get("solver_outage", "mpc").fallbacks.unwrap().total() >= 20);
    assert!(get("outliers", "ampc").observer_rejections.unwrap() > 0);
    let table = faults::table(&s);
    assert!(table.contains("thruster_known") && table.contains("goals:"));
    assert!(faults::csv(&s).lines().count() == 1 + names.len() * Kind::ALL.len());
}

#[test]
fn a_failed_thruster_the_allocator_knows_of_costs_less_than_one_it_does_not() {
    let names = ["thruster_unknown", "thruster_known"].map(String::from);
    let base = scenario(15.0);
    let s = faults::run(
        &names,
        &[Kind::Mpc, Kind::PidTuned],
        &base,
        2.0,
        |_, _, _| {},
        |_, _| Ok(()),
    )
    .unwrap();
    for c in ["mpc", "pid_tuned"] {
        let after = |sc: usize| s.scenarios[sc].controllers[c].rmse_after_m.unwrap();
        let (unknown, known) = (after(0), after(1));
        println!(
            "{c}: RMSE after the failure, allocator not told {unknown:.4} m, told {known:.4} m"
        );
        assert!(known < unknown, "{c}: known {known} unknown {unknown}");
    }
}

#[test]
fn fault_flags_combine_in_one_scenario() {
    // Every fault of `all` is in the plant's, the loop's and the controllers' configuration.
    let f = faults::scenario("all", 20.0).unwrap();
    let s = Scenario {
        faults: f,
        ..scenario(60.0)
    };
    let p = s.plant_config();
    assert_eq!(p.thruster_failure, f.thruster);
    assert_eq!(p.payload, f.payload);
    assert_eq!(p.disturbance.step, f.step);
    let l = s.loop_config();
    assert_eq!(l.sensor_faults.outliers, f.outliers);
    assert_eq!(l.sensor_faults.dropout, f.dropout);
    assert_eq!(f.first_time(), Some(20.0));
    assert!(faults::scenario("nonsense", 1.0).is_none());
    assert!(s
        .setup()
        .describe()
        .contains("payload +2 kg, +50 % quadratic damping"));
}
