//! `mrvis choose`: recommend a backend and parameters for a scene under
//! limits on memory, access time or bound inflation, and say why.

use clap::{ArgGroup, Args, ValueEnum};
use mrvis::MrvisError;
use mrvis::report::choose::{Constraint, Quantity, choose};
use mrvis::report::comparison::comparison_table;

use super::compare::LadderArgs;

/// What to minimise among the configurations that meet the limits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Objective {
    /// Serialised bytes per cluster.
    Bytes,
    /// Nanoseconds per lookup.
    Ns,
    /// Median bound inflation.
    Inflation,
}

/// Arguments of `mrvis choose`.
#[derive(Args, Debug)]
#[command(group(
    ArgGroup::new("limits")
        .required(true)
        .multiple(true)
        .args(["max_bytes", "max_ns", "max_inflation"])
))]
pub struct ChooseArgs {
    #[command(flatten)]
    pub ladder: LadderArgs,
    /// Largest acceptable serialised bytes per cluster.
    #[arg(long)]
    pub max_bytes: Option<f64>,
    /// Largest acceptable median nanoseconds per lookup.
    #[arg(long)]
    pub max_ns: Option<f64>,
    /// Largest acceptable median bound inflation (stored ÷ exact, ≥ 1).
    #[arg(long)]
    pub max_inflation: Option<f64>,
    /// What to minimise (default: bound inflation unless limited, then bytes, then time).
    #[arg(long, value_enum)]
    pub minimize: Option<Objective>,
    /// Also print the table of every configuration measured.
    #[arg(long)]
    pub table: bool,
}

/// Runs `mrvis choose`.
///
/// # Errors
/// Scene, parameter, codec, evaluator and storage errors; a bad or
/// unsatisfiable limit (the message names the closest configuration).
pub fn run(args: &ChooseArgs) -> Result<(), MrvisError> {
    let mut limits = Vec::new();
    for (q, v) in [
        (Quantity::Bytes, args.max_bytes),
        (Quantity::Ns, args.max_ns),
        (Quantity::Inflation, args.max_inflation),
    ] {
        if let Some(max) = v {
            limits.push(Constraint { quantity: q, max });
        }
    }
    // Check the limits before measuring (choose checks them again).
    choose(&[], &limits, None)
        .map(|_| ())
        .or_else(|e| match e {
            MrvisError::BadParameter { ref reason, .. }
                if reason.starts_with("no configuration") =>
            {
                Ok(())
            }
            other => Err(other),
        })?;
    let (_, rows) = args.ladder.measure()?;
    if args.table {
        print!("{}", comparison_table(&rows).render());
        println!();
    }
    let objective = args.minimize.map(|o| match o {
        Objective::Bytes => Quantity::Bytes,
        Objective::Ns => Quantity::Ns,
        Objective::Inflation => Quantity::Inflation,
    });
    let choice = choose(&rows, &limits, objective)?;
    print!("{}", choice.explain());
    Ok(())
}
