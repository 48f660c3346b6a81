//! What a fresh process pays before its solver runs at speed: the construction of the BlueROV2
//! solver, its first full SQP, and the median of the next ones (every solve from the same cold
//! start, so each does the same work). Run with
//! `cargo run --release --example first_solve [N]` (horizon N, default 20).

use std::time::{Duration, Instant};

use generated::bluerov2::{Solver, NY, NYN};
use nalgebra::{SMatrix, SVector};
use oc_runtime::sqp::SolverConfig;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n = match std::env::args().nth(1) {
        Some(a) => a.parse()?,
        None => 20,
    };
    let t = Instant::now();
    let mut solver = Solver::new(SolverConfig::new(n, 0.05))?;
    let construction = t.elapsed();
    let mut w = SVector::<f64, NY>::from_element(10.0);
    w.fixed_rows_mut::<4>(12)
        .copy_from_slice(&[0.01, 0.01, 0.01, 0.005]);
    solver.set_weight_all(&SMatrix::from_diagonal(&w))?;
    solver.set_terminal_weight(&SMatrix::<f64, NYN, NYN>::identity())?;
    let mut target = SVector::<f64, NY>::zeros();
    target[0] = 1.0;
    target[1] = 1.0;
    solver.set_reference_all(&target)?;
    let mut times: Vec<Duration> = (0..21)
        .map(|_| {
            solver.cold_start();
            let t = Instant::now();
            solver.solve();
            t.elapsed()
        })
        .collect();
    let first = times.remove(0);
    times.sort();
    println!(
        "N = {n}: construction {construction:.2?}, first solve {first:.2?}, \
         later solves {:.2?} (median of 20, {} iterations each)",
        times[times.len() / 2],
        solver.stats().iterations
    );
    Ok(())
}
