//! Command-line interface: one file per command.

mod choose;
mod common;
mod compare;
mod demo;
mod eval;
mod inspect;
mod pairs;
mod precompute;
mod sweep;
mod validate;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

pub mod exact;
pub mod generate;

/// Error-bounded visibility through cluster hierarchies.
#[derive(Parser, Debug)]
#[command(name = "mrvis", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// The main job on an embedded scene: every backend, the comparison table, charts (a)-(d) in ./mrvis-out/.
    Demo(demo::DemoArgs),
    /// The exact reference form factor between two segments through a scene.
    Exact(exact::ExactArgs),
    /// Generate a scene (canopy, periodic grille, paper setup).
    Generate(generate::GenerateArgs),
    /// Build a scene's hierarchy, precompute and encode its directional functions, write a .mrvis file.
    Precompute(precompute::PrecomputeArgs),
    /// An error-bounded form factor between two segments through a stored hierarchy.
    Eval(eval::EvalArgs),
    /// Show what a .mrvis file holds: header, backend, counts, bytes per function kind, depth, compression.
    Inspect(inspect::InspectArgs),
    /// Check a .mrvis file against its scene: every stored function vs exact enclosures, random configurations vs the exact reference.
    Validate(validate::ValidateArgs),
    /// Measure every backend and parameter ladder on a scene: table and charts (memory, time, bound inflation).
    Compare(compare::CompareArgs),
    /// Recommend a backend and parameters under limits on bytes, time or bound inflation.
    Choose(choose::ChooseArgs),
    /// The ε sweep (paper §8.2) for one pair: CSV and SVG of error, bound, time and clusters against ε.
    Sweep(sweep::SweepArgs),
}

/// Parses the command line, runs the command, and maps errors to exit codes:
/// 0 success, 1 failure of the command (message on stderr), 2 bad usage (clap).
pub fn run() -> ExitCode {
    let cli = Cli::parse();
    let result: Result<(), mrvis::MrvisError> = match cli.command {
        Command::Demo(a) => demo::run(&a),
        Command::Exact(a) => exact::run(&a),
        Command::Generate(a) => generate::run(&a),
        Command::Precompute(a) => precompute::run(&a),
        Command::Eval(a) => eval::run(&a),
        Command::Inspect(a) => inspect::run(&a),
        Command::Validate(a) => validate::run(&a),
        Command::Compare(a) => compare::run(&a),
        Command::Choose(a) => choose::run(&a),
        Command::Sweep(a) => sweep::run(&a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("mrvis: error: {e}");
            ExitCode::FAILURE
        }
    }
}
