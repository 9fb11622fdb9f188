//! What a user would pick instead of a certified answer, beside it, on the
//! pair kinds of docs/measurements.md ("The default precompute, batch
//! queries and exact pieces"): a 10⁴-leaf canopy (leaves 0.0012 long, box
//! [-4,4]×[1,1.6], seed 1), the store the default precompute chooses
//! ([`mrvis::build_auto`]), ε = 1 % of F0.
//!
//! - **certified**: [`mrvis::evaluate`] warm, with its proven bound;
//! - **Monte Carlo**: uniform random lines meeting S1 (`LineSampler`), each
//!   cast from S1 to S2 through a parry2d BVH of the leaves when it meets
//!   S2; `N` lines so that 3σ ≤ ε, with σ from the exact answer
//!   (`σ = sqrt(F (1 − F) / N)`);
//! - **Beer–Lambert**: the turbid-medium estimate with no bound, each line's
//!   transmittance `exp(−G λ ℓ)` with leaf length density λ (total leaf
//!   length over the box area), `G = 2/π` (the mean |cos| of randomly
//!   oriented leaves) and ℓ the line's length inside the box, summed over
//!   the same line samples.
//!
//! `cargo bench --bench alternatives` prints a table (exact, certified, Monte
//! Carlo lines and time to 3σ ≤ ε, Beer–Lambert error), then criterion
//! groups `alternatives/<pair>` with ids `certified`, `monte-carlo-3sigma`.
#![allow(missing_docs)]

use std::f64::consts::PI;
use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use mrvis::scene::rng::Rng;
use mrvis::{Auto, BoundForm, EvalParams, Segment, StoreParams, build_auto, evaluate};
use mrvis::{CanopyParams, DVec2, Scene, canopy, exact_form_factor};
use parry2d_f64::math::Vector;
use parry2d_f64::query::{Ray, RayCast};
use parry2d_f64::shape::Polyline;

fn scene() -> Scene {
    canopy(&CanopyParams {
        count: 10_000,
        leaf_length: 0.0012,
        region: mrvis::Aabb::new(DVec2::new(-4.0, 1.0), DVec2::new(4.0, 1.6)),
        ..CanopyParams::default()
    })
    .expect("the canopy")
}

fn seg(x0: f64, y0: f64, x1: f64, y1: f64) -> Segment {
    Segment::new(DVec2::new(x0, y0), DVec2::new(x1, y1))
}

const PAIRS: [(&str, [f64; 4], [f64; 4]); 5] = [
    (
        "ground-2-wide",
        [-1.0, 0.0, 1.0, 0.0],
        [-1.0, 3.0, 1.0, 3.0],
    ),
    (
        "ground-4-wide",
        [-2.0, 0.0, 2.0, 0.0],
        [-2.0, 3.0, 2.0, 3.0],
    ),
    (
        "ground-0.4-wide",
        [-0.2, 0.0, 0.2, 0.0],
        [-0.2, 3.0, 0.2, 3.0],
    ),
    ("oblique", [-3.0, 0.0, -2.0, 0.0], [2.0, 3.0, 3.0, 3.0]),
    ("in-canopy", [-0.5, 1.3, 0.5, 1.3], [-1.0, 3.0, 1.0, 3.0]),
];

/// Uniform random lines meeting S1 (uniform in the line measure of
/// docs/design.md §2.1 restricted to lines that meet S1, whose total is
/// `2 L1`): a uniform point of S1, and a direction at angle φ to S1 with
/// density `sin φ / 2` on `[0, π)` (`cos φ = 1 − 2U`). The share of them
/// that also meet S2 through no leaf is the two-sided form factor itself,
/// so `σ = sqrt(F (1 − F) / N)`: the sampler a ray-casting user would
/// write, not one drawing lines that miss S1.
struct LineSampler {
    s1: Segment,
    s2: Segment,
}

impl LineSampler {
    fn new(s1: Segment, s2: Segment) -> Self {
        Self { s1, s2 }
    }

    /// The chord from S1 to S2 of the next line, if it meets S2.
    fn next(&self, rng: &mut Rng) -> Option<(DVec2, DVec2)> {
        let d1 = self.s1.b - self.s1.a;
        let p1 = self.s1.a + d1 * rng.uniform(0.0, 1.0);
        let cos_phi: f64 = 1.0 - 2.0 * rng.uniform(0.0, 1.0);
        let sin_phi = (1.0 - cos_phi * cos_phi).max(0.0).sqrt();
        let t = d1 / d1.length();
        let dir = t * cos_phi + t.perp() * sin_phi;
        // Where the line p1 + s·dir meets S2's supporting line, within S2.
        let d2 = self.s2.b - self.s2.a;
        let den = dir.perp_dot(d2);
        if den == 0.0 {
            return None;
        }
        let u = dir.perp_dot(p1 - self.s2.a) / den;
        (0.0..=1.0).contains(&u).then(|| (p1, self.s2.a + d2 * u))
    }
}

