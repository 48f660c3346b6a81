//! The linearisation cache of the SQP (`build_qp_cached`): the QP it builds is bitwise the one
//! `build_qp` builds from scratch, before and after a shift and after a parameter change; after
//! a shift it reuses exactly the intervals whose point recurs; and a full SQP in a closed loop
//! gives the same iterates with the cache as a solver rebuilt for every step.

use generated::bluerov2::{Model, Solver, NP, NU, NX};
use nalgebra::SVector;
use oc_runtime::model::Dynamics;
use oc_runtime::qp::OcpQp;
use oc_runtime::sqp::linearise::{build_qp, build_qp_cached, LinearisationCache};
use oc_runtime::sqp::SolverConfig;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[test]
fn cached_qps_are_the_fresh_ones_and_a_shift_reuses_all_but_the_last_interval() {
    let (n, dt) = (10, 0.05);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut s = Solver::new(SolverConfig::new(n, dt)).unwrap();
    let mut xs: Vec<SVector<f64, NX>> = (0..=n)
        .map(|_| SVector::from_fn(|_, _| rng.random_range(-0.5..0.5)))
        .collect();
    let mut us: Vec<SVector<f64, NU>> = (0..n)
        .map(|_| SVector::from_fn(|_, _| rng.random_range(-10.0..10.0)))
        .collect();
    let mut cache = LinearisationCache::<NX, NU, NP>::new(n);
    let (mut fresh, mut cached) = (OcpQp::<NX, NU>::new(n), OcpQp::<NX, NU>::new(n));
    let check = |xs: &[SVector<f64, NX>],
                 us: &[SVector<f64, NU>],
                 s: &Solver,
                 cache: &mut LinearisationCache<NX, NU, NP>,
                 fresh: &mut OcpQp<NX, NU>,
                 cached: &mut OcpQp<NX, NU>| {
        let c1 = build_qp::<Model, NX, NU, NP, 16, 12>(s.ocp(), xs, us, dt, 1, fresh);
        let c2 =
            build_qp_cached::<Model, NX, NU, NP, 16, 12>(s.ocp(), xs, us, dt, 1, cache, cached);
        assert_eq!(c1.to_bits(), c2.to_bits());
        assert_eq!(fresh, cached);
    };

    check(&xs, &us, &s, &mut cache, &mut fresh, &mut cached);
    assert_eq!(cache.reused(), 0);
    // The same point again: every interval reused.
    check(&xs, &us, &s, &mut cache, &mut fresh, &mut cached);
    assert_eq!(cache.reused(), n);

    // The solver's shift: stage k takes stage k+1, a new last control and state.
    xs.rotate_left(1);
    us.rotate_left(1);
    us[n - 1] = SVector::from_fn(|_, _| rng.random_range(-10.0..10.0));
    xs[n] = SVector::from_fn(|_, _| rng.random_range(-0.5..0.5));
    cache.shift();
    check(&xs, &us, &s, &mut cache, &mut fresh, &mut cached);
    assert_eq!(cache.reused(), n + (n - 1));

    // New parameter slots at one stage: that interval is linearised again.
    let mut p = SVector::<f64, NP>::from_column_slice(&Model::PARAM_DEFAULTS);
    p[3] = 4.0;
    s.set_params(2, &p).unwrap();
    check(&xs, &us, &s, &mut cache, &mut fresh, &mut cached);
    assert_eq!(cache.reused(), n + (n - 1) + (n - 1));
}

#[test]
fn a_closed_loop_sqp_with_the_cache_matches_a_solver_rebuilt_every_step() {
    let (n, dt) = (10, 0.05);
    let config = SolverConfig::new(n, dt);
    let mut kept = Solver::new(config).unwrap();
    let target = SVector::<f64, 16>::from_fn(|i, _| if i < 3 { 1.0 } else { 0.0 });
    kept.set_reference_all(&target).unwrap();
    kept.set_terminal_reference(&target.fixed_rows::<12>(0).into_owned())
        .unwrap();
    let mut x = SVector::<f64, NX>::zeros();
    let p = SVector::<f64, NP>::from_column_slice(&Model::PARAM_DEFAULTS);
    for _ in 0..15 {
        // A fresh solver with the kept one's warm start: no cached linearisation.
        let mut fresh = Solver::new(config).unwrap();
        fresh.set_reference_all(&target).unwrap();
        fresh
            .set_terminal_reference(&target.fixed_rows::<12>(0).into_owned())
            .unwrap();
        for (k, xk) in kept.states().iter().enumerate() {
            fresh.set_state_guess(k, xk).unwrap();
        }
        for (k, uk) in kept.controls().iter().enumerate() {
            fresh.set_control_guess(k, uk).unwrap();
        }
        kept.set_x0(&x).unwrap();
        fresh.set_x0(&x).unwrap();
        let (a, b) = (kept.solve(), fresh.solve());
        assert_eq!(a.status, b.status);
        // The multipliers' warm start differs (the fresh solver starts them at zero), so the
        // iterates agree to the tolerance, not bitwise.
        let du = (kept.first_control() - fresh.first_control()).amax();
        assert!(du < 1e-4, "first controls differ by {du:e}");
        x = oc_runtime::integrator::rk4_step::<Model, NX, NU, NP>(
            &x,
            kept.first_control(),
            &p,
            dt,
            4,
        );
        kept.shift();
    }
}
