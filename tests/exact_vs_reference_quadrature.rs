//! Verification of `exact_form_factor` (and `mrvis exact --json`) against an
//! independent reference (tests/support/reference.rs: per-θ exact
//! blocked intervals, adaptive Gauss–Kronrod over θ), docs/design.md §2.2.
//!
//! The reference is validated first against Hottel's crossed strings,
//! Howell's closed forms and hand-solved single-occluder cases; then the
//! library must agree with it to 1e-9 on every case family: clumped
//! canopies, grilles, tilted and touching pairs, occluders near S1 or across
//! the hull, dense walls, moved frames, lattice ties, split pairs and the CLI.

#[path = "support/cli.rs"]
mod cli_common;
#[path = "support/reference.rs"]
mod reference;

use mrvis::formfactor::exact_form_factor;
use mrvis::scene::rng::Rng;
use mrvis::{DVec2, Segment};
use reference::{gk15, reference};
use std::f64::consts::PI;

/// Agreement required between the library and the reference.
const AGREE: f64 = 1e-9;
/// Accuracy required of the reference itself against closed forms.
const REF_ACC: f64 = 1e-11;

fn seg(x0: f64, y0: f64, x1: f64, y1: f64) -> Segment {
    Segment::new(DVec2::new(x0, y0), DVec2::new(x1, y1))
}

/// Hottel's crossed strings for a convex-position pair (docs/design.md §2.2).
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
    if std::env::var_os("MRVIS_TEST_VERBOSE").is_some() {
        eprintln!(
            "  {name}: F = {lib:.15}, reference {:.15}, |Δ| = {d:.2e}, {} occluders, {} pieces",
            r.form_factor,
            occ.len(),
            r.pieces
        );
    }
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
fn clumped_canopy(
    rng: &mut Rng,
    s1: Segment,
    s2: Segment,
    n: usize,
    clumps: usize,
    leaf_len: f64,
    spread: f64,
) -> Vec<Segment> {
    let centres: Vec<DVec2> = (0..clumps)
        .map(|_| point_between(rng, s1, s2, 0.2, 0.8))
        .collect();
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
    Segment::new(
        rotate(s.a, phi, DVec2::ZERO) + shift,
        rotate(s.b, phi, DVec2::ZERO) + shift,
    )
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
        let s1 = seg(
            rng.uniform(-3.0, 3.0),
            rng.uniform(-3.0, 3.0),
            rng.uniform(-3.0, 3.0),
            rng.uniform(-3.0, 3.0),
        );
        let s2 = seg(
            rng.uniform(-3.0, 3.0),
            rng.uniform(-3.0, 3.0),
            rng.uniform(-3.0, 3.0),
            rng.uniform(-3.0, 3.0),
        );
        // Convex position: neither supporting line separates the other's ends.
        let side = |a: DVec2, b: DVec2, p: DVec2| (b - a).perp_dot(p - a);
        let cut = |s: Segment, t: Segment| side(s.a, s.b, t.a) * side(s.a, s.b, t.b) < 0.0;
        if cut(s1, s2) || cut(s2, s1) || s1.length() < 0.1 || s2.length() < 0.1 {
            continue;
        }
        n += 1;
        let r = reference(s1, s2, &[]);
        let d = (r.form_factor - crossed_strings(s1, s2)).abs();
        assert!(
            d < REF_ACC,
            "crossed strings {s1:?} {s2:?}: {} vs {}",
            r.form_factor,
            crossed_strings(s1, s2)
        );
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
        worst = worst.max(compare(
            "Howell parallel (negative)",
            transform(s1, 0.0, DVec2::new(-7.5, -3.25)),
            transform(s2, 0.0, DVec2::new(-7.5, -3.25)),
            &[],
        ));
    }
    for &(w1, w2) in &[(1.0, 1.0), (1.0, 3.0), (2.0, 0.25), (1.0, 1e-3)] {
        // Perpendicular plates sharing an edge: F = (1 + W − √(1+W²))/2, W = w2/w1 (Howell).
        let s1 = seg(0.0, 0.0, w1, 0.0);
        let s2 = seg(0.0, 0.0, 0.0, w2);
        let ww: f64 = w2 / w1;
        let f = 0.5 * (1.0 + ww - (1.0 + ww * ww).sqrt());
        let r = reference(s1, s2, &[]).form_factor;
        assert!(
            (r - f).abs() < REF_ACC,
            "perpendicular w1={w1} w2={w2}: {r} vs {f}"
        );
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
    let occ = [
        seg(-1.0, -0.5, 2.0, -0.5),
        seg(1.5, 0.0, 1.5, 1.0),
        seg(-0.2, -3.0, -0.2, 4.0),
    ];
    let f0 = 2f64.sqrt() - 1.0;
    let r = reference(s1, s2, &occ).form_factor;
    assert!((r - f0).abs() < REF_ACC, "outside: {r} vs {f0}");
    worst = worst.max(compare("hand outside", s1, s2, &occ));
    report("hand-solved single occluders (library)", worst, 5);
}

