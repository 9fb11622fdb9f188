//! The exact reference (docs/design.md §2.2) against closed forms: crossed
//! strings, Howell's catalogue, occluders solved by crossed strings on
//! sub-configurations; and its laws: invariance under rigid motions,
//! monotonicity in the occluder set, conventions at the hull boundary.

mod support;

use mrvis::formfactor::exact_form_factor;
use mrvis::formfactor::{Beam, BoxPlacement};
use mrvis::{Aabb, DVec2, MrvisError, Segment};
use proptest::prelude::*;
use support::{arb_canopy, arb_grille, arb_segment_pair, seg};

const TOL: f64 = 1e-12;

fn ff(s1: Segment, s2: Segment, occ: &[Segment]) -> f64 {
    exact_form_factor(s1, s2, occ).unwrap().form_factor
}

#[test]
fn howell_parallel_opposed_plates() {
    // Howell C-2 (2D): F = √(1 + H²) − H, H = h/w.
    for (w, h) in [(1.0, 1.0), (2.0, 0.5), (0.3, 3.0), (1.0, 1e-3), (5.0, 40.0)] {
        let hh: f64 = h / w;
        let expect = (1.0 + hh * hh).sqrt() - hh;
        let got = ff(seg(0.0, 0.0, w, 0.0), seg(0.0, h, w, h), &[]);
        assert!((got - expect).abs() < TOL, "w {w} h {h}: {got} vs {expect}");
    }
}

#[test]
fn howell_perpendicular_plates_with_a_common_edge() {
    // Howell C-3 (2D): F = (1 + W − √(1 + W²))/2, W = w2/w1.
    for (w1, w2) in [(1.0, 1.0), (1.0, 3.0), (2.5, 0.1), (1.0, 1e-4)] {
        let ww: f64 = w2 / w1;
        let expect = 0.5 * (1.0 + ww - (1.0 + ww * ww).sqrt());
        let got = ff(seg(0.0, 0.0, w1, 0.0), seg(0.0, 0.0, 0.0, w2), &[]);
        assert!((got - expect).abs() < TOL, "{got} vs {expect}");
        // Orientation of the segments does not matter.
        let got = ff(seg(w1, 0.0, 0.0, 0.0), seg(0.0, w2, 0.0, 0.0), &[]);
        assert!((got - expect).abs() < TOL, "{got} vs {expect}");
    }
}

#[test]
fn perpendicular_plates_blocked_by_the_diagonal_from_the_common_corner() {
    // Every chord from (x, 0) to (0, y), x, y ≤ 1, crosses y = x at a distance
    // xy/(x+y) ≤ 1/2 from the corner along each axis: a wall to (0.5, 0.5) blocks all.
    let got = ff(
        seg(0.0, 0.0, 1.0, 0.0),
        seg(0.0, 0.0, 0.0, 1.0),
        &[seg(0.0, 0.0, 0.5, 0.5)],
    );
    assert!(got.abs() < TOL, "{got}");
}

#[test]
fn full_and_dense_walls_block_everything() {
    let (s1, s2) = (seg(0.0, 0.0, 1.0, 0.0), seg(0.2, 1.0, 1.4, 1.3));
    // A dense wall of 200 overlapping short pieces, wider than the hull.
    let wall: Vec<Segment> = (0..200)
        .map(|i| {
            let x = -1.0 + 3.5 * f64::from(i) / 200.0;
            seg(x, 0.5 + 0.001 * f64::from(i % 3), x + 0.03, 0.5)
        })
        .collect();
    assert!(ff(s1, s2, &wall).abs() < TOL);
    // With a gap the wall lets light through, and the gap's share shrinks to 0 with it.
    let mut last = f64::INFINITY;
    for gap in [0.2, 0.05, 0.01, 0.001] {
        let occ = [seg(-1.0, 0.5, 0.5, 0.5), seg(0.5 + gap, 0.5, 3.0, 0.5)];
        let f = ff(s1, s2, &occ);
        assert!(f > 0.0 && f < last, "gap {gap}: {f}");
        last = f;
    }
    assert!(last < 2e-3);
}

#[test]
fn occluders_lying_on_s1_or_s2_block_nothing() {
    let (s1, s2) = (seg(0.0, 0.0, 1.0, 0.0), seg(0.0, 1.0, 1.0, 1.0));
    let f0 = ff(s1, s2, &[]);
    let on = [
        seg(0.1, 0.0, 0.9, 0.0),
        seg(-1.0, 1.0, 2.0, 1.0),
        seg(0.0, 0.0, 0.0, 1.0),
    ];
    assert!((ff(s1, s2, &on) - f0).abs() < TOL);
    // Just inside, the same segment blocks a lot.
    assert!(ff(s1, s2, &[seg(0.1, 1e-9, 0.9, 1e-9)]) < 0.5 * f0);
}

