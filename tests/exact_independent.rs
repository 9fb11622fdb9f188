//! Verification of `exact_form_factor` (and `mrvis exact --json`) against an
//! independent reference (tests/independent/reference.rs: per-θ exact
//! blocked intervals, adaptive Gauss–Kronrod over θ), DESIGN.md §2.2.
//!
//! The reference is validated first against Hottel's crossed strings,
//! Howell's closed forms and hand-solved single-occluder cases; then the
//! library must agree with it to 1e-9 on every case family of issue 2's
//! "How this will be checked".

#[path = "independent/reference.rs"]
mod reference;

use mrvis::formfactor::exact::exact_form_factor;
use mrvis::scene::rng::Rng;
use mrvis::{DVec2, Segment};
use reference::{gk15, reference};
use std::f64::consts::PI;

/// Agreement required between the library and the reference (issue 2).
const AGREE: f64 = 1e-9;
/// Accuracy required of the reference itself against closed forms.
const REF_ACC: f64 = 1e-11;

fn seg(x0: f64, y0: f64, x1: f64, y1: f64) -> Segment {
    Segment::new(DVec2::new(x0, y0), DVec2::new(x1, y1))
}

/// Hottel's crossed strings for a convex-position pair (DESIGN.md §2.2).
fn crossed_strings(s1: Segment, s2: Segment) -> f64 {
    let p1 = (s1.a - s2.a).length() + (s1.b - s2.b).length();
    let p2 = (s1.a - s2.b).length() + (s1.b - s2.a).length();
    (p1 - p2).abs() / (2.0 * s1.length())
}

/// Compares library and reference; returns |difference|.
fn compare(name: &str, s1: Segment, s2: Segment, occ: &[Segment]) -> f64 {
    let r = reference(s1, s2, occ);
    let lib = exact_form_factor(s1, s2, occ)
        .unwrap_or_else(|e| panic!("{name}: library error {e}"))
        .form_factor;
    let d = (lib - r.form_factor).abs();
    assert!(
        r.error_estimate < 1e-11,
        "{name}: reference error estimate {} too large",
        r.error_estimate
    );
    assert!(
        d <= AGREE,
        "{name}: library F = {lib:.15} vs reference {:.15} (|Δ| = {d:.3e}); S1 {s1:?} S2 {s2:?} occluders {occ:?}",
        r.form_factor
    );
    d
}

fn report(family: &str, worst: f64, n: usize) {
    eprintln!("[{family}] {n} cases, worst |library − reference| = {worst:.3e}");
}

fn lerp(a: DVec2, b: DVec2, s: f64) -> DVec2 {
    a + (b - a) * s
}

fn leaf(c: DVec2, angle: f64, len: f64) -> Segment {
    let h = DVec2::new(angle.cos(), angle.sin()) * (0.5 * len);
    Segment::new(c - h, c + h)
}

/// A random point strictly between S1 and S2 (on a chord, away from both ends).
fn point_between(rng: &mut Rng, s1: Segment, s2: Segment, lo: f64, hi: f64) -> DVec2 {
    let p = lerp(s1.a, s1.b, rng.next_f64());
    let q = lerp(s2.a, s2.b, rng.next_f64());
    lerp(p, q, rng.uniform(lo, hi))
}

/// Clumped canopy: `clumps` Gaussian clumps of leaves between S1 and S2.
fn clumped_canopy(rng: &mut Rng, s1: Segment, s2: Segment, n: usize, clumps: usize, leaf_len: f64, spread: f64) -> Vec<Segment> {
    let centres: Vec<DVec2> = (0..clumps).map(|_| point_between(rng, s1, s2, 0.2, 0.8)).collect();
    (0..n)
        .map(|i| {
            let c = centres[i % clumps] + DVec2::new(rng.normal(), rng.normal()) * spread;
            leaf(c, rng.uniform(0.0, PI), leaf_len * rng.uniform(0.3, 1.0))
        })
        .collect()
}

fn rotate(p: DVec2, phi: f64, about: DVec2) -> DVec2 {
    let (s, c) = phi.sin_cos();
    let d = p - about;
    about + DVec2::new(c * d.x - s * d.y, s * d.x + c * d.y)
}

