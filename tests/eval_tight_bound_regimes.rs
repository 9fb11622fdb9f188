//! The tight form (docs/design.md §2.6 with the stored-value terms of §2.7) and
//! the paper form (§2.5) in the regimes most likely to break them: each
//! node's bound alone ([`cluster_bound`]) is judged against the exact
//! form factor of the node's own occluders, and the whole evaluator against
//! the exact form factor of the scene, on the exact-enclosure store and on
//! the stored backends. Regimes: single and collinear walls (flat boxes),
//! large offsets (2^20, 1e7), tiny leaves and tiny scenes, Θ touching 0, π/2
//! and π, pairs nearly parallel to the walls, receivers close to the
//! cluster, huge clusters and tiny beams, and far-apart pairs.
//!
//! Truth: every scene is drawn on a grid of step `2^-k` so that the shift to
//! the origin (and back) is exact; F is judged in the frame at the origin,
//! where the reference's 1e-12 absolute accuracy is documented.

#[path = "support/eval.rs"]
mod eval_support;

use eval_support::{bounding_box, canopy, diagonal_pair, exact_and_coded, seg, store_params};
use mrvis::formfactor::Beam;
use mrvis::formfactor::exact_form_factor;
use mrvis::formfactor::{BoundForm, EvalParams, cluster_bound, evaluate};
use mrvis::scene::rng::Rng;
use mrvis::stored::{
    Prepared, StoreParams, StoredHierarchy, encode_prepared, exact_prepared, prepare,
};
use mrvis::{DVec2, Scene, Segment};
use mrvis_storage::DirectionalFunction;
use mrvis_storage::{AnyFunction, Circle, Enclosure};
use proptest::prelude::*;
use serde::de::DeserializeOwned;

/// The exact reference's documented accuracy (1e-12 absolute).
const REFERENCE_ACCURACY: f64 = 1e-12;

/// The stored backends judged besides the exact enclosures.
const BACKENDS: [&str; 6] = [
    "dense-f32",
    "dense",
    "dense-rice",
    "dense-arith",
    "haar",
    "harmonic",
];

/// `v` rounded to a multiple of `q` (a power of two), so that `v + offset`
/// is exact for offsets that are multiples of `q`.
fn snap(v: f64, q: f64) -> f64 {
    (v / q).round() * q
}

fn snap_seg(s: Segment, q: f64) -> Segment {
    Segment::new(
        DVec2::new(snap(s.a.x, q), snap(s.a.y, q)),
        DVec2::new(snap(s.b.x, q), snap(s.b.y, q)),
    )
}

fn shift(s: Segment, by: DVec2) -> Segment {
    Segment::new(s.a + by, s.b + by)
}

/// Worst observations of one check.
#[derive(Clone, Copy, Debug)]
struct Worst {
    checked: usize,
    /// max |F̂ − F| / bound.
    ratio: f64,
    /// max |F̂ − F| − bound.
    excess: f64,
}

impl Default for Worst {
    fn default() -> Self {
        Self {
            checked: 0,
            ratio: 0.0,
            excess: f64::NEG_INFINITY,
        }
    }
}

impl Worst {
    fn add(&mut self, err: f64, bound: f64) {
        self.checked += 1;
        if bound > 0.0 {
            self.ratio = self.ratio.max(err / bound);
        }
        self.excess = self.excess.max(err - bound);
    }
    fn merge(&mut self, o: Worst) {
        self.checked += o.checked;
        self.ratio = self.ratio.max(o.ratio);
        self.excess = self.excess.max(o.excess);
    }
}

/// A scene at the origin (coordinates on the grid `q`) and pairs, judged at
/// `offset` (a multiple of `q`, so the shift is exact).
struct Case {
    scene0: Scene,
    pairs0: Vec<(Segment, Segment)>,
    offset: DVec2,
}

impl Case {
    fn new(occ: Vec<Segment>, pairs: Vec<(Segment, Segment)>, offset: DVec2, q: f64) -> Self {
        let scene0 = Scene {
            occluders: occ
                .into_iter()
                .map(|s| snap_seg(s, q))
                .filter(|s| s.a != s.b)
                .collect(),
        };
        let pairs0 = pairs
            .into_iter()
            .map(|(a, b)| (snap_seg(a, q), snap_seg(b, q)))
            .filter(|(a, b)| {
                a.a != a.b && b.a != b.b && Beam::new(*a, *b).is_ok_and(|x| x.unoccluded() > 0.0)
            })
            .collect();
        Self {
            scene0,
            pairs0,
            offset,
        }
    }

    fn scene(&self) -> Scene {
        Scene {
            occluders: self
                .scene0
                .occluders
                .iter()
                .map(|s| shift(*s, self.offset))
                .collect(),
        }
    }
}

