//! Bytes per function against one-sided slack (issue 3, performance), for
//! every backend beside bit-packed dense, on step-rich (synthetic canopy
//! τ̄, 30/300/3000 leaves) and smooth inputs at N = 256. Not a timing
//! bench: it prints the table that storage/README.md publishes.
//!
//! Run: `cargo bench --bench storage_size` (add `-- --plans` to print
//! every chosen plan).
use mrvis_storage::codec::Envelope;
use mrvis_storage::report::{SizeTable, size_table};
use mrvis_storage::synthetic::{canopy, smooth};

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
    let slacks = [0.001, 0.004, 0.01];
    for (label, env) in [
        ("upper-only", Envelope::UpperOnly),
        ("two-sided", Envelope::TwoSided),
    ] {
        let rows = size_table(&inputs, &slacks, env);
        println!("\n### Bytes per function, N = {n}, {label} (ratio = bit-packed dense / codec)\n");
        println!("{}", SizeTable(&rows));
        if verbose {
            for r in &rows {
                if let Some(p) = &r.plan {
                    println!("{} {} @ {}: {p}", r.input, r.codec, r.target);
                }
            }
        }
    }
}
