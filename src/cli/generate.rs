//! `mrvis generate KIND`: seeded scene generators, written atomically.

use clap::{Args, Subcommand, ValueEnum};
use std::path::PathBuf;

use mrvis::scene::generate::{
    CanopyParams, DensityProfile, PaperParams, PeriodicParams, canopy, paper, periodic,
};
use mrvis::scene::{Scene, write_scene_with_header};
use mrvis::{Aabb, DVec2, MrvisError};

/// Arguments of `mrvis generate`.
#[derive(Args, Debug)]
pub struct GenerateArgs {
    #[command(subcommand)]
    kind: Kind,
}

#[derive(Subcommand, Debug)]
enum Kind {
    /// Random leaves in a box.
    Canopy(CanopyArgs),
    /// The paper's Fig. 2 grille: two groups of regularly spaced slats.
    Periodic(PeriodicArgs),
    /// Our approximation of the paper's §8.2 setup (S1, S2 written as comments).
    Paper(PaperArgs),
}

#[derive(ValueEnum, Clone, Copy, Debug)]
enum Profile {
    Uniform,
    Clumped,
    Layered,
}

/// Parses comma-separated numbers (each trimmed); the message names the
/// first field that is not a number.
fn parse_numbers(s: &str) -> Result<Vec<f64>, String> {
    s.split(',')
        .map(|f| {
            f.trim()
                .parse::<f64>()
                .map_err(|_| format!("\"{f}\" is not a number"))
        })
        .collect()
}

/// Parses `x0,y0,x1,y1` into a box (corners in any order).
fn parse_box(s: &str) -> Result<Aabb, String> {
    let v = parse_numbers(s)?;
    if v.len() != 4 || v.iter().any(|x| !x.is_finite()) {
        return Err(format!(
            "expected 4 finite numbers x0,y0,x1,y1, found \"{s}\""
        ));
    }
    let (a, b) = (DVec2::new(v[0], v[1]), DVec2::new(v[2], v[3]));
    Ok(Aabb::new(a.min(b), a.max(b)))
}

fn parse_pair(s: &str) -> Result<[f64; 2], String> {
    let v = parse_numbers(s)?;
    if v.len() != 2 {
        return Err(format!("expected 2 numbers a,b, found \"{s}\""));
    }
    Ok([v[0], v[1]])
}

#[derive(Args, Debug)]
struct CanopyArgs {
    /// Seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Number of leaves.
    #[arg(long, default_value_t = 1000)]
    count: usize,
    /// The box x0,y0,x1,y1 holding the leaves.
    #[arg(long = "box", allow_hyphen_values = true, value_parser = parse_box, default_value = "0,0.25,1,0.75")]
    region: Aabb,
    /// Nominal leaf length.
    #[arg(long, default_value_t = 0.05)]
    leaf_length: f64,
    /// Relative length jitter in [0, 1).
    #[arg(long, default_value_t = 0.5)]
    length_jitter: f64,
    /// Mean leaf direction, radians.
    #[arg(long, allow_hyphen_values = true, default_value_t = 0.0)]
    orientation: f64,
    /// Full width of the direction spread, radians in [0, π].
    #[arg(long, default_value_t = std::f64::consts::PI)]
    spread: f64,
    /// Density profile.
    #[arg(long, value_enum, default_value_t = Profile::Uniform)]
    profile: Profile,
    /// Clumps (profile clumped; default 4).
    #[arg(long)]
    clumps: Option<usize>,
    /// Clump standard deviation relative to the box side (profile clumped; default 0.1).
    #[arg(long)]
    clump_spread: Option<f64>,
    /// Layers (profile layered; default 3).
    #[arg(long)]
    layers: Option<usize>,
    /// Layer thickness relative to the layer spacing (profile layered; default 0.3).
    #[arg(long)]
    thickness: Option<f64>,
    /// Output file (written atomically).
    #[arg(long)]
    out: PathBuf,
}

