//! `mrvis validate`: prove a `.mrvis` file safe to use with its scene.
//!
//! 1. Rebuild the hierarchy and recompute the exact enclosures from the scene
//!    with the file's own parameters (leaf size, cells, R1 ladder), and check
//!    the file was built from this scene (same occluder count and cluster
//!    boxes).
//! 2. Check every stored function of every cluster against its exact
//!    enclosure with [`mrvis::report::check::check_function`]: `upper`,
//!    `lower` at every cell centre, both cell edges and their floating-point
//!    neighbours, the wrap-around and seeded random angles; `max_over`,
//!    `min_over` on every one- and two-cell window and seeded random windows.
//!    A profiled file's profiles ([`mrvis::visibility::profile`]) must
//!    contain the recomputed ones at every fine cell and edge, and the exact
//!    cumulative blocked measure at `--angles` seeded random angles each.
//! 3. Evaluate seeded random configurations (pairs around the scene, random ε,
//!    both bound forms) and check |F̃ − F| ≤ bound ≤ ε against the exact
//!    reference (accurate to about 1e-12, the tolerance of the first test).
//!
//! Any violation is listed and the command exits with status 1.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use mrvis::formfactor::exact_form_factor;
use mrvis::formfactor::{BoundForm, EvalParams, evaluate};
use mrvis::report::check::{SplitMix64, Violation, check_function};
use mrvis::report::measure::{Query, default_queries, scene_box};
use mrvis::stored::{StoreParams, StoredHierarchy, prepare};
use mrvis::{DVec2, MrvisError, Scene, Segment};
use mrvis_storage::DirectionalFunction;
use mrvis_storage::{AnyFunction, CodecSpec};

use super::common::{load_stored, naming, naming_storage};
use super::compare::progress;

/// Checks that the root's stored functions are on the header's cells and
/// hold the header's R1 ladder, so that a file claiming (say) 2^20 cells
/// over functions on 64 is refused before anything is recomputed.
///
/// # Errors
/// [`MrvisError::Io`]-style errors naming `path` for a mismatch or an
/// undecodable root.
fn check_header_against_root(
    path: &std::path::Path,
    stored: &StoredHierarchy<AnyFunction>,
) -> Result<(), MrvisError> {
    let meta = stored.meta();
    if stored.is_empty() {
        return Err(naming(
            path,
            MrvisError::Validation("the file holds no cluster".into()),
        ));
    }
    let root = stored.node(0).map_err(|e| naming(path, e))?;
    let f = &root.functions;
    let inconsistent = |what: String| {
        naming(
            path,
            MrvisError::Validation(format!("the header does not match frame 0: {what}")),
        )
    };
    for (name, g) in [
        ("τ̄", &f.transmittance),
        ("R2", &f.r2),
        ("D", &f.discrepancy),
    ]
    .into_iter()
    .chain(f.r1.iter().map(|g| ("R1", g)))
    {
        let cells = g.domain().cells();
        if cells != meta.cells {
            return Err(inconsistent(format!(
                "the header claims {} cells, the root's {name} is stored on {cells}",
                meta.cells
            )));
        }
    }
    if f.r1.len() != meta.r1_deltas.len() {
        return Err(inconsistent(format!(
            "the header claims {} R1 widths, the root stores {}",
            meta.r1_deltas.len(),
            f.r1.len()
        )));
    }
    Ok(())
}

/// Most `--angles` and `--windows` (each costs one lookup per function).
pub const MAX_PROBES: i64 = 1_000_000;

/// Most `--queries` (each costs an exact reference and two evaluations).
pub const MAX_QUERIES: i64 = 100_000;

/// Tolerance of |F̃ − F| ≤ bound: the exact reference's accuracy.
pub const REFERENCE_TOLERANCE: f64 = 1e-12;