// ---------------------------------------------------------------------------
// 2. The library against the reference, case family by case family
// ---------------------------------------------------------------------------

/// Facing pairs used by several families: parallel, tilted, non-parallel,
/// different lengths, offset.
fn pairs() -> Vec<(Segment, Segment)> {
    vec![
        (seg(0.0, 0.0, 4.0, 0.0), seg(0.0, 3.0, 4.0, 3.0)),
        (seg(0.0, 0.0, 4.0, 0.0), seg(1.0, 2.5, 3.5, 4.0)),
        (seg(-1.0, -0.5, 3.0, 0.7), seg(4.0, 5.0, -0.5, 3.0)),
        (seg(0.0, 0.0, 1.0, 0.0), seg(3.0, 1.0, 2.0, 4.0)),
    ]
}

#[test]
fn clumped_canopies() {
    let mut worst = 0.0f64;
    let mut n = 0;
    for (k, (s1, s2)) in pairs().into_iter().enumerate() {
        for seed in 0..3u64 {
            let mut rng = Rng::new(1000 + 10 * k as u64 + seed);
            let occ = clumped_canopy(&mut rng, s1, s2, 45, 1 + (seed as usize % 3) * 2, 0.5, 0.25);
            worst = worst.max(compare(
                &format!("canopy pair {k} seed {seed}"),
                s1,
                s2,
                &occ,
            ));
            n += 1;
        }
    }
    report("clumped canopies", worst, n);
}

/// The paper's Fig. 2 grille: two groups of regularly spaced parallel slats.
fn grille(
    x0: f64,
    x1: f64,
    y: f64,
    count: usize,
    slat: f64,
    angle: f64,
    gap_y: f64,
) -> Vec<Segment> {
    let mut out = Vec::new();
    for g in 0..2 {
        let yy = y + g as f64 * gap_y;
        for i in 0..count {
            let x = x0 + (x1 - x0) * (i as f64 + 0.5) / count as f64;
            out.push(leaf(DVec2::new(x, yy), angle + g as f64 * 0.0, slat));
        }
    }
    out
}

#[test]
fn grilles() {
    let mut worst = 0.0f64;
    let mut n = 0;
    let (s1, s2) = (seg(0.0, 0.0, 4.0, 0.0), seg(0.0, 3.0, 4.0, 3.0));
    for &(count, slat, angle) in &[
        (10, 0.3, 0.0),
        (12, 0.35, PI / 2.0),
        (8, 0.5, PI / 4.0),
        (20, 0.19, 0.3),
        (15, 0.2666, PI / 2.0),
    ] {
        let occ = grille(0.0, 4.0, 1.0, count, slat, angle, 1.0);
        worst = worst.max(compare(
            &format!("grille {count} {slat} {angle}"),
            s1,
            s2,
            &occ,
        ));
        n += 1;
    }
    // Hand-made slats exactly parallel to the beam direction (vertical between
    // horizontal plates), some touching S1 or S2, some with collinear ends.
    let mut occ = Vec::new();
    for i in 0..9 {
        let x = 0.4 * (i as f64 + 1.0);
        occ.push(seg(x, 0.5, x, 2.5));
    }
    worst = worst.max(compare("vertical slats", s1, s2, &occ));
    let occ: Vec<Segment> = (0..9)
        .map(|i| {
            seg(
                0.4 * (i as f64 + 1.0),
                0.0,
                0.4 * (i as f64 + 1.0),
                1.0 + 0.1 * i as f64,
            )
        })
        .collect();
    worst = worst.max(compare("vertical slats from S1", s1, s2, &occ));
    let occ: Vec<Segment> = (0..9)
        .map(|i| seg(0.4 * (i as f64 + 1.0), 1.0, 0.4 * (i as f64 + 1.0), 3.0))
        .collect();
    worst = worst.max(compare("vertical slats to S2", s1, s2, &occ));
    // Horizontal louvres (parallel to S1 and S2), staggered in two rows with overlap.
    let mut occ = Vec::new();
    for i in 0..10 {
        let x = 0.4 * i as f64;
        occ.push(seg(x, 1.0, x + 0.2, 1.0));
        occ.push(seg(x + 0.2, 1.2, x + 0.4, 1.2));
    }
    worst = worst.max(compare("horizontal louvres", s1, s2, &occ));
    // Slats parallel to a tilted beam: S2 shifted so the beam axis is oblique.
    let (t1, t2) = (seg(0.0, 0.0, 2.0, 0.0), seg(3.0, 3.0, 5.0, 3.0));
    let occ: Vec<Segment> = (0..6)
        .map(|i| {
            let b = DVec2::new(0.3 * i as f64 + 0.2, 0.0);
            Segment::new(b + DVec2::new(0.5, 0.5), b + DVec2::new(2.5, 2.5))
        })
        .collect();
    worst = worst.max(compare("slats parallel to oblique beam", t1, t2, &occ));
    n += 5;
    report("grilles", worst, n);
}

