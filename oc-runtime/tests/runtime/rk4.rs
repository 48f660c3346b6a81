//! RK4 against independent references: a fine-step explicit-midpoint integration of the same
//! right-hand side, the analytic surge response, the convergence order, and the trajectory of the
//! independently solved open-loop reference problem.

use nalgebra::SVector;
use oc_runtime::integrator::{rk4_step, to_array, to_vector};
use oc_runtime::model::Dynamics;

/// Explicit midpoint rule with `steps` steps: a different method from RK4, used as the reference.
fn midpoint<M: Dynamics<NX, NU, NP>, const NX: usize, const NU: usize, const NP: usize>(
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    p: &SVector<f64, NP>,
    dt: f64,
    steps: usize,
) -> SVector<f64, NX> {
    let (ua, pa) = (to_array(u), to_array(p));
    let f = |x: &SVector<f64, NX>| to_vector(&M::rhs(&to_array(x), &ua, &pa));
    let h = dt / steps as f64;
    let mut x = *x;
    for _ in 0..steps {
        let k1 = f(&x);
        x += h * f(&(x + 0.5 * h * k1));
    }
    x
}

#[test]
fn bluerov2_rk4_matches_a_fine_midpoint_integration() {
    use generated::bluerov2::{Model, NP, NU, NX};
    let p = SVector::<f64, NP>::from_column_slice(&Model::PARAM_DEFAULTS);
    let x = SVector::<f64, NX>::from_column_slice(&[
        1.0, -2.0, 3.0, 0.3, -0.2, 1.0, 0.8, -0.5, 0.3, 0.4, -0.6, 0.9,
    ]);
    let u = SVector::<f64, NU>::new(30.0, -20.0, 10.0, 5.0);
    let dt = 0.05;
    let reference = midpoint::<Model, NX, NU, NP>(&x, &u, &p, dt, 200_000);
    let e1 = (rk4_step::<Model, NX, NU, NP>(&x, &u, &p, dt, 1) - reference).amax();
    let e2 = (rk4_step::<Model, NX, NU, NP>(&x, &u, &p, dt, 2) - reference).amax();
    let e4 = (rk4_step::<Model, NX, NU, NP>(&x, &u, &p, dt, 4) - reference).amax();
    // The yaw axis is fast (I_z − N_rdot = 0.28 kg m², so h·λ ≈ 0.5 here): one step is accurate to
    // a few mm/s, four substeps to 1e-5.
    assert!(e1 < 3e-3, "one RK4 step over 50 ms: error {e1}");
    assert!(e4 < 1e-5, "four RK4 substeps over 50 ms: error {e4}");
    // Fourth order: halving the substep divides the error by about 2^4.
    for (coarse, fine) in [(e1, e2), (e2, e4)] {
        let ratio = coarse / fine;
        assert!(
            (12.0..26.0).contains(&ratio),
            "error ratio {ratio} ({coarse} / {fine})"
        );
    }
}

#[test]
fn bluerov2_surge_step_matches_the_analytic_response() {
    use generated::bluerov2::{Control, Model, Params, State};
    // Pure surge with linear damping only: (m − X_udot) u_dot = X + X_u u, so
    // u(t) = −X/X_u (1 − exp(X_u t / (m − X_udot))) and x(t) = ∫ u.
    let params = Params {
        x_uu: 0.0,
        ..Params::DEFAULTS
    };
    let (m, xu, xud, force) = (generated::bluerov2::M, params.x_u, params.x_udot, 10.0);
    let tau = (m - xud) / -xu;
    let u_inf = -force / xu;
    let control = Control {
        fx: force,
        fy: 0.0,
        fz: 0.0,
        mz: 0.0,
    };
    let mut x = State::from_array([0.0; 12]);
    let dt = 0.05;
    for k in 1..=200 {
        x = Model::rk4(&x, &control, &params, dt);
        let t = k as f64 * dt;
        let u_exact = u_inf * (1.0 - (-t / tau).exp());
        let x_exact = u_inf * (t - tau * (1.0 - (-t / tau).exp()));
        assert!(
            (x.u - u_exact).abs() < 1e-9,
            "t = {t}: u {} vs {u_exact}",
            x.u
        );
        assert!(
            (x.x - x_exact).abs() < 1e-8,
            "t = {t}: x {} vs {x_exact}",
            x.x
        );
    }
    // Heave is pushed by the net buoyancy B − W = 2 N (upwards: negative z in NED).
    assert!(x.z < 0.0 && x.w < 0.0);
}

#[test]
fn the_reference_solution_is_a_trajectory_of_the_model() {
    // The independently solved open-loop problem's (U, X) must satisfy x_{k+1} = F(x_k, u_k):
    // this checks the model's equations, frames and signs against an outside implementation.
    use generated::bluerov2::{Model, NP, NU, NX};
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../tests/data/bluerov2_open_loop_N20.json"
    );
    let text = std::fs::read_to_string(path)
        .expect("tests/data/bluerov2_open_loop_N20.json of the repository");
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let rows = |key: &str| -> Vec<Vec<f64>> {
        json["solution"][key]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| {
                r.as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_f64().unwrap())
                    .collect()
            })
            .collect()
    };
    let (xs, us) = (rows("X"), rows("U"));
    assert_eq!((xs.len(), us.len()), (21, 20));
    let p = SVector::<f64, NP>::from_column_slice(&Model::PARAM_DEFAULTS);
    for k in 0..20 {
        let x = SVector::<f64, NX>::from_column_slice(&xs[k]);
        let u = SVector::<f64, NU>::from_column_slice(&us[k]);
        let next = rk4_step::<Model, NX, NU, NP>(&x, &u, &p, 0.05, 1);
        let err = (next - SVector::<f64, NX>::from_column_slice(&xs[k + 1])).amax();
        assert!(err < 1e-9, "stage {k}: |F(x_k, u_k) − x_(k+1)| = {err}");
    }
}

#[test]
fn cart_pole_rk4_matches_a_fine_midpoint_integration() {
    use generated::cart_pole::{Model, NP, NU, NX};
    let p = SVector::<f64, NP>::from_column_slice(&Model::PARAM_DEFAULTS);
    let x = SVector::<f64, NX>::new(0.2, 2.5, -1.0, 3.0);
    let u = SVector::<f64, NU>::new(25.0);
    let reference = midpoint::<Model, NX, NU, NP>(&x, &u, &p, 0.05, 200_000);
    let e2 = (rk4_step::<Model, NX, NU, NP>(&x, &u, &p, 0.05, Model::SUBSTEPS) - reference).amax();
    let e4 =
        (rk4_step::<Model, NX, NU, NP>(&x, &u, &p, 0.05, 2 * Model::SUBSTEPS) - reference).amax();
    assert!(
        e2 < 1e-5,
        "error {e2} with the model's {} substeps",
        Model::SUBSTEPS
    );
    assert!(
        (12.0..26.0).contains(&(e2 / e4)),
        "fourth order: ratio {}",
        e2 / e4
    );
}