/// Checks one node's bounds on one store, the tight form into `tight` and
/// the paper form into `paper` (each merged into the worst seen so far).
#[allow(clippy::too_many_arguments)]
fn judge_node<F>(
    (tight, paper): (&mut Worst, &mut Worst),
    stored: &StoredHierarchy<F>,
    name: &str,
    s1: Segment,
    s2: Segment,
    node: u32,
    truth: f64,
    what: &str,
) where
    F: DirectionalFunction<Domain = Circle> + DeserializeOwned,
{
    for (form, worst) in [(BoundForm::Tight, tight), (BoundForm::Paper, paper)] {
        let Ok(Some(b)) = cluster_bound(stored, s1, s2, node, form) else {
            continue;
        };
        let err = (b.estimate - truth).abs();
        assert!(
            err <= b.error + REFERENCE_ACCURACY,
            "{what} {name} {form} node {node} pair {s1:?} {s2:?}: |F̂ − F| = |{} − {truth}| = {err:e} > bound {:e}",
            b.estimate,
            b.error
        );
        worst.add(err, b.error);
    }
}

/// Judges every node of the hierarchy on every pair, on the exact store and
/// on `backends`, with the tight (and paper) forms; and the whole evaluator
/// at three ε. Returns the worst (tight, paper) observations.
fn judge(
    case: &Case,
    cells: usize,
    leaf: usize,
    backends: &[&str],
    whole: bool,
    what: &str,
) -> (Worst, Worst) {
    let scene = case.scene();
    let mut p = store_params("exact", cells, leaf);
    p.r1_levels = 4;
    let (prepared, exact, coded) = exact_and_coded(&scene, &p, backends);
    let h = &prepared.hierarchy;
    let (mut tight, mut paper) = (Worst::default(), Worst::default());
    for &(a0, b0) in &case.pairs0 {
        let (s1, s2) = (shift(a0, case.offset), shift(b0, case.offset));
        if Beam::new(s1, s2).is_err() {
            continue;
        }
        for id in 0..h.len() as u32 {
            // F_C at the origin (the occluders shifted back exactly).
            let occ0: Vec<Segment> = h
                .occluders_of(id)
                .iter()
                .map(|s| shift(*s, -case.offset))
                .collect();
            let truth = exact_form_factor(a0, b0, &occ0).unwrap().form_factor;
            judge_node(
                (&mut tight, &mut paper),
                &exact,
                "exact",
                s1,
                s2,
                id,
                truth,
                what,
            );
            for (name, st) in &coded {
                judge_node((&mut tight, &mut paper), st, name, s1, s2, id, truth, what);
            }
        }
        if !whole {
            continue;
        }
        // The whole evaluator.
        let reference = exact_form_factor(a0, b0, &case.scene0.occluders).unwrap();
        let f0 = reference.unoccluded;
        for frac in [0.3, 0.03, 1e-3] {
            for form in [BoundForm::Tight, BoundForm::Paper] {
                let stores: Vec<(&str, mrvis::formfactor::EvalResult)> = std::iter::once((
                    "exact",
                    evaluate(&exact, s1, s2, &EvalParams::new(frac * f0, form)).unwrap(),
                ))
                .chain(coded.iter().map(|(n, st)| {
                    (
                        *n,
                        evaluate(st, s1, s2, &EvalParams::new(frac * f0, form)).unwrap(),
                    )
                }))
                .collect();
                for (name, r) in stores {
                    let err = (r.form_factor - reference.form_factor).abs();
                    assert!(
                        err <= r.bound + REFERENCE_ACCURACY,
                        "{what} evaluate {name} {form} ε {frac}·F0 pair {s1:?} {s2:?}: \
                         |F̂ − F| = {err:e} > bound {:e} ({:?})",
                        r.bound,
                        r.stats
                    );
                    match form {
                        BoundForm::Tight => tight.add(err, r.bound),
                        BoundForm::Paper => paper.add(err, r.bound),
                    }
                }
            }
        }
    }
    eprintln!(
        "{what}: tight {} checks, worst |F̂−F|/bound {:.3}, max |F̂−F|−bound {:e}; \
         paper {} checks, worst {:.3}, max excess {:e}",
        tight.checked, tight.ratio, tight.excess, paper.checked, paper.ratio, paper.excess
    );
    (tight, paper)
}