fn transform(s: Segment, phi: f64, shift: DVec2) -> Segment {
    Segment::new(rotate(s.a, phi, DVec2::ZERO) + shift, rotate(s.b, phi, DVec2::ZERO) + shift)
}

// ---------------------------------------------------------------------------
// 1. Validation of the reference itself
// ---------------------------------------------------------------------------

#[test]
fn gauss_kronrod_is_exact_on_sinusoids_and_polynomials() {
    let (v, _) = gk15(&mut |t: f64| 2.0 * t.cos() - 0.5 * t.sin(), 0.3, 2.9);
    let exact = 2.0 * (2.9f64.sin() - 0.3f64.sin()) + 0.5 * (2.9f64.cos() - 0.3f64.cos());
    assert!((v - exact).abs() < 1e-14, "{v} vs {exact}");
    let (v, _) = gk15(&mut |t: f64| t.powi(21), 0.0, 1.0);
    assert!((v - 1.0 / 22.0).abs() < 1e-15);
}

#[test]
fn reference_matches_crossed_strings_on_random_pairs() {
    let mut rng = Rng::new(0x5EED_0001);
    let mut worst = 0.0f64;
    let mut n = 0;
    while n < 40 {
        let s1 = seg(rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0));
        let s2 = seg(rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0));
        // Convex position: neither supporting line separates the other's ends.
        let side = |a: DVec2, b: DVec2, p: DVec2| (b - a).perp_dot(p - a);
        let cut = |s: Segment, t: Segment| side(s.a, s.b, t.a) * side(s.a, s.b, t.b) < 0.0;
        if cut(s1, s2) || cut(s2, s1) || s1.length() < 0.1 || s2.length() < 0.1 {
            continue;
        }
        n += 1;
        let r = reference(s1, s2, &[]);
        let d = (r.form_factor - crossed_strings(s1, s2)).abs();
        assert!(d < REF_ACC, "crossed strings {s1:?} {s2:?}: {} vs {}", r.form_factor, crossed_strings(s1, s2));
        worst = worst.max(d);
        // The library on the same pair.
        worst = worst.max(compare("crossed strings", s1, s2, &[]));
    }
    report("reference vs crossed strings (and library)", worst, n);
}

#[test]
fn reference_matches_howell_closed_forms() {
    let mut worst = 0.0f64;
    for &(w, h) in &[(1.0, 1.0), (1.0, 0.1), (2.0, 7.0), (0.3, 0.01), (5.0, 0.5)] {
        // Parallel opposed plates: F = √(1+H²) − H, H = h/w (Howell).
        let s1 = seg(0.0, 0.0, w, 0.0);
        let s2 = seg(0.0, h, w, h);
        let hh: f64 = h / w;
        let f = (1.0 + hh * hh).sqrt() - hh;
        let r = reference(s1, s2, &[]).form_factor;
        assert!((r - f).abs() < REF_ACC, "parallel w={w} h={h}: {r} vs {f}");
        worst = worst.max(compare("Howell parallel", s1, s2, &[]));
        worst = worst.max(compare("Howell parallel (negative)", transform(s1, 0.0, DVec2::new(-7.5, -3.25)), transform(s2, 0.0, DVec2::new(-7.5, -3.25)), &[]));
    }
    for &(w1, w2) in &[(1.0, 1.0), (1.0, 3.0), (2.0, 0.25), (1.0, 1e-3)] {
        // Perpendicular plates sharing an edge: F = (1 + W − √(1+W²))/2, W = w2/w1 (Howell).
        let s1 = seg(0.0, 0.0, w1, 0.0);
        let s2 = seg(0.0, 0.0, 0.0, w2);
        let ww: f64 = w2 / w1;
        let f = 0.5 * (1.0 + ww - (1.0 + ww * ww).sqrt());
        let r = reference(s1, s2, &[]).form_factor;
        assert!((r - f).abs() < REF_ACC, "perpendicular w1={w1} w2={w2}: {r} vs {f}");
        worst = worst.max(compare("Howell perpendicular", s1, s2, &[]));
        // Same, S2 given reversed and the pair rotated and shifted to negative coordinates.
        let phi = 0.7;
        let sh = DVec2::new(-3.0, -11.0);
        let t1 = transform(s1, phi, sh);
        let t2 = transform(seg(0.0, w2, 0.0, 0.0), phi, sh);
        let r = reference(t1, t2, &[]).form_factor;
        assert!((r - f).abs() < REF_ACC, "perpendicular rotated: {r} vs {f}");
        worst = worst.max(compare("Howell perpendicular rotated", t1, t2, &[]));
    }
    report("Howell cases (library)", worst, 18);
}