#[test]
fn non_parallel_tilted_and_touching_pairs() {
    let mut worst = 0.0f64;
    let mut n = 0;
    let mut rng = Rng::new(77);
    let cfgs = [
        // non-parallel, tilted
        (seg(0.0, 0.0, 3.0, 1.0), seg(0.5, 4.0, 2.0, 2.5)),
        (seg(0.0, 0.0, 2.0, 0.0), seg(2.5, 0.5, 3.0, 3.0)),
        // perpendicular plates sharing an end point, both orientations
        (seg(0.0, 0.0, 3.0, 0.0), seg(0.0, 0.0, 0.0, 2.0)),
        (seg(3.0, 0.0, 0.0, 0.0), seg(0.0, 2.0, 0.0, 0.0)),
        // wedge sharing an end point at 30°
        (
            seg(0.0, 0.0, 3.0, 0.0),
            seg(0.0, 0.0, 2.0 * (PI / 6.0).cos(), 2.0 * (PI / 6.0).sin()),
        ),
        // T-like: the supporting line of S2 cuts S1 (the library splits S1)
        (seg(-2.0, 0.0, 2.0, 0.0), seg(0.0, 0.5, 0.0, 3.0)),
        (seg(-2.0, 0.0, 2.0, 0.0), seg(0.5, 0.5, -0.5, 2.0)),
    ];
    for (k, &(s1, s2)) in cfgs.iter().enumerate() {
        let hull_pts = [s1.a, s1.b, s2.a, s2.b];
        let lo = hull_pts
            .iter()
            .fold(DVec2::splat(f64::MAX), |m, p| m.min(*p));
        let hi = hull_pts
            .iter()
            .fold(DVec2::splat(f64::MIN), |m, p| m.max(*p));
        for seed in 0..2 {
            let occ: Vec<Segment> = (0..40)
                .map(|_| {
                    let c = if seed == 0 {
                        point_between(&mut rng, s1, s2, 0.05, 0.95)
                    } else {
                        DVec2::new(rng.uniform(lo.x, hi.x), rng.uniform(lo.y, hi.y))
                    };
                    leaf(c, rng.uniform(0.0, PI), rng.uniform(0.05, 0.5))
                })
                .collect();
            worst = worst.max(compare(&format!("pair {k} seed {seed}"), s1, s2, &occ));
            n += 1;
        }
        worst = worst.max(compare(&format!("pair {k} unoccluded"), s1, s2, &[]));
        n += 1;
    }
    report("non-parallel / tilted / shared end / T pairs", worst, n);
}