/// The leaves as one parry2d polyline of disjoint segments (its BVH).
fn bvh(scene: &Scene) -> Polyline {
    let mut vertices = Vec::with_capacity(2 * scene.occluders.len());
    let mut indices = Vec::with_capacity(scene.occluders.len());
    for (k, o) in scene.occluders.iter().enumerate() {
        vertices.push(Vector::new(o.a.x, o.a.y));
        vertices.push(Vector::new(o.b.x, o.b.y));
        indices.push([2 * k as u32, 2 * k as u32 + 1]);
    }
    Polyline::new(vertices, Some(indices))
}

/// The Monte Carlo estimate from `lines` lines through the BVH.
fn monte_carlo(sampler: &LineSampler, leaves: &Polyline, lines: u64, seed: u64) -> f64 {
    let mut rng = Rng::new(seed);
    let mut visible = 0u64;
    for _ in 0..lines {
        let Some((p1, p2)) = sampler.next(&mut rng) else {
            continue;
        };
        let d = p2 - p1;
        let ray = Ray::new(Vector::new(p1.x, p1.y), Vector::new(d.x, d.y));
        // The open chord: hits within 1e-9 of either end do not block.
        let blocked = leaves
            .cast_local_ray(&ray, 1.0 - 1e-9, true)
            .is_some_and(|t| t > 1e-9);
        if !blocked {
            visible += 1;
        }
    }
    visible as f64 / lines as f64
}

/// The length of the chord `p1 → p2` inside the box `[lo, hi]`.
fn inside_length(p1: DVec2, p2: DVec2, lo: DVec2, hi: DVec2) -> f64 {
    let d = p2 - p1;
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, v, l, h) in [(p1.x, d.x, lo.x, hi.x), (p1.y, d.y, lo.y, hi.y)] {
        if v == 0.0 {
            if p < l || p > h {
                return 0.0;
            }
        } else {
            let (a, b) = ((l - p) / v, (h - p) / v);
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
    }
    (t1 - t0).max(0.0) * d.length()
}

/// The Beer–Lambert estimate from `lines` lines (module docs).
fn beer_lambert(sampler: &LineSampler, scene: &Scene, lines: u64, seed: u64) -> f64 {
    let b = mrvis::Aabb::new(DVec2::new(-4.0, 1.0), DVec2::new(4.0, 1.6));
    let density: f64 = scene.occluders.iter().map(Segment::length).sum::<f64>()
        / ((b.max.x - b.min.x) * (b.max.y - b.min.y));
    let g = 2.0 / PI;
    let mut rng = Rng::new(seed);
    let mut sum = 0.0;
    for _ in 0..lines {
        if let Some((p1, p2)) = sampler.next(&mut rng) {
            sum += (-g * density * inside_length(p1, p2, b.min, b.max)).exp();
        }
    }
    sum / lines as f64
}

fn bench(c: &mut Criterion) {
    let scene = scene();
    let leaves = bvh(&scene);
    let t = Instant::now();
    let built = build_auto(
        &scene,
        &StoreParams::new("dense".parse().expect("codec")),
        Auto::default(),
        None,
    )
    .expect("the default store");
    println!("default store built in {:.1?}:", t.elapsed());
    for r in &built.reasons {
        println!("  chose: {r}");
    }
    println!(
        "{:<16} {:>10} {:>22} {:>18} {:>12} {:>14}",
        "pair", "exact", "certified (bound)", "MC lines (3σ≤ε)", "MC time", "Beer–Lambert"
    );
    let mut group = c.benchmark_group("alternatives");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(10));
    for (name, a, b) in PAIRS {
        let (s1, s2) = (seg(a[0], a[1], a[2], a[3]), seg(b[0], b[1], b[2], b[3]));
        let t = Instant::now();
        let exact = exact_form_factor(s1, s2, &scene.occluders).expect("exact");
        let exact_time = t.elapsed();
        let eps = 0.01 * exact.unoccluded;
        let params = EvalParams::new(eps, BoundForm::Tight);
        let r = evaluate(&built.stored, s1, s2, &params).expect("evaluate");
        assert!((r.form_factor - exact.form_factor).abs() <= r.bound);
        let t = Instant::now();
        let r = evaluate(&built.stored, s1, s2, &params).expect("evaluate");
        let certified_time = t.elapsed();
        let sampler = LineSampler::new(s1, s2);
        let f = exact.form_factor;
        let lines = ((3.0 / eps).powi(2) * f * (1.0 - f)).ceil() as u64;
        let t = Instant::now();
        let mc = monte_carlo(&sampler, &leaves, lines, 7);
        let mc_time = t.elapsed();
        let bl = beer_lambert(&sampler, &scene, 200_000, 7);
        println!(
            "{name:<16} {:>10.2?} {:>10.2?} ({:>5.2} %) {lines:>18} {:>12.2?} {:>+13.2} %   (MC error {:+.2} %)",
            exact_time,
            certified_time,
            100.0 * r.bound / exact.unoccluded,
            mc_time,
            100.0 * (bl - exact.form_factor) / exact.unoccluded,
            100.0 * (mc - exact.form_factor) / exact.unoccluded,
        );
        group.bench_function(format!("{name}/certified"), |bch| {
            bch.iter(|| black_box(evaluate(&built.stored, s1, s2, &params).expect("evaluate")));
        });
        group.bench_function(format!("{name}/monte-carlo-3sigma"), |bch| {
            bch.iter(|| black_box(monte_carlo(&sampler, &leaves, lines, 7)));
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
