//! Precomputing the angular enclosures of every cluster (docs/design.md §2.3):
//! canopies of 10³, 10⁴, 10⁵ occluders at N = 256 with the default R1 ladder.
//! The baseline is the hierarchy build, the step every precomputation starts from.
#![allow(missing_docs)]

use std::f64::consts::PI;
use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use mrvis::hierarchy::{BuildParams, Hierarchy};
use mrvis::visibility::precompute::{PrecomputeParams, precompute};
use mrvis::{DVec2, Scene, Segment};

/// A seeded canopy of `n` leaves (length 0.05–0.15, any orientation) in a box
/// whose area grows with `n`, so the leaf density stays that of 10³ leaves in 10 × 5.
fn canopy(n: usize, seed: u64) -> Scene {
    let mut state = seed;
    let mut rnd = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let scale = (n as f64 / 1000.0).sqrt();
    let occluders = (0..n)
        .map(|_| {
            let c = DVec2::new(10.0 * scale * rnd(), 5.0 * scale * rnd());
            let a = PI * rnd();
            let d = DVec2::new(a.cos(), a.sin()) * (0.025 + 0.05 * rnd());
            Segment::new(c - d, c + d)
        })
        .collect();
    Scene { occluders }
}

fn bench_precompute(c: &mut Criterion) {
    let mut group = c.benchmark_group("precompute");
    group.sample_size(10);
    for &n in &[1_000usize, 10_000, 100_000] {
        let scene = canopy(n, 0x5eed_0000 + n as u64);
        let h = Hierarchy::build(&scene, BuildParams::default()).expect("valid canopy");
        group.measurement_time(Duration::from_secs(match n {
            1_000 => 5,
            10_000 => 20,
            _ => 60,
        }));
        group.bench_with_input(BenchmarkId::new("build_hierarchy", n), &scene, |b, s| {
            b.iter(|| Hierarchy::build(black_box(s), BuildParams::default()).expect("valid"))
        });
        group.bench_with_input(BenchmarkId::new("enclosures_n256", n), &h, |b, h| {
            b.iter(|| precompute(black_box(h), PrecomputeParams::default(), None).expect("valid"))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_precompute);
criterion_main!(benches);