#[test]
fn occluders_very_close_to_s1() {
    let mut worst = 0.0f64;
    let mut n = 0;
    let (s1, s2) = (seg(0.0, 0.0, 2.0, 0.0), seg(0.0, 1.5, 2.0, 1.5));
    for &eps in &[1e-6, 1e-7, 1e-5] {
        // parallel to S1, at distance eps, inside the hull
        let occ = [seg(0.3, eps, 0.9, eps), seg(1.1, eps, 1.9, eps)];
        worst = worst.max(compare(&format!("parallel at {eps}"), s1, s2, &occ));
        // tilted, one end eps above S1
        let occ = [seg(0.5, eps, 0.8, 0.3), seg(1.5, eps, 1.2, 0.01)];
        worst = worst.max(compare(&format!("tilted end at {eps}"), s1, s2, &occ));
        // parallel, eps above S1, extending beyond the ends of S1
        let occ = [seg(-1.0, eps, 0.7, eps), seg(1.3, eps, 3.0, eps)];
        worst = worst.max(compare(&format!("overhanging at {eps}"), s1, s2, &occ));
        // eps below S1 (outside the hull): blocks nothing
        let occ = [seg(0.3, -eps, 1.9, -eps)];
        worst = worst.max(compare(&format!("below S1 at {eps}"), s1, s2, &occ));
        n += 4;
    }
    // Tilted S1 with a canopy layer 1e-6 above it.
    let (t1, t2) = (seg(0.0, 0.0, 2.0, 0.6), seg(0.3, 2.0, 2.2, 1.7));
    let mut rng = Rng::new(4242);
    let u = (t1.b - t1.a).normalize();
    let nrm = DVec2::new(-u.y, u.x);
    let occ: Vec<Segment> = (0..30)
        .map(|_| {
            let s = rng.uniform(0.05, 0.95);
            let p = lerp(t1.a, t1.b, s) + nrm * 1e-6;
            let l = rng.uniform(0.02, 0.1);
            if rng.next_f64() < 0.5 {
                Segment::new(p, p + u * l)
            } else {
                Segment::new(p, p + (u * 0.3 + nrm).normalize() * l)
            }
        })
        .collect();
    worst = worst.max(compare("tilted S1 with layer at 1e-6", t1, t2, &occ));
    n += 1;
    // Occluders lying exactly on S1 (block a null set by convention) and touching it.
    let occ = [
        seg(0.2, 0.0, 0.8, 0.0),
        seg(1.0, 0.0, 1.2, 0.5),
        seg(1.5, 0.0, 1.5, 0.4),
    ];
    worst = worst.max(compare("on / touching S1", s1, s2, &occ));
    n += 1;
    report("occluders very close to S1", worst, n);
}

#[test]
fn occluders_straddling_crossing_and_outside_the_hull() {
    let mut worst = 0.0f64;
    let mut n = 0;
    for (k, (s1, s2)) in pairs().into_iter().enumerate() {
        let c = 0.25 * (s1.a + s1.b + s2.a + s2.b);
        let mut rng = Rng::new(900 + k as u64);
        // Segments centred near the hull boundary (on the side strings, or just
        // outside S1/S2): they straddle the boundary, many cross S1 or S2.
        let occ: Vec<Segment> = (0..14)
            .map(|i| {
                let p = match i % 4 {
                    0 => lerp(s1.a, s2.a, rng.uniform(0.1, 0.9)),
                    1 => lerp(s1.b, s2.b, rng.uniform(0.1, 0.9)),
                    2 => lerp(s1.a, s1.b, rng.uniform(0.0, 1.0)),
                    _ => lerp(s2.a, s2.b, rng.uniform(0.0, 1.0)),
                };
                let l = s1.length().min(s2.length());
                leaf(
                    p + DVec2::new(rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1)) * l,
                    rng.uniform(0.0, PI),
                    rng.uniform(0.1, 0.4) * l,
                )
            })
            .collect();
        let d = compare(&format!("straddling pair {k}"), s1, s2, &occ);
        assert!(
            exact_form_factor(s1, s2, &occ).unwrap().form_factor > 0.01,
            "straddling pair {k}: scene blocks everything"
        );
        worst = worst.max(d);
        // Segments crossing S1 and S2 specifically.
        let occ: Vec<Segment> = (0..12)
            .map(|i| {
                let (s, base) = if i % 2 == 0 { (s1, s2) } else { (s2, s1) };
                let p = lerp(s.a, s.b, rng.uniform(0.1, 0.9));
                let q = lerp(base.a, base.b, rng.uniform(0.1, 0.9));
                let d = (q - p).normalize();
                let dir = rotate(d, rng.uniform(-0.6, 0.6), DVec2::ZERO);
                Segment::new(
                    p - dir * rng.uniform(0.05, 0.5),
                    p + dir * rng.uniform(0.1, 1.0),
                )
            })
            .collect();
        worst = worst.max(compare(&format!("crossing S1/S2 pair {k}"), s1, s2, &occ));
        // Entirely outside the hull: behind S1, behind S2, beside.
        let out = |p: DVec2, rng: &mut Rng| leaf(p, rng.uniform(0.0, PI), 0.3);
        let n1 = (s1.b - s1.a).perp().normalize();
        let n1 = if n1.dot(c - s1.a) > 0.0 { -n1 } else { n1 };
        let n2 = (s2.b - s2.a).perp().normalize();
        let n2 = if n2.dot(c - s2.a) > 0.0 { -n2 } else { n2 };
        let occ: Vec<Segment> = (0..10)
            .flat_map(|_| {
                let a = lerp(s1.a, s1.b, rng.next_f64()) + n1 * rng.uniform(0.2, 1.0);
                let b = lerp(s2.a, s2.b, rng.next_f64()) + n2 * rng.uniform(0.2, 1.0);
                [out(a, &mut rng), out(b, &mut rng)]
            })
            .collect();
        let d = compare(&format!("outside pair {k}"), s1, s2, &occ);
        let lib = exact_form_factor(s1, s2, &occ).unwrap();
        assert!(
            (lib.form_factor - lib.unoccluded).abs() <= AGREE,
            "outside pair {k}: F {} ≠ F0 {}",
            lib.form_factor,
            lib.unoccluded
        );
        worst = worst.max(d);
        n += 3;
    }
    report("straddling / crossing / outside", worst, n);
}

