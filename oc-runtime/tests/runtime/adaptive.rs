//! Algorithm 1 end to end on the controller model as plant (with hydrodynamics that differ from
//! the prior and a constant external force): the adaptive MPC writes the clamped identified
//! parameters into every stage and removes the steady-state offset that standard MPC keeps.

use crate::common::groups::identification_groups;
use generated::bluerov2::{Model, Solver, NP, NU, NX, NY, NYN};
use nalgebra::{SMatrix, SVector};
use oc_runtime::adaptive::{AdaptiveMpc, Injection, SlotLimits, SolveMode};
use oc_runtime::estimation::{
    observer_config_for_groups, AccelerationSource, Eaob, Identifier, Rls, RlsSettings, VffSettings,
};
use oc_runtime::integrator::rk4_step;
use oc_runtime::model::Dynamics;
use oc_runtime::sqp::SolverConfig;

const DT: f64 = 0.05;

fn solver(target: &SVector<f64, NY>) -> Solver {
    let mut s = Solver::new(SolverConfig::new(20, DT)).unwrap();
    let q = [
        300.0, 300.0, 150.0, 10.0, 10.0, 150.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0,
    ];
    let mut w = SVector::<f64, NY>::zeros();
    w.fixed_rows_mut::<12>(0).copy_from_slice(&q);
    w.fixed_rows_mut::<4>(12)
        .copy_from_slice(&[0.01, 0.01, 0.01, 0.005]);
    s.set_weight_all(&SMatrix::from_diagonal(&w)).unwrap();
    s.set_terminal_weight(&SMatrix::<f64, NYN, NYN>::from_diagonal(
        &SVector::from_column_slice(&q),
    ))
    .unwrap();
    s.set_reference_all(target).unwrap();
    s.set_terminal_reference(&target.fixed_rows::<12>(0).into_owned())
        .unwrap();
    s
}

/// The plant's truth: hydrodynamics 1.5x the prior's, and an external body force.
fn truth() -> SVector<f64, NP> {
    let mut p = SVector::<f64, NP>::from_column_slice(&Model::PARAM_DEFAULTS).map(|v| 1.5 * v);
    p[3] = 6.0; // x_ext (N)
    p[7] = -5.0; // y_ext
    p[11] = 4.0; // z_ext
    p
}

fn target() -> SVector<f64, NY> {
    let mut y = SVector::<f64, NY>::zeros();
    y[0] = 1.0;
    y[1] = -1.0;
    y[2] = 0.5;
    y
}

/// Mean position error over the last 5 s of a 15 s setpoint run.
fn final_error(mut control: impl FnMut(&SVector<f64, NX>) -> SVector<f64, NU>) -> f64 {
    let p = truth();
    let mut x = SVector::<f64, NX>::zeros();
    let (mut sum, mut count) = (0.0, 0);
    for k in 0..300 {
        let u = control(&x);
        x = rk4_step::<Model, NX, NU, NP>(&x, &u, &p, DT, 4);
        if k >= 200 {
            let e = SVector::<f64, 3>::new(x[0] - 1.0, x[1] + 1.0, x[2] - 0.5);
            sum += e.norm();
            count += 1;
        }
    }
    sum / count as f64
}

fn adaptive(injection: Injection) -> AdaptiveMpc<Model, NX, NU, NP, NY, NYN, 4, 16, NX, 4> {
    let groups = identification_groups();
    let mut cfg = observer_config_for_groups::<Model, NX, NU, NP, 4, 4>(DT, &groups).unwrap();
    cfg.r = SMatrix::identity() * 1e-8;
    cfg.q_state = [1e-4; NX];
    cfg.q_disturbance = [50.0, 50.0, 50.0, 1.0];
    // R = 1e-8 is a tuning, not the statistics of these (noise-free) measurements: the χ² gate
    // of the default configuration rejected most of them (MPC + EAOB then tracked at 0.131 m
    // against standard MPC's 0.060 m). The gate of the experiments' observer, for the same
    // reason (src/experiments/controllers.rs, OBSERVER_GATE).
    cfg.gate = 1e8;
    let observer = Eaob::<Model, NX, NU, NP, 4, 16, NX>::new(cfg).unwrap();
    let identifiers = groups.map(|g| {
        let rls = Rls::<4>::with_initial(
            RlsSettings::variable(VffSettings::noise_robust()),
            SVector::zeros(),
            SMatrix::identity() * 1e3,
        )
        .unwrap();
        Identifier::new(g, rls, AccelerationSource::Model).unwrap()
    });
    let prior = SVector::<f64, NP>::from_column_slice(&Model::PARAM_DEFAULTS);
    let limits = SlotLimits::from_defaults(&Model::PARAM_DEFAULTS, 5.0, 50.0);
    let mut a = AdaptiveMpc::new(
        observer,
        identifiers,
        solver(&target()),
        prior,
        limits,
        injection,
        SolveMode::Rti,
    )
    .unwrap();
    a.initialise(&SVector::zeros()).unwrap();
    a
}

#[test]
fn adaptive_mpc_removes_the_offset_that_standard_mpc_keeps() {
    // Standard MPC: prior model, no disturbance estimate, RTI.
    let mut mpc = solver(&target());
    mpc.prepare();
    let standard = final_error(|x| {
        mpc.feedback(x).unwrap();
        let u = *mpc.first_control();
        mpc.shift();
        mpc.prepare();
        u
    });

    let limits = SlotLimits::from_defaults(&Model::PARAM_DEFAULTS, 5.0, 50.0);
    let mut ampc = adaptive(Injection::Identified);
    let mut checked = 0;
    let adaptive_error = final_error(|x| {
        let step = ampc.step(Some(x)).unwrap();
        // Line 12: the clamped estimates are in every stage's slots, within the limits.
        for k in 0..=20 {
            assert_eq!(ampc.solver().ocp().params(k), &step.params);
        }
        for i in 0..NP {
            assert!(step.params[i] >= limits.lower[i] && step.params[i] <= limits.upper[i]);
        }
        checked += 1;
        step.u
    });
    assert_eq!(checked, 300);

    let mut eaob = adaptive(Injection::DisturbanceOnly);
    let disturbance_only = final_error(|x| eaob.step(Some(x)).unwrap().u);

    println!("mean final position error: standard {standard:.4} m, MPC+EAOB {disturbance_only:.4} m, adaptive {adaptive_error:.4} m");
    assert!(standard > 0.02, "the disturbance must matter: {standard}");
    assert!(
        adaptive_error < standard / 3.0,
        "adaptive {adaptive_error} vs standard {standard}"
    );
    assert!(
        disturbance_only < standard / 3.0,
        "MPC+EAOB {disturbance_only} vs standard {standard}"
    );
    // The identified external force converged towards the truth.
    let x_ext = ampc.identifiers()[0].theta()[3];
    assert!((x_ext - 6.0).abs() < 1.5, "x_ext estimate {x_ext}");
}

#[test]
fn a_bad_measurement_changes_nothing() {
    let mut a = adaptive(Injection::Identified);
    let x = SVector::<f64, NX>::zeros();
    a.step(Some(&x)).unwrap();
    let before = *a.observer().augmented();
    let mut bad = x;
    bad[4] = f64::NAN;
    assert!(a.step(Some(&bad)).is_err());
    assert_eq!(a.observer().augmented(), &before);
    assert!(a.step(Some(&x)).is_ok());
}
