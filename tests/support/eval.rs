//! Test scenes and query pairs for the evaluator tests (eval helper). Include
//! with `#[path = "support/eval.rs"] mod eval_support;`.
#![allow(dead_code)]

use mrvis::scene::rng::Rng;
use mrvis::stored::{
    Prepared, StoreParams, StoredHierarchy, encode_prepared, exact_prepared, prepare,
};
use mrvis::{DVec2, Scene, Segment};
use mrvis_storage::{AnyFunction, Circle, Enclosure};

/// The eight stored backends under test (codec names of `CodecSpec::from_str`).
pub const BACKENDS: [&str; 8] = [
    "dense",
    "dense-f32",
    "dense-rice",
    "dense-arith",
    "haar",
    "daubechies",
    "harmonic",
    "harmonic-continuous",
];

/// A segment from four coordinates.
pub fn seg(x0: f64, y0: f64, x1: f64, y1: f64) -> Segment {
    Segment::new(DVec2::new(x0, y0), DVec2::new(x1, y1))
}

/// `n` leaves of length `leaf·[0.3, 1]`, any orientation, centres uniform in `[lo, hi]`.
pub fn canopy(seed: u64, n: usize, lo: DVec2, hi: DVec2, leaf: f64) -> Vec<Segment> {
    let mut r = Rng::new(seed);
    (0..n)
        .map(|_| {
            let c = DVec2::new(r.uniform(lo.x, hi.x), r.uniform(lo.y, hi.y));
            let a = r.uniform(0.0, std::f64::consts::PI);
            let l = leaf * r.uniform(0.3, 1.0);
            let h = DVec2::new(a.cos(), a.sin()) * (0.5 * l);
            Segment::new(c - h, c + h)
        })
        .collect()
}

/// The paper's Fig. 2 "bad configuration": two columns of `k` vertical slats
/// (duty 1/2) at `x0` and `x1` between heights 0 and 1, the second shifted by `phase`.
pub fn grille(k: usize, x0: f64, x1: f64, phase: f64) -> Vec<Segment> {
    let p = 1.0 / k as f64;
    let mut v = Vec::new();
    for (x, ph) in [(x0, 0.0), (x1, phase)] {
        for i in 0..k {
            let y0 = (i as f64 + ph) * p;
            let y1 = (y0 + 0.5 * p).min(1.0);
            if y1 > y0 {
                v.push(seg(x, y0.min(1.0), x, y1));
            }
        }
    }
    v
}

/// The kinds of random scenes the contract tests draw.
#[derive(Clone, Copy, Debug)]
pub enum Kind {
    /// A canopy band between a ground and a sky segment.
    Canopy,
    /// The paper's Fig. 2 grille between two vertical plates.
    Grille,
    /// A canopy with non-parallel, tilted S1 and S2.
    Tilted,
    /// Leaves crowded just above S1 (some touching or crossing it).
    NearS1,
    /// Leaves spread well beyond the hull (clusters straddle it).
    Straddling,
}

