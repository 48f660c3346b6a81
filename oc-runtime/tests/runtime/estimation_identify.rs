//! End-to-end: EAOB + surge identifier on a simulated sinusoidal surge excitation of the
//! BlueROV2 model recover the four surge parameters (truth: the plant's slots).

use crate::common::groups::identification_groups;
use generated::bluerov2::{Model, NP, NU, NX};
use nalgebra::{SMatrix, SVector};
use oc_runtime::estimation::{
    observer_config_for_groups, AccelerationSource, Eaob, Identifier, Rls, RlsSettings, VffSettings,
};
use oc_runtime::integrator::rk4_step;
use oc_runtime::model::Dynamics;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const DT: f64 = 0.05;

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

fn identify(noise: bool, settings: RlsSettings, source: AccelerationSource) -> [f64; 4] {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let groups = identification_groups();
    let mut cfg = observer_config_for_groups::<Model, NX, NU, NP, 4, 4>(DT, &groups).unwrap();
    let sd = [
        0.02, 0.02, 0.02, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.005, 0.005, 0.005,
    ];
    cfg.r = SMatrix::from_diagonal(&SVector::from(
        sd.map(|s: f64| if noise { s * s } else { 1e-8 }),
    ));
    cfg.q_state = [1e-4; NX];
    cfg.q_disturbance = [50.0, 50.0, 50.0, 1.0];
    let mut obs = Eaob::<Model, NX, NU, NP, 4, 16, NX>::new(cfg).unwrap();
    let rls =
        Rls::<4>::with_initial(settings, SVector::zeros(), SMatrix::identity() * 1e3).unwrap();
    let mut surge = Identifier::new(groups[0], rls, source).unwrap();
    let mut p_true = SVector::<f64, NP>::from_column_slice(&Model::PARAM_DEFAULTS);
    p_true[3] = 3.0; // x_ext
    let mut x = SVector::<f64, NX>::zeros();
    obs.initialise(&x, &SVector::zeros()).unwrap();
    for k in 0..(60.0 / DT) as usize {
        let t = k as f64 * DT;
        // Surge excitation: two sines, both signs of u, varying amplitude.
        let fx = 25.0 * (2.0 * std::f64::consts::PI * 0.25 * t).sin()
            + 10.0 * (2.0 * std::f64::consts::PI * 0.07 * t).sin();
        let u = SVector::<f64, NU>::new(fx, 0.0, 0.0, 0.0);
        x = rk4_step::<Model, NX, NU, NP>(&x, &u, &p_true, DT, 50);
        let z = SVector::<f64, NX>::from_fn(|i, _| {
            x[i] + if noise { sd[i] * gauss(&mut rng) } else { 0.0 }
        });
        obs.step(&u, Some(&z)).unwrap();
        surge
            .update::<Model, NX, NU, NP>(&obs.state(), &u, &obs.params())
            .unwrap();
    }
    let th = surge.theta();
    [th[0], th[1], th[2], th[3]]
}

fn within(rel: &[f64; 4], tol: [f64; 4]) {
    assert!(
        rel.iter().zip(tol).all(|(e, t)| *e < t),
        "{rel:?} vs {tol:?}"
    );
}

const TRUTH: [f64; 4] = [-5.5, -4.03, -18.18, 3.0];

fn report(name: &str, est: [f64; 4]) -> [f64; 4] {
    let rel = core::array::from_fn(|i| ((est[i] - TRUTH[i]) / TRUTH[i]).abs());
    println!("{name}: Θ = {est:.3?} (truth {TRUTH:?}), rel. errors {rel:.3?}");
    rel
}

#[test]
fn observer_and_identifier_recover_the_surge_parameters() {
    let ff = report(
        "noise-free, RLS-FF 0.98, model acceleration",
        identify(
            false,
            RlsSettings::constant(0.98),
            AccelerationSource::Model,
        ),
    );
    within(&ff, [0.03, 0.08, 0.02, 0.01]);
    let vff = report(
        "noise-free, RLS-VFF noise-robust, model acceleration",
        identify(
            false,
            RlsSettings::variable(VffSettings::noise_robust()),
            AccelerationSource::Model,
        ),
    );
    within(&vff, [0.03, 0.08, 0.02, 0.01]);
    let fd = report(
        "noise-free, RLS-VFF noise-robust, filtered difference (T = 0.1 s)",
        identify(
            false,
            RlsSettings::variable(VffSettings::noise_robust()),
            AccelerationSource::FilteredDifference {
                dt: DT,
                time_constant: 0.1,
            },
        ),
    );
    within(&fd, [0.05, 0.08, 0.02, 0.02]);
}

#[test]
fn observer_and_identifier_recover_the_surge_parameters_with_noise() {
    for (name, source) in [
        ("model acceleration", AccelerationSource::Model),
        (
            "filtered difference",
            AccelerationSource::FilteredDifference {
                dt: DT,
                time_constant: 0.2,
            },
        ),
    ] {
        let e = report(
            &format!("noisy, RLS-VFF noise-robust, {name}"),
            identify(
                true,
                RlsSettings::variable(VffSettings::noise_robust()),
                source,
            ),
        );
        // Velocity noise 0.01 m/s at 20 Hz: errors-in-variables bias on X_udot and X_u.
        within(&e, [0.3, 0.4, 0.1, 0.05]);
    }
}
