//! `oc`: the program that runs the paper's experiments and the benchmarks, and inspects models.
//!
//! Run `oc --help` for the commands; the conventions (frames, signs, units, cost scaling) are in
//! `docs/conventions.md`.

mod commands;

use clap::{Parser, Subcommand};

/// oc — optimal-control compiler and runtime for adaptive NMPC of the BlueROV2.
#[derive(Parser)]
#[command(version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Describe a model of `models/`: dimensions, names, bounds, parameter slots and one
    /// linearisation of its RK4 map (with the exact Jacobians).
    Model(commands::model::Args),
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::Model(args)) => commands::model::run(&args),
        // The richest job that exists so far: describe the BlueROV2.
        None => commands::model::run(&commands::model::Args::default()),
    };
    if let Err(e) = result {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}
