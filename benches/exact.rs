//! The exact reference form factor (docs/design.md §2.2) against the number of
//! occluders: a canopy in `[0, 1] × [0.25, 0.75]` between a ground segment
//! S1 = (0,0)–(1,0) and a sky segment S2 = (0,1)–(1,1).
//!
//! Two canopy families:
//! - `leaf0.02`: leaves of fixed length 0.02 (±50 %), so the canopy gets
//!   denser with the count (optical depth ≈ 1.3 at 10², opaque from 10³);
//! - `depth0.7`: leaf length 1.1/n, so the optical depth stays ≈ 0.7 and F
//!   stays ≈ F0/2 (the hardest case for any event-based exact method: the
//!   union's boundary changes Θ(n²) times).
//!
//! Backends: `culled_sweep` (the reference, [`exact_form_factor`]),
//! `single_sweep` (one kinetic sweep over all of Θ, no culling) and `direct`
//! (every pairwise crossing a break, the union rebuilt per piece), plus
//! `crossed_strings` (F0 alone) as the floor.
//!
//! Run: `cargo bench --bench exact`.
#![allow(missing_docs)]

use criterion::{BenchmarkId, Criterion, black_box, criterion_group, criterion_main};
use mrvis::formfactor::Beam;
use mrvis::formfactor::{exact_form_factor, visible_measure_direct, visible_measure_single_sweep};
use mrvis::scene::generate::{CanopyParams, canopy};
use mrvis::{Aabb, DVec2, Segment};
use std::time::Duration;

fn ground_sky() -> (Segment, Segment) {
    (
        Segment::new(DVec2::new(0.0, 0.0), DVec2::new(1.0, 0.0)),
        Segment::new(DVec2::new(0.0, 1.0), DVec2::new(1.0, 1.0)),
    )
}

fn leaves(count: usize, leaf_length: f64) -> Vec<Segment> {
    canopy(&CanopyParams {
        seed: 2026,
        count,
        region: Aabb::new(DVec2::new(0.0, 0.25), DVec2::new(1.0, 0.75)),
        leaf_length,
        ..CanopyParams::default()
    })
    .expect("valid canopy parameters")
    .occluders
}

fn bench_exact(c: &mut Criterion) {
    let (s1, s2) = ground_sky();
    let beam = Beam::new(s1, s2).expect("ground and sky form a supported pair");
    let mut g = c.benchmark_group("exact_form_factor");
    g.sample_size(10);
    g.warm_up_time(Duration::from_secs(1));
    g.measurement_time(Duration::from_secs(4));
    g.bench_function(BenchmarkId::new("crossed_strings", 0), |b| {
        b.iter(|| Beam::new(black_box(s1), black_box(s2)).map(|b| b.unoccluded()))
    });
    for (family, sizes) in [
        ("leaf0.02", &[100usize, 1000, 10_000][..]),
        ("depth0.7", &[100usize, 1000][..]),
    ] {
        for &n in sizes {
            let len = if family == "leaf0.02" {
                0.02
            } else {
                1.1 / n as f64
            };
            let occ = leaves(n, len);
            let clipped: Vec<Segment> = occ.iter().filter_map(|o| beam.clip(o)).collect();
            g.bench_with_input(
                BenchmarkId::new(format!("culled_sweep/{family}"), n),
                &occ,
                |b, occ| b.iter(|| exact_form_factor(black_box(s1), black_box(s2), black_box(occ))),
            );
            // The uncut sweep takes ~30 s at 10⁴ leaves of 0.02: baseline up to 10³.
            if n <= 1000 {
                g.bench_with_input(
                    BenchmarkId::new(format!("single_sweep/{family}"), n),
                    &clipped,
                    |b, cl| b.iter(|| visible_measure_single_sweep(&beam, black_box(cl))),
                );
            }
            if n <= 100 {
                g.bench_with_input(
                    BenchmarkId::new(format!("direct/{family}"), n),
                    &clipped,
                    |b, cl| b.iter(|| visible_measure_direct(&beam, black_box(cl))),
                );
            }
        }
    }
    g.finish();
}

criterion_group!(benches, bench_exact);
criterion_main!(benches);
