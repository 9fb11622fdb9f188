//! `mrvis eval`: an error-bounded form factor through a stored hierarchy,
//! for one pair (`--s1`, `--s2`) or for every pair of a file (`--pairs`).
//!
//! In the batch form the hierarchy is built or loaded once and the pairs are
//! answered one after the other, in file order, one line of output each, so
//! that each answer's `elapsed_us` times that query alone on the loaded file
//! (the decoding it triggers included). A bad line stops the run with an
//! error naming it, after the answers to the lines before it.

use std::path::{Path, PathBuf};

use clap::Args;
use mrvis::formfactor::{BoundForm, EvalParams, EvalResult, evaluate};
use mrvis::stored::{StoredHierarchy, build_stored};
use mrvis::{MrvisError, Segment};
use mrvis_storage::AnyFunction;

use super::common::{Eps, check_pair, load_stored, naming_storage, parse_bound, parse_segment};
use super::pairs::for_each_pair_in_file;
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
    #[arg(long, allow_hyphen_values = true, value_parser = parse_segment,
          required_unless_present = "pairs", conflicts_with = "pairs")]
    pub s1: Option<Segment>,
    /// The second segment, `x0,y0,x1,y1`.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_segment,
          required_unless_present = "pairs", conflicts_with = "pairs")]
    pub s2: Option<Segment>,
    /// A file of pairs, one `x0,y0,x1,y1 x0,y0,x1,y1` (S1 then S2) per line,
    /// blank lines and `#` comments allowed: answer each, in file order, one
    /// line of output per pair (instead of --s1 and --s2).
    #[arg(long)]
    pub pairs: Option<PathBuf>,
    /// The requested absolute error bound ε > 0 (a `%` suffix: percent of F0).
    #[arg(long, allow_hyphen_values = true)]
    pub eps: Eps,
    /// The bound form of the refinement test: `tight` (ours, default) or `paper`.
    #[arg(long, default_value = "tight", value_parser = parse_bound)]
    pub bound: BoundForm,
    /// Print one JSON object (per pair) instead of text.
    #[arg(long)]
    pub json: bool,
}

/// A segment as the four numbers `[x0, y0, x1, y1]` of the JSON output.
#[must_use]
pub fn segment_json(s: &Segment) -> [f64; 4] {
    [s.a.x, s.a.y, s.b.x, s.b.y]
}

/// The JSON object printed by `mrvis eval --json` for the pair `(s1, s2)`.
#[must_use]
pub fn result_json(
    r: &EvalResult,
    (s1, s2): (Segment, Segment),
    eps: f64,
    bound: BoundForm,
    backend: &str,
) -> serde_json::Value {
    serde_json::json!({
        "s1": segment_json(&s1),
        "s2": segment_json(&s2),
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
        "profile_exact_arcs": r.stats.profile_exact_arcs,
        "elapsed_us": r.stats.elapsed.as_micros() as u64,
    })
}

/// Builds the hierarchy of `--scene` in memory or loads `--vis` (a scene
/// file always holds an occluder: the loader refuses an empty one).
fn open_stored(args: &EvalArgs) -> Result<StoredHierarchy<AnyFunction>, MrvisError> {
    match (&args.scene, &args.vis) {
        (Some(scene), None) => {
            let scene = mrvis::scene::load_scene(scene)?;
            build_stored(&scene, &args.codec.store_params()?, None)
        }
        (None, Some(vis)) => load_stored(vis),
        _ => Err(MrvisError::BadParameter {
            name: "scene",
            reason: "give exactly one of --scene and --vis".into(),
        }),
    }
}

/// The answer for one pair at the requested ε (a relative ε resolved
/// against this pair's F0), and that ε.
fn answer(
    args: &EvalArgs,
    stored: &StoredHierarchy<AnyFunction>,
    s1: Segment,
    s2: Segment,
) -> Result<(EvalResult, f64), MrvisError> {
    // F0 for a relative ε (integrated; split pairs sum to the same).
    let f0 = mrvis::formfactor::exact_form_factor(s1, s2, &[])?.unoccluded;
    let eps = args.eps.resolve(f0)?;
    let r =
        evaluate(stored, s1, s2, &EvalParams::new(eps, args.bound)).map_err(|e| {
            match &args.vis {
                Some(vis) => naming_storage(vis, e),
                None => e,
            }
        })?;
    Ok((r, eps))
}

/// The full text report of one answer (the single-pair form).
fn print_text(r: &EvalResult, eps: f64, bound: BoundForm, backend: &str) {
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

/// One line of text per answer (the batch form).
fn print_line(line: usize, r: &EvalResult, eps: f64) {
    println!(
        "line {line}  F {:.12}  bound {:.3e}  ε {eps:.3e}  {}  clusters {}  {} µs",
        r.form_factor,
        r.bound,
        if r.certified {
            "certified"
        } else {
            "ESTIMATE, not certified"
        },
        r.stats.clusters_visited,
        r.stats.elapsed.as_micros()
    );
}

/// Answers every pair of `pairs` through `source`, in file order.
fn run_batch(
    args: &EvalArgs,
    stored: &StoredHierarchy<AnyFunction>,
    pairs: &Path,
) -> Result<(), MrvisError> {
    let backend = &stored.meta().backend;
    for_each_pair_in_file(pairs, |p| {
        let (r, eps) = answer(args, stored, p.s1, p.s2)?;
        if args.json {
            println!(
                "{}",
                result_json(&r, (p.s1, p.s2), eps, args.bound, backend)
            );
        } else {
            print_line(p.line, &r, eps);
        }
        Ok(())
    })
}

/// Runs `mrvis eval`.
///
/// # Errors
/// Parameter, scene, storage and geometry errors; in the batch form, the
/// first bad line of the pair file.
pub fn run(args: &EvalArgs) -> Result<(), MrvisError> {
    let single = match (args.s1, args.s2) {
        (Some(s1), Some(s2)) => {
            // A bad pair is refused before the (possibly long) build.
            check_pair(&s1, &s2)?;
            Some((s1, s2))
        }
        _ => None,
    };
    if let Some(pairs) = &args.pairs {
        // A missing pair file is refused before the (possibly long) build.
        std::fs::metadata(pairs).map_err(|source| MrvisError::Io {
            path: pairs.clone(),
            source,
        })?;
    }
    let stored = open_stored(args)?;
    match (single, &args.pairs) {
        (Some((s1, s2)), None) => {
            let (r, eps) = answer(args, &stored, s1, s2)?;
            let backend = &stored.meta().backend;
            if args.json {
                println!("{}", result_json(&r, (s1, s2), eps, args.bound, backend));
            } else {
                print_text(&r, eps, args.bound, backend);
            }
            Ok(())
        }
        (None, Some(pairs)) => run_batch(args, &stored, pairs),
        _ => Err(MrvisError::BadParameter {
            name: "pairs",
            reason: "give either --s1 and --s2, or --pairs".into(),
        }),
    }
}
