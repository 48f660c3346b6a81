//! QP back ends on a BlueROV2-like problem: 12 states (NED position, Euler angles, body
//! velocities), 4 inputs (surge, sway, heave, yaw), dt = 0.05 s, a linearised
//! double-integrator chain with damping, input bounds active (the vehicle starts 3 m from the
//! target). Time per QP for `riccati` and `clarabel`, N in {10, 20, 40, 80}.
//!
//! `riccati_warm` solves a cycle of slightly perturbed QPs (initial state and gradients moved by
//! about 1e-3, as consecutive MPC problems), each warm-started from the previous solution.
//!
//! `cargo bench --bench qp -- --warm-up-time 1 --measurement-time 3`
//!
//! With `OC_QP_PROFILE=N` (and optionally `OC_QP_PROFILE_SOLVES`, default 200) the binary only
//! runs that many cold Riccati solves at horizon `N` and exits: a fixed amount of work for
//! `perf` or `valgrind --tool=callgrind`.

use std::hint::black_box;

use criterion::{criterion_group, BenchmarkId, Criterion};
use nalgebra::{SMatrix, SVector};
use oc_runtime::qp::{
    ClarabelQpSettings, ClarabelQpSolver, OcpQp, QpSolution, QpSolver, QpStatus, RiccatiSettings,
    RiccatiSolver,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const NX: usize = 12;
const NU: usize = 4;
const DT: f64 = 0.05;

/// The linearised vehicle at rest, discretised to second order, with a seeded small
/// perturbation per stage (as an SQP linearisation along a trajectory would give).
fn bluerov_qp(n: usize, seed: u64) -> OcpQp<NX, NU> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // Rigid-body + added mass and linear damping per DOF (surge, sway, heave, roll, pitch, yaw).
    let mass = [17.5, 23.0, 25.5, 0.4, 0.45, 0.5];
    let damping = [4.0, 6.2, 5.2, 0.07, 0.07, 0.07];
    let restoring = [0.0, 0.0, 0.0, 2.0, 2.0, 0.0];
    let mut ac = SMatrix::<f64, NX, NX>::zeros();
    let mut bc = SMatrix::<f64, NX, NU>::zeros();
    for i in 0..6 {
        ac[(i, 6 + i)] = 1.0;
        ac[(6 + i, 6 + i)] = -damping[i] / mass[i];
        ac[(6 + i, i)] = -restoring[i] / mass[i];
    }
    for (j, dof) in [0, 1, 2, 5].into_iter().enumerate() {
        bc[(6 + dof, j)] = 1.0 / mass[dof];
    }
    let a0 = SMatrix::<f64, NX, NX>::identity() + ac * DT + ac * ac * (0.5 * DT * DT);
    let b0 = bc * DT + ac * bc * (0.5 * DT * DT);

    let mut q = SMatrix::<f64, NX, NX>::zeros();
    for (i, w) in [
        20.0, 20.0, 20.0, 5.0, 5.0, 10.0, 1.0, 1.0, 1.0, 0.5, 0.5, 0.5,
    ]
    .into_iter()
    .enumerate()
    {
        q[(i, i)] = w;
    }
    let r = SMatrix::<f64, NU, NU>::from_diagonal(&SVector::from([1e-3, 1e-3, 1e-3, 1e-2]));
    let x_ref = SVector::<f64, NX>::from_fn(|i, _| if i < 3 { 3.0 } else { 0.0 });

    let mut qp = OcpQp::<NX, NU>::new(n);
    qp.x0 = SVector::from_fn(|_, _| rng.random_range(-0.05..0.05));
    for st in &mut qp.stages {
        st.a = a0 + SMatrix::from_fn(|_, _| rng.random_range(-1e-3..1e-3));
        st.b = b0
            + SMatrix::from_fn(|i, j| {
                if b0[(i, j)] != 0.0 {
                    rng.random_range(-1e-4..1e-4)
                } else {
                    0.0
                }
            });
        st.q = q;
        st.r = r;
        st.qv = -(q * x_ref);
        st.u_lb = SVector::from([-40.0, -40.0, -40.0, -10.0]);
        st.u_ub = SVector::from([40.0, 40.0, 40.0, 10.0]);
    }
    qp.terminal.q = q * 10.0;
    qp.terminal.qv = -(qp.terminal.q * x_ref);
    qp
}