#[test]
fn an_occluder_a_picometre_inside_the_hull_still_blocks() {
    // The "lies on the boundary" tolerance is a rounding allowance (16 ulps
    // of the coordinates), not a modelling choice: 1e-12 inside is geometry.
    // F is continuous in the distance, so 1e-12 and 1e-9 agree to ~1e-9.
    let (s1, s2) = (seg(0.0, 0.0, 1.0, 0.0), seg(1.0, 1.0, 0.0, 1.0));
    let f0 = ff(s1, s2, &[]);
    let near = ff(s1, s2, &[seg(0.2, 1e-12, 0.8, 1e-12)]);
    let inside = ff(s1, s2, &[seg(0.2, 1e-9, 0.8, 1e-9)]);
    assert!(near < 0.5 * f0, "near {near}, F0 {f0}");
    assert!(
        (near - inside).abs() < 1e-8,
        "near {near}, 1e-9 inside {inside}"
    );
}

#[test]
fn unsupported_pairs_are_errors_not_numbers() {
    let cross = exact_form_factor(seg(0.0, 0.0, 1.0, 1.0), seg(0.0, 1.0, 1.0, 0.0), &[]);
    assert!(matches!(cross, Err(MrvisError::Unsupported(_))));
    let overlap = exact_form_factor(seg(0.0, 0.0, 2.0, 0.0), seg(1.0, 0.0, 3.0, 0.0), &[]);
    assert!(matches!(overlap, Err(MrvisError::Unsupported(_))));
    let degenerate = exact_form_factor(seg(0.0, 0.0, 0.0, 0.0), seg(1.0, 0.0, 3.0, 0.0), &[]);
    assert!(matches!(degenerate, Err(MrvisError::BadGeometry(_))));
    let nan = exact_form_factor(
        seg(0.0, 0.0, 1.0, 0.0),
        seg(0.0, 1.0, 1.0, 1.0),
        &[seg(f64::NAN, 0.0, 1.0, 1.0)],
    );
    assert!(matches!(nan, Err(MrvisError::BadGeometry(_))));
    // Collinear disjoint: F = 0.
    let r = exact_form_factor(seg(0.0, 0.0, 1.0, 0.0), seg(2.0, 0.0, 3.0, 0.0), &[]).unwrap();
    assert_eq!((r.form_factor, r.unoccluded), (0.0, 0.0));
}

#[test]
fn split_pairs_add_up() {
    // S2's end inside the triangle of S1 and S2's other end: S1 is split by line(S2).
    let (s1, s2) = (seg(0.0, 0.0, 2.0, 0.0), seg(1.2, 0.5, 0.6, 1.5));
    assert!(Beam::new(s1, s2).is_err());
    let r = exact_form_factor(s1, s2, &[]).unwrap();
    assert_eq!(r.pieces, 2);
    assert!((r.form_factor - r.unoccluded).abs() < TOL);
    assert!((r.unoccluded_crossed_strings - r.unoccluded).abs() < TOL);
    // Reciprocity of the line measure: L1 F12 = L2 F21.
    let back = exact_form_factor(s2, s1, &[]).unwrap();
    assert!((s1.length() * r.form_factor - s2.length() * back.form_factor).abs() < TOL);
}

fn rigid(s: &Segment, phi: f64, t: DVec2) -> Segment {
    let r = DVec2::new(phi.cos(), phi.sin());
    Segment::new(r.rotate(s.a) + t, r.rotate(s.b) + t)
}