/// Pairs about the band `[lo, hi]` (at the origin): ground/sky (Θ about 0,
/// crossing π), left/right (Θ about π/2), diagonal, receivers close to the
/// band, pairs symmetric about an axis (Θ centred on 0 or π/2 exactly), and
/// pairs nearly parallel to the band.
fn pairs_about(rng: &mut Rng, lo: DVec2, hi: DVec2, n: usize) -> Vec<(Segment, Segment)> {
    let (w, ht) = (hi.x - lo.x, hi.y - lo.y);
    let s = w.max(ht).max(1e-300);
    let c = (lo + hi) * 0.5;
    let mut v = Vec::new();
    for i in 0..n {
        let t = rng.uniform(0.02, 1.0);
        match i % 6 {
            0 => {
                let (x1, x2) = (rng.uniform(lo.x, hi.x), rng.uniform(lo.x, hi.x));
                let (a, b) = (rng.uniform(0.02, 0.6) * s, rng.uniform(0.02, 0.6) * s);
                let (y1, y2) = (lo.y - t * s, hi.y + rng.uniform(0.02, 1.0) * s);
                v.push((seg(x1 - a, y1, x1 + a, y1), seg(x2 + b, y2, x2 - b, y2)));
            }
            1 => {
                let (y1, y2) = (rng.uniform(lo.y, hi.y), rng.uniform(lo.y, hi.y));
                let (a, b) = (rng.uniform(0.02, 0.6) * s, rng.uniform(0.02, 0.6) * s);
                let (x1, x2) = (lo.x - t * s, hi.x + rng.uniform(0.02, 1.0) * s);
                v.push((seg(x1, y1 + a, x1, y1 - a), seg(x2, y2 - b, x2, y2 + b)));
            }
            2 => v.push(diagonal_pair(rng, lo, hi, s, t)),
            3 => {
                // Symmetric about the vertical through the centre: Θ = [π − δ, π + δ].
                let (a, b) = (rng.uniform(0.01, 0.8) * s, rng.uniform(0.01, 0.8) * s);
                let (y1, y2) = (lo.y - 1e-3 * t * s, hi.y + 1e-3 * s);
                v.push((seg(c.x - a, y1, c.x + a, y1), seg(c.x + b, y2, c.x - b, y2)));
            }
            4 => {
                // Symmetric about the horizontal through the centre: Θ about π/2.
                let (a, b) = (rng.uniform(0.01, 0.8) * s, rng.uniform(0.01, 0.8) * s);
                let (x1, x2) = (lo.x - 1e-3 * t * s, hi.x + 1e-3 * s);
                v.push((seg(x1, c.y + a, x1, c.y - a), seg(x2, c.y - b, x2, c.y + b)));
            }
            _ => {
                // Nearly parallel to the band, close to it: long, thin beams.
                let e = rng.uniform(1e-4, 0.05) * s;
                let x1 = lo.x - rng.uniform(0.0, 0.5) * s;
                let x2 = hi.x + rng.uniform(0.0, 0.5) * s;
                v.push((
                    seg(x1 + rng.uniform(0.1, 0.5) * s, lo.y - e, x1, lo.y - e),
                    seg(x2 - rng.uniform(0.1, 0.5) * s, hi.y + e, x2, hi.y + e),
                ));
            }
        }
    }
    v
}

// ---------------------------------------------------------------------------
// Reproducers: far-apart pairs and Hottel's crossed strings.
// ---------------------------------------------------------------------------

/// F0 of a pair by crossed strings, each difference of lengths computed as
/// `(|u|² − |v|²)/(|u| + |v|)` with `|u|² − |v|² = (u − v)·(u + v)`, which
/// has no cancellation (the independent judge of the reproducers below).
fn stable_unoccluded(s1: Segment, s2: Segment) -> f64 {
    let diff = |p: DVec2, c: DVec2, d: DVec2| {
        // |p − c| − |p − d| = ((d − c)·(2p − c − d)) / (|p − c| + |p − d|)
        let (u, v) = (p - c, p - d);
        (d - c).dot(u + v) / (u.length() + v.length())
    };
    // (|a − c| + |b − d|) − (|a − d| + |b − c|)
    let x = diff(s1.a, s2.a, s2.b) + diff(s1.b, s2.b, s2.a);
    x.abs() / (2.0 * s1.length())
}

/// A short S1 (L1 = 1e-3) facing a unit S2 at distance `d`, and one tiny
/// occluder in the middle of the beam.
/// One leaf per occluder on `cells` cells: the store's parameters and its
/// preparation.
fn one_leaf_prepared(occ: Vec<Segment>, codec: &str, cells: usize) -> (StoreParams, Prepared) {
    let scene = Scene { occluders: occ };
    let p = store_params(codec, cells, 1);
    let prepared = prepare(&scene, &p, None).unwrap();
    (p, prepared)
}

/// [`one_leaf_prepared`] with exact enclosures.
fn one_leaf_exact(occ: Vec<Segment>, cells: usize) -> StoredHierarchy<Enclosure<Circle>> {
    let (p, prepared) = one_leaf_prepared(occ, "exact", cells);
    exact_prepared(&prepared, &p).unwrap()
}

/// [`one_leaf_prepared`] stored as dense f32 on 64 cells.
fn one_leaf_f32(occ: Vec<Segment>) -> StoredHierarchy<AnyFunction> {
    let (p, prepared) = one_leaf_prepared(occ, "dense-f32", 64);
    encode_prepared(&prepared, &p, None).unwrap()
}

fn far_pair(d: f64) -> (Segment, Segment, Vec<Segment>) {
    let s1 = seg(0.0, 0.0, 1.0 / 1024.0, 0.0);
    let s2 = seg(1.0, d, 0.0, d);
    let occ = vec![seg(0.25, 0.5 * d, 0.25 + 1.0 / 1024.0, 0.5 * d)];
    (s1, s2, occ)
}

