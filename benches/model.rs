//! One RK4 step plus its exact Jacobians (A, B) for the BlueROV2 — the linearisation of one
//! shooting interval. For scale: acados spends about 3.7 µs per interval on this (CasADi C code).
//!
//! `cargo bench --bench model`

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::SVector;
use oc_runtime::integrator::Tape;
use oc_runtime::integrator::{
    rk4_hessian, rk4_linearise, rk4_linearise_chunked, rk4_linearise_scalar, rk4_param_jacobian,
    rk4_step, Curvature, Linearisation,
};
use oc_runtime::model::Dynamics;
use std::hint::black_box;

fn bluerov2(c: &mut Criterion) {
    use generated::bluerov2::{Model, NP, NU, NX};
    let p = SVector::<f64, NP>::from_column_slice(&Model::PARAM_DEFAULTS);
    let x = SVector::<f64, NX>::from_column_slice(&[
        0.5, -0.3, 1.0, 0.05, -0.04, 0.3, 0.6, -0.2, 0.1, 0.05, -0.03, 0.2,
    ]);
    let u = SVector::<f64, NU>::new(20.0, -10.0, 5.0, 2.0);
    let mut lin = Linearisation::<NX, NU>::default();
    let mut g = c.benchmark_group("bluerov2");
    g.bench_function("rk4_step", |b| {
        b.iter(|| rk4_step::<Model, NX, NU, NP>(black_box(&x), black_box(&u), &p, 0.05, 1))
    });
    g.bench_function("rk4_step_and_jacobians", |b| {
        b.iter(|| {
            rk4_linearise::<Model, NX, NU, NP>(black_box(&x), black_box(&u), &p, 0.05, 1, &mut lin);
            black_box(&lin);
        })
    });
    g.bench_function("rk4_step_and_jacobians_scalar_sweeps", |b| {
        b.iter(|| {
            rk4_linearise_scalar::<Model, NX, NU, NP>(
                black_box(&x),
                black_box(&u),
                &p,
                0.05,
                1,
                &mut lin,
            );
            black_box(&lin);
        })
    });
    chunked::<4>(&mut g, &x, &u, &p);
    chunked::<8>(&mut g, &x, &u, &p);
    chunked::<16>(&mut g, &x, &u, &p);
    // The exact Hessian's part of one interval (the full SQP's `Hessian::Exact`): the map, its
    // Jacobians and the curvature of λᵀF by forward-over-reverse AD.
    let lambda = SVector::<f64, NX>::from_fn(|i, _| 1.0 + 0.1 * i as f64);
    let mut tape = Tape::default();
    let mut curv = Curvature::<NX, NU>::default();
    g.bench_function("rk4_step_jacobians_and_hessian", |b| {
        b.iter(|| {
            rk4_hessian::<Model, NX, NU, NP>(
                black_box(&x),
                black_box(&u),
                &p,
                0.05,
                1,
                &lambda,
                &mut tape,
                &mut lin,
                &mut curv,
            );
            black_box(&curv);
        })
    });
    g.bench_function("rk4_param_jacobian", |b| {
        b.iter(|| {
            rk4_param_jacobian::<Model, NX, NU, NP>(black_box(&x), black_box(&u), &p, 0.05, 1)
        })
    });
    g.finish();
}

/// RK4 + A + B with vector-dual seeding of `W` directions per sweep.
fn chunked<const W: usize>(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    x: &SVector<f64, 12>,
    u: &SVector<f64, 4>,
    p: &SVector<f64, { generated::bluerov2::NP }>,
) {
    use generated::bluerov2::{Model, NP};
    let mut lin = Linearisation::<12, 4>::default();
    g.bench_function(format!("rk4_step_and_jacobians_chunk{W}"), |b| {
        b.iter(|| {
            rk4_linearise_chunked::<Model, 12, 4, NP, W>(
                black_box(x),
                black_box(u),
                p,
                0.05,
                1,
                &mut lin,
            );
            black_box(&lin);
        })
    });
}

criterion_group!(benches, bluerov2);
criterion_main!(benches);
