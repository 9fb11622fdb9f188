//! The profile form in the regimes most likely to break it: flat and
//! axis-aligned boxes, a single wall covering the beam, occluders on the box
//! edge, K = 2 and 2 fine cells, 1e6 offsets, tiny leaves, Θ crossing 0, π/2
//! and π, pairs in every direction. Each profiled node's profile form alone
//! is judged against the exact form factor of its own occluders, and the
//! profile laws at the angles where rounding bites (cell edges, ulps inside
//! the widened cell).

#[path = "support/eval.rs"]
mod eval_support;

use eval_support::{bounding_box, canopy, diagonal_pair, seg, store_params};
use mrvis::formfactor::exact_form_factor;
use mrvis::formfactor::{BoundForm, EvalParams, evaluate, profile_bound};
use mrvis::scene::rng::Rng;
use mrvis::stored::{StoreParams, encode_prepared, exact_prepared, prepare};
use mrvis::visibility::profile::ProfileParams;
use mrvis::{DVec2, Scene, Segment};
use mrvis_storage::Circle;

const REFERENCE_ACCURACY: f64 = 1e-12;

fn params(cells: usize, leaf: usize, depth: usize, bins: usize, factor: usize) -> StoreParams {
    let mut p = store_params("dense", cells, leaf);
    p.r1_levels = 2;
    p.profile = Some(ProfileParams {
        depth,
        bins,
        factor,
    });
    p
}

/// Checks every profiled node on every pair; returns (checked, worst err/bound).
fn check(scene: &Scene, p: &StoreParams, pairs: &[(Segment, Segment)], what: &str) -> (usize, f64) {
    let prepared = prepare(scene, p, None).unwrap();
    let h = &prepared.hierarchy;
    // The laws at the edges, ulps inside and interior of every fine cell.
    let (_, profiles) = prepared.profiles.as_ref().unwrap();
    for prof in profiles {
        let d = Circle::half_turn(prof.cells).unwrap();
        for c in 0..prof.cells {
            let (a, b) = d.cell_range(c);
            let mut angles = vec![a, b, 0.5 * (a + b), a - 9e-13, b + 9e-13];
            if a > 0.0 {
                angles.push(f64::from_bits(a.to_bits() + 1));
            }
            angles.push(f64::from_bits(b.to_bits() - 1));
            for t in angles {
                let pairs: Vec<(usize, usize)> = (0..prof.bins)
                    .flat_map(|k0| (k0 + 1..=prof.bins).map(move |k1| (k0, k1)))
                    .take(200)
                    .collect();
                let bad = prof.violations_at(h, c, t, &pairs);
                assert!(
                    bad.is_empty(),
                    "{what}: {}",
                    bad[..bad.len().min(5)].join("\n")
                );
            }
        }
    }
    let exact = exact_prepared(&prepared, p).unwrap();
    let dense = encode_prepared(&prepared, p, None).unwrap();
    let nodes = exact.meta().profile.as_ref().unwrap().nodes.clone();
    let (mut checked, mut worst, mut excess) = (0usize, 0.0f64, f64::NEG_INFINITY);
    for &(s1, s2) in pairs {
        let reference = exact_form_factor(s1, s2, &scene.occluders).unwrap();
        for &id in &nodes {
            let f = exact_form_factor(s1, s2, h.occluders_of(id))
                .unwrap()
                .form_factor;
            for (name, b) in [
                ("exact", profile_bound(&exact, s1, s2, id)),
                ("dense", profile_bound(&dense, s1, s2, id)),
            ] {
                let Ok(Some(b)) = b else { continue };
                let err = (b.estimate - f).abs();
                assert!(
                    err <= b.error + REFERENCE_ACCURACY,
                    "{what} {name} node {id} pair {s1:?} {s2:?}: |{} − {f}| = {err:e} > {:e}",
                    b.estimate,
                    b.error
                );
                checked += 1;
                excess = excess.max(err - b.error);
                if b.error > 0.0 {
                    worst = worst.max(err / b.error);
                }
            }
        }
        // The whole evaluator at a tight ε.
        if reference.unoccluded > 1e-9 {
            for eps in [0.3, 0.03, 1e-3] {
                let r = evaluate(
                    &dense,
                    s1,
                    s2,
                    &EvalParams::new(eps * reference.unoccluded, BoundForm::Tight),
                )
                .unwrap();
                let err = (r.form_factor - reference.form_factor).abs();
                assert!(
                    err <= r.bound + REFERENCE_ACCURACY,
                    "{what} evaluate {s1:?} {s2:?} ε {eps}: {err:e} > {:e} ({:?})",
                    r.bound,
                    r.stats
                );
            }
        }
    }
    eprintln!("{what}: {checked} bounds, worst err/bound {worst:.3}, max err − bound {excess:e}");
    (checked, worst)
}