/// The two halves of S1 and of S2 on each side of the wall p–q (p ∈ S1, q ∈ S2).
fn halves(s1: Segment, s2: Segment, p: DVec2, q: DVec2) -> [(Segment, Segment); 2] {
    let side = |x: DVec2| (q - p).perp_dot(x - p) > 0.0;
    let (a1, a2) = (Segment::new(s1.a, p), Segment::new(p, s1.b));
    let (b1, b2) = (Segment::new(s2.a, q), Segment::new(q, s2.b));
    if side(s1.a) == side(s2.a) {
        [(a1, b1), (a2, b2)]
    } else {
        [(a1, b2), (a2, b1)]
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// F0 of the sweep equals Hottel's crossed strings.
    #[test]
    fn unoccluded_equals_crossed_strings((s1, s2) in arb_segment_pair()) {
        let r = exact_form_factor(s1, s2, &[]).unwrap();
        prop_assert!((r.form_factor - r.unoccluded).abs() < TOL, "{:?}", r);
        prop_assert!((r.unoccluded_crossed_strings - r.unoccluded).abs() < TOL);
    }

    /// A wall from a point of S1 to a point of S2 splits the beam in two
    /// sub-beams, each solved by crossed strings (also when the wall overhangs
    /// the hull and must be clipped).
    #[test]
    fn wall_between_s1_and_s2_by_crossed_strings(
        (s1, s2) in arb_segment_pair(), u in 0.05..0.95f64, v in 0.05..0.95f64,
        over in 0.0..0.5f64,
    ) {
        let p = s1.a + (s1.b - s1.a) * u;
        let q = s2.a + (s2.b - s2.a) * v;
        let expect: f64 = halves(s1, s2, p, q)
            .iter()
            .map(|(x, y)| {
                let b = Beam::new(*x, *y).unwrap();
                b.unoccluded() * b.length1()
            })
            .sum::<f64>() / s1.length();
        let wall = Segment::new(p - (q - p) * over, q + (q - p) * over);
        let got = ff(s1, s2, &[wall]);
        prop_assert!((got - expect).abs() < TOL, "{} vs {}", got, expect);
    }

    /// Rotating and translating the whole configuration changes nothing.
    #[test]
    fn invariant_under_rigid_motions(
        (s1, s2) in arb_segment_pair(),
        occ in arb_canopy(0..30, DVec2::new(-1.0, -0.5), DVec2::new(1.0, 2.0), 0.4),
        phi in -7.0..7.0f64, tx in -50.0..50.0f64, ty in -50.0..50.0f64,
    ) {
        let f = ff(s1, s2, &occ);
        let t = DVec2::new(tx, ty);
        let moved: Vec<Segment> = occ.iter().map(|o| rigid(o, phi, t)).collect();
        let g = ff(rigid(&s1, phi, t), rigid(&s2, phi, t), &moved);
        prop_assert!((f - g).abs() < TOL, "{} vs {}", f, g);
        prop_assert!(f >= -TOL && f <= exact_form_factor(s1, s2, &[]).unwrap().unoccluded + TOL);
    }

    /// Adding occluders never lets more light through.
    #[test]
    fn monotone_in_the_occluder_set(
        (s1, s2) in arb_segment_pair(),
        occ in arb_canopy(0..20, DVec2::new(-1.0, -0.5), DVec2::new(1.0, 2.0), 0.4),
        extra in arb_canopy(1..10, DVec2::new(-1.0, -0.5), DVec2::new(1.0, 2.0), 0.4),
    ) {
        let f = ff(s1, s2, &occ);
        let mut all = occ.clone();
        all.extend(extra);
        prop_assert!(ff(s1, s2, &all) <= f + TOL);
    }

    /// Θ and W agree: positive windows inside Θ, empty or null ones outside.
    #[test]
    fn theta_range_is_where_the_window_is_open((s1, s2) in arb_segment_pair(), u in 0.0..1.0f64) {
        let b = Beam::new(s1, s2).unwrap();
        let th = b.theta_range().unwrap();
        prop_assert!((0.0..std::f64::consts::PI).contains(&th.start));
        prop_assert!(th.end >= th.start && th.end - th.start <= std::f64::consts::PI);
        let inside = th.start + (th.end - th.start) * (0.001 + 0.998 * u);
        prop_assert!(b.window(inside).len() > 0.0);
        let len = th.end - th.start;
        let outside = th.end + (std::f64::consts::PI - len) * (0.001 + 0.998 * u);
        prop_assert!(b.window(outside).len() <= 1e-12 * b.scale());
    }

    /// `classify` is consistent with `clip`.
    #[test]
    fn classify_agrees_with_clip(
        (s1, s2) in arb_segment_pair(),
        occ in arb_canopy(1..20, DVec2::new(-2.0, -1.0), DVec2::new(2.0, 3.0), 0.3),
        c in support::arb_point(2.0), e in 0.01..1.0f64,
    ) {
        let b = Beam::new(s1, s2).unwrap();
        let bx = Aabb::new(c - DVec2::splat(e), c + DVec2::splat(e));
        let in_box: Vec<&Segment> = occ.iter().filter(|o| bx.contains_box(&o.bounding_box())).collect();
        match b.classify(&bx) {
            BoxPlacement::Inside => for o in in_box { prop_assert_eq!(b.clip(o), Some(*o)); },
            BoxPlacement::Outside => for o in in_box { prop_assert!(b.clip(o).is_none()); },
            BoxPlacement::Straddling => {}
        }
    }

    /// Grilles between side-by-side plates: F ≤ F0, and staggering the second
    /// group never lets more light through than both groups alone.
    #[test]
    fn grilles_are_bounded(g in arb_grille()) {
        let (s1, s2) = (seg(0.0, 0.0, 0.0, 1.0), seg(1.0, 0.0, 1.0, 1.0));
        let f = ff(s1, s2, &g);
        let half = g.len() / 2;
        let f1 = ff(s1, s2, &g[..half]);
        let f2 = ff(s1, s2, &g[half..]);
        prop_assert!(f <= f1.min(f2) + TOL);
        // Recombination (docs/design.md §2.8): F = F1 + F2 − F0 + ε12 with ε12 ≥ 0.
        let f0 = ff(s1, s2, &[]);
        prop_assert!(f >= f1 + f2 - f0 - TOL);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// The kinetic sweep equals the direct event-by-event integration
    /// (`integrate_pieces` with a union rebuilt on every piece) to 1e-12.
    #[test]
    fn sweep_equals_direct_integration(
        (s1, s2) in arb_segment_pair(),
        occ in arb_canopy(0..120, DVec2::new(-1.2, -0.7), DVec2::new(1.2, 2.2), 0.3),
    ) {
        let b = Beam::new(s1, s2).unwrap();
        let clipped: Vec<Segment> = occ.iter().filter_map(|o| b.clip(o)).collect();
        let (sweep, _) = mrvis::formfactor::visible_measure(&b, &clipped);
        let direct = mrvis::formfactor::visible_measure_direct(&b, &clipped).unwrap();
        prop_assert!((sweep - direct).abs() / (2.0 * b.length1()) < TOL, "{} vs {}", sweep, direct);
    }

    /// The same on grilles, whose many collinear end points make simultaneous swaps.
    #[test]
    fn sweep_equals_direct_integration_on_grilles(g in arb_grille(), y in -0.3..0.3f64) {
        let b = Beam::new(seg(0.0, 0.0, 0.0, 1.0), seg(1.0, y, 1.0, 1.0 + y)).unwrap();
        let clipped: Vec<Segment> = g.iter().filter_map(|o| b.clip(o)).collect();
        let (sweep, _) = mrvis::formfactor::visible_measure(&b, &clipped);
        let direct = mrvis::formfactor::visible_measure_direct(&b, &clipped).unwrap();
        prop_assert!((sweep - direct).abs() / (2.0 * b.length1()) < TOL, "{} vs {}", sweep, direct);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]

    /// Slab culling changes nothing: the culled sweep equals one sweep over
    /// all of Θ on dense canopies (where culling removes most leaves) and on
    /// sparse ones.
    #[test]
    fn culled_sweep_equals_single_sweep(
        (s1, s2) in arb_segment_pair(),
        dense in arb_canopy(200..400, DVec2::new(-0.6, 0.3), DVec2::new(0.6, 1.2), 0.15),
        sparse in arb_canopy(50..150, DVec2::new(-1.2, -0.7), DVec2::new(1.2, 2.2), 0.05),
    ) {
        let b = Beam::new(s1, s2).unwrap();
        for occ in [&dense, &sparse] {
            let clipped: Vec<Segment> = occ.iter().filter_map(|o| b.clip(o)).collect();
            let (culled, _) = mrvis::formfactor::visible_measure(&b, &clipped);
            let (single, _) = mrvis::formfactor::visible_measure_single_sweep(&b, &clipped);
            prop_assert!((culled - single).abs() / (2.0 * b.length1()) < TOL, "{} vs {}", culled, single);
        }
    }
}

#[test]
fn post_standing_on_s1_by_taut_crossed_strings() {
    // Unit plates at distance 1, a post (0.5, 0)–(0.5, h) standing on S1. By
    // symmetry F = M, the line measure from S1's left half to S2, which is
    // Hottel's crossed − uncrossed strings pulled taut around the post:
    // uncrossed: 1 and h + √(1/4 + (1−h)²) (up the post, then to (1, 1));
    // crossed: √(5/4), and √2 or, for h > 1/2, √(1/4 + h²) + √(1/4 + (1−h)²).
    // A post taller than the gap is clipped at S2 (h = 1: two separate halves).
    for h_in in [0.05, 0.2, 0.5, 0.7, 0.99, 3.0] {
        let h = f64::min(h_in, 1.0);
        let up = (0.25 + (1.0f64 - h).powi(2)).sqrt();
        let crossed = 1.25f64.sqrt()
            + if h > 0.5 {
                (0.25 + h * h).sqrt() + up
            } else {
                2f64.sqrt()
            };
        let uncrossed = 1.0 + h + up;
        let expect = crossed - uncrossed;
        let got = ff(
            seg(0.0, 0.0, 1.0, 0.0),
            seg(0.0, 1.0, 1.0, 1.0),
            &[seg(0.5, 0.0, 0.5, h_in)],
        );
        assert!((got - expect).abs() < TOL, "h {h_in}: {got} vs {expect}");
    }
}