fn bench_qp(c: &mut Criterion) {
    let mut group = c.benchmark_group("qp");
    for n in [10, 20, 40, 80] {
        let qp = bluerov_qp(n, 2024);
        let mut ric = RiccatiSolver::<NX, NU>::new(n, RiccatiSettings::default());
        let mut cla = ClarabelQpSolver::<NX, NU>::new(n, ClarabelQpSettings::default());
        let mut sol = QpSolution::new(n);

        let info = ric.solve(&qp, &mut sol).expect("valid QP");
        assert_eq!(info.status, QpStatus::Solved, "riccati N = {n}: {info:?}");
        let active = sol
            .lam_u_lb
            .iter()
            .chain(&sol.lam_u_ub)
            .flat_map(|l| l.iter())
            .filter(|&&l| l > 1e-6)
            .count();
        let mut sol_c = QpSolution::new(n);
        let info_c = cla.solve(&qp, &mut sol_c).expect("valid QP");
        assert_eq!(
            info_c.status,
            QpStatus::Solved,
            "clarabel N = {n}: {info_c:?}"
        );
        eprintln!(
            "N = {n}: active input bounds {active}, iterations riccati {} clarabel {}, objective {:.9} / {:.9}",
            info.iterations, info_c.iterations, info.objective, info_c.objective
        );

        group.bench_with_input(BenchmarkId::new("riccati", n), &qp, |bch, qp| {
            bch.iter(|| ric.solve(black_box(qp), &mut sol).map(|i| i.iterations))
        });
        group.bench_with_input(BenchmarkId::new("clarabel", n), &qp, |bch, qp| {
            bch.iter(|| cla.solve(black_box(qp), &mut sol_c).map(|i| i.iterations))
        });
    }
    group.finish();
}

/// `count` perturbations of `qp`: initial state and gradients moved by about `scale`.
fn perturbed(qp: &OcpQp<NX, NU>, count: usize, scale: f64, seed: u64) -> Vec<OcpQp<NX, NU>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            let mut q = qp.clone();
            q.x0 += SVector::<f64, NX>::from_fn(|_, _| rng.random_range(-scale..scale));
            for st in &mut q.stages {
                st.qv += SVector::<f64, NX>::from_fn(|_, _| rng.random_range(-scale..scale));
                st.rv += SVector::<f64, NU>::from_fn(|_, _| rng.random_range(-scale..scale));
            }
            q
        })
        .collect()
}

fn bench_warm(c: &mut Criterion) {
    let mut group = c.benchmark_group("qp");
    for n in [10, 20, 40, 80] {
        let qps = perturbed(&bluerov_qp(n, 2024), 8, 1e-3, 7);
        let settings = {
            let mut s = RiccatiSettings::default();
            s.warm_start = true;
            s
        };
        let mut ric = RiccatiSolver::<NX, NU>::new(n, settings);
        let mut sol = QpSolution::new(n);
        let mut cold = RiccatiSolver::<NX, NU>::new(n, RiccatiSettings::default());
        cold.solve(&qps[0], &mut sol).expect("valid QP");
        let (mut it_warm, mut it_cold) = (0, 0);
        for qp in qps.iter().cycle().skip(1).take(qps.len()) {
            let info = ric.solve(qp, &mut sol).expect("valid QP");
            assert_eq!(info.status, QpStatus::Solved, "warm N = {n}: {info:?}");
            it_warm += info.iterations;
            let mut s = QpSolution::new(n);
            it_cold += cold.solve(qp, &mut s).expect("valid QP").iterations;
        }
        eprintln!(
            "N = {n}: mean iterations over {} perturbed QPs: warm {:.1} cold {:.1}",
            qps.len(),
            it_warm as f64 / qps.len() as f64,
            it_cold as f64 / qps.len() as f64
        );
        let mut i = 0;
        group.bench_with_input(BenchmarkId::new("riccati_warm", n), &qps, |bch, qps| {
            bch.iter(|| {
                i = (i + 1) % qps.len();
                ric.solve(black_box(&qps[i]), &mut sol)
                    .map(|i| i.iterations)
            })
        });
    }
    group.finish();
}

/// A fixed number of cold solves at horizon `n`, for profilers.
fn profile(n: usize, solves: usize) {
    let qp = bluerov_qp(n, 2024);
    let mut ric = RiccatiSolver::<NX, NU>::new(n, RiccatiSettings::default());
    let mut sol = QpSolution::new(n);
    let mut iterations = 0;
    for _ in 0..solves {
        iterations += ric
            .solve(black_box(&qp), &mut sol)
            .expect("valid QP")
            .iterations;
    }
    eprintln!("N = {n}: {solves} solves, {iterations} iterations");
}

criterion_group!(benches, bench_qp, bench_warm);

fn main() {
    if let Ok(n) = std::env::var("OC_QP_PROFILE") {
        let n = n.parse().expect("OC_QP_PROFILE: a horizon");
        let solves = std::env::var("OC_QP_PROFILE_SOLVES")
            .map(|s| s.parse().expect("OC_QP_PROFILE_SOLVES: a count"))
            .unwrap_or(200);
        profile(n, solves);
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
