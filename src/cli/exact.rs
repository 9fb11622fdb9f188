//! `mrvis exact`: the exact reference form factor for a scene and two segments.

use clap::Args;
use std::path::PathBuf;

use mrvis::formfactor::exact_form_factor;
use mrvis::{MrvisError, Segment};

use super::common::{check_pair, parse_segment};

/// Arguments of `mrvis exact`.
#[derive(Args, Debug)]
pub struct ExactArgs {
    /// Scene file (one occluder `x0 y0 x1 y1` per line); without it, no occluders.
    #[arg(long)]
    scene: Option<PathBuf>,
    /// The segment S1 (the form factor is normalised by its length), `x0,y0,x1,y1`.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_segment)]
    s1: Segment,
    /// The segment S2, `x0,y0,x1,y1`.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_segment)]
    s2: Segment,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

/// Runs the command.
pub fn run(args: &ExactArgs) -> Result<(), MrvisError> {
    check_pair(&args.s1, &args.s2)?;
    let (occluders, scene_name) = match &args.scene {
        Some(p) => (
            mrvis::scene::load_scene(p)?.occluders,
            p.display().to_string(),
        ),
        None => (Vec::new(), String::new()),
    };
    let r = exact_form_factor(args.s1, args.s2, &occluders)?;
    if args.json {
        let seg = |s: &Segment| [s.a.x, s.a.y, s.b.x, s.b.y];
        let v = serde_json::json!({
            "form_factor": r.form_factor,
            "unoccluded": r.unoccluded,
            "unoccluded_crossed_strings": r.unoccluded_crossed_strings,
            "occluders": occluders.len(),
            "occluders_in_beam": r.occluders_in_beam,
            "events": r.events,
            "pieces": r.pieces,
            "scene": scene_name,
            "s1": seg(&args.s1),
            "s2": seg(&args.s2),
        });
        println!("{v}");
    } else {
        println!("form factor F   = {:.15}", r.form_factor);
        println!("unoccluded F0   = {:.15} (integrated)", r.unoccluded);
        println!(
            "occluders       = {} ({} in the beam after clipping)",
            occluders.len(),
            r.occluders_in_beam
        );
        println!("sweep events    = {}", r.events);
    }
    Ok(())
}
