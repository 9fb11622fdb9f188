//! Shared test support: proptest strategies (random segment pairs, canopies,
//! grilles) and an independent Monte Carlo line-sampling estimate of the form
//! factor. Include with `mod support;` from any `tests/*.rs` file; other
//! helpers may add files here.
#![allow(dead_code)]

use mrvis::formfactor::Beam;
use mrvis::scene::rng::Rng;
use mrvis::{DVec2, Scene, Segment};
use proptest::prelude::*;

/// A segment from four coordinates.
pub fn seg(x0: f64, y0: f64, x1: f64, y1: f64) -> Segment {
    Segment::new(DVec2::new(x0, y0), DVec2::new(x1, y1))
}

/// A point in `[-r, r]²`.
pub fn arb_point(r: f64) -> impl Strategy<Value = DVec2> {
    (-r..r, -r..r).prop_map(|(x, y)| DVec2::new(x, y))
}

/// A random pair (S1, S2) accepted by [`Beam::new`], not collinear, with
/// lengths ≥ 0.05 and F0 ≥ 1e-3 (ends in `[-1, 1]²` and `[-1, 1]² + (0, 1.5)`).
pub fn arb_segment_pair() -> impl Strategy<Value = (Segment, Segment)> {
    (
        arb_point(1.0),
        arb_point(1.0),
        arb_point(1.0),
        arb_point(1.0),
    )
        .prop_map(|(a, b, c, d)| {
            let up = DVec2::new(0.0, 1.5);
            (Segment::new(a, b), Segment::new(c + up, d + up))
        })
        .prop_filter("supported, non-degenerate pair", |(s1, s2)| {
            s1.length() >= 0.05
                && s2.length() >= 0.05
                && Beam::new(*s1, *s2).is_ok_and(|b| b.unoccluded() >= 1e-3)
        })
}

/// A random canopy: `n` leaves with centres in the box `[lo, hi]`, lengths in
/// `[0.2, 1] · leaf`, any orientation.
pub fn arb_canopy(
    n: std::ops::Range<usize>,
    lo: DVec2,
    hi: DVec2,
    leaf: f64,
) -> impl Strategy<Value = Vec<Segment>> {
    prop::collection::vec(
        (
            0.0..1.0f64,
            0.0..1.0f64,
            0.2..1.0f64,
            0.0..std::f64::consts::PI,
        ),
        n,
    )
    .prop_map(move |v| {
        v.into_iter()
            .map(|(u, w, l, a)| {
                let c = lo + (hi - lo) * DVec2::new(u, w);
                let h = DVec2::new(a.cos(), a.sin()) * (0.5 * l * leaf);
                Segment::new(c - h, c + h)
            })
            .collect()
    })
}

/// A random scene of 1 to `max − 1` leaves `(x, y, length, angle)` in a
/// `w × 3` box (`w ∈ [1, 8)`, lengths in `[0.02, 0.6)`) at the origin or at
/// (−40, 1000).
pub fn arb_leaf_scene(max: usize) -> impl Strategy<Value = Scene> {
    (
        prop::collection::vec(
            (
                0.0..1.0f64,
                0.0..1.0f64,
                0.02..0.6f64,
                0.0..std::f64::consts::PI,
            ),
            1..max,
        ),
        1.0..8.0f64,
        prop_oneof![Just(DVec2::ZERO), Just(DVec2::new(-40.0, 1000.0))],
    )
        .prop_map(|(leaves, w, offset)| Scene {
            occluders: leaves
                .into_iter()
                .map(|(x, y, l, a)| {
                    let c = offset + DVec2::new(x * w, y * 3.0);
                    let d = DVec2::new(a.cos(), a.sin()) * (0.5 * l);
                    Segment::new(c - d, c + d)
                })
                .collect(),
        })
}

/// The paper's Fig. 2 grille as a strategy: two columns of `k` vertical slats
/// of period `p` and duty 1/2 at x = 0.3 and 0.7, the second shifted by a
/// random phase.
pub fn arb_grille() -> impl Strategy<Value = Vec<Segment>> {
    (2usize..12, 0.0..1.0f64).prop_map(|(k, phase)| {
        let p = 1.0 / k as f64;
        let mut v = Vec::new();
        for (x, ph) in [(0.3, 0.0), (0.7, phase)] {
            for i in 0..k {
                let y0 = (i as f64 + ph) * p;
                v.push(seg(x, y0, x, y0 + 0.5 * p));
            }
        }
        v
    })
}

/// Whether segments `p–q` and `r–s` cross properly (strict orientation test).
pub fn segments_cross(p: DVec2, q: DVec2, r: DVec2, s: DVec2) -> bool {
    let o = |a: DVec2, b: DVec2, c: DVec2| (b - a).perp_dot(c - a);
    let (d1, d2) = (o(p, q, r), o(p, q, s));
    let (d3, d4) = (o(r, s, p), o(r, s, q));
    ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
}

/// Where the line `{x : x·n = rho}` meets segment `s`, if it does.
fn line_hits(s: &Segment, n: DVec2, rho: f64) -> Option<DVec2> {
    let (pa, pb) = (s.a.dot(n), s.b.dot(n));
    let den = pb - pa;
    if den == 0.0 {
        return None;
    }
    let u = (rho - pa) / den;
    (0.0..=1.0).contains(&u).then(|| s.a + (s.b - s.a) * u)
}

/// An independent Monte Carlo estimate of the two-sided form factor: `lines`
/// lines sampled uniformly in `(θ, ρ) ∈ [0, π) × [c·n − R, c·n + R]` (c, R the
/// centre and radius of a disc holding S1 ∪ S2), a hit when the line meets S1
/// and S2 and no occluder (unclipped) crosses the chord between them (shrunk
/// by 1e-9 at both ends: the open-chord convention), by brute-force segment
/// intersection. Returns `(estimate, standard deviation)`.
pub fn monte_carlo_form_factor(
    s1: Segment,
    s2: Segment,
    occluders: &[Segment],
    lines: u64,
    seed: u64,
) -> (f64, f64) {
    let c = (s1.a + s1.b + s2.a + s2.b) * 0.25;
    let r = [s1.a, s1.b, s2.a, s2.b]
        .iter()
        .map(|p| (*p - c).length())
        .fold(0.0, f64::max)
        * 1.000_001;
    let mut rng = Rng::new(seed);
    let mut hits = 0u64;
    for _ in 0..lines {
        let theta = rng.uniform(0.0, std::f64::consts::PI);
        let n = DVec2::new(theta.cos(), theta.sin());
        let rho = c.dot(n) + rng.uniform(-r, r);
        let (Some(p1), Some(p2)) = (line_hits(&s1, n, rho), line_hits(&s2, n, rho)) else {
            continue;
        };
        let d = p2 - p1;
        let (q1, q2) = (p1 + d * 1e-9, p2 - d * 1e-9);
        if !occluders.iter().any(|o| segments_cross(q1, q2, o.a, o.b)) {
            hits += 1;
        }
    }
    let area = std::f64::consts::PI * 2.0 * r;
    let p = hits as f64 / lines as f64;
    let scale = area / (2.0 * s1.length());
    (scale * p, scale * (p * (1.0 - p) / lines as f64).sqrt())
}