#[test]
fn dense_walls() {
    let mut worst = 0.0f64;
    let mut n = 0;
    let mut rng = Rng::new(31337);
    for (k, (s1, s2)) in pairs().into_iter().enumerate() {
        // A wall of overlapping short segments across the whole beam: F ≈ 0.
        // Pair the ends along the uncrossed strings so the wall spans the beam.
        let (e2a, e2b) = if (s1.a - s2.a).length() + (s1.b - s2.b).length()
            <= (s1.a - s2.b).length() + (s1.b - s2.a).length()
        {
            (s2.a, s2.b)
        } else {
            (s2.b, s2.a)
        };
        let c1 = 0.5 * (s1.a + e2a);
        let c2 = 0.5 * (s1.b + e2b);
        let dir = (c2 - c1).normalize();
        let lo = c1 - dir * 0.5;
        let hi = c2 + dir * 0.5;
        let m = 40;
        let occ: Vec<Segment> = (0..m)
            .map(|i| {
                let p = lerp(lo, hi, i as f64 / (m - 1) as f64);
                let len = 1.5 * (hi - lo).length() / m as f64;
                leaf(
                    p + DVec2::new(rng.uniform(-0.02, 0.02), rng.uniform(-0.02, 0.02)),
                    dir.y.atan2(dir.x) + rng.uniform(-0.3, 0.3),
                    len,
                )
            })
            .collect();
        let d = compare(&format!("dense wall pair {k}"), s1, s2, &occ);
        let f = exact_form_factor(s1, s2, &occ).unwrap().form_factor;
        eprintln!("  dense wall pair {k}: F = {f:.3e}");
        worst = worst.max(d);
        // A dense random canopy (60 leaves).
        let occ = clumped_canopy(&mut rng, s1, s2, 60, 1, 0.6, 0.6);
        worst = worst.max(compare(&format!("dense canopy pair {k}"), s1, s2, &occ));
        n += 2;
    }
    report("dense walls", worst, n);
}

#[test]
fn negative_coordinates_translations_and_rotations() {
    let mut worst = 0.0f64;
    let mut n = 0;
    let (s1, s2) = (seg(0.0, 0.0, 3.0, 0.5), seg(0.5, 2.5, 2.5, 3.0));
    let mut rng = Rng::new(2024);
    let occ = clumped_canopy(&mut rng, s1, s2, 40, 3, 0.4, 0.3);
    let base = reference(s1, s2, &occ).form_factor;
    for &(phi, shift) in &[
        (0.0, DVec2::new(-5.0, -7.0)),
        (0.0, DVec2::new(1e3, -1e3)),
        (0.0, DVec2::new(-1234.5, 987.25)),
        (1.1, DVec2::new(-1e3, -1e3)),
        (PI / 2.0, DVec2::new(-2.0, 0.0)),
        (2.9, DVec2::new(1e3, 1e3)),
    ] {
        let t1 = transform(s1, phi, shift);
        let t2 = transform(s2, phi, shift);
        let to: Vec<Segment> = occ.iter().map(|o| transform(*o, phi, shift)).collect();
        let r = reference(t1, t2, &to).form_factor;
        // The reference itself is invariant (rounding of the 1e3 shift only).
        assert!(
            (r - base).abs() < 1e-10,
            "reference not invariant: {r} vs {base}"
        );
        worst = worst.max(compare(
            &format!("moved φ={phi} shift={shift:?}"),
            t1,
            t2,
            &to,
        ));
        n += 1;
    }
    report(
        "negative coordinates / 1e3 translations / rotations",
        worst,
        n,
    );
}

// ---------------------------------------------------------------------------
// 3. The library's own generators, near-tolerance distances, ties, split pairs
// ---------------------------------------------------------------------------

