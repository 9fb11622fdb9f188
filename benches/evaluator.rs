//! Queries per second of the error-bounded evaluator (RFormFactor) at
//! ε = 30%, 10%, 1%, 0.1% of F0 on canopies of 10³ and 10⁴ occluders, a ground
//! segment under the canopy and a sky segment above it, beside the exact
//! reference on the same queries (the baseline).
//!
//! `cargo bench --bench evaluator`; groups `evaluator/<size>` with ids
//! `exact-reference` and `<backend>-<form>-eps<pct>`; `dense-refined` is
//! dense with the top four levels' enclosures refined
//! ([`mrvis::visibility::refine`]), `dense-profiled` dense with the root's
//! cumulative blocked profile ([`mrvis::visibility::profile`], 1024 bins on
//! 64 fine cells per cell; tight form only).
#![allow(missing_docs)]

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use mrvis::formfactor::exact_form_factor;
use mrvis::formfactor::{BoundForm, EvalParams, evaluate};
use mrvis::scene::rng::Rng;
use mrvis::stored::{StoreParams, encode_prepared, prepare};
use mrvis::visibility::profile::ProfileParams;
use mrvis::visibility::refine::RefineParams;
use mrvis::{DVec2, Scene, Segment};
use std::hint::black_box;
use std::time::Duration;

/// A canopy band `[-4, 4] × [1, 1.6]` with `n` leaves of mean length `12/n`
/// (about one expected crossing across the band: `F/F0 ≈ 0.3–0.5`).
fn canopy(n: usize, seed: u64) -> Scene {
    let mut r = Rng::new(seed);
    let w = 4.0;
    let leaf = 16.0 / n as f64;
    let occluders = (0..n)
        .map(|_| {
            let c = DVec2::new(r.uniform(-w, w), r.uniform(1.0, 1.6));
            let a = r.uniform(0.0, std::f64::consts::PI);
            let h = DVec2::new(a.cos(), a.sin()) * (0.5 * leaf * r.uniform(0.5, 1.0));
            Segment::new(c - h, c + h)
        })
        .collect();
    Scene { occluders }
}

/// Ground segments under the canopy and sky segments above it.
fn queries(seed: u64, k: usize) -> Vec<(Segment, Segment)> {
    let mut r = Rng::new(seed);
    (0..k)
        .map(|_| {
            let x = r.uniform(-1.5, 1.5);
            let g = r.uniform(0.2, 0.6);
            let s = r.uniform(0.5, 1.5);
            let xs = x + r.uniform(-0.5, 0.5);
            (
                Segment::new(DVec2::new(x - g, 0.0), DVec2::new(x + g, 0.0)),
                Segment::new(DVec2::new(xs + s, 3.0), DVec2::new(xs - s, 3.0)),
            )
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let qs = queries(99, 8);
    for &n in &[1_000usize, 10_000] {
        let scene = canopy(n, 7);
        let params = StoreParams::new("dense".parse().expect("codec"));
        let prepared = prepare(&scene, &params, None).expect("prepare");
        let mut group = c.benchmark_group(format!("evaluator/{n}"));
        group.sample_size(10);
        group.measurement_time(Duration::from_secs(3));
        group.warm_up_time(Duration::from_millis(500));
        let f0s: Vec<f64> = qs
            .iter()
            .map(|&(a, b)| exact_form_factor(a, b, &[]).expect("pair").unoccluded)
            .collect();
        group.bench_function(BenchmarkId::new("exact-reference", n), |b| {
            let mut i = 0;
            b.iter(|| {
                let (s1, s2) = qs[i % qs.len()];
                i += 1;
                black_box(exact_form_factor(s1, s2, black_box(&scene.occluders)).expect("exact"))
            });
        });
        // Haar encoding of 10⁴ occluders takes tens of seconds: dense only there.
        let codecs: &[&str] = if n <= 1_000 {
            &["dense", "haar"]
        } else {
            &["dense"]
        };
        // The refined store (README "Known limits"): the top four levels'
        // enclosures recomputed on 16 fine cells per cell.
        let mut refined_params = params.clone();
        refined_params.refine = Some(RefineParams::default());
        let refined = prepare(&scene, &refined_params, None).expect("prepare refined");
        // The profiled store (README "Speed at tight ε"): the root's
        // cumulative blocked profile, 1024 bins on 64 fine cells per cell
        // (the default 32 leave the narrowest of these pairs above 1 % of F0).
        let mut profiled_params = params.clone();
        profiled_params.profile = Some(ProfileParams {
            factor: 64,
            ..ProfileParams::default()
        });
        let profiled = prepare(&scene, &profiled_params, None).expect("prepare profiled");
        for &codec in codecs.iter().chain(&["dense-refined", "dense-profiled"]) {
            let mut p = params.clone();
            let (name, source) = if let Some(base) = codec.strip_suffix("-refined") {
                (base, &refined)
            } else if let Some(base) = codec.strip_suffix("-profiled") {
                (base, &profiled)
            } else {
                (codec, &prepared)
            };
            p.codec = name.parse().expect("codec");
            let stored = encode_prepared(source, &p, None).expect("encode");
            // Profiles serve the tight form only.
            let forms: &[BoundForm] = if codec.ends_with("-profiled") {
                &[BoundForm::Tight]
            } else {
                &[BoundForm::Tight, BoundForm::Paper]
            };
            for &form in forms {
                for pct in [30.0, 10.0, 1.0, 0.1] {
                    let id = format!("{codec}-{form}-eps{pct}%");
                    group.bench_function(BenchmarkId::new(id, n), |b| {
                        let mut i = 0;
                        b.iter(|| {
                            let k = i % qs.len();
                            i += 1;
                            let (s1, s2) = qs[k];
                            let ep = EvalParams::new(pct / 100.0 * f0s[k], form);
                            black_box(evaluate(&stored, s1, s2, &ep).expect("eval"))
                        });
                    });
                }
            }
        }
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
