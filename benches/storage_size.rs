//! Bytes per function against one-sided slack (issue 3, performance), for
//! every backend beside bit-packed dense, on step-rich (synthetic canopy
//! τ̄, 30/300/3000 leaves) and smooth inputs at N = 256. Not a timing
//! bench: it prints the table that storage/README.md publishes.
//!
//! Run: `cargo bench --bench storage_size` (add `-- --plans` to print
//! every chosen plan).
use mrvis_storage::codec::{Envelope, Precision};
use mrvis_storage::report::{SizeTable, arith_stream_table, size_table};
use mrvis_storage::synthetic::{canopy, canopy_r2, smooth};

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
        if verbose {
            for r in &rows {
                if let Some(p) = &r.plan {
                    println!("{} {} @ {:?}: {p}", r.input, r.codec, r.target);
                }
            }
        }
    }
    // Relative precision on R2-like upper envelopes (R1/R2/D tolerate
    // relative error, DESIGN.md §5).
    let r2: Vec<_> = [30usize, 300, 3000]
        .iter()
        .map(|&l| (format!("canopy-{l} R2"), canopy_r2(l, n, 11).expect("r2")))
        .collect();
    let rel = [0.01, 0.05, 0.1].map(Precision::Relative);
    let rows = size_table(&r2, &rel, Envelope::UpperOnly);
    println!("\n### Bytes per function, N = {n}, R2-like upper envelopes, relative slack\n");
    println!("{}", SizeTable(&rows));
}
