//! The EAOB on the BlueROV2 model itself: plant = the model with its default hydrodynamics and a
//! constant external wrench (RK4 at 1 ms), observer = rigid body + w. The truth for w is computed
//! from the plant: the w that makes the observer's acceleration equal the plant's.

use crate::common::groups::identification_groups;
use generated::bluerov2::{Model, NP, NU, NX};
use nalgebra::{SMatrix, SVector};
use oc_runtime::estimation::{observer_config_for_groups, Eaob, EaobConfig, EstimationError};
use oc_runtime::integrator::{rhs_linearise, rk4_step};
use oc_runtime::model::Dynamics;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

type Observer = Eaob<Model, NX, NU, NP, 4, 16, NX>;
const DT: f64 = 0.05;
/// Surge, sway, heave, yaw slots of the external wrench.
const EXT: [usize; 4] = [3, 7, 11, 15];
const VEL: [usize; 4] = [6, 7, 8, 11];

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

fn true_params() -> SVector<f64, NP> {
    let mut p = SVector::<f64, NP>::from_column_slice(&Model::PARAM_DEFAULTS);
    for (s, v) in EXT.iter().zip([5.0, -3.0, 2.0, 0.5]) {
        p[*s] = v;
    }
    p
}

/// The lumped disturbance the rigid-body observer should see at the plant's state: per DOF,
/// `w = (f_true − f_obs(w = 0)) / (∂f_obs/∂w)`.
fn true_lumped(x: &SVector<f64, NX>, u: &SVector<f64, NU>, p_obs0: &SVector<f64, NP>) -> [f64; 4] {
    let truth = rhs_linearise::<Model, NX, NU, NP>(x, u, &true_params());
    let obs = rhs_linearise::<Model, NX, NU, NP>(x, u, p_obs0);
    core::array::from_fn(|i| (truth.f[VEL[i]] - obs.f[VEL[i]]) / obs.dfdp[(VEL[i], EXT[i])])
}

fn config(noise: bool) -> EaobConfig<NX, NP, 4, NX> {
    let groups = identification_groups();
    let mut c = observer_config_for_groups::<Model, NX, NU, NP, 4, 4>(DT, &groups).unwrap();
    let sd = sensor_sd();
    c.r = SMatrix::from_diagonal(&SVector::from(sd.map(
        |s: f64| {
            if noise {
                s * s
            } else {
                1e-8
            }
        },
    )));
    c.q_state = [1e-4; NX];
    // Random-walk intensity of w: fast for exact sensors, smoother with noisy ones.
    c.q_disturbance = if noise {
        [2.0, 2.0, 2.0, 0.05]
    } else {
        [50.0, 50.0, 50.0, 1.0]
    };
    c
}

/// Sensor standard deviations: pose (m, rad), body velocity (m/s, rad/s).
fn sensor_sd() -> [f64; NX] {
    [
        0.02, 0.02, 0.02, 0.01, 0.01, 0.01, 0.02, 0.02, 0.02, 0.01, 0.01, 0.01,
    ]
}

struct Stats {
    /// Time after which every component stays within its tolerance (0–15 s).
    settle: f64,
    /// The same after the change of the wrench at 15 s (seconds after 15 s).
    resettle: f64,
    /// RMS error per DOF after `t_eval`.
    rms: [f64; 4],
    max: [f64; 4],
}

