//! `oc`: the program that runs the paper's experiments and the benchmarks, and inspects models.
//!
//! Run `oc --help` for the commands; the conventions (frames, signs, units, cost scaling) are in
//! `docs/conventions.md`.

// `!(a <= b)` rejects NaN together with out-of-range values (as in oc-runtime).
#![allow(clippy::neg_cmp_op_on_partial_ord)]

/// `println!` that ends the program with exit status 2 and a message when standard output
/// cannot be written (a full disk, a closed descriptor) instead of panicking.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        if let Err(e) = writeln!(std::io::stdout(), $($arg)*) {
            eprintln!("error: cannot write to standard output: {e}");
            std::process::exit(2);
        }
    }};
}

/// `print!` with the error handling of [`outln!`].
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        if let Err(e) = write!(std::io::stdout(), $($arg)*) {
            eprintln!("error: cannot write to standard output: {e}");
            std::process::exit(2);
        }
    }};
}

mod commands;
mod experiments;
mod files;
mod problem;

use clap::{Parser, Subcommand};

/// oc — optimal-control compiler and runtime for adaptive NMPC of the BlueROV2.
#[derive(Parser)]
// `name`: the binary, not the package (`oc-cli`).
#[command(name = "oc", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Run the paper's experiments on the simulated BlueROV2: `oc sim lemniscate` (controller
    /// comparison, the default of `oc` without arguments) and `oc sim training`
    /// (identification with RLS-FF and RLS-VFF). Writes CSV logs, `summary.json` and SVG
    /// figures; `--json` prints the summary.
    Sim(commands::sim::Args),
    /// Describe a model of `models/`: dimensions, names, bounds, parameter slots and one
    /// linearisation of its RK4 map (with the exact Jacobians).
    Model(commands::model::Args),
    /// Solve an open-loop OCP given as JSON (the format of docs/problem-format.md, e.g.
    /// `tests/data/bluerov2_open_loop_N20.json`) with the full SQP; prints the solution
    /// (`status`, `iterations`, `cost`, `U`, `X`, times) as JSON. Exit status 0 when the solve
    /// converged, 3 when it ended otherwise (the JSON says how), 2 for bad input.
    Solve(commands::solve::Args),
    /// Closed-loop timing of the BlueROV2 solver (RTI step, feedback, full SQP; both QP back
    /// ends; N = 20 and 60 by default), repeatable by other tools; `--json` for machine output.
    Bench(commands::bench::Args),
}

#[global_allocator]
static ALLOCATOR: commands::bench::CountingAllocator = commands::bench::CountingAllocator;

fn main() {
    // Rust ignores SIGPIPE, so printing into a closed pipe (`oc model bluerov2 | head`) would
    // panic; the default action ends the program quietly, as other command-line tools do.
    #[cfg(unix)]
    // SAFETY: called once at start-up, before any other thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::Model(args)) => commands::model::run(&args).map_err(|e| e.to_string()),
        Some(Command::Bench(args)) => match &args.command {
            Some(commands::bench::BenchCommand::Robustness(r)) => {
                commands::robustness::run(r).map_err(|e| e.to_string())
            }
            None => commands::bench::run(&args).map_err(|e| e.to_string()),
        },
        Some(Command::Solve(args)) => match commands::solve::run(&args) {
            Ok(true) => Ok(()),
            // Solved, not converged: the output says why.
            Ok(false) => std::process::exit(3),
            Err(e) => Err(e.to_string()),
        },
        Some(Command::Sim(args)) => commands::sim::run(&args),
        // The main job: the lemniscate experiment with every controller.
        None => commands::sim::run(&commands::sim::default_args()),
    };
    if let Err(e) = result {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}