#[test]
fn far_pair_estimate_inherits_the_cancellation_of_crossed_strings() {
    // Regression test (failed before the fix of 2026-12-12). Every estimate of the
    // evaluator is `F0 − (1/2L1)·blocked` with F0 = `Beam::unoccluded()`,
    // Hottel's crossed strings `(p1 − p2)/(2 L1)` (beam.rs ~line 302). For a
    // pair at distance d ≫ L1, p1 and p2 are ≈ 2d and their difference loses
    // ~ε·d/L1 in F0 (relative 1e-3 at d = 1e5, L1 ≈ 1e-3), while the
    // blocked part is integrated exactly and the reported bound (tight form
    // + rounding allowance) knows nothing of it.
    let mut worst = 0.0f64;
    for d in [1e3, 1e4, 1e5] {
        let (s1, s2, occ) = far_pair(d);
        let reference = exact_form_factor(s1, s2, &occ).unwrap();
        let f0_stable = stable_unoccluded(s1, s2);
        let f0_int = exact_form_factor(s1, s2, &[]).unwrap().form_factor;
        // The judges agree with each other.
        assert!(
            (f0_stable - f0_int).abs() <= 1e-12 * f0_int,
            "judges disagree: {f0_stable:e} vs {f0_int:e}"
        );
        let exact = one_leaf_exact(occ, 64);
        let b = cluster_bound(&exact, s1, s2, 0, BoundForm::Tight)
            .unwrap()
            .expect("between the supporting lines");
        let err = (b.estimate - reference.form_factor).abs();
        eprintln!(
            "d {d:e}: F0 crossed strings {:e}, integrated {f0_int:e} (rel. diff {:e}); tight \
             F̂ {:e} F {:e} |F̂ − F| {err:e} bound {:e} ratio {:.3}",
            reference.unoccluded,
            (reference.unoccluded - f0_int) / f0_int,
            b.estimate,
            reference.form_factor,
            b.error,
            err / b.error
        );
        worst = worst.max(err / b.error);
    }
    assert!(
        worst <= 1.0,
        "tight form: |F̂ − F| / bound = {worst:.3} > 1 (the error of F0 is not covered)"
    );
}

#[test]
fn far_pair_evaluate_is_not_honest() {
    // Regression test (failed before the fix of 2026-12-12): the whole evaluator at an ε
    // the tight form accepts for the tiny occluder; same root cause as
    // [`far_pair_estimate_inherits_the_cancellation_of_crossed_strings`].
    let (s1, s2, occ) = far_pair(1e5);
    let reference = exact_form_factor(s1, s2, &occ).unwrap();
    let dense = one_leaf_f32(occ);
    let f0 = stable_unoccluded(s1, s2);
    let mut failures = Vec::new();
    for form in [BoundForm::Tight, BoundForm::Paper] {
        for frac in [0.1, 0.01] {
            let r = evaluate(&dense, s1, s2, &EvalParams::new(frac * f0, form)).unwrap();
            let err = (r.form_factor - reference.form_factor).abs();
            eprintln!(
                "{form} ε {frac}·F0: F̂ {:e} F {:e} |F̂ − F| {err:e} bound {:e} ({} accepted, {} exact leaves)",
                r.form_factor,
                reference.form_factor,
                r.bound,
                r.stats.accepted,
                r.stats.exact_leaves
            );
            if err > r.bound + REFERENCE_ACCURACY {
                failures.push(format!("{form} ε {frac}: {err:e} > {:e}", r.bound));
            }
        }
    }
    assert!(failures.is_empty(), "dishonest bounds: {failures:?}");
}

/// A double-double number `hi + lo` (|lo| ≤ ulp(hi)/2).
#[derive(Clone, Copy)]
struct Dd(f64, f64);

fn two_sum(a: f64, b: f64) -> Dd {
    let s = a + b;
    let bb = s - a;
    Dd(s, (a - (s - bb)) + (b - bb))
}

fn dd_add(x: Dd, y: Dd) -> Dd {
    let s = two_sum(x.0, y.0);
    two_sum(s.0, s.1 + x.1 + y.1)
}

/// `|p − q|` in double-double, for points whose coordinate differences are
/// exact (checked).
fn dd_dist(p: DVec2, q: DVec2) -> Dd {
    let (dx, dy) = (q.x - p.x, q.y - p.y);
    assert!(dx - (q.x - p.x) == 0.0 && q.x - dx == p.x && q.y - dy == p.y);
    let sq = |v: f64| Dd(v * v, v.mul_add(v, -(v * v)));
    let n = dd_add(sq(dx), sq(dy));
    let r = n.0.sqrt();
    // One Newton step: r + (n − r²)/(2r).
    let r2 = sq(r);
    let corr = ((n.0 - r2.0) - r2.1 + n.1) / (2.0 * r);
    two_sum(r, corr)
}

