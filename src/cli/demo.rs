//! `mrvis demo`: the main job on an embedded scene — precompute with every
//! backend, evaluate a set of queries, print the comparison table and write
//! charts (a)–(d) to `./mrvis-out/`.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use mrvis::MrvisError;
use mrvis::formfactor::exact_form_factor;
use mrvis::report::comparison::comparison_table;
use mrvis::report::measure::{FULL_LADDER, QUICK_LADDER, Query, bound_comparison, default_queries};
use mrvis::report::sweep::{bounds_chart, bounds_table, sweep_chart, sweep_table};
use mrvis::scene::generate::{PaperParams, paper};
use mrvis::stored::{StoreParams, encode_prepared, exact_prepared, prepare};
use mrvis_storage::CodecSpec;

use super::common::{ensure_dir, output_path, write_output};
use super::compare::{progress, run_ladder, write_comparison};
use super::sweep::{eps_ladder, forms, sweep_rows};

/// Arguments of `mrvis demo`.
#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Output folder (created if missing; every file written atomically).
    #[arg(long, default_value = "mrvis-out")]
    pub out: PathBuf,
    /// Leaves of the embedded scene (our version of the paper's §8.2 setup:
    /// a clumped canopy between two facing unit segments).
    #[arg(long, default_value_t = 150)]
    pub leaves: usize,
    /// Seed of the embedded scene.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Cells N on [0, π) (a power of two).
    #[arg(long, default_value_t = 256)]
    pub cells: usize,
    /// Measure the full parameter ladder (slower) instead of one
    /// configuration per backend.
    #[arg(long)]
    pub full: bool,
}

/// Runs `mrvis demo`.
///
/// # Errors
/// Parameter, evaluator, storage and I/O errors.
pub fn run(args: &DemoArgs) -> Result<(), MrvisError> {
    let start = Instant::now();
    let setup = paper(&PaperParams {
        seed: args.seed,
        leaves: args.leaves,
        ..PaperParams::default()
    })?;
    let scene = &setup.scene;
    ensure_dir(&args.out)?;
    let scene_path = output_path(&args.out, "scene.txt", &[])?;
    mrvis::scene::write_scene(&scene_path, scene)?;
    progress(&format!(
        "embedded scene: {} leaves between S1 = (-0.5,0)-(0.5,0) and S2 = (-0.5,2)-(0.5,2), written to {}",
        scene.occluders.len(),
        scene_path.display()
    ));
    let mut queries = vec![Query {
        name: "S1-S2 (paper §8.2)".into(),
        s1: setup.s1,
        s2: setup.s2,
    }];
    queries.extend(default_queries(scene)?);
    let ladder: Vec<String> = if args.full { FULL_LADDER } else { QUICK_LADDER }
        .iter()
        .map(|s| s.to_string())
        .collect();

    // (a), (b): every backend on the queries.
    progress(&format!(
        "step 1/3: precompute and measure {} configurations",
        ladder.len()
    ));
    let rows = run_ladder(scene, args.cells, 8, &ladder, &queries, 1.0)?;
    println!(
        "Backends on the embedded scene ({} leaves, {} cells, {} queries, evaluator at ε = 1% of F0):\n",
        scene.occluders.len(),
        args.cells,
        queries.len()
    );
    print!("{}", comparison_table(&rows).render());
    let mut written = write_comparison(&rows, &args.out, "embedded paper scene", &[])?;

    // (c): the ε sweep of the paper's §8.2 on S1-S2, dense 8-bit storage.
    progress("step 2/3: ε sweep on S1-S2 (dense 8-bit), both bound forms");
    let mut base = StoreParams::new(CodecSpec::Exact);
    base.cells = args.cells;
    let prepared = prepare(scene, &base, None)?;
    let dense = StoreParams {
        codec: "dense:8".parse()?,
        ..base.clone()
    };
    let stored = encode_prepared(&prepared, &dense, None)?;
    let truth = exact_form_factor(setup.s1, setup.s2, &scene.occluders)?;
    let eps = eps_ladder(0.01, 100.0, 13, truth.unoccluded)?;
    let sweep = sweep_rows(
        &stored,
        setup.s1,
        setup.s2,
        truth.form_factor,
        &eps,
        &forms("both"),
    )?;
    write_output(&mut written, &args.out, "sweep.csv", &[], |p| {
        sweep_table(&sweep).write_csv(p)
    })?;
    write_output(&mut written, &args.out, "sweep.svg", &[], |p| {
        sweep_chart(
            &sweep,
            "Paper §8.2: error and bound, time and clusters against ε (S1-S2, dense 8-bit)",
        )
        .write_svg(p)
    })?;
    let broken = sweep.iter().filter(|r| !r.holds()).count();
    println!(
        "\nε sweep on S1-S2: F = {:.9}, F0 = {:.9}; {} of {} evaluations within |F̃ − F| ≤ bound ≤ ε",
        truth.form_factor,
        truth.unoccluded,
        sweep.len() - broken,
        sweep.len()
    );

    // (d): paper bound, tight bound and true error over configurations.
    progress("step 3/3: paper bound, tight bound and true error per configuration");
    let exact = exact_prepared(&prepared, &base)?;
    let mut configs = queries.clone();
    configs.push(Query {
        name: "wide pair".into(),
        s1: mrvis::Segment::try_new(mrvis::DVec2::new(-1.0, 0.0), mrvis::DVec2::new(1.0, 0.0))?,
        s2: mrvis::Segment::try_new(mrvis::DVec2::new(-1.0, 2.0), mrvis::DVec2::new(1.0, 2.0))?,
    });
    let bounds = bound_comparison(&prepared, &exact, &configs)?;
    let table = bounds_table(&bounds);
    println!(
        "\nBound forms per configuration (exact values; true error of the tight form's estimate):\n"
    );
    print!("{}", table.render());
    write_output(&mut written, &args.out, "bounds.csv", &[], |p| {
        table.write_csv(p)
    })?;
    write_output(&mut written, &args.out, "bounds.svg", &[], |p| {
        bounds_chart(
            &bounds,
            "Paper bound, tight bound and true error per configuration",
        )
        .write_svg(p)
    })?;

    println!("\nWrote:");
    for p in &written {
        println!("  {}", p.display());
    }
    progress(&format!("done in {:.1} s", start.elapsed().as_secs_f64()));
    if broken > 0 {
        return Err(MrvisError::Validation(format!(
            "{broken} sweep evaluations broke |F̃ − F| ≤ bound ≤ ε (see sweep.csv)"
        )));
    }
    Ok(())
}