fn run(noise: bool, seed: u64, tol: [f64; 4]) -> (Stats, Observer) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let cfg = config(noise);
    let p_obs0 = {
        let mut p = SVector::<f64, NP>::from_column_slice(&cfg.params);
        for (i, z) in cfg.zeroed.iter().enumerate() {
            if *z {
                p[i] = 0.0;
            }
        }
        for s in EXT {
            p[s] = 0.0;
        }
        p
    };
    let mut obs = Observer::new(cfg).unwrap();
    let mut x = SVector::<f64, NX>::zeros();
    x[2] = 5.0;
    obs.initialise(&x, &SVector::zeros()).unwrap();
    let p_true = true_params();
    let (t_end, t_eval) = (30.0, 10.0);
    let steps = (t_end / DT) as usize;
    let mut last_out = 0.0;
    let mut last_out2 = 15.0;
    let mut sq = [0.0; 4];
    let mut max = [0.0f64; 4];
    let mut n = 0.0;
    for k in 0..steps {
        let t = k as f64 * DT;
        // A constant wrench, then a change at 15 s.
        let u = if t < 15.0 {
            SVector::<f64, NU>::new(10.0, 5.0, 0.0, 1.0)
        } else {
            SVector::<f64, NU>::new(-15.0, 0.0, 5.0, -1.0)
        };
        x = rk4_step::<Model, NX, NU, NP>(&x, &u, &p_true, DT, 50);
        let sd = sensor_sd();
        let z = SVector::<f64, NX>::from_fn(|i, _| {
            x[i] + if noise { sd[i] * gauss(&mut rng) } else { 0.0 }
        });
        obs.step(&u, Some(&z)).unwrap();
        let w_true = true_lumped(&x, &u, &p_obs0);
        let w = obs.disturbance();
        let mut out = false;
        for i in 0..4 {
            let e = (w[i] - w_true[i]).abs();
            if e > tol[i] {
                out = true;
            }
            if t >= t_eval && !(15.0..18.0).contains(&t) {
                sq[i] += e * e;
                max[i] = max[i].max(e);
            }
        }
        if t >= t_eval && !(15.0..18.0).contains(&t) {
            n += 1.0;
        }
        if out && t < 15.0 {
            last_out = t + DT;
        }
        if out && t >= 15.0 {
            last_out2 = t + DT;
        }
    }
    let stats = Stats {
        settle: last_out,
        resettle: last_out2 - 15.0,
        rms: sq.map(|s| (s / n).sqrt()),
        max,
    };
    (stats, obs)
}

#[test]
fn eaob_converges_to_the_lumped_force_without_noise() {
    let (s, obs) = run(false, 0, [0.1, 0.1, 0.1, 0.02]);
    println!(
        "noise-free: within [0.1 N, 0.1 N, 0.1 N, 0.02 N m] after {:.2} s, after the change at 15 s \
         within {:.2} s; RMS (10–30 s without 15–18 s) {:.3?}, max {:.3?}",
        s.settle, s.resettle, s.rms, s.max
    );
    assert!(
        s.settle <= 1.5 && s.resettle <= 1.0,
        "{} {}",
        s.settle,
        s.resettle
    );
    assert!(s.rms.iter().zip([0.1, 0.1, 0.1, 0.02]).all(|(r, t)| *r < t));
    let eig = obs.covariance().symmetric_eigen().eigenvalues;
    assert!(eig.min() > 0.0);
    assert_eq!(obs.covariance(), &obs.covariance().transpose());
}

#[test]
fn eaob_converges_to_the_lumped_force_with_measurement_noise() {
    for seed in [1, 2] {
        let (s, obs) = run(true, seed, [1.5, 1.5, 1.5, 0.25]);
        println!(
            "noisy (seed {seed}): within [1.5 N, 1.5 N, 1.5 N, 0.25 N m] after {:.2} s, after the \
             change within {:.2} s; RMS (10–30 s without 15–18 s) {:.3?}, max {:.3?}",
            s.settle, s.resettle, s.rms, s.max
        );
        assert!(
            s.settle <= 3.0 && s.resettle <= 3.0,
            "{} {}",
            s.settle,
            s.resettle
        );
        assert!(s.rms.iter().zip([0.5, 0.5, 0.5, 0.1]).all(|(r, t)| *r < t));
        let eig = obs.covariance().symmetric_eigen().eigenvalues;
        assert!(eig.min() > 0.0);
    }
}

