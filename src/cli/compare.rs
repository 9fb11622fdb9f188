//! `mrvis compare`: every backend and parameter ladder on the user's scene —
//! the table (bytes/cluster, ns/lookup, bound inflation, evaluator time,
//! worst |error|/bound) and charts (a) access time against memory and (b)
//! bound inflation against bytes, both with the Pareto front marked.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use mrvis::MrvisError;
use mrvis::report::comparison::{Measurement, access_chart, comparison_table, inflation_chart};
use mrvis::report::measure::{
    FULL_LADDER, MeasureParams, QUICK_LADDER, Query, default_queries, exact_answers, measure_all,
};
use mrvis::scene::Scene;
use mrvis::stored::{StoreParams, prepare};
use mrvis_storage::CodecSpec;

use super::common::{ensure_dir, output_path, parse_codec, write_output};

/// Which configurations to measure and on what hierarchy (shared by
/// `compare` and `choose`).
#[derive(Args, Debug, Clone)]
pub struct LadderArgs {
    /// The scene file (one occluder `x0 y0 x1 y1` per line).
    #[arg(long)]
    pub scene: PathBuf,
    /// Cells N on [0, π) (a power of two).
    #[arg(long, default_value_t = 256)]
    pub cells: usize,
    /// Hierarchy leaf size (occluders per leaf).
    #[arg(long, default_value_t = 8)]
    pub leaf_size: usize,
    /// Comma-separated `--codec` values to measure instead of the full ladder
    /// (e.g. `exact,dense:8,haar:0.004`).
    #[arg(long, value_delimiter = ',', conflicts_with = "quick", value_parser = parse_codec)]
    pub codecs: Option<Vec<String>>,
    /// Measure one configuration per backend (exact, dense f32/8/4 bits,
    /// dense-rice, haar, d4 and harmonic at slack 0.004) instead of the full ladder.
    #[arg(long)]
    pub quick: bool,
    /// ε of the evaluator runs, in percent of each query's F0.
    #[arg(long, default_value_t = 1.0)]
    pub eps_percent: f64,
}

impl LadderArgs {
    /// The codec strings to measure.
    pub fn codecs(&self) -> Vec<String> {
        match (&self.codecs, self.quick) {
            (Some(c), _) => c.iter().map(|s| s.trim().to_string()).collect(),
            (None, true) => QUICK_LADDER.iter().map(|s| s.to_string()).collect(),
            (None, false) => FULL_LADDER.iter().map(|s| s.to_string()).collect(),
        }
    }

    /// Loads the scene, makes its default queries and measures every
    /// configuration on them ([`run_ladder`]); returns the queries and the
    /// measurements.
    ///
    /// # Errors
    /// Scene, parameter, codec, evaluator and storage errors.
    pub fn measure(&self) -> Result<(Vec<Query>, Vec<Measurement>), MrvisError> {
        let scene = mrvis::scene::load_scene(&self.scene)?;
        let queries = default_queries(&scene)?;
        let rows = run_ladder(
            &scene,
            self.cells,
            self.leaf_size,
            &self.codecs(),
            &queries,
            self.eps_percent,
        )?;
        Ok((queries, rows))
    }
}

/// Prints a progress line on stderr.
pub fn progress(line: &str) {
    eprintln!("mrvis: {line}");
}

