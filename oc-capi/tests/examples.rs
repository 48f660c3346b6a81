//! The C and C++ examples, built with the system compilers against the static and the shared
//! library and run: their closed loop on the figure-eight tracks exactly as the same loop
//! written against the Rust API does (the plant, the references and the solver are the same
//! computations, so the trajectories agree to the QPs' tolerance, see [`AGREE`]).

mod common;

use common::{compile, examples_dir, run, scratch, Link};
use generated::bluerov2::{Model, Solver, NP, NX, NY, NYN};
use nalgebra::{SMatrix, SVector};
use oc_runtime::integrator::rk4_step;
use oc_runtime::model::Dynamics;
use oc_runtime::sim::{ned_to_body, rotation};
use oc_runtime::sqp::SolverConfig;

const STEPS: usize = 200;
const DT: f64 = 0.05;
/// How closely the examples' trajectories must follow the Rust loop's. They run other builds of
/// the same library (the static and the shared library, the test binary), whose results can
/// differ in the last bits, and every QP is solved to a tolerance of 1e-8, so decisions at that
/// tolerance (an active-set solution accepted or not) can go differently. Measured with
/// `GUESS_ROUNDS` = 12: the C++ node's first control 8.1e-9 from the Rust loop's, later steps
/// less; with 3 rounds both examples were within 1e-9.
const AGREE: f64 = 1e-7;

/// One line of a trace: t, position, control.
type Row = [f64; 8];

fn parse(out: &str) -> Vec<Row> {
    out.lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().expect("a number")).collect();
            v.try_into().expect("8 columns")
        })
        .collect()
}

/// The examples' loop against the Rust API (as `oc bench` runs it).
fn rust_loop(n: usize, steps: usize) -> Vec<Row> {
    let mut s = Solver::new(SolverConfig::new(n, DT)).expect("solver");
    let q = [
        300.0, 300.0, 150.0, 10.0, 10.0, 150.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0,
    ];
    let r = [0.01, 0.01, 0.01, 0.005];
    let w = SVector::<f64, NY>::from_fn(|i, _| if i < NX { q[i] } else { r[i - NX] });
    s.set_weight_all(&SMatrix::from_diagonal(&w)).expect("W");
    s.set_terminal_weight(&SMatrix::<f64, NYN, NYN>::from_diagonal(
        &SVector::from_column_slice(&q),
    ))
    .expect("W_N");
    let omega = 2.0 * std::f64::consts::PI / 40.0;
    let reference = |t: f64| {
        let (sn, c) = ((omega * t).sin(), (omega * t).cos());
        let mut y = SVector::<f64, NY>::zeros();
        y[0] = 2.0 * sn;
        y[1] = 2.0 * sn * c;
        y[2] = 1.0;
        y[6] = 2.0 * omega * c;
        y[7] = 2.0 * omega * (c * c - sn * sn);
        y
    };
    let set_refs = |s: &mut Solver, t0: f64| {
        for k in 0..n {
            s.set_reference(k, &reference(t0 + k as f64 * DT))
                .expect("y_ref");
        }
        s.set_terminal_reference(&reference(t0 + n as f64 * DT).fixed_rows::<NYN>(0).into())
            .expect("y_ref_N");
    };
    let mut x = SVector::<f64, NX>::zeros();
    set_refs(&mut s, 0.0);
    s.set_x0(&x).expect("x0");
    s.cold_start();
    s.prepare();
    let mut rows = Vec::new();
    for step in 0..steps {
        let t = step as f64 * DT;
        let stats = s.feedback(&x).expect("feedback");
        assert!(stats.status.is_usable());
        let u = *s.first_control();
        s.shift();
        set_refs(&mut s, t + DT);
        s.prepare();
        let mut p = SVector::<f64, NP>::from_column_slice(&Model::PARAM_DEFAULTS);
        let body = ned_to_body(&rotation(x[3], x[4], x[5]), &[10.0, 10.0, 10.0]);
        p[3] = body[0];
        p[7] = body[1];
        p[11] = body[2];
        x = rk4_step::<Model, NX, 4, NP>(&x, &u, &p, DT, 4);
        rows.push([t + DT, x[0], x[1], x[2], u[0], u[1], u[2], u[3]]);
    }
    rows
}

fn max_difference(a: &[Row], b: &[Row]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| x.iter().zip(y).map(|(p, q)| (p - q).abs()))
        .fold(0.0, f64::max)
}

#[test]
fn the_c_example_tracks_as_the_rust_loop_does() {
    let dir = scratch("c-example");
    let exe = dir.join("rti_figure_eight");
    compile(
        "cc",
        &["-std=c99", "-pedantic"],
        &examples_dir().join("c/rti_figure_eight.c"),
        &exe,
        Some(Link::Static),
    );
    let out = run(&exe, &[&STEPS.to_string(), "20", "--trace"]);
    let c = parse(&out);
    let rust = rust_loop(20, STEPS);
    let diff = max_difference(&c, &rust);
    assert!(diff <= AGREE, "C and Rust loops differ by {diff:e}");
    // It tracks: within 0.2 m of the figure-eight at the end (10 N it does not know).
    let last = c.last().expect("rows");
    let omega = 2.0 * std::f64::consts::PI / 40.0;
    let t = last[0];
    let e = ((last[1] - 2.0 * (omega * t).sin()).powi(2)
        + (last[2] - 2.0 * (omega * t).sin() * (omega * t).cos()).powi(2)
        + (last[3] - 1.0).powi(2))
    .sqrt();
    assert!(e < 0.2, "tracking error {e} m at t = {t}");
    assert!(out.lines().any(|l| l.starts_with("# N = 20")), "{out}");
}

#[test]
fn the_cpp_node_tracks_as_the_rust_loop_does() {
    let dir = scratch("cpp-example");
    let exe = dir.join("mpc_node");
    compile(
        "c++",
        &["-std=c++17"],
        &examples_dir().join("cpp/mpc_node.cpp"),
        &exe,
        Some(Link::Shared),
    );
    let cpp = parse(&run(&exe, &[&STEPS.to_string(), "--trace"]));
    let diff = max_difference(&cpp, &rust_loop(20, STEPS));
    assert!(diff <= AGREE, "C++ and Rust loops differ by {diff:e}");
}
