//! Command-line interface: one file per command.

mod eval;
mod precompute;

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
    /// Run the main job on an embedded default scene.
    Demo,
    /// The exact reference form factor between two segments through a scene.
    Exact(exact::ExactArgs),
    /// Generate a scene (canopy, periodic grille, paper setup).
    Generate(generate::GenerateArgs),
    /// Build a scene's hierarchy, precompute and encode its directional functions, write a .mrvis file.
    Precompute(precompute::PrecomputeArgs),
    /// An error-bounded form factor between two segments through a stored hierarchy.
    Eval(eval::EvalArgs),
}

/// Parses the command line, runs the command, and maps errors to exit codes:
/// 0 success, 1 failure of the command (message on stderr), 2 bad usage (clap).
pub fn run() -> ExitCode {
    let cli = Cli::parse();
    let result: Result<(), mrvis::MrvisError> = match cli.command {
        Command::Demo => Ok(()),
        Command::Exact(a) => exact::run(&a),
        Command::Generate(a) => generate::run(&a),
        Command::Precompute(a) => precompute::run(&a),
        Command::Eval(a) => eval::run(&a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("mrvis: error: {e}");
            ExitCode::FAILURE
        }
    }
}