/// F0 by crossed strings in double-double (an independent judge for pairs
/// where the plain f64 formula cancels).
fn dd_unoccluded(s1: Segment, s2: Segment) -> f64 {
    let p1 = dd_add(dd_dist(s1.a, s2.a), dd_dist(s1.b, s2.b));
    let p2 = dd_add(dd_dist(s1.a, s2.b), dd_dist(s1.b, s2.a));
    let d = dd_add(p1, Dd(-p2.0, -p2.1));
    (d.0 + d.1).abs() / (2.0 * s1.length())
}

#[test]
fn near_collinear_pair_exceeds_the_tight_bound_relatively() {
    // Regression test (failed before the fix of 2026-12-12), same root cause as the far
    // pairs: S1 = [0, 1]×{0} and S2 = [2, 3]×{h} nearly collinear (Θ ≈ h
    // wide, F0 ≈ h²/6); crossed strings cancel to a relative error of up to
    // ~ε·4/F0·… (6e-7 at h = 1e-4), while a cluster of one tiny occluder is
    // accepted with a bound of 4e-9·F0. The absolute errors are below the
    // reference's documented 1e-12, so the judge here is relative: the
    // reference's integrated F0 is first checked against crossed strings in
    // double-double arithmetic. (The integrator itself keeps ~1e-11
    // relative here: each piece's ∫ p·n cancels ~|p||π| down to ~h|π|.)
    const JUDGE: f64 = 1e-10;
    let mut worst = 0.0f64;
    for h in [1e-3, 1e-4] {
        let s1 = seg(0.0, 0.0, 1.0, 0.0);
        let s2 = seg(3.0, h, 2.0, h);
        let occ = vec![seg(1.5, 0.5 * h, 1.5, 0.5 * h + 1e-6 * h)];
        let reference = exact_form_factor(s1, s2, &occ).unwrap();
        let f0 = dd_unoccluded(s1, s2);
        assert!(
            (reference.unoccluded - f0).abs() <= JUDGE * f0,
            "judges disagree: integrated {:e} vs double-double {f0:e}",
            reference.unoccluded
        );
        let exact = one_leaf_exact(occ, 256);
        let b = cluster_bound(&exact, s1, s2, 0, BoundForm::Tight)
            .unwrap()
            .expect("between the supporting lines");
        let err = (b.estimate - reference.form_factor).abs();
        let r = evaluate(
            &exact,
            s1,
            s2,
            &EvalParams::new(1e-3 * f0, BoundForm::Tight),
        )
        .unwrap();
        let eval_err = (r.form_factor - reference.form_factor).abs();
        eprintln!(
            "h {h:e}: F0 {f0:e}, crossed strings rel. error {:e}; tight |F̂ − F| {err:e} bound {:e} \
             (ratio {:.2}); evaluate |F̂ − F| {eval_err:e} bound {:e} ({} accepted)",
            (reference.unoccluded_crossed_strings - f0) / f0,
            b.error,
            err / b.error,
            r.bound,
            r.stats.accepted
        );
        worst = worst.max((err - JUDGE * f0) / b.error);
        worst = worst.max((eval_err - JUDGE * f0) / r.bound);
    }
    assert!(
        worst <= 1.0,
        "|F̂ − F| exceeds the reported bound {worst:.1}-fold (beyond a 1e-10·F0 judge tolerance)"
    );
}

// ---------------------------------------------------------------------------
// Probes that found no violation (they stay as regression tests).
// ---------------------------------------------------------------------------

#[test]
fn walls_flat_boxes_at_offsets() {
    let mut rng = Rng::new(41);
    let walls: Vec<Vec<Segment>> = vec![
        vec![seg(-1.0, 0.5, 1.0, 0.5)],
        vec![seg(0.25, -1.0, 0.25, 1.0)],
        // Collinear pieces with gaps: a flat box with D > 0.
        (0..9)
            .map(|i| seg(-1.0 + 0.25 * i as f64, 0.5, -0.9 + 0.25 * i as f64, 0.5))
            .collect(),
        // A wall tilted by 1e-9: a box 1e-9 thick.
        vec![seg(-1.0, 0.5, 1.0, 0.5 + 1e-9)],
        // A diagonal wall (the box is its square).
        vec![seg(-0.5, 0.0, 0.5, 1.0)],
    ];
    for (wi, occ) in walls.into_iter().enumerate() {
        let (lo, hi) = bounding_box(&occ);
        let pairs = pairs_about(&mut rng, lo, hi, 12);
        for (off, q) in [
            (DVec2::ZERO, 2f64.powi(-40)),
            (DVec2::new(2f64.powi(20), -(2f64.powi(20))), 2f64.powi(-30)),
            (DVec2::new(1e7, 3e6), 2f64.powi(-28)),
        ] {
            let case = Case::new(occ.clone(), pairs.clone(), off, q);
            for (cells, leaf) in [(8, 1), (64, 2)] {
                judge(
                    &case,
                    cells,
                    leaf,
                    &BACKENDS[..2],
                    true,
                    &format!("wall {wi} offset {:e} N {cells} leaf {leaf}", off.x),
                );
            }
        }
    }
}