/// Ground/sky pairs (Θ around 0, passing π) and left/right pairs (around π/2)
/// about a band `[x0, x1] × [y0, y1]`, and tilted pairs.
fn pairs_about(rng: &mut Rng, lo: DVec2, hi: DVec2, n: usize) -> Vec<(Segment, Segment)> {
    let (w, ht) = (hi.x - lo.x, hi.y - lo.y);
    let s = w.max(ht);
    let mut v = Vec::new();
    for i in 0..n {
        let t = rng.uniform(0.05, 1.0);
        match i % 3 {
            0 => {
                let (x1, x2) = (rng.uniform(lo.x, hi.x), rng.uniform(lo.x, hi.x));
                let (a, b) = (rng.uniform(0.02, 0.6) * w, rng.uniform(0.02, 0.6) * w);
                let (y1, y2) = (lo.y - t * s, hi.y + rng.uniform(0.05, 1.0) * s);
                v.push((
                    seg(x1 - a, y1 + rng.uniform(-0.1, 0.1) * t * s, x1 + a, y1),
                    seg(x2 + b, y2, x2 - b, y2 + rng.uniform(-0.1, 0.1) * s),
                ));
            }
            1 => {
                let (y1, y2) = (rng.uniform(lo.y, hi.y), rng.uniform(lo.y, hi.y));
                let (a, b) = (rng.uniform(0.02, 0.6) * ht, rng.uniform(0.02, 0.6) * ht);
                let (x1, x2) = (lo.x - t * s, hi.x + rng.uniform(0.05, 1.0) * s);
                v.push((
                    seg(x1, y1 + a, x1 + rng.uniform(-0.1, 0.1) * t * s, y1 - a),
                    seg(x2 + rng.uniform(-0.1, 0.1) * s, y2 - b, x2, y2 + b),
                ));
            }
            // Diagonal pairs: S1 below-left, S2 above-right.
            _ => v.push(diagonal_pair(rng, lo, hi, s, t)),
        }
    }
    v
}

#[test]
fn single_walls_flat_boxes_and_coarse_profiles() {
    let mut rng = Rng::new(11);
    let walls = [
        vec![seg(-5.0, 1.0, 5.0, 1.0)],
        vec![seg(0.3, -2.0, 0.3, 2.0)],
        vec![seg(-1.0, -1.0, 1.0, 1.0)],
        // A wall made of abutting pieces, and one crossing piece.
        (0..8)
            .map(|i| seg(-2.0 + 0.5 * i as f64, 0.5, -1.5 + 0.5 * i as f64, 0.5))
            .chain([seg(0.0, 0.2, 0.0, 0.8)])
            .collect(),
    ];
    for (wi, occ) in walls.into_iter().enumerate() {
        let (blo, bhi) = bounding_box(&occ);
        let scene = Scene { occluders: occ };
        let pairs = pairs_about(&mut rng, blo, bhi, 12);
        for (cells, factor, bins) in [(1, 2, 2), (2, 1, 2), (4, 2, 3), (8, 4, 16)] {
            let p = params(cells, 2, 2, bins, factor);
            check(
                &scene,
                &p,
                &pairs,
                &format!("wall {wi} N {cells}×{factor} K {bins}"),
            );
        }
    }
}