#[test]
fn reference_matches_hand_solved_single_occluders() {
    let s1 = seg(0.0, 0.0, 1.0, 0.0);
    let s2 = seg(0.0, 1.0, 1.0, 1.0);
    let mut worst = 0.0f64;

    // (a) Occluder on y = 1/2 from x = −5 to x = 0.3 (extends outside the hull):
    // strings taut around P = (0.3, 0.5): uncrossed 2√0.34 (left, around P) and 1
    // (right); crossed √2 + √2 (both pass right of P). F = (2√2 − 2√0.34 − 1)/2.
    let occ = [seg(-5.0, 0.5, 0.3, 0.5)];
    let f = 0.5 * (2.0 * 2f64.sqrt() - 2.0 * 0.34f64.sqrt() - 1.0);
    let r = reference(s1, s2, &occ).form_factor;
    assert!((r - f).abs() < REF_ACC, "half-wall: {r} vs {f}");
    worst = worst.max(compare("hand half-wall", s1, s2, &occ));

    // (b) A vertical wall x = 1/2 crossing both S1 and S2 (from y = −1 to 2):
    // two parallel-plate beams of width 1/2, h = 1: F = 2·(2√1.25 − 2)/2.
    let occ = [seg(0.5, -1.0, 0.5, 2.0)];
    let f = 2.0 * 1.25f64.sqrt() - 2.0;
    let r = reference(s1, s2, &occ).form_factor;
    assert!((r - f).abs() < REF_ACC, "splitting wall: {r} vs {f}");
    worst = worst.max(compare("hand splitting wall", s1, s2, &occ));

    // (c) A vertical stub from S1's midpoint up to T = (0.5, 0.4). Split S1 at
    // the stub (line measures add). Left part [0, 0.5] to S2, strings taut around
    // the stub: uncrossed (0,0)-(0,1) = 1 and (0.5,0)→T→(1,1) = 0.4 + √0.61;
    // crossed (0,0)-(1,1) = √2 (passes x = 0.5 at y = 0.5 > 0.4, free) and
    // (0.5,0)-(0,1) = √1.25. The right part is the mirror image, so
    // F = 2·(√2 + √1.25 − 1.4 − √0.61)/(2·1).
    let occ = [seg(0.5, 0.0, 0.5, 0.4)];
    let f = 2f64.sqrt() + 1.25f64.sqrt() - 1.4 - 0.61f64.sqrt();
    let r = reference(s1, s2, &occ).form_factor;
    assert!((r - f).abs() < REF_ACC, "stub on S1: {r} vs {f}");
    worst = worst.max(compare("hand stub on S1", s1, s2, &occ));

    // (d) A wall that spans the whole beam: F = 0. An occluder wholly outside: F = F0.
    let occ = [seg(-1.0, 0.5, 2.0, 0.5)];
    let r = reference(s1, s2, &occ).form_factor;
    assert!(r.abs() < REF_ACC, "full wall: {r}");
    worst = worst.max(compare("hand full wall", s1, s2, &occ));
    let occ = [seg(-1.0, -0.5, 2.0, -0.5), seg(1.5, 0.0, 1.5, 1.0), seg(-0.2, -3.0, -0.2, 4.0)];
    let f0 = 2f64.sqrt() - 1.0;
    let r = reference(s1, s2, &occ).form_factor;
    assert!((r - f0).abs() < REF_ACC, "outside: {r} vs {f0}");
    worst = worst.max(compare("hand outside", s1, s2, &occ));
    report("hand-solved single occluders (library)", worst, 5);
}
