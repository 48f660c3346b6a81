//! RLS-FF and RLS-VFF against synthetic regressions with a known Θ (the independent truth).

use nalgebra::{SMatrix, SVector};
use oc_runtime::estimation::{EstimationError, Rls, RlsSettings, VffSettings};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

type V4 = SVector<f64, 4>;

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// A persistently exciting regressor shaped like eq. 24: `[a, v, |v|v, 1]` of a noisy sinusoid.
fn regressor(k: usize, rng: &mut ChaCha8Rng) -> V4 {
    let t = k as f64 * 0.05;
    let v = 0.6 * (1.3 * t).sin() + 0.3 * (0.37 * t).cos() + 0.1 * gauss(rng);
    let a = 0.8 * (1.3 * t).cos() - 0.1 * (0.37 * t).sin() + 0.2 * gauss(rng);
    V4::new(a, v, v.abs() * v, 1.0)
}

const THETA: [f64; 4] = [-5.5, -4.03, -18.18, 3.0];
const THETA2: [f64; 4] = [-8.0, -2.0, -25.0, -2.0];
const STEPS: usize = 5000;

fn rel_err(est: &V4, truth: &V4) -> f64 {
    (est - truth).norm() / truth.norm()
}

fn max_component_rel_err(est: &V4, truth: &V4) -> f64 {
    (0..4)
        .map(|i| ((est[i] - truth[i]) / truth[i]).abs())
        .fold(0.0, f64::max)
}

#[test]
fn ff_and_vff_converge_with_little_noise() {
    let truth = V4::from(THETA);
    for (name, settings, p0) in [
        // Eq. 28 initialisation: Θ = 0, P = I/λ.
        ("FF 0.98", RlsSettings::constant(0.98), None),
        (
            "VFF paper",
            RlsSettings::variable(VffSettings::default()),
            None,
        ),
        // λ near 1 from the start keeps the prior P = I/λ for long (v and |v|v are nearly
        // collinear): a custom, uninformative P_0.
        (
            "VFF noise-robust",
            RlsSettings::variable(VffSettings::noise_robust()),
            Some(1e3),
        ),
    ] {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut rls = match p0 {
            None => Rls::<4>::new(settings).unwrap(),
            Some(p0) => {
                Rls::<4>::with_initial(settings, V4::zeros(), SMatrix::identity() * p0).unwrap()
            }
        };
        for k in 0..2000 {
            let phi = regressor(k, &mut rng);
            let y = phi.dot(&truth) + 1e-3 * gauss(&mut rng);
            rls.update(&phi, y).unwrap();
        }
        let e = max_component_rel_err(rls.theta(), &truth);
        println!(
            "{name}: max component rel. error {e:.2e}, λ = {:.3}",
            rls.lambda()
        );
        assert!(e < 0.01, "{name}: {e}");
    }
}

/// Samples after `k0` until the relative error first falls below `tol`.
fn settling(errors: &[f64], k0: usize, tol: f64) -> usize {
    (k0..errors.len())
        .find(|&k| errors[k] < tol)
        .map_or(errors.len() - k0, |k| k - k0)
}

/// Mean relative error over `len` samples after `k0`.
fn mean_error(errors: &[f64], k0: usize, len: usize) -> f64 {
    errors[k0..k0 + len].iter().sum::<f64>() / len as f64
}

struct Run {
    errors: Vec<f64>,
    thetas: Vec<V4>,
    lambdas: Vec<f64>,
}

fn step_run(settings: RlsSettings, noise: f64, seed: u64) -> Run {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut rls =
        Rls::<4>::with_initial(settings, V4::zeros(), SMatrix::identity() * 100.0).unwrap();
    let mut run = Run {
        errors: vec![],
        thetas: vec![],
        lambdas: vec![],
    };
    for k in 0..STEPS {
        let truth = V4::from(if k < 1500 { THETA } else { THETA2 });
        let phi = regressor(k, &mut rng);
        let y = phi.dot(&truth) + noise * gauss(&mut rng);
        rls.update(&phi, y).unwrap();
        run.errors.push(rel_err(rls.theta(), &truth));
        run.thetas.push(*rls.theta());
        run.lambdas.push(rls.lambda());
    }
    run
}