/// Arguments of `mrvis validate`.
#[derive(Args, Debug)]
pub struct ValidateArgs {
    /// The stored hierarchy (written by `mrvis precompute`).
    #[arg(long)]
    pub vis: PathBuf,
    /// The scene the file was built from.
    #[arg(long)]
    pub scene: PathBuf,
    /// Seeded random angles per function, on top of every cell's centre and
    /// edges (at most 10^6).
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(0..=MAX_PROBES))]
    pub angles: u32,
    /// Seeded random windows per function, on top of every one- and
    /// two-cell window (at most 10^6).
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(0..=MAX_PROBES))]
    pub windows: u32,
    /// Seeded random query pairs evaluated against the exact reference
    /// (plus six fixed ones around the scene), each with both bound forms
    /// (at most 10^5).
    #[arg(long, default_value_t = 24, value_parser = clap::value_parser!(u32).range(0..=MAX_QUERIES))]
    pub queries: u32,
    /// Seed of the random angles, windows and queries.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Most violations listed (all are counted).
    #[arg(long, default_value_t = 20)]
    pub max_report: usize,
}

/// Random ground-to-sky pairs around the scene's box.
///
/// # Errors
/// [`MrvisError::BadParameter`] for an empty scene.
pub fn random_queries(scene: &Scene, count: usize, seed: u64) -> Result<Vec<Query>, MrvisError> {
    let b = scene_box(scene)?;
    let e = b.extent();
    let (w, h) = (e.x.max(e.y * 0.1).max(1e-6), e.y.max(e.x * 0.1).max(1e-6));
    let mut rng = SplitMix64::new(seed ^ 0x0051_EEDE);
    // Nothing reserved up front: a caller's count costs only what is made.
    let mut out = Vec::new();
    while out.len() < count {
        let mut r = |lo: f64, hi: f64| lo + (hi - lo) * rng.next_f64();
        let gy = b.min.y - r(0.05, 1.0) * h;
        let sy = b.max.y + r(0.05, 1.0) * h;
        let gx = r(b.min.x - 0.3 * w, b.max.x);
        let sx = r(b.min.x - 0.3 * w, b.max.x);
        let gl = r(0.02, 0.8) * w;
        let sl = r(0.02, 0.8) * w;
        let tilt1 = r(-0.3, 0.3) * h;
        let tilt2 = r(-0.3, 0.3) * h;
        let s1 = Segment::try_new(DVec2::new(gx, gy), DVec2::new(gx + gl, gy + tilt1.min(0.0)))?;
        let s2 = Segment::try_new(DVec2::new(sx, sy), DVec2::new(sx + sl, sy + tilt2.max(0.0)))?;
        out.push(Query {
            name: format!("random {}", out.len() + 1),
            s1,
            s2,
        });
    }
    Ok(out)
}

fn fmt_seg(s: &Segment) -> String {
    format!("{},{},{},{}", s.a.x, s.a.y, s.b.x, s.b.y)
}

