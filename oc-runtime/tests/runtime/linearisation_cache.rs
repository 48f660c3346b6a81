//! The linearisation cache of the SQP through the solver: a full SQP in a closed loop gives the
//! same iterates with the cache as a solver rebuilt for every step. (The cache's bitwise
//! equality with fresh linearisations is a unit test of `oc_runtime::sqp::linearise`.)

use generated::bluerov2::{Model, Solver, NP, NU, NX};
use nalgebra::SVector;
use oc_runtime::model::Dynamics;
use oc_runtime::sqp::SolverConfig;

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