fn steady_std(run: &Run, from: usize, to: usize) -> f64 {
    // RMS over components of the standard deviation of each component, relative to |Θ|.
    let n = (to - from) as f64;
    let mean: V4 = run.thetas[from..to].iter().sum::<V4>() / n;
    let var: V4 = run.thetas[from..to]
        .iter()
        .map(|t| (t - mean).component_mul(&(t - mean)))
        .sum::<V4>()
        / n;
    var.sum().sqrt() / V4::from(THETA2).norm()
}

#[test]
fn vff_tracks_a_step_faster_than_ff_099_and_is_steadier_than_ff_098() {
    let noise = 0.1;
    let mut vff_wins = 0;
    for seed in 0..6 {
        let ff99 = step_run(RlsSettings::constant(0.99), noise, seed);
        let ff98 = step_run(RlsSettings::constant(0.98), noise, seed);
        let vff = step_run(
            RlsSettings::variable(VffSettings::noise_robust()),
            noise,
            10 + seed,
        );
        let paper = step_run(
            RlsSettings::variable(VffSettings::default()),
            noise,
            10 + seed,
        );
        let tol = 0.05;
        let (t99, tv, tp) = (
            settling(&ff99.errors, 1500, tol),
            settling(&vff.errors, 1500, tol),
            settling(&paper.errors, 1500, tol),
        );
        // Steady state: the last 1500 samples, 2000 after the step.
        let (s98, sv, sp) = (
            steady_std(&ff98, 3500, STEPS),
            steady_std(&vff, 3500, STEPS),
            steady_std(&paper, 3500, STEPS),
        );
        let (m99, mv) = (
            mean_error(&ff99.errors, 1500, 300),
            mean_error(&vff.errors, 1500, 300),
        );
        let lmin = vff.lambdas[1500..1600].iter().cloned().fold(1.0, f64::min);
        println!(
            "seed {seed}: first below {tol}: FF0.99 {t99}, VFF(γ=3) {tv}, VFF(γ=0.8) {tp} samples; \
             mean rel. error over 300 samples after the step: FF0.99 {m99:.3}, VFF(γ=3) {mv:.3}; \
             steady rel. std: FF0.98 {s98:.2e}, VFF(γ=3) {sv:.2e}, VFF(γ=0.8) {sp:.2e}; \
             VFF(γ=3) min λ after step {lmin:.2}, mean λ steady {:.3}, paper mean λ steady {:.3}",
            vff.lambdas[3500..].iter().sum::<f64>() / 1500.0,
            paper.lambdas[3500..].iter().sum::<f64>() / 1500.0,
        );
        assert!(tv < t99, "VFF settling {tv} not faster than FF 0.99 {t99}");
        assert!(
            mv < m99,
            "VFF mean error after the step {mv} not below FF 0.99 {m99}"
        );
        assert!(sv < s98, "VFF steady std {sv} not below FF 0.98 {s98}");
        vff_wins += 1;
    }
    assert_eq!(vff_wins, 6);
}

fn white_run(settings: VffSettings, n: usize, noise: impl Fn(usize) -> f64, seed: u64) -> Vec<f64> {
    // K = 2 regression [sin, 1]; Θ = [2, 1]; the prediction errors are the noise once converged.
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut rls = Rls::<2>::with_initial(
        RlsSettings::variable(settings),
        SVector::from([2.0, 1.0]),
        SMatrix::identity() * 1e-6,
    )
    .unwrap();
    (0..n)
        .map(|k| {
            let phi = SVector::<f64, 2>::new((0.3 * k as f64).sin(), 1.0);
            let y = 2.0 * phi[0] + 1.0 + noise(k) * gauss(&mut rng);
            rls.update(&phi, y).unwrap();
            rls.lambda()
        })
        .collect()
}