#[test]
fn library_generators() {
    use mrvis::Aabb;
    use mrvis::scene::generate::{
        CanopyParams, DensityProfile, PaperParams, PeriodicParams, canopy, paper, periodic,
    };
    let mut worst = 0.0f64;
    let mut n = 0;
    // Clumped canopies whose box straddles the hull of tilted, non-parallel pairs.
    let cfgs = [
        (seg(-0.5, 0.0, 0.5, 0.0), seg(-0.5, 2.0, 0.5, 2.0)),
        (seg(-0.6, -0.1, 0.4, 0.2), seg(0.7, 2.1, -0.3, 1.8)),
        (seg(-0.5, 0.0, 0.5, 0.0), seg(-0.5, 0.0, -0.5, 2.0)),
    ];
    for (k, &(s1, s2)) in cfgs.iter().enumerate() {
        for seed in 1..=2u64 {
            let sc = canopy(&CanopyParams {
                seed: seed + 10 * k as u64,
                count: 60,
                region: Aabb::new(DVec2::new(-0.7, 0.1), DVec2::new(0.7, 1.9)),
                leaf_length: 0.15,
                length_jitter: 0.5,
                orientation: 0.3,
                orientation_spread: PI,
                profile: DensityProfile::Clumped {
                    clumps: 3,
                    spread: 0.08,
                },
            })
            .unwrap();
            worst = worst.max(compare(
                &format!("generated canopy pair {k} seed {seed}"),
                s1,
                s2,
                &sc.occluders,
            ));
            n += 1;
        }
    }
    // The paper's setup (fewer leaves so the O(n²)-break reference stays quick).
    for seed in 1..=2 {
        let p = paper(&PaperParams {
            seed,
            leaves: 70,
            leaf_length: 0.1,
        })
        .unwrap();
        worst = worst.max(compare(
            &format!("paper seed {seed}"),
            p.s1,
            p.s2,
            &p.scene.occluders,
        ));
        n += 1;
    }
    // Fig. 2 grilles between two vertical segments (beam along x), aligned,
    // staggered (F ≈ 0) and tilted; slats exactly parallel to S1/S2 at tilt 0.
    let (s1, s2) = (seg(0.0, 0.0, 0.0, 1.0), seg(1.0, 0.0, 1.0, 1.0));
    for &(phase, tilt, duty) in &[
        (0.0, 0.0, 0.5),
        (0.5, 0.0, 0.5),
        (0.25, 0.4, 0.6),
        (0.5, PI / 2.0, 0.5),
        (0.1, 0.0, 1.0),
    ] {
        let sc = periodic(&PeriodicParams {
            slats: 10,
            period: 0.1,
            duty,
            columns: [0.4, 0.6],
            y0: 0.0,
            phase,
            tilt,
        })
        .unwrap();
        worst = worst.max(compare(
            &format!("periodic phase {phase} tilt {tilt} duty {duty}"),
            s1,
            s2,
            &sc.occluders,
        ));
        n += 1;
    }
    report("library generators (canopy, paper, periodic)", worst, n);
}

/// The library treats occluders within 1e-12 × scale of S1's line as lying on
/// it; above that they block. This ladder checks distances from 1e-6 down to
/// 1e-10 (well above the library tolerance and the reference's 1e-13).
#[test]
fn occluders_near_s1_distance_ladder() {
    let mut worst = 0.0f64;
    let mut n = 0;
    let (s1, s2) = (seg(-1.0, -1.0, 1.0, -1.0), seg(-1.0, 1.0, 1.0, 1.0));
    for &eps in &[1e-6, 1e-8, 1e-9, 1e-10, 1e-11] {
        let occ = [
            seg(-0.5, -1.0 + eps, 0.5, -1.0 + eps),
            seg(0.6, -1.0 + eps, 0.8, 1.0 - eps),
        ];
        worst = worst.max(compare(&format!("parallel to S1 at {eps}"), s1, s2, &occ));
        let occ = [seg(-0.5, 1.0 - eps, 0.5, 1.0 - eps)];
        worst = worst.max(compare(&format!("parallel to S2 at {eps}"), s1, s2, &occ));
        // Same, shifted by 1e3 (the distance is still resolved: ulp(1e3) ≈ 1e-13).
        let sh = DVec2::new(-1e3, 1e3);
        let occ = [transform(seg(-0.5, -1.0 + eps, 0.5, -1.0 + eps), 0.0, sh)];
        worst = worst.max(compare(
            &format!("parallel to S1 at {eps}, shifted"),
            transform(s1, 0.0, sh),
            transform(s2, 0.0, sh),
            &occ,
        ));
        n += 3;
    }
    report("near-S1/S2 distance ladder", worst, n);
}