#[test]
fn tiny_leaves_and_tiny_scenes_at_offsets() {
    let mut rng = Rng::new(42);
    for (ci, off, size, leaf) in [
        (0, 0.0, 1e-4, 1e-6),
        (1, 1e6, 1e-2, 1e-6),
        (2, 2f64.powi(20), 1.0, 1e-6),
        (3, 0.0, 1e-6, 1e-8),
    ] {
        let lo = DVec2::new(-size, 0.0);
        let hi = DVec2::new(size, 0.3 * size);
        let occ = canopy(ci, 40, lo, hi, leaf);
        let pairs = pairs_about(&mut rng, lo, hi, 12);
        let q = if off == 0.0 {
            size * 2f64.powi(-40)
        } else {
            2f64.powi(-30)
        };
        let q = 2f64.powi(q.log2().floor() as i32);
        let case = Case::new(occ, pairs, DVec2::new(off, 0.5 * off), q);
        judge(&case, 64, 4, &BACKENDS, true, &format!("tiny {ci}"));
    }
}

#[test]
fn huge_cluster_tiny_close_beams() {
    // A band 2e4 wide and 1 thick, sparse leaves; small pairs just below and
    // above it (the root box overhangs the beam by 1e4 on both sides).
    let mut rng = Rng::new(43);
    let mut occ = canopy(7, 200, DVec2::new(-1e4, 0.0), DVec2::new(1e4, 1.0), 0.3);
    occ.extend(canopy(
        8,
        40,
        DVec2::new(-2.0, 0.0),
        DVec2::new(2.0, 1.0),
        0.2,
    ));
    let mut pairs = Vec::new();
    for _ in 0..10 {
        let x = rng.uniform(-1.0, 1.0);
        let (a, b) = (rng.uniform(0.01, 0.5), rng.uniform(0.01, 0.5));
        let (e1, e2) = (rng.uniform(1e-6, 0.1), rng.uniform(1e-6, 0.1));
        pairs.push((
            seg(x - a, -e1, x + a, -e1),
            seg(x + b + rng.uniform(-0.2, 0.2), 1.0 + e2, x - b, 1.0 + e2),
        ));
    }
    let case = Case::new(occ, pairs, DVec2::ZERO, 2f64.powi(-38));
    judge(&case, 64, 8, &BACKENDS[..3], true, "huge cluster");
}

#[test]
fn theta_on_cell_edges_and_axes() {
    // Pairs whose Θ ends lie on (within an ulp of) cell edges kπ/N and on
    // 0, π/2, π: S2's ends placed on lines through S1's ends at those angles.
    let occ = canopy(9, 60, DVec2::new(-1.0, 0.4), DVec2::new(1.0, 0.6), 0.1);
    let n = 16usize;
    let mut pairs = Vec::new();
    for k in [0usize, 1, 3, 7, 8, 15] {
        // A line with normal θ_k has direction θ_k + π/2.
        let theta = k as f64 * std::f64::consts::PI / n as f64;
        let dir = DVec2::new(-(theta.sin()), theta.cos());
        if dir.y.abs() < 0.2 {
            continue;
        }
        let d = dir * (1.0 / dir.y);
        let s1 = seg(-0.4, 0.0, 0.4, 0.0);
        // S2's left end on the line from S1's right end with direction d.
        let p = s1.b + d * 1.0;
        pairs.push((s1, Segment::new(p + DVec2::new(0.9, 0.0), p)));
        pairs.push((s1, Segment::new(s1.a + d, s1.a + d - DVec2::new(0.9, 0.0))));
    }
    let case = Case::new(occ, pairs, DVec2::ZERO, 2f64.powi(-50));
    judge(&case, n, 4, &BACKENDS, true, "cell edges");
}

// ---------------------------------------------------------------------------
// A modest proptest over the regimes.
// ---------------------------------------------------------------------------

