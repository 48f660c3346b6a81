//! The program of the edit-loop measurement (`benches/edit_loop.sh`): the BlueROV2 model in a
//! crate of a user's own (`model.rs`, a copy of `models/bluerov2.rs` that the script edits), its
//! solver in an RTI loop and in full SQP solves, timed.
//!
//! Prints one line: the median RTI step (feedback, shift, prepare) over five 10 s approaches to a
//! setpoint, and the median full SQP solve from a cold start. Not a crate of this workspace: the
//! script copies it into a temporary crate that depends on `oc` by path.

use bluerov2::{Model, Solver, NP, NX, NY, NYN};
use oc::integrator::rk4_step;
use oc::model::Dynamics;
use oc::nalgebra::{SMatrix, SVector};
use oc::sqp::SolverConfig;

include!("model.rs");

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dt = 0.05;
    let mut solver = Solver::new(SolverConfig::new(20, dt))?;
    // Weights of the paper's Table II: y = [x; u].
    let q = [
        300.0, 300.0, 150.0, 10.0, 10.0, 150.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0,
    ];
    let mut w = SVector::<f64, NY>::zeros();
    w.fixed_rows_mut::<12>(0).copy_from_slice(&q);
    w.fixed_rows_mut::<4>(12)
        .copy_from_slice(&[0.01, 0.01, 0.01, 0.005]);
    solver.set_weight_all(&SMatrix::from_diagonal(&w))?;
    solver.set_terminal_weight(&SMatrix::<f64, NYN, NYN>::from_diagonal(
        &SVector::from_column_slice(&q),
    ))?;
    // To (1, 1, 0.5) m, yaw 0.5 rad, from rest at the origin.
    let mut target = SVector::<f64, NY>::zeros();
    target[0] = 1.0;
    target[1] = 1.0;
    target[2] = 0.5;
    target[5] = 0.5;
    solver.set_reference_all(&target)?;
    solver.set_terminal_reference(&target.fixed_rows::<12>(0).into_owned())?;
    let p = SVector::<f64, NP>::from_column_slice(&Model::PARAM_DEFAULTS);

    let mut rti = Vec::new();
    for _ in 0..5 {
        let mut x = SVector::<f64, NX>::zeros();
        solver.cold_start();
        solver.prepare();
        for _ in 0..200 {
            let t = std::time::Instant::now();
            solver.feedback(&x)?;
            let u = *solver.first_control();
            solver.shift();
            solver.prepare();
            rti.push(t.elapsed().as_secs_f64());
            x = rk4_step::<Model, NX, 4, NP>(&x, &u, &p, dt, 10);
        }
    }
    let mut full = Vec::new();
    let mut iterations = 0;
    for _ in 0..50 {
        solver.cold_start();
        solver.set_x0(&SVector::<f64, NX>::zeros())?;
        let t = std::time::Instant::now();
        let stats = solver.solve();
        full.push(t.elapsed().as_secs_f64());
        iterations = stats.iterations;
    }
    println!(
        "RTI step median {:.4} ms; full SQP (cold, {iterations} iterations) median {:.3} ms",
        median(rti) * 1e3,
        median(full) * 1e3
    );
    Ok(())
}
