//! The BlueROV2 solver embedded in a user's own control loop (SQP-RTI, as with acados):
//! `prepare()` while waiting for the measurement, `feedback(x)` when it arrives, apply the first
//! control, `shift()` for the next period. Run with `cargo run --release --example embedded_rti`.

use generated::bluerov2::{Model, Solver, NP, NX, NY, NYN};
use nalgebra::{SMatrix, SVector};
use oc_runtime::integrator::rk4_step;
use oc_runtime::model::Dynamics;
use oc_runtime::sqp::SolverConfig;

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
    // Go to (1, 1, 0.5) m, yaw 0.5 rad.
    let mut target = SVector::<f64, NY>::zeros();
    target[0] = 1.0;
    target[1] = 1.0;
    target[2] = 0.5;
    target[5] = 0.5;
    solver.set_reference_all(&target)?;
    solver.set_terminal_reference(&target.fixed_rows::<12>(0).into_owned())?;

    // The "vehicle": the model itself, integrated finely.
    let p = SVector::<f64, NP>::from_column_slice(&Model::PARAM_DEFAULTS);
    let mut x = SVector::<f64, NX>::zeros();
    solver.prepare();
    for step in 0..100 {
        let stats = solver.feedback(&x)?; // measurement in, control out
        let u = *solver.first_control();
        x = rk4_step::<Model, NX, 4, NP>(&x, &u, &p, dt, 10);
        solver.shift();
        solver.prepare(); // linearise for the next period while the vehicle moves
        if step % 20 == 0 {
            println!(
                "t = {:4.2} s  pos = ({:+.3}, {:+.3}, {:+.3})  u = {:?}  {:.3} ms",
                step as f64 * dt,
                x[0],
                x[1],
                x[2],
                u.as_slice()
                    .iter()
                    .map(|v| (v * 10.0).round() / 10.0)
                    .collect::<Vec<_>>(),
                stats.time_total * 1e3
            );
        }
    }
    println!("final pose: {:?}", &x.as_slice()[..6]);
    Ok(())
}