#[test]
fn node_bounds_sweep_all_backends() {
    // Random canopies, flat and thick bands and walls with gaps, 1e-4..1e2
    // in size, at offsets 0, 2^20, 1e7 and 1e3, random cell counts and leaf
    // sizes; every node's tight and paper bound on the exact store and on
    // one of the eight backends (600 such seeds, ~200k bounds, gave a
    // worst |F̂ − F|/bound of 1 − 4e-7, never above 1).
    const ALL: [&str; 8] = [
        "dense-f32",
        "dense",
        "dense-rice",
        "dense-arith",
        "haar",
        "harmonic",
        "daubechies",
        "harmonic-continuous",
    ];
    let (mut tight, mut paper) = (Worst::default(), Worst::default());
    for seed in 0..24u64 {
        let mut rng = Rng::new(seed * 7 + 1);
        let size = 10f64.powi(rng.below(7) as i32 - 4);
        let flat = rng.below(4);
        let thick = match flat {
            0 => 0.3 * size,
            1 => 1e-9 * size,
            2 => 0.0,
            _ => 2.0 * size,
        };
        let (lo, hi) = (DVec2::new(-size, 0.0), DVec2::new(size, thick));
        let n = 1 + rng.below(30) as usize;
        let mut occ = canopy(seed, n, lo, hi, rng.uniform(0.01, 0.6) * size);
        if flat == 2 {
            occ = occ
                .into_iter()
                .map(|s| seg(s.a.x, 0.0, s.b.x, 0.0))
                .collect();
        }
        let (blo, bhi) = bounding_box(&occ);
        let pairs = pairs_about(&mut rng, blo, bhi, 6);
        let offset = [
            DVec2::ZERO,
            DVec2::new(2f64.powi(20), -(2f64.powi(21))),
            DVec2::new(-1e7, 3e6),
            DVec2::new(1e3, 1e3),
        ][seed as usize % 4];
        let g = (offset.x.abs().max(offset.y.abs()) * f64::EPSILON).max(size * 2f64.powi(-44));
        let case = Case::new(occ, pairs, offset, 2f64.powi(g.log2().ceil() as i32));
        if case.scene0.occluders.is_empty() {
            continue;
        }
        let cells = 1 << (1 + rng.below(8));
        let leaf = 1 + rng.below(5) as usize;
        let backend = ALL[seed as usize % ALL.len()];
        let (t, p) = judge(
            &case,
            cells,
            leaf,
            &[backend],
            false,
            &format!("sweep {seed} {backend} offset {offset:?} size {size:e} flat {flat}"),
        );
        tight.merge(t);
        paper.merge(p);
    }
    eprintln!(
        "sweep: tight {} bounds, worst ratio {:.6}; paper {} bounds, worst ratio {:.6}",
        tight.checked, tight.ratio, paper.checked, paper.ratio
    );
    assert!(tight.checked > 1000 && paper.checked > 1000);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn random_regimes_keep_the_tight_bound(
        seed in 0u64..1_000_000,
        off_kind in 0usize..4,
        scale_exp in -6i32..3,
        n in 1usize..40,
        leaf_rel in 0.01f64..0.5,
        flat in 0usize..3,
        cells_exp in 2u32..7,
        leaf_size in 1usize..6,
    ) {
        let mut rng = Rng::new(seed);
        let size = 10f64.powi(scale_exp);
        let thick = match flat { 0 => 0.3 * size, 1 => 1e-9 * size, _ => 0.0 };
        let lo = DVec2::new(-size, 0.0);
        let hi = DVec2::new(size, thick);
        let mut occ = canopy(seed, n, lo, hi, leaf_rel * size);
        if flat == 2 {
            // All occluders on one line: a wall with gaps.
            occ = occ.into_iter().map(|s| seg(s.a.x, 0.0, s.b.x, 0.0)).collect();
        }
        let (blo, bhi) = bounding_box(&occ);
        let pairs = pairs_about(&mut rng, blo, bhi, 4);
        let offset = match off_kind {
            0 => DVec2::ZERO,
            1 => DVec2::new(1e3, -2e3),
            2 => DVec2::new(2f64.powi(20), 2f64.powi(19)),
            _ => DVec2::new(-1e7, 1e7),
        };
        let ulp_grid = if offset == DVec2::ZERO {
            size * 2f64.powi(-40)
        } else {
            (offset.x.abs().max(offset.y.abs()) * f64::EPSILON).max(size * 2f64.powi(-40))
        };
        let q = 2f64.powi(ulp_grid.log2().ceil() as i32);
        let case = Case::new(occ, pairs, offset, q);
        prop_assume!(!case.scene0.occluders.is_empty() && !case.pairs0.is_empty());
        // The whole evaluator only at the origin: at offsets its exact leaves
        // clip at the offset ([`offset_leaf_crossing_s1_is_clipped_at_the_offset`]).
        let whole = offset == DVec2::ZERO;
        judge(&case, 1 << cells_exp, leaf_size, &BACKENDS[..1], whole, &format!("prop seed {seed} off {off_kind} scale {scale_exp} n {n} leaf {leaf_rel} flat {flat} cells {cells_exp} leafsize {leaf_size}"));
    }
}