#[test]
fn eaob_rejects_bad_measurements_and_predicts_without_one() {
    let mut obs = Observer::new(config(false)).unwrap();
    let u = SVector::<f64, NU>::new(10.0, 0.0, 0.0, 0.0);
    obs.step(&u, Some(&SVector::zeros())).unwrap();
    let (xa, p) = (*obs.augmented(), *obs.covariance());
    let mut z = SVector::<f64, NX>::zeros();
    z[4] = f64::NAN;
    assert!(matches!(
        obs.step(&u, Some(&z)),
        Err(EstimationError::NonFinite {
            what: "measurement",
            index: 4
        })
    ));
    z[4] = f64::INFINITY;
    assert!(obs.update(&z).is_err());
    assert_eq!(obs.augmented(), &xa);
    assert_eq!(obs.covariance(), &p);
    // Prediction only: the model moves the state, the covariance grows.
    obs.step(&u, None).unwrap();
    let expected = rk4_step::<Model, NX, NU, NP>(
        &xa.fixed_rows::<NX>(0).into_owned(),
        &u,
        &obs.params(),
        DT,
        1,
    );
    assert!((obs.state() - expected).norm() < 1e-12);
    assert!(obs.covariance().trace() > p.trace());
    // NA must be NX + NW.
    let bad = Eaob::<Model, NX, NU, NP, 4, 15, NX>::new(config(false));
    assert!(matches!(
        bad,
        Err(EstimationError::DimensionMismatch { .. })
    ));
    // Unknown slot names are errors.
    let e = EaobConfig::<NX, NP, 1, 1>::from_names::<Model, NU>(DT, ["x_nope"], &[], ["u"]);
    assert!(matches!(e, Err(EstimationError::UnknownName { .. })));
    assert_eq!(Model::PARAM_NAMES[EXT[0]], "x_ext");
}

/// A measurement stream of the model with its default hydrodynamics under `u`, from rest at 5 m.
fn stream(u: &SVector<f64, NU>, steps: usize) -> Vec<SVector<f64, NX>> {
    let p_true = true_params();
    let mut x = SVector::<f64, NX>::zeros();
    x[2] = 5.0;
    (0..steps)
        .map(|_| {
            x = rk4_step::<Model, NX, NU, NP>(&x, u, &p_true, DT, 10);
            x
        })
        .collect()
}

fn started(u: &SVector<f64, NU>, zs: &[SVector<f64, NX>]) -> Observer {
    let mut obs = Observer::new(config(true)).unwrap();
    let mut x0 = SVector::<f64, NX>::zeros();
    x0[2] = 5.0;
    obs.initialise(&x0, &SVector::zeros()).unwrap();
    for z in zs {
        obs.step(u, Some(z)).unwrap();
    }
    obs
}

fn assert_spd(obs: &Observer) {
    let p = obs.covariance();
    assert!(p.iter().all(|v| v.is_finite()));
    assert_eq!(p, &p.transpose());
    assert!(p.cholesky().is_some(), "P not positive definite");
}

#[test]
fn eaob_gates_an_absurd_measurement_and_accepts_the_next_valid_one() {
    let u = SVector::<f64, NU>::new(10.0, 5.0, -3.0, 1.0);
    let zs = stream(&u, 60);
    let mut obs = started(&u, &zs[..40]);
    assert_eq!(obs.stats().rejected, 0, "normal measurements rejected");
    assert_eq!(obs.stats().accepted, 40);
    // The outlier: u = 1e10 m/s. Rejected, the step is the prediction alone.
    let mut predicted = obs.clone();
    predicted.step(&u, None).unwrap();
    let mut bad = zs[40];
    bad[6] = 1e10;
    obs.step(&u, Some(&bad)).unwrap();
    assert_eq!(obs.stats().rejected, 1);
    assert_eq!(obs.stats().consecutive_rejections, 1);
    assert!(obs.stats().last_nis > obs.config().gate);
    assert_eq!(obs.augmented(), predicted.augmented());
    assert_eq!(obs.covariance(), predicted.covariance());
    // As a pure update too: nothing changes but the count.
    let before = obs.clone();
    obs.update(&bad).unwrap();
    assert_eq!(obs.augmented(), before.augmented());
    assert_eq!(obs.covariance(), before.covariance());
    assert_eq!(obs.stats().rejected, 2);
    // The next valid measurement is accepted and the estimate stays on the truth.
    obs.step(&u, Some(&zs[41])).unwrap();
    assert_eq!(obs.stats().accepted, 41);
    assert_eq!(obs.stats().consecutive_rejections, 0);
    assert!((obs.state() - zs[41]).norm() < 0.05);
    assert_spd(&obs);
    println!(
        "gate {:.2}; the outlier's d² {:.3e}; the next sample's d² {:.2}",
        obs.config().gate,
        before.stats().last_nis,
        obs.stats().last_nis
    );
}