/// Loads the scene, builds and precomputes its hierarchy once, then
/// encodes and measures every configuration on the default queries.
///
/// # Errors
/// Scene, parameter, codec, evaluator and storage errors.
pub fn run_ladder(
    scene: &Scene,
    cells: usize,
    leaf_size: usize,
    codecs: &[String],
    queries: &[Query],
    eps_percent: f64,
) -> Result<Vec<Measurement>, MrvisError> {
    if !(eps_percent.is_finite() && eps_percent > 0.0) {
        return Err(MrvisError::BadParameter {
            name: "eps-percent",
            reason: format!("must be finite and positive, found {eps_percent}"),
        });
    }
    if codecs.is_empty() {
        return Err(MrvisError::BadParameter {
            name: "codecs",
            reason: "no codec to measure".into(),
        });
    }
    // Reject a bad codec name before the expensive steps.
    for c in codecs {
        c.parse::<CodecSpec>()
            .map_err(|e| MrvisError::BadParameter {
                name: "codecs",
                reason: format!("`{c}`: {e}"),
            })?;
    }
    let mut base = StoreParams::new(CodecSpec::Exact);
    base.cells = cells;
    base.leaf_size = leaf_size;
    let t = Instant::now();
    let prepared = prepare(scene, &base, None)?;
    progress(&format!(
        "hierarchy of {} occluders: {} clusters, depth {}; enclosures on {cells} cells in {:.1} s",
        scene.occluders.len(),
        prepared.hierarchy.len(),
        prepared.hierarchy.depth(),
        t.elapsed().as_secs_f64()
    ));
    let t = Instant::now();
    let truth = exact_answers(scene, queries)?;
    progress(&format!(
        "exact reference for {} queries in {:.2} s",
        queries.len(),
        t.elapsed().as_secs_f64()
    ));
    let params = MeasureParams {
        eps_fraction: eps_percent / 100.0,
        ..MeasureParams::default()
    };
    measure_all(
        &prepared, &base, codecs, queries, &truth, &params, &progress,
    )
}

/// Arguments of `mrvis compare`.
#[derive(Args, Debug)]
pub struct CompareArgs {
    #[command(flatten)]
    pub ladder: LadderArgs,
    /// Folder for comparison.csv, comparison.txt, access-vs-memory.svg and
    /// inflation-vs-bytes.svg (created if missing; files written atomically).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the measurements as JSON (one array) instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// The files [`write_comparison`] writes into its folder.
pub const COMPARISON_FILES: [&str; 4] = [
    "comparison.csv",
    "comparison.txt",
    "access-vs-memory.svg",
    "inflation-vs-bytes.svg",
];

/// Writes the table, CSV and charts (a), (b) of a comparison into `dir`.
///
/// # Errors
/// I/O errors naming the file, chart errors.
pub fn write_comparison(
    rows: &[Measurement],
    dir: &Path,
    scene_name: &str,
    inputs: &[&Path],
) -> Result<Vec<PathBuf>, MrvisError> {
    ensure_dir(dir)?;
    let [csv, txt, access, inflation] = COMPARISON_FILES;
    let table = comparison_table(rows);
    let mut written = Vec::new();
    write_output(&mut written, dir, csv, inputs, |p| table.write_csv(p))?;
    write_output(&mut written, dir, txt, inputs, |p| {
        mrvis::report::write_text(p, &table.render())
    })?;
    write_output(&mut written, dir, access, inputs, |p| {
        access_chart(rows, scene_name).write_svg(p)
    })?;
    write_output(&mut written, dir, inflation, inputs, |p| {
        inflation_chart(rows, scene_name).write_svg(p)
    })?;
    Ok(written)
}

/// The file name of a path, for chart titles.
pub fn display_name(p: &Path) -> String {
    p.file_name().map_or_else(
        || p.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

/// Runs `mrvis compare`.
///
/// # Errors
/// Scene, parameter, codec, evaluator, storage and I/O errors.
pub fn run(args: &CompareArgs) -> Result<(), MrvisError> {
    let a = &args.ladder;
    // Before any work: no output may replace the scene.
    if let Some(dir) = &args.out {
        for name in COMPARISON_FILES {
            output_path(dir, name, &[&a.scene])?;
        }
    }
    let (queries, rows) = a.measure()?;
    if args.json {
        let text = serde_json::to_string_pretty(&rows)
            .map_err(|e| MrvisError::Unsupported(format!("cannot write JSON: {e}")))?;
        println!("{text}");
    } else {
        print!("{}", comparison_table(&rows).render());
        println!(
            "\nbytes/cluster: serialised bytes of τ̄, R2, D and the R1 ladder per cluster \
             (resident: in memory); ns/lookup: median upper(θ) over every cluster's τ̄; \
             inflation: tight bound from stored ÷ from exact values over {} queries × clusters; \
             eval: median evaluator time at ε = {}% of F0; worst |err|/bound against the exact reference",
            queries.len(),
            a.eps_percent
        );
    }
    if let Some(dir) = &args.out {
        for p in write_comparison(&rows, dir, &display_name(&a.scene), &[&a.scene])? {
            progress(&format!("wrote {}", p.display()));
        }
    }
    Ok(())
}