#[test]
fn offset_leaf_crossing_s1_is_clipped_at_the_offset() {
    // Regression test (failed before the fix of 2026-12-12). Facing plates 2^-20 apart at
    // (−1e7, 1e7) and one occluder crossing both S1 and S2. The evaluator's
    // exact leaf (recursive.rs `exact_occluders`) clips the occluder to the
    // hull with `Beam::clip` (beam.rs ~line 415) in absolute coordinates:
    // the clipped ends `seg.a + d·t` round to an ulp of 1e7 (1.9e-9), 6e-4
    // of the plates' size, and an end on S1 moves the blocked measure to
    // first order. The rounding allowance (`ROUNDING_PER_TERM · U · w`,
    // U = R|Θ|/(2 L1)) scales with the hull, not with the coordinates, so the
    // reported bound is ~1e-13 while |F̂ − F| ≈ 1e-4. (The exact reference
    // clips the same way, so it is judged here on the same scene at the
    // origin, where the shift by (−1e7, 1e7) is exact, and against a closed
    // form.)
    let u = 2f64.powi(-20);
    let x0 = DVec2::new(-1e7, 1e7);
    let s1 = seg(0.0, 0.0, 0.0, u);
    let s2 = seg(u, u, u, 0.0);
    let o = snap_seg(seg(-0.2 * u, 0.3 * u, 1.3 * u, 0.55 * u), 2f64.powi(-29));
    let truth = exact_form_factor(s1, s2, &[o]).unwrap().form_factor;
    // Independent judge: the occluder cuts the square beam into a lower and
    // an upper pair of sub-plates, each unoccluded (crossed strings).
    let at = |x: f64| o.a.y + (o.b.y - o.a.y) * (x - o.a.x) / (o.b.x - o.a.x);
    let (ya, yb) = (at(0.0), at(u));
    let strings = |a: f64, b: f64| (u.hypot(b) + u.hypot(a)) - (u + u.hypot(b - a));
    let analytic = (strings(ya, yb) + strings(u - ya, u - yb)) / (2.0 * u);
    assert!(
        (analytic - truth).abs() <= 1e-12,
        "judges disagree: {analytic} vs {truth}"
    );
    let (t1, t2, to) = (shift(s1, x0), shift(s2, x0), shift(o, x0));
    // The shift is exact: the scene at the offset is the same scene.
    assert_eq!(shift(to, -x0), o);
    let stored = one_leaf_f32(vec![to]);
    let at_offset = exact_form_factor(t1, t2, &[to]).unwrap().form_factor;
    let mut failures = Vec::new();
    for form in [BoundForm::Tight, BoundForm::Paper] {
        let r = evaluate(&stored, t1, t2, &EvalParams::new(1e-3, form)).unwrap();
        let err = (r.form_factor - truth).abs();
        eprintln!(
            "{form}: F {truth:e} (closed form {analytic:e}, reference at the offset {at_offset:e}); \
             F̂ {:e} |F̂ − F| {err:e} bound {:e} ({} exact leaves)",
            r.form_factor, r.bound, r.stats.exact_leaves
        );
        if err > r.bound + REFERENCE_ACCURACY {
            failures.push(format!("{form}: {err:e} > {:e}", r.bound));
        }
    }
    assert!(failures.is_empty(), "dishonest bounds: {failures:?}");
}

#[test]
fn offset_slat_near_s1_is_dropped_by_the_coordinate_tolerance() {
    // Regression test (failed before the fix of 2026-12-12). S1 = [0, u]×{0} facing
    // S2 = [u, 0]×{u}, u = 2^-20, at (−1e7, 1e7); an opaque slat spanning
    // the beam at height y = 2^-26 (1.6 % of u, 8 ulps of 1e7). Every beam
    // line crosses the slat, so F = 0 exactly. `Beam::tolerance()` is
    // 16 ulps of the largest coordinate (beam.rs `tolerance_of`, 3.6e-8 at
    // 1e7), so `between_supporting_lines` calls the slat's box straddling
    // and `Beam::clip` drops the slat as "along the boundary" (both clipped
    // ends within the tolerance of the edge S1): the evaluator returns F0 =
    // 0.414 with a bound of 1e-13.
    let u = 2f64.powi(-20);
    let x0 = DVec2::new(-1e7, 1e7);
    let (s1, s2) = (seg(0.0, 0.0, u, 0.0), seg(u, u, 0.0, u));
    let y = 2f64.powi(-26);
    let slat = seg(-u, y, 2.0 * u, y);
    // At the origin the reference agrees with F = 0.
    assert_eq!(exact_form_factor(s1, s2, &[slat]).unwrap().form_factor, 0.0);
    let (t1, t2, to) = (shift(s1, x0), shift(s2, x0), shift(slat, x0));
    assert_eq!(shift(to, -x0), slat);
    let stored = one_leaf_f32(vec![to]);
    let r = evaluate(&stored, t1, t2, &EvalParams::new(1e-3, BoundForm::Tight)).unwrap();
    eprintln!(
        "F = 0; F̂ {:e} bound {:e}; tolerance {:e} ({} exact leaves)",
        r.form_factor,
        r.bound,
        Beam::new(t1, t2).unwrap().tolerance(),
        r.stats.exact_leaves
    );
    assert!(
        r.form_factor <= r.bound + REFERENCE_ACCURACY,
        "|F̂ − 0| = {:e} > bound {:e}",
        r.form_factor,
        r.bound
    );
}