#[test]
fn f_test_white_errors_lower_lambda_with_the_papers_gamma() {
    // Paper's γ = 0.8: F ≈ 1 >= γ for white errors, so λ falls to λ_min.
    let paper = white_run(VffSettings::default(), 400, |_| 0.1, 3);
    let mean_paper = paper[200..].iter().sum::<f64>() / 200.0;
    // γ = 3: the same white errors keep λ near 1.
    let robust = white_run(VffSettings::noise_robust(), 400, |_| 0.1, 3);
    let mean_robust = robust[200..].iter().sum::<f64>() / 200.0;
    println!("white errors: mean λ (γ=0.8) {mean_paper:.3}, (γ=3) {mean_robust:.3}");
    // Held during start-up (d = 50 samples).
    assert!(paper[..49].iter().all(|&l| l == 0.98));
    assert!(mean_paper < 0.6);
    assert!(mean_robust > 0.95);
}

#[test]
fn f_test_variance_jump_drops_lambda_within_a_few_samples() {
    for (name, settings, before) in [
        // Paper's γ: noise-free converged regression (λ at 1), then noise appears.
        ("γ=0.8", VffSettings::default(), 0.0),
        // γ = 3: small white noise (λ near 1), then 10× the standard deviation.
        ("γ=3", VffSettings::noise_robust(), 0.01),
    ] {
        let lam = white_run(settings, 600, |k| if k < 400 { before } else { 0.1 }, 4);
        let drop_at = (400..600)
            .find(|&k| lam[k] <= lam[399] - 0.03)
            .map(|k| k - 400);
        println!(
            "{name}: λ before {:.3}, 3Δλ drop after {drop_at:?} samples",
            lam[399]
        );
        assert!(lam[399] >= 0.99);
        assert!(drop_at.is_some_and(|k| k <= 6), "{name}: {drop_at:?}");
    }
}

#[test]
fn f_test_stationary_well_fitted_regression_returns_lambda_towards_one() {
    // Paper's γ, noise-free: after a disturbance of the fit (noise burst) the errors decay and
    // F < 0.8, so λ climbs back to 1.
    let paper = white_run(
        VffSettings::default(),
        800,
        |k| if (300..350).contains(&k) { 0.1 } else { 0.0 },
        5,
    );
    // γ = 3 with stationary noise after the burst.
    let robust = white_run(
        VffSettings::noise_robust(),
        800,
        |k| if (300..350).contains(&k) { 0.1 } else { 0.005 },
        5,
    );
    let min_p = paper[300..450].iter().cloned().fold(1.0, f64::min);
    let min_r = robust[300..450].iter().cloned().fold(1.0, f64::min);
    println!(
        "after a burst: γ=0.8 min λ {min_p:.2} → λ_end {:.3}; γ=3 min λ {min_r:.2} → λ_end {:.3}",
        paper[799], robust[799]
    );
    assert!(min_p < 0.95 && min_r < 0.95, "λ did not react to the burst");
    assert!(paper[799] >= 0.99 && robust[799] >= 0.99);
}