#[test]
fn canopies_offset_tiny_and_on_the_edge() {
    let mut rng = Rng::new(12);
    for (case, off, size, leaf) in [
        (0, 0.0, 1.0, 0.05),
        (1, 1e6, 1.0, 0.05),
        (2, 0.0, 1e-4, 1e-6),
        (3, -3e5, 10.0, 2.0),
    ] {
        let o = DVec2::new(off, 0.7 * off);
        let lo = o + DVec2::new(-size, 0.0);
        let hi = o + DVec2::new(size, 0.4 * size);
        let mut occ = canopy(case as u64, 60, lo, hi, 2.0 * leaf);
        // Occluders along the box edges.
        occ.push(Segment::new(lo, DVec2::new(hi.x, lo.y)));
        occ.push(Segment::new(DVec2::new(hi.x, lo.y + 0.1 * size), hi));
        let (blo, bhi) = bounding_box(&occ);
        let scene = Scene { occluders: occ };
        let pairs = pairs_about(&mut rng, blo, bhi, 12);
        for (cells, factor, bins) in [(2, 1, 2), (16, 2, 8), (8, 8, 64)] {
            let p = params(cells, 4, 2, bins, factor);
            check(
                &scene,
                &p,
                &pairs,
                &format!("canopy {case} N {cells}×{factor} K {bins}"),
            );
        }
    }
}

/// Rotates `v` about the origin by `a`.
fn rot(v: DVec2, a: f64) -> DVec2 {
    let (s, c) = a.sin_cos();
    DVec2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

#[test]
fn rotated_dense_bands_with_close_narrow_pairs() {
    // A dense band rotated by random angles (every quadrant of Θ), pairs
    // close to the band (fast-moving window ends), coarse profiles.
    let mut rng = Rng::new(21);
    for case in 0..6u64 {
        let a = rng.uniform(0.0, std::f64::consts::TAU);
        let occ: Vec<Segment> =
            canopy(case, 150, DVec2::new(-1.0, 0.9), DVec2::new(1.0, 1.1), 0.15)
                .into_iter()
                .map(|s| Segment::new(rot(s.a, a), rot(s.b, a)))
                .collect();
        let scene = Scene { occluders: occ };
        let mut pairs = Vec::new();
        for _ in 0..16 {
            let (x1, x2) = (rng.uniform(-1.2, 1.2), rng.uniform(-1.2, 1.2));
            let (w1, w2) = (rng.uniform(0.01, 1.0), rng.uniform(0.01, 1.0));
            let (y1, y2) = (rng.uniform(0.5, 0.88), rng.uniform(1.12, 1.6));
            let (t1, t2) = (rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3));
            let s1 = Segment::new(
                rot(DVec2::new(x1 - w1, y1 + t1 * w1), a),
                rot(DVec2::new(x1 + w1, y1 - t1 * w1), a),
            );
            let s2 = Segment::new(
                rot(DVec2::new(x2 + w2, y2 + t2 * w2), a),
                rot(DVec2::new(x2 - w2, y2 - t2 * w2), a),
            );
            pairs.push((s1, s2));
        }
        for (cells, factor, bins, leaf) in [(2, 1, 2, 8), (4, 2, 4, 4), (16, 4, 32, 16)] {
            let p = params(cells, leaf, 3, bins, factor);
            check(
                &scene,
                &p,
                &pairs,
                &format!("rotated {case} a {a:.3} N {cells}×{factor} K {bins}"),
            );
        }
    }
}

/// The scene of [`cap_and_beyond_box_end_miss_the_rounded_box_centre`] at
/// x offset `x`: a short flat wall (with `second`, cut in two so that the
/// root is internal), S1 just below its left end, S2 high
/// above. `right` is the wall's right end's offset from `x + a`.
fn offset_wall(x: f64, right: f64, second: bool) -> (Scene, Segment, Segment) {
    let a = 2f64.powi(-17);
    let d = 2f64.powi(-23);
    let wall = if second {
        // The same box, two occluders: the root is internal.
        vec![
            seg(x - a + 2f64.powi(-32), 0.0, x + a - 2f64.powi(-19), 0.0),
            seg(x + a - 2f64.powi(-20), 0.0, x + a + right, 0.0),
        ]
    } else {
        vec![seg(x - a + 2f64.powi(-32), 0.0, x + a + right, 0.0)]
    };
    let s1 = seg(x - 3.0 * a, -d, x - a + 2f64.powi(-26), -d);
    let s2 = seg(x + 0.0625, 1.0, x - 0.0625, 1.0);
    (Scene { occluders: wall }, s1, s2)
}