/// A scene and a query pair of the given kind.
pub fn case(kind: Kind, seed: u64, n: usize) -> (Scene, Segment, Segment) {
    let mut r = Rng::new(seed ^ 0x9e37_79b9);
    match kind {
        Kind::Canopy => {
            let occ = canopy(
                seed,
                n,
                DVec2::new(-1.0, 0.8),
                DVec2::new(1.0, 1.3),
                0.5 / (n as f64).sqrt(),
            );
            let w = r.uniform(0.3, 1.2);
            let x = r.uniform(-0.5, 0.5);
            (
                Scene { occluders: occ },
                seg(x - 0.5 * w, 0.0, x + 0.5 * w, 0.0),
                seg(x + 0.5 * w + r.uniform(-0.3, 0.3), 2.0, x - 0.5 * w, 2.0),
            )
        }
        Kind::Grille => {
            let k = 2 + r.below(10) as usize;
            let occ = grille(k, 0.3, 0.7, r.uniform(0.0, 1.0));
            (
                Scene { occluders: occ },
                seg(0.0, 0.0, 0.0, 1.0),
                seg(1.0, r.uniform(-0.2, 0.2), 1.0, 1.0 + r.uniform(-0.2, 0.2)),
            )
        }
        Kind::Tilted => {
            let occ = canopy(
                seed,
                n,
                DVec2::new(-0.6, 0.4),
                DVec2::new(0.8, 1.2),
                0.5 / (n as f64).sqrt(),
            );
            let t1 = r.uniform(-0.5, 0.5);
            let t2 = r.uniform(-0.5, 0.5);
            let (c1, c2) = (
                DVec2::new(r.uniform(-0.3, 0.3), 0.0),
                DVec2::new(r.uniform(-0.3, 0.3), 1.7),
            );
            let h1 = DVec2::new(t1.cos(), t1.sin()) * r.uniform(0.2, 0.6);
            let h2 = DVec2::new(t2.cos(), t2.sin()) * r.uniform(0.2, 0.6);
            (
                Scene { occluders: occ },
                Segment::new(c1 - h1, c1 + h1),
                Segment::new(c2 + h2, c2 - h2),
            )
        }
        Kind::NearS1 => {
            let occ = canopy(
                seed,
                n,
                DVec2::new(-0.8, -0.02),
                DVec2::new(0.8, 0.1),
                0.3 / (n as f64).sqrt(),
            );
            (
                Scene { occluders: occ },
                seg(-0.6, 0.0, 0.6, 0.0),
                seg(0.7, 1.0, -0.7, 1.0),
            )
        }
        Kind::Straddling => {
            let occ = canopy(
                seed,
                n,
                DVec2::new(-2.0, 0.2),
                DVec2::new(2.0, 1.0),
                1.0 / (n as f64).sqrt(),
            );
            (
                Scene { occluders: occ },
                seg(-0.4, 0.0, 0.4, 0.0),
                seg(0.5, 1.2, -0.3, 1.2),
            )
        }
    }
}

/// All kinds.
pub const KINDS: [Kind; 5] = [
    Kind::Canopy,
    Kind::Grille,
    Kind::Tilted,
    Kind::NearS1,
    Kind::Straddling,
];

/// The corners `(min, max)` of the bounding box of `occ` (not empty).
pub fn bounding_box(occ: &[Segment]) -> (DVec2, DVec2) {
    let b = occ
        .iter()
        .fold(occ[0].bounding_box(), |a, s| a.union(&s.bounding_box()));
    (b.min, b.max)
}

/// A diagonal pair about the box `[lo, hi]` of size `s`: S1 below-left at
/// distance `t·s`, S2 above-right, of random lengths (two draws of `rng`).
pub fn diagonal_pair(rng: &mut Rng, lo: DVec2, hi: DVec2, s: f64, t: f64) -> (Segment, Segment) {
    let c1 = DVec2::new(lo.x - t * s, lo.y - t * s);
    let c2 = DVec2::new(hi.x + t * s, hi.y + t * s);
    let d = DVec2::new(1.0, -1.0) * (rng.uniform(0.05, 0.7) * s);
    (
        Segment::new(c1 + d, c1 - d),
        Segment::new(c2 - d * rng.uniform(0.3, 1.5), c2 + d),
    )
}

/// Store parameters with `codec` on `cells` cells and leaves of `leaf`
/// occluders (every other parameter at its default).
pub fn store_params(codec: &str, cells: usize, leaf: usize) -> StoreParams {
    let mut p = StoreParams::new(codec.parse().expect("codec name"));
    p.cells = cells;
    p.leaf_size = leaf;
    p
}

/// Stores of one hierarchy, each under the codec that names it.
pub type CodedStores<'a> = Vec<(&'a str, StoredHierarchy<AnyFunction>)>;

/// The hierarchy of `scene` prepared under `params`, its store of exact
/// enclosures, and its store under each codec of `codecs` (named by it).
pub fn exact_and_coded<'a>(
    scene: &Scene,
    params: &StoreParams,
    codecs: &[&'a str],
) -> (
    Prepared,
    StoredHierarchy<Enclosure<Circle>>,
    CodedStores<'a>,
) {
    let prepared = prepare(scene, params, None).unwrap();
    let exact = exact_prepared(&prepared, params).unwrap();
    let coded = codecs
        .iter()
        .map(|name| {
            let mut p = params.clone();
            p.codec = name.parse().unwrap();
            (*name, encode_prepared(&prepared, &p, None).unwrap())
        })
        .collect();
    (prepared, exact, coded)
}