#[test]
fn wind_up_is_bounded_and_bad_input_is_rejected() {
    let s = VffSettings {
        lambda_initial: 0.5,
        lambda_min: 0.5,
        lambda_max: 0.5,
        ..VffSettings::default()
    };
    let mut settings = RlsSettings::variable(s);
    settings.max_trace = 1e4;
    let mut rls = Rls::<2>::new(settings).unwrap();
    // No excitation in the second direction: P would grow like 2^k.
    for _ in 0..500 {
        rls.update(&SVector::from([1.0, 0.0]), 1.0).unwrap();
    }
    assert!(rls.covariance().trace() <= 1e4 * (1.0 + 1e-12));
    assert!(rls.covariance().iter().all(|v| v.is_finite()));
    let before = rls.clone();
    assert!(matches!(
        rls.update(&SVector::from([f64::NAN, 0.0]), 1.0),
        Err(EstimationError::NonFinite { .. })
    ));
    assert!(rls
        .update(&SVector::from([1.0, 0.0]), f64::INFINITY)
        .is_err());
    assert_eq!(rls.theta(), before.theta());
    assert_eq!(rls.covariance(), before.covariance());
    // Settings are checked.
    let bad = VffSettings {
        long_window: 100,
        ..VffSettings::default()
    };
    assert!(Rls::<2, 64>::new(RlsSettings::variable(bad)).is_err());
    assert!(Rls::<2>::new(RlsSettings::constant(1.5)).is_err());
}

fn assert_spd(rls: &Rls<4>) {
    let p = rls.covariance();
    assert!(p.iter().all(|v| v.is_finite()));
    assert_eq!(p, &p.transpose());
    assert!(p.cholesky().is_some(), "P not positive definite: {p}");
    assert!(rls.theta().iter().all(|v| v.is_finite()));
}

/// Clean samples of Θ = THETA with noise 0.01; returns the estimator's error after them.
fn feed_clean(rls: &mut Rls<4>, rng: &mut ChaCha8Rng, from: usize, n: usize) -> f64 {
    let truth = V4::from(THETA);
    for k in from..from + n {
        let phi = regressor(k, rng);
        rls.update(&phi, phi.dot(&truth) + 0.01 * gauss(rng))
            .unwrap();
        assert_spd(rls);
    }
    max_component_rel_err(rls.theta(), &truth)
}

#[test]
fn rls_survives_extreme_finite_input_and_converges_again() {
    use oc_runtime::estimation::SampleOutcome;
    let settings = [
        ("RLS-FF(0.98)", RlsSettings::constant(0.98)),
        ("RLS-VFF", RlsSettings::variable(VffSettings::default())),
        (
            "RLS-VFF robust",
            RlsSettings::variable(VffSettings::noise_robust()),
        ),
    ];
    for (name, s) in settings {
        for fresh in [true, false] {
            let mut rng = ChaCha8Rng::seed_from_u64(3);
            let mut rls = Rls::<4>::new(s).unwrap();
            if !fresh {
                let err = feed_clean(&mut rls, &mut rng, 0, 2000);
                let tol = if name == "RLS-VFF" { 0.2 } else { 0.05 };
                assert!(err < tol, "{name}: not converged before the faults: {err}");
            }
            let before = rls.clone();
            // A twin that never sees the faults, fed the same clean data afterwards.
            let (mut twin, mut twin_rng) = (rls.clone(), rng.clone());
            let phi = regressor(2000, &mut rng);
            regressor(2000, &mut twin_rng);
            rls.update(&phi, 1.7e308).unwrap();
            assert_eq!(rls.last_outcome(), SampleOutcome::OutOfRange);
            rls.update(&phi, -1.7e308).unwrap();
            rls.update(&V4::new(1e100, 0.0, 0.0, 1.0), 0.0).unwrap();
            assert_eq!(rls.last_outcome(), SampleOutcome::OutOfRange);
            if !fresh {
                // Large but within the hard range: the relative gates take them (a fresh
                // estimator in its warm-up has no scale to compare with).
                rls.update(&V4::new(1e9, 0.0, 0.0, 1.0), 3.0).unwrap();
                assert_eq!(rls.last_outcome(), SampleOutcome::RegressorOutlier);
                rls.update(&phi, 1e9).unwrap();
                assert_eq!(rls.last_outcome(), SampleOutcome::ErrorOutlier);
            }
            assert_spd(&rls);
            assert_eq!(
                rls.theta(),
                before.theta(),
                "{name}: Θ moved on rejected samples"
            );
            assert_eq!(rls.covariance(), before.covariance());
            let rejected = rls.stats().rejected - before.stats().rejected;
            let accepted = rls.stats().accepted - before.stats().accepted;
            let err = feed_clean(&mut rls, &mut rng, 2001, 600);
            let twin_err = feed_clean(&mut twin, &mut twin_rng, 2001, 600);
            let apart = rel_err(rls.theta(), twin.theta());
            println!(
                "{name} ({}): {rejected} rejected, {accepted} accepted of the extreme samples; \
                 max relative error of Θ after 600 clean samples {err:.2e} (without the faults \
                 {twin_err:.2e}; the two estimates {apart:.1e} apart)",
                if fresh { "fresh" } else { "converged" }
            );
            assert_eq!(accepted, 0);
            assert_eq!(rejected, if fresh { 3 } else { 5 });
            // As if the faults never happened; converged estimators back within 5 % (the paper's
            // VFF 20 %: λ drifts to λ_min at a noise floor, see the module docs), fresh ones
            // where the same data alone takes them (from Θ = 0, P = I/λ_0, λ_0 close to 1).
            let tol = match (fresh, name) {
                (true, _) => 1.01 * twin_err,
                (false, "RLS-VFF") => 0.2,
                _ => 0.05,
            };
            assert!(err < tol, "{name}: Θ off by {err} after 600 clean samples");
            assert!(
                apart < 0.02,
                "{name}: {apart} from the estimator without faults"
            );
        }
    }
}