#[test]
fn lattice_ties_and_special_lines() {
    let mut worst = 0.0f64;
    let mut n = 0;
    let (s1, s2) = (seg(0.0, 0.0, 4.0, 0.0), seg(0.0, 4.0, 4.0, 4.0));
    // Integer lattice of unit slats: many collinear triples of end points.
    let mut occ = Vec::new();
    for i in 0..4 {
        for j in 1..4 {
            let (x, y) = (i as f64, j as f64);
            occ.push(if (i + j) % 2 == 0 {
                seg(x, y, x + 0.5, y)
            } else {
                seg(x + 0.5, y, x + 0.5, y + 0.5)
            });
        }
    }
    worst = worst.max(compare("lattice", s1, s2, &occ));
    // 45° slats on the lattice, end points on the diagonals of S1/S2's ends.
    let occ: Vec<Segment> = (0..5)
        .map(|i| seg(i as f64 * 0.8, 1.0, i as f64 * 0.8 + 0.5, 1.5))
        .collect();
    worst = worst.max(compare("lattice 45°", s1, s2, &occ));
    // Occluders along the side strings (hull boundary: null set) and along a
    // diagonal (crossed string: blocks).
    let occ = [seg(0.0, 0.0, 0.0, 4.0), seg(4.0, 1.0, 4.0, 3.0)];
    worst = worst.max(compare("along side strings", s1, s2, &occ));
    let occ = [seg(1.0, 1.0, 3.0, 3.0)];
    worst = worst.max(compare("along a diagonal", s1, s2, &occ));
    // Collinear with S1 but beyond its ends; through S1's end points.
    let occ = [
        seg(-2.0, 0.0, -0.5, 0.0),
        seg(4.5, 0.0, 6.0, 0.0),
        seg(0.0, 0.0, 1.0, 2.0),
        seg(4.0, 0.0, 2.0, 4.0),
    ];
    worst = worst.max(compare("collinear beyond / through ends", s1, s2, &occ));
    // Perpendicular plates sharing a corner, occluders through the corner.
    let (p1, p2) = (seg(0.0, 0.0, 2.0, 0.0), seg(0.0, 0.0, 0.0, 1.5));
    let occ = [
        seg(-0.5, -0.5, 0.5, 0.5),
        seg(0.3, 0.3, 1.0, 0.2),
        seg(0.0, 0.0, 0.8, 0.9),
    ];
    worst = worst.max(compare("corner occluders", p1, p2, &occ));
    n += 6;
    report("lattice ties and special lines", worst, n);
}

#[test]
fn split_pairs_with_occluders_across_the_split() {
    let mut worst = 0.0f64;
    let mut n = 0;
    let mut rng = Rng::new(555);
    let cfgs = [
        // line(S2) cuts S1: T-junction and an S2 end inside the triangle.
        (seg(0.0, 0.0, 4.0, 0.0), seg(1.0, 1.0, 2.0, 0.2)),
        (seg(-2.0, 0.0, 2.0, 0.0), seg(0.0, 0.0, 0.5, 3.0)),
        // line(S1) cuts S2 (S1 is the short one).
        (seg(1.0, 1.0, 2.0, 0.2), seg(0.0, 0.0, 4.0, 0.0)),
    ];
    for (k, &(s1, s2)) in cfgs.iter().enumerate() {
        let lo = s1.a.min(s1.b).min(s2.a).min(s2.b);
        let hi = s1.a.max(s1.b).max(s2.a).max(s2.b);
        for _ in 0..2 {
            let occ: Vec<Segment> = (0..20)
                .map(|_| {
                    leaf(
                        DVec2::new(rng.uniform(lo.x, hi.x), rng.uniform(lo.y, hi.y)),
                        rng.uniform(0.0, PI),
                        rng.uniform(0.1, 0.8),
                    )
                })
                .collect();
            worst = worst.max(compare(&format!("split pair {k}"), s1, s2, &occ));
            n += 1;
        }
        worst = worst.max(compare(&format!("split pair {k} unoccluded"), s1, s2, &[]));
        n += 1;
    }
    report("split (non-convex-position) pairs", worst, n);
}

