//! `mrvis sweep`: the paper's §8.2 experiment on the user's scene — evaluate
//! one pair for a ladder of ε from near 0 up to F0 (where nothing is refined)
//! with both bound forms, against the exact reference; write CSV and SVG.

use std::path::PathBuf;

use clap::Args;
use mrvis::formfactor::exact_form_factor;
use mrvis::formfactor::{BoundForm, EvalParams, evaluate};
use mrvis::report::sweep::{SweepRow, sweep_chart, sweep_table};
use mrvis::stored::{StoredHierarchy, build_stored};
use mrvis::{MrvisError, Segment};
use mrvis_storage::AnyFunction;
use serde::de::DeserializeOwned;

use super::common::{check_pair, ensure_dir, output_path, parse_segment};
use super::compare::{display_name, progress};
use super::precompute::CodecArgs;

/// Arguments of `mrvis sweep`.
#[derive(Args, Debug)]
pub struct SweepArgs {
    /// The scene file (one occluder `x0 y0 x1 y1` per line).
    #[arg(long)]
    pub scene: PathBuf,
    /// The first segment, `x0,y0,x1,y1` (the form factor is normalised by its length).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_segment)]
    pub s1: Segment,
    /// The second segment, `x0,y0,x1,y1`.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_segment)]
    pub s2: Segment,
    #[command(flatten)]
    pub codec: CodecArgs,
    /// Bound form(s) of the refinement test: tight, paper or both.
    #[arg(long, default_value = "both", value_parser = ["tight", "paper", "both"])]
    pub bound: String,
    /// Number of ε values, log-spaced from --eps-min to --eps-max (percent of F0).
    #[arg(long, default_value_t = 13)]
    pub points: usize,
    /// Smallest ε, in percent of F0.
    #[arg(long, default_value_t = 0.01)]
    pub eps_min: f64,
    /// Largest ε, in percent of F0 (100 = F0: nothing needs refining).
    #[arg(long, default_value_t = 100.0)]
    pub eps_max: f64,
    /// Folder for sweep.csv and sweep.svg (created if missing; written atomically).
    #[arg(long)]
    pub out: PathBuf,
}

/// The ε ladder: `points` values log-spaced over `[min, max]` (percent of F0).
///
/// # Errors
/// [`MrvisError::BadParameter`] for a bad range or count.
pub fn eps_ladder(min: f64, max: f64, points: usize, f0: f64) -> Result<Vec<f64>, MrvisError> {
    if !(min.is_finite() && max.is_finite() && min > 0.0 && max >= min) {
        return Err(MrvisError::BadParameter {
            name: "eps-min/eps-max",
            reason: format!("need 0 < eps-min ≤ eps-max, found {min} and {max}"),
        });
    }
    if !(1..=200).contains(&points) {
        return Err(MrvisError::BadParameter {
            name: "points",
            reason: format!("must be in 1..=200, found {points}"),
        });
    }
    let (a, b) = (min.ln(), max.ln());
    Ok((0..points)
        .map(|i| {
            let t = if points == 1 {
                1.0
            } else {
                i as f64 / (points - 1) as f64
            };
            (a + t * (b - a)).exp() / 100.0 * f0
        })
        .collect())
}

/// Evaluations per (ε, form); the median time is reported.
pub const REPEATS: usize = 5;

/// Evaluates `s1`–`s2` through `stored` for every ε and bound form
/// ([`REPEATS`] times each; the results are identical, the median time is
/// kept).
///
/// # Errors
/// Evaluator errors.
pub fn sweep_rows<F>(
    stored: &StoredHierarchy<F>,
    s1: Segment,
    s2: Segment,
    exact: f64,
    eps: &[f64],
    forms: &[BoundForm],
) -> Result<Vec<SweepRow>, MrvisError>
where
    F: mrvis_storage::DirectionalFunction<Domain = mrvis_storage::Circle> + DeserializeOwned,
{
    let mut rows = Vec::new();
    for &form in forms {
        for &e in eps {
            let params = EvalParams::new(e, form);
            let r = evaluate(stored, s1, s2, &params)?;
            let mut times = vec![r.stats.elapsed.as_secs_f64() * 1e6];
            for _ in 1..REPEATS {
                times.push(
                    evaluate(stored, s1, s2, &params)?
                        .stats
                        .elapsed
                        .as_secs_f64()
                        * 1e6,
                );
            }
            times.sort_by(f64::total_cmp);
            rows.push(SweepRow {
                bound_form: form.to_string(),
                eps: e,
                form_factor: r.form_factor,
                bound: r.bound,
                exact,
                unoccluded: r.unoccluded,
                elapsed_us: times[times.len() / 2],
                clusters: r.stats.clusters_visited,
                certified: r.certified,
            });
        }
    }
    Ok(rows)
}

/// The forms named by `--bound`.
pub fn forms(bound: &str) -> Vec<BoundForm> {
    match bound {
        "tight" => vec![BoundForm::Tight],
        "paper" => vec![BoundForm::Paper],
        _ => vec![BoundForm::Tight, BoundForm::Paper],
    }
}

/// Runs `mrvis sweep`.
///
/// # Errors
/// Scene, parameter, codec, evaluator, storage and I/O errors.
pub fn run(args: &SweepArgs) -> Result<(), MrvisError> {
    let (s1, s2) = (args.s1, args.s2);
    check_pair(&s1, &s2)?;
    // Before any work: no output may replace the scene.
    for name in ["sweep.csv", "sweep.svg"] {
        output_path(&args.out, name, &[&args.scene])?;
    }
    let params = args.codec.store_params()?;
    let scene = mrvis::scene::load_scene(&args.scene)?;
    let truth = exact_form_factor(s1, s2, &scene.occluders)?;
    let eps = eps_ladder(args.eps_min, args.eps_max, args.points, truth.unoccluded)?;
    progress(&format!(
        "exact F = {:.12}, F0 = {:.12}; building the stored hierarchy ({})",
        truth.form_factor,
        truth.unoccluded,
        args.codec.codec_name()
    ));
    let stored: StoredHierarchy<AnyFunction> = build_stored(&scene, &params, None)?;
    let rows = sweep_rows(
        &stored,
        s1,
        s2,
        truth.form_factor,
        &eps,
        &forms(&args.bound),
    )?;
    let table = sweep_table(&rows);
    print!("{}", table.render());
    let broken = rows.iter().filter(|r| !r.holds()).count();
    ensure_dir(&args.out)?;
    let csv = output_path(&args.out, "sweep.csv", &[&args.scene])?;
    table.write_csv(&csv)?;
    let svg = output_path(&args.out, "sweep.svg", &[&args.scene])?;
    let title = format!(
        "ε sweep ({}, {}): error, time and clusters against ε",
        display_name(&args.scene),
        args.codec.codec_name()
    );
    sweep_chart(&rows, &title).write_svg(&svg)?;
    progress(&format!("wrote {} and {}", csv.display(), svg.display()));
    if broken > 0 {
        return Err(MrvisError::Validation(format!(
            "{broken} of {} evaluations broke |F̃ − F| ≤ bound ≤ ε (see the `holds` column)",
            rows.len()
        )));
    }
    Ok(())
}