#[derive(Args, Debug)]
struct PeriodicArgs {
    /// Slats per group.
    #[arg(long, default_value_t = 10)]
    slats: usize,
    /// Spacing of the slats along y.
    #[arg(long, default_value_t = 0.1)]
    period: f64,
    /// Slat length / period, in (0, 1].
    #[arg(long, default_value_t = 0.5)]
    duty: f64,
    /// x of the two columns, a,b.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_pair, default_value = "0.4,0.6")]
    columns: [f64; 2],
    /// y of the bottom of the first slat.
    #[arg(long, allow_hyphen_values = true, default_value_t = 0.0)]
    y0: f64,
    /// Shift of the second group, in periods.
    #[arg(long, allow_hyphen_values = true, default_value_t = 0.0)]
    phase: f64,
    /// Rotation of each slat about its centre, radians.
    #[arg(long, allow_hyphen_values = true, default_value_t = 0.0)]
    tilt: f64,
    /// Not accepted: the grille is not random (an error says so).
    #[arg(long)]
    seed: Option<u64>,
    /// Output file (written atomically).
    #[arg(long)]
    out: PathBuf,
}

#[derive(Args, Debug)]
struct PaperArgs {
    /// Seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Number of leaves.
    #[arg(long, default_value_t = 300)]
    leaves: usize,
    /// Nominal leaf length.
    #[arg(long, default_value_t = 0.06)]
    leaf_length: f64,
    /// Output file (written atomically).
    #[arg(long)]
    out: PathBuf,
}

fn write(out: &std::path::Path, scene: &Scene, header: Vec<String>) -> Result<(), MrvisError> {
    write_scene_with_header(out, scene, &header)?;
    eprintln!(
        "wrote {} occluders to {}",
        scene.occluders.len(),
        out.display()
    );
    Ok(())
}

/// Runs the command.
pub fn run(args: &GenerateArgs) -> Result<(), MrvisError> {
    match &args.kind {
        Kind::Canopy(a) => {
            let misplaced = |name: &'static str, profile: &str| MrvisError::BadParameter {
                name,
                reason: format!("applies only with --profile {profile}"),
            };
            let clumped_args = a.clumps.is_some() || a.clump_spread.is_some();
            let layered_args = a.layers.is_some() || a.thickness.is_some();
            let profile = match a.profile {
                Profile::Uniform if clumped_args => return Err(misplaced("clumps", "clumped")),
                Profile::Uniform if layered_args => return Err(misplaced("layers", "layered")),
                Profile::Uniform => DensityProfile::Uniform,
                Profile::Clumped if layered_args => return Err(misplaced("layers", "layered")),
                Profile::Clumped => DensityProfile::Clumped {
                    clumps: a.clumps.unwrap_or(4),
                    spread: a.clump_spread.unwrap_or(0.1),
                },
                Profile::Layered if clumped_args => return Err(misplaced("clumps", "clumped")),
                Profile::Layered => DensityProfile::Layered {
                    layers: a.layers.unwrap_or(3),
                    thickness: a.thickness.unwrap_or(0.3),
                },
            };
            let p = CanopyParams {
                seed: a.seed,
                count: a.count,
                region: a.region,
                leaf_length: a.leaf_length,
                length_jitter: a.length_jitter,
                orientation: a.orientation,
                orientation_spread: a.spread,
                profile,
            };
            let scene = canopy(&p)?;
            write(
                &a.out,
                &scene,
                vec![format!("generator: canopy {}", json(&p))],
            )
        }
        Kind::Periodic(a) => {
            if let Some(seed) = a.seed {
                return Err(MrvisError::BadParameter {
                    name: "seed",
                    reason: format!("the periodic grille is not random; drop --seed {seed}"),
                });
            }
            let p = PeriodicParams {
                slats: a.slats,
                period: a.period,
                duty: a.duty,
                columns: a.columns,
                y0: a.y0,
                phase: a.phase,
                tilt: a.tilt,
            };
            let scene = periodic(&p)?;
            write(
                &a.out,
                &scene,
                vec![format!("generator: periodic {}", json(&p))],
            )
        }
        Kind::Paper(a) => {
            let p = PaperParams {
                seed: a.seed,
                leaves: a.leaves,
                leaf_length: a.leaf_length,
            };
            let setup = paper(&p)?;
            let s = |g: &mrvis::Segment| format!("{:?},{:?},{:?},{:?}", g.a.x, g.a.y, g.b.x, g.b.y);
            println!("--s1 {} --s2 {}", s(&setup.s1), s(&setup.s2));
            write(
                &a.out,
                &setup.scene,
                vec![
                    format!("generator: paper {}", json(&p)),
                    format!("s1: {}", s(&setup.s1)),
                    format!("s2: {}", s(&setup.s2)),
                ],
            )
        }
    }
}

fn json<T: serde::Serialize>(v: &T) -> String {
    serde_json::to_string(v).unwrap_or_default()
}
