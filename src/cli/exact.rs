//! `mrvis exact`: the exact reference form factor for a scene and two
//! segments, or for every pair of a file (`--pairs`, one line of output per
//! pair, in file order; `elapsed_us` times the reference alone, the scene
//! already loaded).

use clap::Args;
use std::path::PathBuf;
use std::time::Instant;

use mrvis::formfactor::{ExactFormFactor, exact_form_factor};
use mrvis::{MrvisError, Segment};

use super::common::{check_pair, parse_segment};
use super::eval::segment_json;
use super::pairs::for_each_pair_in_file;

/// Arguments of `mrvis exact`.
#[derive(Args, Debug)]
pub struct ExactArgs {
    /// Scene file (one occluder `x0 y0 x1 y1` per line); without it, no occluders.
    #[arg(long)]
    scene: Option<PathBuf>,
    /// The segment S1 (the form factor is normalised by its length), `x0,y0,x1,y1`.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_segment,
          required_unless_present = "pairs", conflicts_with = "pairs")]
    s1: Option<Segment>,
    /// The segment S2, `x0,y0,x1,y1`.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_segment,
          required_unless_present = "pairs", conflicts_with = "pairs")]
    s2: Option<Segment>,
    /// A file of pairs, one `x0,y0,x1,y1 x0,y0,x1,y1` (S1 then S2) per line,
    /// blank lines and `#` comments allowed: answer each, in file order, one
    /// line of output per pair (instead of --s1 and --s2).
    #[arg(long)]
    pairs: Option<PathBuf>,
    /// Print one JSON object (per pair) instead of text.
    #[arg(long)]
    json: bool,
}

/// The exact answer for one pair and the time it took.
struct Answer {
    s1: Segment,
    s2: Segment,
    result: ExactFormFactor,
    elapsed_us: u64,
}

fn answer(s1: Segment, s2: Segment, occluders: &[Segment]) -> Result<Answer, MrvisError> {
    let start = Instant::now();
    let result = exact_form_factor(s1, s2, occluders)?;
    Ok(Answer {
        s1,
        s2,
        result,
        elapsed_us: start.elapsed().as_micros() as u64,
    })
}

fn answer_json(a: &Answer, occluders: usize, scene_name: &str) -> serde_json::Value {
    let r = &a.result;
    serde_json::json!({
        "form_factor": r.form_factor,
        "unoccluded": r.unoccluded,
        "unoccluded_crossed_strings": r.unoccluded_crossed_strings,
        "occluders": occluders,
        "occluders_in_beam": r.occluders_in_beam,
        "events": r.events,
        "pieces": r.pieces,
        "scene": scene_name,
        "s1": segment_json(&a.s1),
        "s2": segment_json(&a.s2),
        "elapsed_us": a.elapsed_us,
    })
}

/// Runs the command.
///
/// # Errors
/// Scene and geometry errors; in the batch form, the first bad line of the
/// pair file.
pub fn run(args: &ExactArgs) -> Result<(), MrvisError> {
    if let (Some(s1), Some(s2)) = (&args.s1, &args.s2) {
        check_pair(s1, s2)?;
    }
    let (occluders, scene_name) = match &args.scene {
        Some(p) => (
            mrvis::scene::load_scene(p)?.occluders,
            p.display().to_string(),
        ),
        None => (Vec::new(), String::new()),
    };
    match (args.s1, args.s2, &args.pairs) {
        (Some(s1), Some(s2), None) => {
            let a = answer(s1, s2, &occluders)?;
            if args.json {
                println!("{}", answer_json(&a, occluders.len(), &scene_name));
            } else {
                let r = &a.result;
                println!("form factor F   = {:.15}", r.form_factor);
                println!("unoccluded F0   = {:.15} (integrated)", r.unoccluded);
                println!(
                    "occluders       = {} ({} in the beam after clipping)",
                    occluders.len(),
                    r.occluders_in_beam
                );
                println!("sweep events    = {}", r.events);
                println!("time            = {} µs", a.elapsed_us);
            }
            Ok(())
        }
        (None, None, Some(pairs)) => for_each_pair_in_file(pairs, |p| {
            let a = answer(p.s1, p.s2, &occluders)?;
            if args.json {
                println!("{}", answer_json(&a, occluders.len(), &scene_name));
            } else {
                println!(
                    "line {}  F {:.15}  F0 {:.15}  events {}  {} µs",
                    p.line,
                    a.result.form_factor,
                    a.result.unoccluded,
                    a.result.events,
                    a.elapsed_us
                );
            }
            Ok(())
        }),
        _ => Err(MrvisError::BadParameter {
            name: "pairs",
            reason: "give either --s1 and --s2, or --pairs".into(),
        }),
    }
}
