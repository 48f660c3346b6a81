//! The exact RK4 Jacobians (dual numbers) against central finite differences, at many random
//! points, for every model.

use nalgebra::SVector;
use oc_runtime::integrator::{
    output_linearise, rhs_linearise, rk4_linearise, rk4_param_jacobian, rk4_step, Linearisation,
    OutputLinearisation,
};
use oc_runtime::model::{Dynamics, LeastSquares};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::common::control_scale::control_scale;

/// Central difference of `g` along every component of `z`: column j ≈ (g(z + h e_j) − g(z − h e_j)) / 2h.
fn central_difference<const N: usize, const M: usize>(
    z: &SVector<f64, N>,
    g: impl Fn(&SVector<f64, N>) -> SVector<f64, M>,
) -> nalgebra::SMatrix<f64, M, N> {
    let mut jac = nalgebra::SMatrix::<f64, M, N>::zeros();
    for j in 0..N {
        let h = 1e-6 * (1.0 + z[j].abs());
        let (mut zp, mut zm) = (*z, *z);
        zp[j] += h;
        zm[j] -= h;
        jac.set_column(j, &((g(&zp) - g(&zm)) / (2.0 * h)));
    }
    jac
}

fn random_vector<const N: usize>(rng: &mut ChaCha8Rng, scale: &[f64; N]) -> SVector<f64, N> {
    SVector::from_fn(|i, _| rng.random_range(-1.0..1.0) * scale[i])
}

/// Max |exact − fd| relative to 1 + |exact|, for all four Jacobians of one model at one point.
fn check_point<
    M,
    const NX: usize,
    const NU: usize,
    const NP: usize,
    const NY: usize,
    const NYN: usize,
>(
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    p: &SVector<f64, NP>,
    dt: f64,
    tol: f64,
) where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    let m = M::SUBSTEPS;
    let mut lin = Linearisation::<NX, NU>::default();
    rk4_linearise::<M, NX, NU, NP>(x, u, p, dt, m, &mut lin);
    let a_fd = central_difference(x, |x| rk4_step::<M, NX, NU, NP>(x, u, p, dt, m));
    let b_fd = central_difference(u, |u| rk4_step::<M, NX, NU, NP>(x, u, p, dt, m));
    let p_fd = central_difference(p, |p| rk4_step::<M, NX, NU, NP>(x, u, p, dt, m));
    let jp = rk4_param_jacobian::<M, NX, NU, NP>(x, u, p, dt, m);
    let close = |name: &str, exact: &[f64], fd: &[f64]| {
        for (i, (e, f)) in exact.iter().zip(fd).enumerate() {
            assert!(
                (e - f).abs() <= tol * (1.0 + e.abs()),
                "{} {name}[{i}]: exact {e} vs finite difference {f} at x = {x:?}, u = {u:?}",
                M::NAME
            );
        }
    };
    close("A", lin.a.as_slice(), a_fd.as_slice());
    // Other seedings (scalar sweeps, chunks of 4) give the same derivatives.
    let mut lin4 = Linearisation::<NX, NU>::default();
    oc_runtime::integrator::rk4_linearise_chunked::<M, NX, NU, NP, 4>(x, u, p, dt, m, &mut lin4);
    let mut lin1 = Linearisation::<NX, NU>::default();
    oc_runtime::integrator::rk4_linearise_scalar::<M, NX, NU, NP>(x, u, p, dt, m, &mut lin1);
    close("A (scalar)", lin1.a.as_slice(), a_fd.as_slice());
    close("B (scalar)", lin1.b.as_slice(), b_fd.as_slice());
    close("A (chunk 4)", lin4.a.as_slice(), a_fd.as_slice());
    close("B (chunk 4)", lin4.b.as_slice(), b_fd.as_slice());
    close(
        "x_next (chunk 4)",
        lin4.x_next.as_slice(),
        lin.x_next.as_slice(),
    );
    close("B", lin.b.as_slice(), b_fd.as_slice());
    close("dF/dp", jp.as_slice(), p_fd.as_slice());
    let x_next = rk4_step::<M, NX, NU, NP>(x, u, p, dt, m);
    close("x_next", lin.x_next.as_slice(), x_next.as_slice());

    // Continuous-time Jacobians (the observer's F).
    let rl = rhs_linearise::<M, NX, NU, NP>(x, u, p);
    let f = |x: &SVector<f64, NX>, u: &SVector<f64, NU>, p: &SVector<f64, NP>| {
        oc_runtime::integrator::to_vector(&M::rhs(
            &oc_runtime::integrator::to_array(x),
            &oc_runtime::integrator::to_array(u),
            &oc_runtime::integrator::to_array(p),
        ))
    };
    close(
        "df/dx",
        rl.dfdx.as_slice(),
        central_difference(x, |x| f(x, u, p)).as_slice(),
    );
    close(
        "df/du",
        rl.dfdu.as_slice(),
        central_difference(u, |u| f(x, u, p)).as_slice(),
    );
    close(
        "df/dp",
        rl.dfdp.as_slice(),
        central_difference(p, |p| f(x, u, p)).as_slice(),
    );

    // Output Jacobians.
    let mut ol = OutputLinearisation::<NX, NU, NY>::default();
    output_linearise::<M, NX, NU, NP, NY, NYN>(x, u, p, &mut ol);
    let y = |x: &SVector<f64, NX>, u: &SVector<f64, NU>| {
        oc_runtime::integrator::to_vector(&M::output(
            &oc_runtime::integrator::to_array(x),
            &oc_runtime::integrator::to_array(u),
            &oc_runtime::integrator::to_array(p),
        ))
    };
    close(
        "dy/dx",
        ol.dydx.as_slice(),
        central_difference(x, |x| y(x, u)).as_slice(),
    );
    close(
        "dy/du",
        ol.dydu.as_slice(),
        central_difference(u, |u| y(x, u)).as_slice(),
    );
}