/// Runs `mrvis validate`.
///
/// # Errors
/// I/O, corrupt-file and scene errors; [`MrvisError::Validation`] when any
/// check fails (the report is on stdout).
pub fn run(args: &ValidateArgs) -> Result<(), MrvisError> {
    let start = Instant::now();
    let stored: StoredHierarchy<AnyFunction> = load_stored(&args.vis)?;
    let meta = stored.meta().clone();
    // Before rebuilding anything with the header's parameters (the cost of
    // `prepare` grows with the claimed cells and R1 levels), check that
    // the functions the file actually holds are on those cells.
    check_header_against_root(&args.vis, &stored)?;
    let scene = mrvis::scene::load_scene(&args.scene)?;
    let mismatch = |what: String| {
        MrvisError::Validation(format!(
            "{} was not built from {}: {what}",
            args.vis.display(),
            args.scene.display()
        ))
    };
    if meta.occluder_count != scene.occluders.len() {
        return Err(mismatch(format!(
            "the file has {} occluders, the scene {}",
            meta.occluder_count,
            scene.occluders.len()
        )));
    }
    let mut params = StoreParams::new(CodecSpec::Exact);
    params.cells = meta.cells;
    params.leaf_size = meta.leaf_size;
    params.r1_levels = meta.r1_deltas.len();
    // A refined file is checked against the same (rigorous) refinement,
    // a profiled one against profiles recomputed with the same parameters.
    params.refine = meta.refine;
    params.profile = meta.profile.as_ref().map(|p| p.params);
    let prepared = prepare(&scene, &params, None)?;
    if prepared.hierarchy.len() != stored.len() {
        return Err(mismatch(format!(
            "the file has {} clusters, the scene's hierarchy {}",
            stored.len(),
            prepared.hierarchy.len()
        )));
    }
    progress(&format!(
        "recomputed {} clusters' exact enclosures on {} cells in {:.1} s",
        stored.len(),
        meta.cells,
        start.elapsed().as_secs_f64()
    ));

    // 1. Every stored function against its exact enclosure.
    let mut violations: Vec<(String, Violation)> = Vec::new();
    let mut checked = 0usize;
    for id in 0..stored.len() as u32 {
        let node = stored.node(id).map_err(|e| naming(&args.vis, e))?;
        let hnode = prepared.hierarchy.node(id);
        if node.bbox != hnode.bbox {
            return Err(mismatch(format!("cluster {id} has another box")));
        }
        let exact = &prepared.precomputed.clusters[id as usize];
        let f = &node.functions;
        if f.r1.len() != exact.r1.len() {
            return Err(mismatch(format!(
                "cluster {id} stores {} R1 widths, expected {}",
                f.r1.len(),
                exact.r1.len()
            )));
        }
        let mut pairs: Vec<(
            String,
            &AnyFunction,
            &mrvis_storage::Enclosure<mrvis_storage::Circle>,
        )> = vec![
            ("τ̄".into(), &f.transmittance, &exact.transmittance),
            ("R2".into(), &f.r2, &exact.r2),
            ("D".into(), &f.discrepancy, &exact.discrepancy),
        ];
        for (j, (g, e)) in f.r1.iter().zip(&exact.r1).enumerate() {
            pairs.push((format!("R1[δ{j}]"), g, e));
        }
        for (name, g, e) in pairs {
            let seed = args.seed ^ (u64::from(id) << 8) ^ checked as u64;
            for v in check_function(g, e, args.angles as usize, args.windows as usize, seed) {
                violations.push((format!("cluster {id} {name}"), v));
            }
            checked += 1;
        }
    }
    // 1b. Every stored profile against the recomputed one (containment) and
    // against the exact cumulative blocked measure at seeded random angles.
    let mut profile_bad: Vec<String> = Vec::new();
    if let Some((_, recomputed)) = &prepared.profiles {
        let mut rng = SplitMix64::new(args.seed ^ 0x9F0);
        for p in recomputed {
            let s = stored
                .profile(p.node)
                .map_err(|e| naming(&args.vis, e))?
                .ok_or_else(|| mismatch(format!("cluster {} has no stored profile", p.node)))?;
            if (s.cells, s.bins) != (p.cells, p.bins) {
                return Err(mismatch(format!(
                    "cluster {} has another profile shape",
                    p.node
                )));
            }
            let edges = s.bins + 1;
            for i in 0..p.lo.len() {
                let at = format!("fine cell {}, edge {} (recomputed)", i / edges, i % edges);
                if s.lo[i] > p.lo[i] {
                    violations.push((
                        format!("cluster {} profile", p.node),
                        Violation {
                            law: "lower (profile)",
                            at: at.clone(),
                            stored: f64::from(s.lo[i]),
                            required: f64::from(p.lo[i]),
                        },
                    ));
                }
                if s.hi[i] < p.hi[i] {
                    violations.push((
                        format!("cluster {} profile", p.node),
                        Violation {
                            law: "upper (profile)",
                            at,
                            stored: f64::from(s.hi[i]),
                            required: f64::from(p.hi[i]),
                        },
                    ));
                }
            }
            let d = mrvis_storage::Circle::half_turn(s.cells)?;
            let h = &prepared.hierarchy;
            for _ in 0..args.angles.max(1) {
                let c = (rng.next_f64() * s.cells as f64) as usize % s.cells;
                let (a, b) = d.cell_range(c);
                let theta = a + (b - a) * rng.next_f64();
                let k0 = (rng.next_f64() * s.bins as f64) as usize % s.bins;
                let k1 = k0 + 1 + (rng.next_f64() * (s.bins - k0) as f64) as usize % (s.bins - k0);
                profile_bad.extend(s.violations_at(h, c, theta, &[(k0, k1)]));
            }
            checked += 1;
        }
    }
    let function_violations = violations.len() + profile_bad.len();
    println!(
        "stored functions: {checked} ({} clusters) checked against their exact enclosures: {} violations",
        stored.len(),
        function_violations
    );

    // 2. Random configurations against the exact reference.
    let mut queries = default_queries(&scene)?;
    queries.extend(random_queries(&scene, args.queries as usize, args.seed)?);
    let mut rng = SplitMix64::new(args.seed ^ 0xE95);
    let (mut evals, mut worst, mut eval_bad) = (0usize, 0.0f64, Vec::new());
    for q in &queries {
        let truth = exact_form_factor(q.s1, q.s2, &scene.occluders)?;
        // Log-uniform ε from 1e-4 F0 to F0.
        let eps = truth.unoccluded * 10f64.powf(-4.0 * rng.next_f64());
        if eps.is_nan() || eps <= 0.0 {
            continue;
        }
        for form in [BoundForm::Tight, BoundForm::Paper] {
            let r = evaluate(&stored, q.s1, q.s2, &EvalParams::new(eps, form))
                .map_err(|e| naming_storage(&args.vis, e))?;
            evals += 1;
            let err = (r.form_factor - truth.form_factor).abs();
            if r.bound > 0.0 {
                worst = worst.max(err / r.bound);
            }
            let what = format!(
                "{} (--s1 {} --s2 {}, ε = {eps:.3e}, {form} bound)",
                q.name,
                fmt_seg(&q.s1),
                fmt_seg(&q.s2)
            );
            if err > r.bound + REFERENCE_TOLERANCE {
                eval_bad.push(format!(
                    "{what}: |F̃ − F| = {err:.3e} exceeds the bound {:.3e} (F̃ = {:.12}, F = {:.12})",
                    r.bound, r.form_factor, truth.form_factor
                ));
            }
            if r.bound > eps * (1.0 + 1e-9) {
                eval_bad.push(format!("{what}: bound {:.3e} exceeds ε", r.bound));
            }
        }
    }
    println!(
        "configurations: {evals} evaluations ({} pairs × 2 bound forms, random ε) against the exact reference: {} violations, worst |F̃ − F|/bound = {worst:.3}",
        queries.len(),
        eval_bad.len()
    );
    let total = function_violations + eval_bad.len();
    if total == 0 {
        println!(
            "OK: {} is conservative for {} ({:.1} s)",
            args.vis.display(),
            args.scene.display(),
            start.elapsed().as_secs_f64()
        );
        return Ok(());
    }
    println!("\nViolations (first {} of each kind):", args.max_report);
    for (where_, v) in violations.iter().take(args.max_report) {
        println!("  {where_}: {v}");
    }
    for line in profile_bad.iter().take(args.max_report) {
        println!("  profile law: {line}");
    }
    for line in eval_bad.iter().take(args.max_report) {
        println!("  {line}");
    }
    Err(MrvisError::Validation(format!(
        "{total} violations in {} ({function_violations} stored-function laws, {} evaluations)",
        args.vis.display(),
        eval_bad.len()
    )))
}
