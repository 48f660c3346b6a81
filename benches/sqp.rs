//! The BlueROV2 solver per control step: one RTI (prepare + feedback), feedback alone, and a full
//! SQP from a warm start, for N = 20 and 60, on the setpoint problem of the reference file.
//! `cargo bench --bench sqp`; the closed-loop figures of docs/performance.md come from `oc bench`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use generated::bluerov2::{Solver, NX, NY, NYN};
use nalgebra::{SMatrix, SVector};
use oc_runtime::sqp::SolverConfig;
use std::hint::black_box;

fn solver(n: usize) -> Solver {
    let mut config = SolverConfig::new(n, 0.05);
    config.sqp = config.sqp.with_tol(1e-6);
    let mut s = Solver::new(config).unwrap();
    let q = [
        300.0, 300.0, 150.0, 10.0, 10.0, 150.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0,
    ];
    let mut w = SVector::<f64, NY>::zeros();
    w.fixed_rows_mut::<12>(0).copy_from_slice(&q);
    w.fixed_rows_mut::<4>(12)
        .copy_from_slice(&[0.01, 0.01, 0.01, 0.005]);
    s.set_weight_all(&SMatrix::from_diagonal(&w)).unwrap();
    s.set_terminal_weight(&SMatrix::<f64, NYN, NYN>::from_diagonal(
        &SVector::from_column_slice(&q),
    ))
    .unwrap();
    let mut y = SVector::<f64, NY>::zeros();
    y[0] = 1.0;
    y[1] = 1.0;
    y[2] = 0.5;
    y[5] = 0.5;
    s.set_reference_all(&y).unwrap();
    s.set_terminal_reference(&y.fixed_rows::<12>(0).into_owned())
        .unwrap();
    s.solve();
    s
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("bluerov2_sqp");
    for n in [20, 60] {
        let x0 = SVector::<f64, NX>::from_element(0.01);
        let mut s = solver(n);
        g.bench_with_input(BenchmarkId::new("rti_step", n), &n, |b, _| {
            b.iter(|| {
                s.prepare();
                black_box(s.feedback(black_box(&x0)).unwrap());
            })
        });
        let mut s = solver(n);
        g.bench_with_input(BenchmarkId::new("feedback", n), &n, |b, _| {
            b.iter_batched_ref(
                || {
                    let mut t = solver(n);
                    t.prepare();
                    t
                },
                |t| black_box(t.feedback(black_box(&x0)).unwrap()),
                criterion::BatchSize::LargeInput,
            )
        });
        g.bench_with_input(BenchmarkId::new("sqp_warm", n), &n, |b, _| {
            b.iter(|| {
                s.set_x0(black_box(&x0)).unwrap();
                black_box(s.solve())
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
