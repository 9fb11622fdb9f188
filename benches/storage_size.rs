//! Bytes per function against one-sided slack (storage/README.md), for
//! every backend beside bit-packed dense, on step-rich (synthetic canopy
//! τ̄, 30/300/3000 leaves) and smooth inputs at N = 256. Not a timing
//! bench: it prints the table that docs/storage-measurements.md publishes.
//!
//! Run: `cargo bench --bench storage_size` (add `-- --plans` to print
//! every chosen plan).
use mrvis_storage::CodecSpec;
use mrvis_storage::report::{SizeTable, arith_stream_table, goal_table, size_table};
use mrvis_storage::synthetic::{canopy, canopy_r2, canopy_split, smooth};
use mrvis_storage::{Envelope, Precision};

fn main() {
    let verbose = std::env::args().any(|a| a == "--plans");
    let n = 256;
    let mut inputs = Vec::new();
    for leaves in [30usize, 300, 3000] {
        inputs.push((
            format!("canopy-{leaves}"),
            canopy(leaves, n, 11).expect("canopy"),
        ));
    }
    inputs.push(("smooth".to_string(), smooth(n, 5).expect("smooth")));
    let slacks = [0.001, 0.004, 0.01].map(Precision::Absolute);
    for (label, env) in [
        ("upper-only", Envelope::UpperOnly),
        ("two-sided", Envelope::TwoSided),
    ] {
        let rows = size_table(&inputs, &slacks, env);
        println!("\n### Bytes per function, N = {n}, {label} (ratio = bit-packed dense / codec)\n");
        println!("{}", SizeTable(&rows));
        println!(
            "\n#### dense-arith streams, {label}: bits per coded value (range coder vs Rice vs entropy of the same residuals)\n"
        );
        println!("{}", arith_stream_table(&inputs, &slacks, env));
        println!(
            "\n#### The 2× goal, {label}: bytes, and bits per coded value (room for 2×, dense-arith, oracle linear predictor)\n"
        );
        println!("{}", goal_table(&inputs, &slacks, env));
        if verbose {
            for r in &rows {
                if let Some(p) = &r.plan {
                    println!("{} {} @ {:?}: {p}", r.input, r.codec, r.target);
                }
            }
        }
    }
    // Relative precision on R2-like upper envelopes (R1/R2/D tolerate
    // relative error, docs/design.md §5).
    let r2: Vec<_> = [30usize, 300, 3000]
        .iter()
        .map(|&l| (format!("canopy-{l} R2"), canopy_r2(l, n, 11).expect("r2")))
        .collect();
    let rel = [0.01, 0.05, 0.1].map(Precision::Relative);
    let rows = size_table(&r2, &rel, Envelope::UpperOnly);
    println!("\n### Bytes per function, N = {n}, R2-like upper envelopes, relative slack\n");
    println!("{}", SizeTable(&rows));
    // Prediction from the parent (a way towards the 2× size goal): a parent
    // of 2L leaves split by x into two children of L leaves each; bytes of
    // dense-arith for each, and for the second child's residual once
    // predicted from the parent and the first child by inclusion–exclusion
    // (an optimistic proxy, see `synthetic::CanopySplit`).
    println!(
        "\n### Prediction from the parent: dense-arith bytes, N = {n} (upper-only / two-sided)\n"
    );
    println!(
        "| parent leaves | slack | parent | first child | second child | second given parent + first |"
    );
    println!("|---|---|---|---|---|---|");
    for leaves in [60usize, 600, 6000] {
        let split = canopy_split(leaves, n, 11).expect("split");
        for s in [0.001, 0.004, 0.01] {
            let bytes = |e: &mrvis_storage::Enclosure<mrvis_storage::Circle>| {
                let spec = CodecSpec::DenseArith {
                    precision: Precision::Absolute(s),
                    max_downsample: 8,
                };
                let b = |env| {
                    mrvis_storage::plan(&spec, e, env)
                        .map_or("—".to_string(), |p| p.predicted_bytes.to_string())
                };
                format!("{} / {}", b(Envelope::UpperOnly), b(Envelope::TwoSided))
            };
            println!(
                "| {leaves} | {s} | {} | {} | {} | {} |",
                bytes(&split.parent),
                bytes(&split.first),
                bytes(&split.second),
                bytes(&split.second_given_parent_and_first)
            );
        }
    }
}