#[test]
fn rls_recovers_from_a_run_of_rejections_and_follows_a_lasting_change() {
    // Θ jumps to THETA2 after 300 samples (noise 0.01): the first errors are far beyond the
    // running scale and rejected, then after recover_after in a row the estimator follows.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut rls = Rls::<4>::new(RlsSettings::constant(0.98)).unwrap();
    feed_clean(&mut rls, &mut rng, 0, 300);
    let truth2 = V4::from(THETA2);
    let before = *rls.stats();
    for k in 300..600 {
        let phi = regressor(k, &mut rng);
        rls.update(&phi, phi.dot(&truth2) + 0.01 * gauss(&mut rng))
            .unwrap();
        assert_spd(&rls);
    }
    let err = max_component_rel_err(rls.theta(), &truth2);
    println!(
        "after a step of Θ: {} rejected, {} recoveries; max relative error after 300 samples {err:.2e}",
        rls.stats().rejected - before.rejected,
        rls.stats().recoveries - before.recoveries
    );
    assert!(rls.stats().rejected - before.rejected <= 20);
    assert!(err < 0.05, "{err}");
    // A short burst of outliers (3 samples, error 1000) is ignored entirely.
    let theta = *rls.theta();
    let rejected = rls.stats().rejected;
    for k in 600..603 {
        let phi = regressor(k, &mut rng);
        rls.update(&phi, phi.dot(&truth2) + 1000.0).unwrap();
    }
    assert_eq!(rls.stats().rejected, rejected + 3);
    assert_eq!(rls.theta(), &theta);
    // The gate's settings are checked.
    let mut bad = RlsSettings::constant(0.98);
    bad.gate.max_abs = 1e200;
    assert!(matches!(
        Rls::<4>::new(bad),
        Err(EstimationError::InvalidSetting(_))
    ));
}

#[test]
fn clean_runs_reject_nothing() {
    // The relative gate must not touch ordinary noisy data (noise 0.1, the step runs' level).
    for seed in 0..6 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut rls = Rls::<4>::new(RlsSettings::variable(VffSettings::noise_robust())).unwrap();
        let truth = V4::from(THETA);
        for k in 0..3000 {
            let phi = regressor(k, &mut rng);
            rls.update(&phi, phi.dot(&truth) + 0.1 * gauss(&mut rng))
                .unwrap();
        }
        assert_eq!(rls.stats().rejected, 0, "seed {seed}");
    }
}