#[test]
fn eaob_recovers_from_a_burst_and_from_a_jump_of_the_truth() {
    let u = SVector::<f64, NU>::new(10.0, 5.0, -3.0, 1.0);
    let zs = stream(&u, 200);
    // A burst of 50 absurd samples (longer than recover_after): all rejected, P inflated up to
    // its cap and still SPD, then the valid stream is accepted again at once.
    let mut obs = started(&u, &zs[..40]);
    for z in &zs[40..90] {
        let mut bad = *z;
        bad[0] += 1e10;
        obs.step(&u, Some(&bad)).unwrap();
        assert_spd(&obs);
    }
    assert_eq!(obs.stats().rejected, 50);
    assert!(obs.stats().inflations > 0);
    let max_diag = (0..16)
        .map(|i| obs.covariance()[(i, i)])
        .fold(0.0, f64::max);
    // Inflation stops at the cap; the predictions in between grow P as in a dropout (the
    // velocities' variance integrates into the positions'), P stays finite and SPD.
    println!(
        "burst: largest variance {max_diag:.3e}, {} inflations",
        obs.stats().inflations
    );
    assert!(max_diag.is_finite());
    let mut first_accepted = None;
    for (k, z) in zs[90..].iter().enumerate() {
        obs.step(&u, Some(z)).unwrap();
        if first_accepted.is_none() && obs.stats().consecutive_rejections == 0 {
            first_accepted = Some(k);
        }
    }
    assert_eq!(
        first_accepted,
        Some(0),
        "the valid stream was not accepted at once"
    );
    assert!(
        (obs.state() - zs[199]).norm() < 0.05,
        "{}",
        (obs.state() - zs[199]).norm()
    );
    assert_spd(&obs);
    // The truth jumps by 20 m (the observer was wrong, not the sensor): after recover_after
    // rejections the inflation lets the observer follow; it is never stuck.
    let mut obs = started(&u, &zs[..40]);
    let mut accepted_again = None;
    for (k, z) in zs[40..].iter().enumerate() {
        let mut moved = *z;
        moved[0] += 20.0;
        obs.step(&u, Some(&moved)).unwrap();
        if accepted_again.is_none() && k > 0 && obs.stats().consecutive_rejections == 0 {
            accepted_again = Some(k);
        }
    }
    let k = accepted_again.expect("stuck after a jump of the truth");
    println!(
        "jump of 20 m: accepted again after {k} samples ({} rejected, {} inflations)",
        obs.stats().rejected,
        obs.stats().inflations
    );
    assert!(k <= 30, "{k}");
    let mut moved = zs[199];
    moved[0] += 20.0;
    assert!((obs.state() - moved).norm() < 0.1);
    assert_spd(&obs);
}

#[test]
fn eaob_at_pitch_90_degrees_reports_divergence() {
    let u = SVector::<f64, NU>::new(10.0, 5.0, -3.0, 1.0);
    let mut obs = Observer::new(config(true)).unwrap();
    let mut x0 = SVector::<f64, NX>::zeros();
    x0[4] = core::f64::consts::FRAC_PI_2;
    x0[10] = 0.1;
    x0[11] = 0.1;
    obs.initialise(&x0, &SVector::zeros()).unwrap();
    let before = obs.clone();
    let r = obs.step(&u, Some(&x0));
    assert!(
        matches!(r, Err(EstimationError::Diverged)),
        "expected Diverged, got {r:?}"
    );
    assert_eq!(obs.augmented(), before.augmented());
    assert_eq!(obs.covariance(), before.covariance());
}

#[test]
fn eaob_gate_thresholds() {
    use oc_runtime::estimation::chi2_quantile_999;
    // Exact χ² 99.9 % quantiles: 1 → 10.828, 4 → 18.467, 12 → 32.909, 16 → 39.252.
    for (k, exact) in [
        (1, 10.828),
        (2, 13.816),
        (4, 18.467),
        (12, 32.909),
        (16, 39.252),
    ] {
        let q = chi2_quantile_999(k);
        assert!((q - exact).abs() / exact < 0.015, "{k}: {q} vs {exact}");
    }
    let mut cfg = config(true);
    cfg.gate = 0.0;
    assert!(matches!(
        Observer::new(cfg),
        Err(EstimationError::InvalidSetting(_))
    ));
}
