//! The exact Hessian of the Lagrangian's dynamics part, `∇²_{(x,u)} (λ'F(x, u))` of the RK4 map
//! (forward-over-reverse AD, `integrator::rk4_hessian`), against central finite differences of
//! the gradient `[A B]'λ` (whose Jacobians are tested against differences of `F` itself in
//! `jacobians.rs`), at random points and multipliers, for every model of `models/`; and the
//! outputs' curvature, `∇²(w'y)`, against differences of `(∂y/∂z)'w`.

use nalgebra::SVector;
use oc_runtime::integrator::Tape;
use oc_runtime::integrator::{
    output_hessian, output_linearise, rk4_hessian, rk4_linearise, Curvature, Linearisation,
    OutputLinearisation,
};
use oc_runtime::model::LeastSquares;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::common::control_scale::control_scale;

/// `(x, u)` moved by `+h` and by `−h` along the `j`-th entry of `z = (x, u)`.
#[allow(clippy::type_complexity)]
fn perturbed<const NX: usize, const NU: usize>(
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    j: usize,
    h: f64,
) -> (
    (SVector<f64, NX>, SVector<f64, NU>),
    (SVector<f64, NX>, SVector<f64, NU>),
) {
    let (mut xp, mut xm, mut up, mut um) = (*x, *x, *u, *u);
    if j < NX {
        xp[j] += h;
        xm[j] -= h;
    } else {
        up[j - NX] += h;
        um[j - NX] -= h;
    }
    ((xp, up), (xm, um))
}

fn check<M, const NX: usize, const NU: usize, const NP: usize, const NY: usize, const NYN: usize>(
    rng: &mut ChaCha8Rng,
    x_scale: &[f64; NX],
    u_scale: &[f64; NU],
    points: usize,
) where
    M: LeastSquares<NX, NU, NP, NY, NYN>,
{
    let dt = 0.05;
    let m = M::SUBSTEPS;
    let p = SVector::<f64, NP>::from_column_slice(&M::PARAM_DEFAULTS);
    let mut tape = Tape::with_capacity(0);
    for _ in 0..points {
        let x = SVector::<f64, NX>::from_fn(|i, _| rng.random_range(-1.0..1.0) * x_scale[i]);
        let u = SVector::<f64, NU>::from_fn(|i, _| rng.random_range(-1.0..1.0) * u_scale[i]);
        let lam = SVector::<f64, NX>::from_fn(|_, _| rng.random_range(-100.0..100.0));
        let (mut lin, mut curv) = (Linearisation::default(), Curvature::default());
        rk4_hessian::<M, NX, NU, NP>(&x, &u, &p, dt, m, &lam, &mut tape, &mut lin, &mut curv);
        // The Jacobians of the same sweep are the forward-mode ones.
        let mut plain = Linearisation::<NX, NU>::default();
        rk4_linearise::<M, NX, NU, NP>(&x, &u, &p, dt, m, &mut plain);
        for (a, b) in lin
            .a
            .iter()
            .chain(lin.b.iter())
            .zip(plain.a.iter().chain(plain.b.iter()))
        {
            assert!(
                (a - b).abs() <= 1e-12 * (1.0 + b.abs()),
                "{}: {a} vs {b}",
                M::NAME
            );
        }
        // Gradient of λ'F in (x, u) at a perturbed point.
        let grad = |x: &SVector<f64, NX>, u: &SVector<f64, NU>| {
            let mut l = Linearisation::<NX, NU>::default();
            rk4_linearise::<M, NX, NU, NP>(x, u, &p, dt, m, &mut l);
            (l.a.tr_mul(&lam), l.b.tr_mul(&lam))
        };
        let hess = |i: usize, j: usize| -> f64 {
            match (i < NX, j < NX) {
                (true, true) => curv.xx[(i, j)],
                (false, true) => curv.ux[(i - NX, j)],
                (true, false) => curv.ux[(j - NX, i)],
                (false, false) => curv.uu[(i - NX, j - NX)],
            }
        };
        let scale = 1.0 + (0..NX + NU).fold(0.0_f64, |s, i| s.max(hess(i, i).abs()));
        for j in 0..NX + NU {
            let h = 1e-6 * (1.0 + if j < NX { x[j].abs() } else { u[j - NX].abs() });
            let ((xp, up), (xm, um)) = perturbed(&x, &u, j, h);
            let ((gxp, gup), (gxm, gum)) = (grad(&xp, &up), grad(&xm, &um));
            for i in 0..NX + NU {
                let fd = if i < NX {
                    (gxp[i] - gxm[i]) / (2.0 * h)
                } else {
                    (gup[i - NX] - gum[i - NX]) / (2.0 * h)
                };
                let e = hess(i, j);
                assert!(
                    (e - fd).abs() <= 1e-5 * scale,
                    "{}: Hessian ({i}, {j}) exact {e} vs finite difference {fd} at x = {x:?}, u = {u:?}",
                    M::NAME
                );
            }
        }
        // Output curvature with random weights against differences of (∂y/∂z)'w.
        let w = SVector::<f64, NY>::from_fn(|_, _| rng.random_range(-10.0..10.0));
        let mut oc = Curvature::<NX, NU>::default();
        output_hessian::<M, NX, NU, NP, NY, NYN>(&x, &u, &p, &w, &mut tape, &mut oc);
        let ograd = |x: &SVector<f64, NX>, u: &SVector<f64, NU>| {
            let mut ol = OutputLinearisation::<NX, NU, NY>::default();
            output_linearise::<M, NX, NU, NP, NY, NYN>(x, u, &p, &mut ol);
            (ol.dydx.tr_mul(&w), ol.dydu.tr_mul(&w))
        };
        for j in 0..NX + NU {
            let h = 1e-6;
            let ((xp, up), (xm, um)) = perturbed(&x, &u, j, h);
            let ((gxp, gup), (gxm, gum)) = (ograd(&xp, &up), ograd(&xm, &um));
            for i in 0..NX {
                let fd = (gxp[i] - gxm[i]) / (2.0 * h);
                let e = if j < NX {
                    oc.xx[(i, j)]
                } else {
                    oc.ux[(j - NX, i)]
                };
                assert!(
                    (e - fd).abs() <= 1e-5 * (1.0 + e.abs()),
                    "{} output ({i}, {j})",
                    M::NAME
                );
            }
            for i in 0..NU {
                let fd = (gup[i] - gum[i]) / (2.0 * h);
                let e = if j < NX {
                    oc.ux[(i, j)]
                } else {
                    oc.uu[(i, j - NX)]
                };
                assert!(
                    (e - fd).abs() <= 1e-5 * (1.0 + e.abs()),
                    "{} output ({}, {j})",
                    M::NAME,
                    NX + i
                );
            }
        }
    }
}

