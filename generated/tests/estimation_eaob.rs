//! The EAOB on the BlueROV2 model itself: plant = the model with its default hydrodynamics and a
//! constant external wrench (RK4 at 1 ms), observer = rigid body + w. The truth for w is computed
//! from the plant: the w that makes the observer's acceleration equal the plant's.

use generated::bluerov2::{Model, NP, NU, NX};
use nalgebra::{SMatrix, SVector};
use oc_runtime::estimation::{
    bluerov2_groups, observer_config_for_groups, Eaob, EaobConfig, EstimationError,
};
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
    let groups = bluerov2_groups::<Model, NX, NU, NP>().unwrap();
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