/// The profile form alone of the root, `(|F̂ − F|, bound)`, with F from the
/// same scene at the origin (the translation by 2^20 is exact).
fn offset_wall_case(right: f64, second: bool) -> (f64, f64) {
    let x0 = (1u64 << 20) as f64;
    let (scene0, a0, b0) = offset_wall(0.0, right, second);
    let (scene, s1, s2) = offset_wall(x0, right, second);
    let truth = exact_form_factor(a0, b0, &scene0.occluders).unwrap();
    let at_offset = exact_form_factor(s1, s2, &scene.occluders).unwrap();
    let p = params(256, 1, 0, 16, 256);
    let prepared = prepare(&scene, &p, None).unwrap();
    let bbox = prepared.hierarchy.node(0).bbox;
    let stored = exact_prepared(&prepared, &p).unwrap();
    let b = profile_bound(&stored, s1, s2, 0).unwrap().expect("inside");
    let err = (b.estimate - truth.form_factor).abs();
    eprintln!(
        "right {right:e} second {second}: (min − c) + half = {:e}; F0 − F = {:e} (at offset {:e}); \
         |F̂ − F| = {err:e}, bound {:e}",
        (bbox.min.x - bbox.center().x) + 0.5 * bbox.extent().x,
        truth.unoccluded - truth.form_factor,
        at_offset.unoccluded - at_offset.form_factor,
        b.error
    );
    if second {
        // The whole evaluator, at an ε the profile form meets.
        let r = evaluate(
            &stored,
            s1,
            s2,
            &EvalParams::new(1.05 * b.error, BoundForm::Tight),
        )
        .unwrap();
        let e = (r.form_factor - truth.form_factor).abs();
        eprintln!(
            "evaluate: |F̂ − F| = {e:e}, bound {:e}, {:?}",
            r.bound, r.stats
        );
        assert!(
            e <= r.bound + REFERENCE_ACCURACY,
            "evaluate: |F̂ − F| = {e:e} > bound {:e}",
            r.bound
        );
    }
    (err, b.error)
}

#[test]
fn cap_and_beyond_box_end_miss_the_rounded_box_centre() {
    // REPRODUCER (fails on main as of 8b2879f). The box centre
    // (min + max)/2 of a wall at x ≈ 2^20 rounds by 2^-33 ≈ 1.16e-10, so
    // in the centred frame the wall's left end lies 1.16e-10 beyond −half,
    // outside [−r, r]. profile_form assumes B ⊆ [−r, r] twice: the cap
    // |W ∩ [−r_hi, r_hi]| and `upper_at(.., s ≥ K) = hi_K`. With a window
    // covering that end and its other end just inside the box, the cap binds
    // and is short by ≈ 1.16e-10·cos θ; F's 1/(2 L1) with L1 ≈ 2.3e-5 turns
    // that into ≈ 4e-7.
    // Control: the right end moved so that min + max is representable (the
    // centre exact): the bound holds.
    let (err, bound) = offset_wall_case(2f64.powi(-32), false);
    assert!(
        err <= bound + REFERENCE_ACCURACY,
        "control: {err:e} > {bound:e}"
    );
    let cases: Vec<_> = [true, false]
        .map(|second| (second, offset_wall_case(2f64.powi(-31), second)))
        .into();
    for (second, (err, bound)) in cases {
        assert!(
            err <= bound + REFERENCE_ACCURACY,
            "rounded centre (second {second}): |F̂ − F| = {err:e} > bound {bound:e}"
        );
    }
}
