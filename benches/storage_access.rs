//! Access time of the storage backends: ns per
//! `upper()` and per `max_over()` at N = 64, 256, 1024, beside a plain
//! `Vec<f32>` index (the baseline: the same cell mapping,
//! `backend::cell_index`, + one load).
//! Inputs: τ̄ of a seeded 300-leaf synthetic canopy, two-sided, each codec
//! at its default slack target (0.004); `haar-k64` with 64 kept
//! coefficients (all of them at N = 64); harmonic with K = 16 harmonics
//! (the shared row table's path), also with its opt-in per-cell cache
//! (`harmonic-k16-cached`), and with K = 24 (past the row table: the
//! index-table path).
// criterion_group!/criterion_main! generate undocumented public functions.
#![allow(missing_docs)]

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use mrvis_storage::synthetic::{SplitMix, canopy};
use mrvis_storage::{AnyFunction, ArcWindow, Circle, CodecSpec, DirectionalFunction, encode, plan};
use mrvis_storage::{Envelope, Target};
use std::hint::black_box;

const QUERIES: usize = 1024;

fn backends(n: usize) -> (Circle, Vec<f32>, Vec<(&'static str, AnyFunction)>) {
    let enc = canopy(300, n, 7).expect("synthetic canopy");
    let d = *enc.domain();
    let baseline: Vec<f32> = enc.hi().iter().map(|&v| v as f32).collect();
    let specs: Vec<(&str, CodecSpec)> = vec![
        ("exact", CodecSpec::Exact),
        (
            "dense-f32",
            CodecSpec::Dense {
                bits: 0,
                downsample: 1,
            },
        ),
        (
            "dense-8bit",
            CodecSpec::Dense {
                bits: 8,
                downsample: 1,
            },
        ),
        ("haar", "haar".parse().expect("codec")),
        // The planner keeps only 0–5 Haar coefficients for this input (its
        // offsets do the work); 64 kept coefficients show the cost of the
        // level walk itself.
        (
            "haar-k64",
            CodecSpec::Haar {
                target: Target::Coefficients(64),
                block_shift: Some(4),
                coeff_step: None,
            },
        ),
        ("d4", "d4".parse().expect("codec")),
        (
            "harmonic-k16",
            CodecSpec::Harmonic {
                continuous: false,
                target: Target::Coefficients(16),
                block_shift: None,
                coeff_step: None,
            },
        ),
        // Beyond the 16 harmonics of the shared row table: the index-table
        // path (K = 24 so that 2K < N at N = 64).
        (
            "harmonic-k24",
            CodecSpec::Harmonic {
                continuous: false,
                target: Target::Coefficients(24),
                block_shift: None,
                coeff_step: None,
            },
        ),
    ];
    let mut fs: Vec<(&'static str, AnyFunction)> = specs
        .into_iter()
        .map(|(name, spec)| {
            let p = plan(&spec, &enc, Envelope::TwoSided).expect("plan");
            (name, encode(&p, &enc).expect("encode"))
        })
        .collect();
    // The same K = 16 function with its opt-in per-cell cache (8 N bytes).
    let cached = fs.iter().find_map(|(name, f)| match f {
        AnyFunction::Harmonic(h) if *name == "harmonic-k16" => {
            Some(AnyFunction::Harmonic(h.clone().with_cell_cache()))
        }
        _ => None,
    });
    fs.extend(cached.map(|f| ("harmonic-k16-cached", f)));
    (d, baseline, fs)
}

fn angles(d: &Circle, seed: u64) -> Vec<f64> {
    let mut r = SplitMix(seed);
    (0..QUERIES).map(|_| r.range(0.0, d.period())).collect()
}

fn windows(d: &Circle, seed: u64) -> Vec<ArcWindow> {
    let mut r = SplitMix(seed);
    // Windows of 1–8 cells (the R1 ladder's typical query), random starts.
    (0..QUERIES)
        .map(|_| {
            let a = r.range(0.0, d.period());
            ArcWindow::new(a, a + r.range(0.0, 8.0) * d.cell_width())
        })
        .collect()
}

fn upper(c: &mut Criterion) {
    let mut g = c.benchmark_group("upper");
    for n in [64usize, 256, 1024] {
        let (d, base, fs) = backends(n);
        let th = angles(&d, 1);
        let w = d.cell_width();
        g.bench_with_input(BenchmarkId::new("vec-f32-baseline", n), &th, |b, th| {
            let mut i = 0;
            b.iter(|| {
                i = (i + 1) % QUERIES;
                let c = mrvis_storage::cell_index(&d, w, black_box(th[i]));
                f64::from(base[c])
            });
        });
        for (name, f) in &fs {
            g.bench_with_input(BenchmarkId::new(*name, n), &th, |b, th| {
                let mut i = 0;
                b.iter(|| {
                    i = (i + 1) % QUERIES;
                    f.upper(black_box(th[i]))
                });
            });
        }
        // The dense backends as concrete types (what an evaluator generic
        // over the trait calls), without the `AnyFunction` dispatch.
        for (name, f) in &fs {
            let AnyFunction::Dense(dense) = f else {
                continue;
            };
            let id = format!("{name}-direct");
            g.bench_with_input(BenchmarkId::new(id, n), &th, |b, th| {
                let mut i = 0;
                b.iter(|| {
                    i = (i + 1) % QUERIES;
                    dense.upper(black_box(th[i]))
                });
            });
        }
    }
    g.finish();
}

fn max_over(c: &mut Criterion) {
    let mut g = c.benchmark_group("max_over");
    for n in [64usize, 256, 1024] {
        let (d, base, fs) = backends(n);
        let ws = windows(&d, 2);
        g.bench_with_input(BenchmarkId::new("vec-f32-baseline", n), &ws, |b, ws| {
            let mut i = 0;
            b.iter(|| {
                i = (i + 1) % QUERIES;
                let s = d.span(black_box(ws[i]));
                s.cells(n)
                    .map(|c| f64::from(base[c]))
                    .fold(f64::NEG_INFINITY, f64::max)
            });
        });
        for (name, f) in &fs {
            g.bench_with_input(BenchmarkId::new(*name, n), &ws, |b, ws| {
                let mut i = 0;
                b.iter(|| {
                    i = (i + 1) % QUERIES;
                    f.max_over(black_box(ws[i]))
                });
            });
        }
    }
    g.finish();
}

criterion_group!(benches, upper, max_over);
criterion_main!(benches);