#[test]
fn bluerov2_exact_hessian_matches_finite_differences() {
    use generated::bluerov2::{Model, NP, NU, NX, NY, NYN};
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    check::<Model, NX, NU, NP, NY, NYN>(
        &mut rng,
        &[5.0, 5.0, 5.0, 1.0, 1.0, 3.1, 1.5, 1.5, 1.5, 2.0, 2.0, 2.0],
        &[40.0, 40.0, 40.0, 10.0],
        20,
    );
}

#[test]
fn bluerov2_plant_exact_hessian_matches_finite_differences() {
    use generated::bluerov2_plant::{Model, NP, NU, NX, NY, NYN};
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let mut xs = [1.0; NX];
    for (i, s) in xs.iter_mut().enumerate() {
        *s = if i < 3 {
            5.0
        } else if i < 6 {
            1.0
        } else {
            1.5
        };
    }
    let us = [30.0; NU];
    check::<Model, NX, NU, NP, NY, NYN>(&mut rng, &xs, &us, 10);
}

#[test]
fn cart_pole_exact_hessian_matches_finite_differences() {
    use generated::cart_pole::{Model, NP, NU, NX, NY, NYN};
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    check::<Model, NX, NU, NP, NY, NYN>(&mut rng, &[2.0, 3.1, 3.0, 6.0], &[80.0], 40);
}

/// Every model of `models/`, including those added after this test was written: states within
/// ±1, controls within their bounds.
#[test]
fn every_model_exact_hessian_matches_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    generated::for_each_model!(m => {
        let us = control_scale::<m::Model, { m::NX }, { m::NU }, { m::NP }>();
        check::<m::Model, { m::NX }, { m::NU }, { m::NP }, { m::NY }, { m::NYN }>(
            &mut rng,
            &[1.0; m::NX],
            &us,
            10,
        );
    });
}

/// The input-rate augmentation of every model (`RateModel`): the held states add no curvature
/// of their own, and what they do add (none) is checked as the rest is.
#[test]
fn every_rate_model_exact_hessian_matches_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    generated::for_each_model!(m => {
        let us = control_scale::<m::Model, { m::NX }, { m::NU }, { m::NP }>();
        let mut xs = [1.0; m::NX_RATES];
        xs[m::NX..].copy_from_slice(&us);
        check::<m::RateModel, { m::NX_RATES }, { m::NU }, { m::NP }, { m::NY_RATES }, { m::NYN }>(
            &mut rng,
            &xs,
            &us,
            4,
        );
    });
}