#[test]
fn bluerov2_rk4_jacobians_match_finite_differences() {
    use generated::bluerov2::{Model, NP, NU, NX, NY, NYN};
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let defaults = SVector::<f64, NP>::from_column_slice(&Model::PARAM_DEFAULTS);
    for _ in 0..200 {
        // Poses within ±60° roll/pitch, any yaw; velocities up to 1.5 m/s and 2 rad/s, wrenches
        // within the bounds, parameters perturbed by up to ±50 %.
        let x = random_vector::<NX>(
            &mut rng,
            &[5.0, 5.0, 5.0, 1.0, 1.0, 3.1, 1.5, 1.5, 1.5, 2.0, 2.0, 2.0],
        );
        let u = random_vector::<NU>(&mut rng, &[40.0, 40.0, 40.0, 10.0]);
        let p = defaults.map(|d| d * rng.random_range(0.5..1.5))
            + random_vector::<NP>(
                &mut rng,
                &[
                    0.0, 0.0, 0.0, 5.0, 0.0, 0.0, 0.0, 5.0, 0.0, 0.0, 0.0, 5.0, 0.0, 0.0, 0.0, 1.0,
                    // The obstacle slots (which the dynamics do not read).
                    5.0, 5.0, 1.0, 5.0, 5.0, 1.0,
                ],
            );
        check_point::<Model, NX, NU, NP, NY, NYN>(&x, &u, &p, 0.05, 1e-6);
    }
}

#[test]
fn cart_pole_rk4_jacobians_match_finite_differences() {
    use generated::cart_pole::{Model, NP, NU, NX, NY, NYN};
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for _ in 0..200 {
        let x = random_vector::<NX>(&mut rng, &[2.0, 3.1, 3.0, 6.0]);
        let u = random_vector::<NU>(&mut rng, &[80.0]);
        let p = SVector::<f64, NP>::new(
            rng.random_range(0.5..2.0),
            rng.random_range(0.05..0.5),
            rng.random_range(0.3..1.5),
        );
        check_point::<Model, NX, NU, NP, NY, NYN>(&x, &u, &p, 0.05, 1e-6);
    }
}

