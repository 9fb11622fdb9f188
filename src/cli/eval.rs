//! `mrvis eval`: an error-bounded form factor through a stored hierarchy.

use std::path::PathBuf;

use clap::Args;
use mrvis::formfactor::{BoundForm, EvalParams, EvalResult, evaluate};
use mrvis::stored::{StoredHierarchy, build_stored};
use mrvis::{MrvisError, Segment};
use mrvis_storage::AnyFunction;

use super::common::{Eps, check_pair, load_stored, naming_storage, parse_bound, parse_segment};
use super::precompute::CodecArgs;

/// The ids of the options in [`CodecArgs`] (building a hierarchy from
/// `--scene`): meaningless with `--vis`, so refused with it.
const CODEC_OPTIONS: [&str; 11] = [
    "codec",
    "slack",
    "upper_relative",
    "cells",
    "leaf_size",
    "r1_levels",
    "refine_top",
    "refine_factor",
    "profile_top",
    "profile_bins",
    "profile_factor",
];

/// Arguments of `mrvis eval`.
#[derive(Args, Debug)]
pub struct EvalArgs {
    /// A scene file: build and encode its hierarchy in memory first (see the
    /// codec options). Exactly one of --scene and --vis.
    #[arg(long, conflicts_with = "vis", required_unless_present = "vis")]
    pub scene: Option<PathBuf>,
    /// A stored hierarchy written by `mrvis precompute` (its own codec and
    /// parameters are used: the codec options are refused with it).
    #[arg(long, conflicts_with_all = CODEC_OPTIONS)]
    pub vis: Option<PathBuf>,
    #[command(flatten)]
    pub codec: CodecArgs,
    /// The first segment, `x0,y0,x1,y1` (the form factor is normalised by its length).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_segment)]
    pub s1: Segment,
    /// The second segment, `x0,y0,x1,y1`.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_segment)]
    pub s2: Segment,
    /// The requested absolute error bound ε > 0 (a `%` suffix: percent of F0).
    #[arg(long, allow_hyphen_values = true)]
    pub eps: Eps,
    /// The bound form of the refinement test: `tight` (ours, default) or `paper`.
    #[arg(long, default_value = "tight", value_parser = parse_bound)]
    pub bound: BoundForm,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// The JSON object printed by `mrvis eval --json`.
#[must_use]
pub fn result_json(r: &EvalResult, eps: f64, bound: BoundForm, backend: &str) -> serde_json::Value {
    serde_json::json!({
        "form_factor": r.form_factor,
        "bound": r.bound,
        "unoccluded": r.unoccluded,
        "certified": r.certified,
        "eps": eps,
        "eps_met": r.bound <= eps,
        "bound_form": bound.to_string(),
        "backend": backend,
        "clusters_visited": r.stats.clusters_visited,
        "recombinations": r.stats.recombinations,
        "h_calls": r.stats.h_calls,
        "h_exact": r.stats.h_exact,
        "exact_leaves": r.stats.exact_leaves,
        "accepted": r.stats.accepted,
        "paper_partial_coverage": r.stats.paper_partial_coverage,
        "profile_bounds": r.stats.profile_bounds,
        "elapsed_us": r.stats.elapsed.as_micros() as u64,
    })
}

/// The answer for a scene without occluders: `F = F0` (integrated), bound 0.
fn print_unoccluded(
    args: &EvalArgs,
    s1: Segment,
    s2: Segment,
    bound: BoundForm,
) -> Result<(), MrvisError> {
    let start = std::time::Instant::now();
    let f0 = mrvis::formfactor::exact_form_factor(s1, s2, &[])?.unoccluded;
    let eps = args.eps.resolve(f0)?;
    let r = EvalResult {
        form_factor: f0,
        bound: 0.0,
        unoccluded: f0,
        certified: true,
        stats: mrvis::formfactor::EvalStats {
            elapsed: start.elapsed(),
            ..Default::default()
        },
    };
    if args.json {
        println!("{}", result_json(&r, eps, bound, "none"));
    } else {
        println!("form factor   {f0:.12}  (no occluders: F = F0 exactly, bound 0)");
    }
    Ok(())
}

/// Runs `mrvis eval`.
///
/// # Errors
/// Parameter, scene, storage and geometry errors.
pub fn run(args: &EvalArgs) -> Result<(), MrvisError> {
    let (s1, s2, bound) = (args.s1, args.s2, args.bound);
    check_pair(&s1, &s2)?;
    let stored: StoredHierarchy<AnyFunction> = match (&args.scene, &args.vis) {
        (Some(scene), None) => {
            let scene = mrvis::scene::load_scene(scene)?;
            if scene.occluders.is_empty() {
                // No hierarchy to build: the form factor is F0, exactly.
                return print_unoccluded(args, s1, s2, bound);
            }
            build_stored(&scene, &args.codec.store_params()?, None)?
        }
        (None, Some(vis)) => load_stored(vis)?,
        _ => {
            return Err(MrvisError::BadParameter {
                name: "scene",
                reason: "give exactly one of --scene and --vis".into(),
            });
        }
    };
    // F0 for a relative ε (integrated; split pairs sum to the same).
    let f0 = mrvis::formfactor::exact_form_factor(s1, s2, &[])?.unoccluded;
    let eps = args.eps.resolve(f0)?;
    let r =
        evaluate(&stored, s1, s2, &EvalParams::new(eps, bound)).map_err(|e| match &args.vis {
            Some(vis) => naming_storage(vis, e),
            None => e,
        })?;
    let backend = stored.meta().backend.clone();
    if args.json {
        println!("{}", result_json(&r, eps, bound, &backend));
    } else {
        println!("form factor   {:.12}", r.form_factor);
        println!(
            "bound         {:.3e}  (ε = {eps:.3e}, {} form, {})",
            r.bound,
            bound,
            if r.certified {
                "certified"
            } else {
                "ESTIMATE, not certified"
            }
        );
        if r.bound > eps {
            println!(
                "note          the bound exceeds the requested ε: ε is below the \
                 floating-point rounding allowance of this query"
            );
        }
        println!("unoccluded F0 {:.12}", r.unoccluded);
        println!(
            "clusters {}  accepted {}  profile forms {}  recombinations {}  H calls {} ({} exact)  exact leaves {}  backend {}  {} µs",
            r.stats.clusters_visited,
            r.stats.accepted,
            r.stats.profile_bounds,
            r.stats.recombinations,
            r.stats.h_calls,
            r.stats.h_exact,
            r.stats.exact_leaves,
            backend,
            r.stats.elapsed.as_micros()
        );
    }
    Ok(())
}