#[test]
fn cli_exact_json_matches_reference() {
    let (s1, s2) = (seg(-1.0, 0.0, -1.0, 2.0), seg(-3.5, 2.5, -4.0, -0.5));
    let mut rng = Rng::new(99);
    let occ = clumped_canopy(&mut rng, s1, s2, 25, 2, 0.4, 0.2);
    let mut text = String::from("# a clumped canopy for the reference check\n");
    for o in &occ {
        // `{:?}` prints the shortest representation that round-trips exactly.
        text.push_str(&format!(
            "{:?} {:?} {:?} {:?}\n",
            o.a.x, o.a.y, o.b.x, o.b.y
        ));
    }
    let dir = std::env::temp_dir().join(format!("mrvis-reference-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("scene.txt");
    std::fs::write(&file, text).unwrap();
    let out = cli_common::exact(&file, "-1,0,-1,2", "-3.5,2.5,-4,-0.5", &["--json"]);
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        out.status.success(),
        "mrvis exact failed: {}",
        cli_common::stderr(&out)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let f = v["form_factor"].as_f64().unwrap();
    let r = reference(s1, s2, &occ).form_factor;
    let f0 = v["unoccluded"].as_f64().unwrap();
    eprintln!(
        "[cli] form_factor {f:.15} reference {r:.15} |Δ| = {:.3e}; unoccluded {f0:.15}",
        (f - r).abs()
    );
    assert!((f - r).abs() <= AGREE, "CLI F {f} vs reference {r}");
    assert!((f0 - crossed_strings(s1, s2)).abs() <= AGREE);
    assert!(
        f > 0.0 && f < f0,
        "the scene should block some but not all light: F {f}, F0 {f0}"
    );
}

#[test]
fn stress_shallow_crossings_thin_beams_and_long_occluders() {
    let mut worst = 0.0f64;
    let mut n = 0;
    let (s1, s2) = (seg(0.0, 0.0, 2.0, 0.0), seg(0.0, 1.0, 2.0, 1.0));
    // Occluders crossing S1 (or S2) at shallow angles: the part inside the
    // hull is a sliver within 1e-3 .. 1e-4 of S1. (Shallower crossings are
    // ill-conditioned in f64 for any method: the crossing point moves by
    // ~1e-16/angle; the reference's per-θ interpolation then becomes noisy.)
    for &h in &[1e-3, 1e-4] {
        let occ = [seg(0.2, -h, 1.8, h), seg(1.9, 1.0 + h, 0.1, 1.0 - h)];
        worst = worst.max(compare(&format!("shallow crossing {h}"), s1, s2, &occ));
        n += 1;
    }
    // Occluder crossing S1 exactly at its end point, and ends on S1/S2 end points.
    let occ = [
        seg(-0.5, -0.5, 0.5, 0.5),
        seg(2.0, 1.0, 1.0, 0.2),
        seg(2.0, 0.0, 1.5, 0.5),
    ];
    worst = worst.max(compare("through end points", s1, s2, &occ));
    // Very long occluders (1e3) crossing the hull.
    let occ = [seg(-500.0, 0.3, 1.0, 0.35), seg(1.5, -400.0, 1.51, 600.0)];
    worst = worst.max(compare("very long occluders", s1, s2, &occ));
    let occ = [seg(-500.0, -500.0, 500.0, 500.5)];
    worst = worst.max(compare("very long diagonal", s1, s2, &occ));
    // An end of S2 on the supporting line of S1 (outside S1), and a thin,
    // nearly collinear beam.
    let (t1, t2) = (seg(0.0, 0.0, 1.0, 0.0), seg(2.0, 0.0, 3.0, 2.0));
    let occ = [seg(1.5, 0.05, 1.6, 0.3), seg(1.2, -0.1, 1.4, 0.2)];
    worst = worst.max(compare("S2 end on line(S1)", t1, t2, &occ));
    let (t1, t2) = (seg(0.0, 0.0, 1.0, 0.0), seg(2.0, 1e-3, 3.0, 2e-3));
    let occ = [seg(1.5, 0.0, 1.5, 2e-3), seg(1.2, 4e-4, 1.3, 5e-4)];
    worst = worst.max(compare("thin beam", t1, t2, &occ));
    // A tiny S2 far from a long S1.
    let (t1, t2) = (seg(-5.0, 0.0, 5.0, 0.0), seg(0.0, 10.0, 1e-3, 10.0));
    let occ = [seg(-0.1, 5.0, 0.0, 5.0), seg(-3.0, 2.0, -1.0, 2.0)];
    worst = worst.max(compare("tiny S2", t1, t2, &occ));
    n += 6;
    // A larger canopy (150 leaves) on a tilted pair, once.
    let (t1, t2) = (seg(0.0, 0.0, 3.0, 0.5), seg(0.5, 2.5, 2.5, 3.0));
    let mut rng = Rng::new(8080);
    let occ = clumped_canopy(&mut rng, t1, t2, 150, 4, 0.25, 0.3);
    worst = worst.max(compare("150-leaf canopy", t1, t2, &occ));
    n += 1;
    report(
        "stress: shallow crossings, end points, long occluders, thin beams",
        worst,
        n,
    );
}