/// Every model of `models/`, including those added after this test was written: states within
/// ±1, controls within their bounds, parameters at their defaults ±20 %.
#[test]
fn every_model_rk4_jacobians_match_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    generated::for_each_model!(m => {
        use oc_runtime::model::Dynamics;
        let defaults = SVector::<f64, { m::NP }>::from_column_slice(&m::Model::PARAM_DEFAULTS);
        let us = control_scale::<m::Model, { m::NX }, { m::NU }, { m::NP }>();
        for _ in 0..50 {
            let x = random_vector::<{ m::NX }>(&mut rng, &[1.0; m::NX]);
            let u = random_vector::<{ m::NU }>(&mut rng, &us);
            let p = defaults.map(|d| d * rng.random_range(0.8..1.2));
            check_point::<m::Model, { m::NX }, { m::NU }, { m::NP }, { m::NY }, { m::NYN }>(
                &x, &u, &p, 0.05, 1e-6,
            );
        }
    });
}

/// The input-rate augmentation of every model (`RateModel`, `[x; u_prev]`): its Jacobians
/// against finite differences of its own RK4 map, which is the model's map with the held states
/// set to `u` (bit for bit: the augmentation adds no arithmetic to the model's states), and its
/// linearisation, which seeds no direction for the held states, is the model's own in blocks.
#[test]
fn every_rate_model_rk4_jacobians_match_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(33);
    generated::for_each_model!(m => {
        use oc_runtime::model::Dynamics;
        let defaults = SVector::<f64, { m::NP }>::from_column_slice(&m::Model::PARAM_DEFAULTS);
        let us = control_scale::<m::Model, { m::NX }, { m::NU }, { m::NP }>();
        for _ in 0..20 {
            let x = random_vector::<{ m::NX }>(&mut rng, &[1.0; m::NX]);
            let u = random_vector::<{ m::NU }>(&mut rng, &us);
            let u_prev = random_vector::<{ m::NU }>(&mut rng, &us);
            let p = defaults.map(|d| d * rng.random_range(0.8..1.2));
            let xr: SVector<f64, { m::NX_RATES }> = m::RateModel::state(&x, &u_prev);
            check_point::<m::RateModel, { m::NX_RATES }, { m::NU }, { m::NP }, { m::NY_RATES }, { m::NYN }>(
                &xr, &u, &p, 0.05, 1e-6,
            );
            let dt = 0.05;
            let next = rk4_step::<m::RateModel, { m::NX_RATES }, { m::NU }, { m::NP }>(&xr, &u, &p, dt, m::Model::SUBSTEPS);
            let own = rk4_step::<m::Model, { m::NX }, { m::NU }, { m::NP }>(&x, &u, &p, dt, m::Model::SUBSTEPS);
            assert_eq!(next.fixed_rows::<{ m::NX }>(0), own);
            assert_eq!(next.fixed_rows::<{ m::NU }>(m::NX), u);
            let mut lin = Linearisation::<{ m::NX_RATES }, { m::NU }>::default();
            rk4_linearise::<m::RateModel, { m::NX_RATES }, { m::NU }, { m::NP }>(&xr, &u, &p, dt, m::Model::SUBSTEPS, &mut lin);
            let mut base = Linearisation::<{ m::NX }, { m::NU }>::default();
            rk4_linearise::<m::Model, { m::NX }, { m::NU }, { m::NP }>(&x, &u, &p, dt, m::Model::SUBSTEPS, &mut base);
            assert_eq!(lin.a.fixed_view::<{ m::NX }, { m::NX }>(0, 0), base.a);
            assert_eq!(lin.b.fixed_view::<{ m::NX }, { m::NU }>(0, 0), base.b);
            assert!(lin.a.fixed_columns::<{ m::NU }>(m::NX).iter().all(|v| *v == 0.0));
            assert!(lin.a.fixed_rows::<{ m::NU }>(m::NX).iter().all(|v| *v == 0.0));
            assert_eq!(lin.b.fixed_rows::<{ m::NU }>(m::NX), nalgebra::SMatrix::<f64, { m::NU }, { m::NU }>::identity());
        }
    });
}
