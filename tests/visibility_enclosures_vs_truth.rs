//! The per-cell enclosures of the precompute
//! (`precompute`, `refine_top`): independent ground truth at many angles per
//! cell (edges, ulps inside the widened cell, interior, near 0, π/2, π), in
//! the regimes most likely to break a rounding allowance: large offsets,
//! tiny and huge leaves, walls and flat boxes, duplicates, shared end
//! points, axis-aligned occluders, every N from 1 to 4096.
//!
//! The ground truth never calls the library's evaluation: the blocked set
//! is the union of the occluders' projections in the node's centred frame,
//! computed with compensated arithmetic (`p − c` as an unevaluated sum, the
//! products by FMA), so its only error is that of `cos`/`sin` (≤ 1 ulp);
//! |P| comes from the box's corners, and the blocked set is not clipped to
//! P (it lies in the true box's projection by construction). A value outside
//! `[lo − tol, hi + tol]` with `tol` a few ulps of the truth's own error is a
//! violation.

use std::f64::consts::{FRAC_PI_2, PI};

use mrvis::hierarchy::{BuildParams, Hierarchy, NodeId};
use mrvis::visibility::precompute::{PrecomputeParams, Precomputed, precompute};
use mrvis::visibility::refine::{RefineParams, refine_top};
use mrvis::{DVec2, Scene, Segment};
use proptest::prelude::*;

const EPS: f64 = f64::EPSILON;
const WIDEN: f64 = 1e-12;

// ---------------------------------------------------------------- floats

fn next_up(x: f64) -> f64 {
    if x.is_nan() || x == f64::INFINITY {
        return x;
    }
    if x == 0.0 {
        return f64::from_bits(1);
    }
    let b = x.to_bits();
    f64::from_bits(if x > 0.0 { b + 1 } else { b - 1 })
}

fn next_down(x: f64) -> f64 {
    -next_up(-x)
}

fn ulps_up(mut x: f64, k: usize) -> f64 {
    for _ in 0..k {
        x = next_up(x);
    }
    x
}

fn ulps_down(mut x: f64, k: usize) -> f64 {
    for _ in 0..k {
        x = next_down(x);
    }
    x
}

/// `a + b = s + e` exactly.
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// The f64 angles of the widened cell `[lo − w, hi + w]` (reals) closest to
/// its ends but inside it.
fn widened_ends(lo: f64, hi: f64) -> (f64, f64) {
    let (s, e) = two_sum(lo, -WIDEN);
    let a = if e > 0.0 { next_up(s) } else { s };
    let (s, e) = two_sum(hi, WIDEN);
    let b = if e < 0.0 { next_down(s) } else { s };
    (a, b)
}

/// `(p − c)·n(θ)`, compensated: only the error of `cos`/`sin` remains.
fn proj(p: DVec2, c: DVec2, cs: f64, sn: f64) -> f64 {
    let (dx, ex) = two_sum(p.x, -c.x);
    let (dy, ey) = two_sum(p.y, -c.y);
    let px = dx * cs;
    let ppx = dx.mul_add(cs, -px);
    let py = dy * sn;
    let ppy = dy.mul_add(sn, -py);
    let (s, e) = two_sum(px, py);
    s + (e + ppx + ppy + ex * cs + ey * sn)
}

// ---------------------------------------------------------------- truth

/// The true functions of a node at θ (docs/design.md §2.3), computed directly.
#[derive(Clone, Debug)]
struct Truth {
    plen: f64,
    tbar: Option<f64>,
    r2: f64,
    d: f64,
}

fn union(mut v: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    v.retain(|iv| iv.1 > iv.0);
    v.sort_by(|p, q| p.0.total_cmp(&q.0));
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(v.len());
    for iv in v {
        match out.last_mut() {
            Some(last) if iv.0 <= last.1 => last.1 = last.1.max(iv.1),
            _ => out.push(iv),
        }
    }
    out
}

fn blocked(segs: &[Segment], c: DVec2, theta: f64) -> Vec<(f64, f64)> {
    let (sn, cs) = theta.sin_cos();
    union(
        segs.iter()
            .map(|s| {
                let (a, b) = (proj(s.a, c, cs, sn), proj(s.b, c, cs, sn));
                (a.min(b), a.max(b))
            })
            .collect(),
    )
}

fn measure(v: &[(f64, f64)]) -> f64 {
    v.iter().map(|iv| iv.1 - iv.0).sum()
}

fn sym_diff(a: &[(f64, f64)], b: &[(f64, f64)]) -> f64 {
    let (mut i, mut j, mut inter) = (0, 0, 0.0);
    while i < a.len() && j < b.len() {
        let lo = a[i].0.max(b[j].0);
        let hi = a[i].1.min(b[j].1);
        if hi > lo {
            inter += hi - lo;
        }
        if a[i].1 <= b[j].1 {
            i += 1;
        } else {
            j += 1;
        }
    }
    (measure(a) + measure(b) - 2.0 * inter).max(0.0)
}

fn truth(h: &Hierarchy, id: NodeId, theta: f64) -> Truth {
    let node = h.node(id);
    let c = node.bbox.center();
    let (sn, cs) = theta.sin_cos();
    let corners = node.bbox.corners().map(|k| proj(k, c, cs, sn));
    let plo = corners.iter().copied().fold(f64::INFINITY, f64::min);
    let phi = corners.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let plen = phi - plo;
    let b = blocked(h.occluders_of(id), c, theta);
    let blen = measure(&b).min(plen);
    if plen <= 0.0 {
        return Truth {
            plen,
            tbar: None,
            r2: 0.0,
            d: 0.0,
        };
    }
    let f = blen / plen;
    let tbar = 1.0 - f;
    // G(ρ) = ∫_{min P}^{ρ} (τ − τ̄): slope τ̄ off B, −(1 − τ̄) = −f on B... with
    // τ = 1 off B: τ − τ̄ = f off B, −τ̄ on B.
    let (mut g, mut gmax, mut gmin, mut pos) = (0.0f64, 0.0f64, 0.0f64, plo);
    for &(l, u) in &b {
        let (l, u) = (l.max(pos), u.min(phi));
        if u <= l {
            continue;
        }
        g += f * (l - pos);
        gmax = gmax.max(g);
        gmin = gmin.min(g);
        g -= tbar * (u - l);
        gmax = gmax.max(g);
        gmin = gmin.min(g);
        pos = u;
    }
    Truth {
        plen,
        tbar: Some(tbar),
        // √B·√((P − B)/P): no underflow of B·(P − B) at tiny scales.
        r2: blen.sqrt() * ((plen - blen) / plen).max(0.0).sqrt(),
        d: gmax - gmin,
    }
}

// ---------------------------------------------------------------- checks

/// The worst normalised slack seen (negative = violation beyond tolerance).
#[derive(Debug, Default)]
struct Report {
    checks: usize,
    violations: Vec<String>,
    /// Smallest positive `(bound − value)/tol` per function (exact ties,
    /// e.g. τ̄ = 0 = lo on an opaque cell, are counted in `ties`).
    worst: [f64; 5],
    worst_at: [String; 5],
    ties: usize,
}

impl Report {
    fn new() -> Self {
        Self {
            worst: [f64::INFINITY; 5],
            ..Default::default()
        }
    }

    fn note(&mut self, k: usize, slack: f64, tol: f64, msg: impl Fn() -> String) {
        self.checks += 1;
        let r = slack / tol;
        if slack == 0.0 {
            self.ties += 1;
        } else if r < self.worst[k] {
            self.worst[k] = r;
            if std::env::var_os("MRVIS_TEST_VERBOSE").is_some() {
                self.worst_at[k] = format!("slack {slack:e} tol {tol:e}: {}", msg());
            }
        }
        if slack < -tol && self.violations.len() < 2000 {
            self.violations.push(msg());
        }
    }

    fn assert_ok(&self, what: &str) {
        assert!(self.checks > 0, "{what}: nothing checked");
        assert!(
            self.violations.is_empty(),
            "{what}: {} violations, e.g.\n{}",
            self.violations.len(),
            self.violations.join("\n")
        );
    }
}

/// The angles sampled in cell `c`: the widened ends and 1..4 ulps inside,
/// the cell's own edges, interior points and, if inside, 0, π/2, π and
/// their neighbours.
fn cell_angles(pre: &Precomputed, c: usize, interior: usize, seed: u64) -> Vec<f64> {
    let (lo, hi) = pre.domain.cell_range(c);
    let (a, b) = widened_ends(lo, hi);
    let mut v = vec![a, b, lo, hi, 0.5 * (lo + hi)];
    for k in 1..=4 {
        v.push(ulps_up(a, k));
        v.push(ulps_down(b, k));
        v.push(ulps_up(lo, k));
        v.push(ulps_down(lo, k));
        v.push(ulps_up(hi, k));
        v.push(ulps_down(hi, k));
    }
    let mut s = seed ^ (c as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    for k in 0..interior {
        s = s
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        let u = (s >> 11) as f64 / (1u64 << 53) as f64;
        v.push(a + (b - a) * u);
        v.push(lo + (hi - lo) * (k as f64 + 0.5) / interior as f64);
    }
    for special in [0.0, FRAC_PI_2, PI, next_up(FRAC_PI_2), next_down(FRAC_PI_2)] {
        for k in 0..=3 {
            for t in [ulps_up(special, k), ulps_down(special, k)] {
                if t >= a && t <= b {
                    v.push(t);
                }
            }
        }
    }
    v.retain(|t| *t >= a && *t <= b);
    v
}

/// The error bound of the truth's blocked length of node `id`: each end
/// point's projection is within `2ε|p − c|` (cos/sin rounding, ≤ 1 ulp each,
/// and the final rounding), the sum of `k` lengths within `kε` of itself.
fn blocked_tol(h: &Hierarchy, id: NodeId) -> f64 {
    let node = h.node(id);
    let r = 0.5 * node.bbox.extent().length();
    let k = node.len() as f64;
    (4.0 * r + 2.0 * r) * EPS * (k + 2.0) + f64::MIN_POSITIVE
}

/// The truth's error on R2 = √g from an error `tb` on B: `|∂g/∂B| ≤ 1`,
/// so `|ΔR2| ≤ min(Δg/R2, √Δg)` (plus the final roundings).
fn r2_tol(r2: f64, tb: f64) -> f64 {
    let dg = 2.0 * tb;
    let d = if r2 > 0.0 {
        (dg / r2).min(dg.sqrt())
    } else {
        dg.sqrt()
    };
    d + 4.0 * EPS * r2
}

fn check_base(h: &Hierarchy, pre: &Precomputed, interior: usize, rep: &mut Report) {
    for c in 0..pre.cells {
        let angles = cell_angles(pre, c, interior, 7);
        for id in 0..h.len() as NodeId {
            let e = &pre.clusters[id as usize];
            let tb = blocked_tol(h, id);
            for &t in &angles {
                let v = truth(h, id, t);
                let n = pre.cells;
                let ctx = |what: &str, x: f64, lo: f64, hi: f64| {
                    format!("N {n} node {id} cell {c} θ {t:e}: {what} {x:e} ∉ [{lo:e}, {hi:e}]")
                };
                let (pl, ph) = (e.projection_len.lo()[c], e.projection_len.hi()[c]);
                let tp = 4.0 * EPS * v.plen + f64::MIN_POSITIVE;
                rep.note(0, v.plen - pl, tp, || ctx("|P|", v.plen, pl, ph));
                rep.note(0, ph - v.plen, tp, || ctx("|P|", v.plen, pl, ph));
                if let Some(tbar) = v.tbar {
                    let (tl, th) = (e.transmittance.lo()[c], e.transmittance.hi()[c]);
                    let tt = 2.0 * tb / v.plen + 4.0 * EPS;
                    rep.note(1, tbar - tl, tt, || ctx("τ̄", tbar, tl, th));
                    rep.note(1, th - tbar, tt, || ctx("τ̄", tbar, tl, th));
                }
                let (rl, rh) = (e.r2.lo()[c], e.r2.hi()[c]);
                // |dR2| ≤ |dB|·max(|∂R2/∂B|): R2 = √g, dg = (P − 2B)/P dB.
                let tr = r2_tol(v.r2, tb);
                rep.note(2, v.r2 - rl, tr, || ctx("R2", v.r2, rl, rh));
                rep.note(2, rh - v.r2, tr, || ctx("R2", v.r2, rl, rh));
                let dh = e.discrepancy.hi()[c];
                rep.note(3, dh - v.d, 4.0 * tb, || ctx("D", v.d, 0.0, dh));
            }
        }
    }
}

/// Notes node `id`'s τ̄, R2 and D enclosures in cell `c` against the truth
/// at each of `angles` (the checks of [`check_base`] but |P|).
fn check_cell_values(
    h: &Hierarchy,
    pre: &Precomputed,
    id: NodeId,
    c: usize,
    angles: &[f64],
    rep: &mut Report,
) {
    let cells = pre.cells;
    let e = &pre.clusters[id as usize];
    let tb = blocked_tol(h, id);
    for &t in angles {
        let v = truth(h, id, t);
        if let Some(tbar) = v.tbar {
            let tt = 2.0 * tb / v.plen + 4.0 * EPS;
            let (tl, th) = (e.transmittance.lo()[c], e.transmittance.hi()[c]);
            let m =
                || format!("N {cells} node {id} cell {c} θ {t:e}: τ̄ {tbar:e} ∉ [{tl:e}, {th:e}]");
            rep.note(1, tbar - tl, tt, m);
            rep.note(1, th - tbar, tt, m);
        }
        let tr = r2_tol(v.r2, tb);
        let (rl, rh) = (e.r2.lo()[c], e.r2.hi()[c]);
        let m = || {
            format!(
                "N {cells} node {id} cell {c} θ {t:e}: R2 {:e} ∉ [{rl:e}, {rh:e}]",
                v.r2
            )
        };
        rep.note(2, v.r2 - rl, tr, m);
        rep.note(2, rh - v.r2, tr, m);
        let dh = e.discrepancy.hi()[c];
        rep.note(3, dh - v.d, 4.0 * tb, || {
            format!("N {cells} node {id} cell {c} θ {t:e}: D {:e} > {dh:e}", v.d)
        });
    }
}

/// R1(θ; δ_j) sampled: for θ in cell `c`, θ′ over a grid of `[θ − δ, θ + δ]`
/// (ends included); a sampled value is a lower estimate of the sup.
fn check_r1(h: &Hierarchy, pre: &Precomputed, cells: &[usize], grid: usize, rep: &mut Report) {
    for &c in cells {
        let (lo, hi) = pre.domain.cell_range(c);
        let (a, b) = widened_ends(lo, hi);
        for id in 0..h.len() as NodeId {
            let e = &pre.clusters[id as usize];
            let node = h.node(id);
            let centre = node.bbox.center();
            let segs = h.occluders_of(id);
            let tb = blocked_tol(h, id);
            for theta in [a, b, lo, hi, 0.5 * (lo + hi), a + 0.3 * (b - a)] {
                let b0 = blocked(segs, centre, theta);
                for (j, &delta) in pre.r1_deltas.iter().enumerate() {
                    let bound = e.r1[j].hi()[c];
                    let mut best = 0.0f64;
                    let mut arg = theta;
                    for k in 0..=grid {
                        let t2 = theta - delta + 2.0 * delta * k as f64 / grid as f64;
                        let t2 = t2.clamp(theta - delta, theta + delta);
                        let s = sym_diff(&b0, &blocked(segs, centre, t2));
                        if s > best {
                            best = s;
                            arg = t2;
                        }
                    }
                    let r = best.sqrt();
                    let tol = if r > 0.0 { 2.0 * tb / r } else { 0.0 } + 4.0 * EPS * r + 1e-300;
                    rep.note(4, bound - r, tol, || {
                        format!(
                            "N {} node {id} cell {c} θ {theta:e} θ′ {arg:e} j {j}: R1 {r:e} > {bound:e}",
                            pre.cells
                        )
                    });
                }
            }
        }
    }
}

fn build(scene: &Scene, leaf: usize) -> Hierarchy {
    let h = Hierarchy::build(scene, BuildParams { leaf_size: leaf }).unwrap();
    h.assert_well_formed();
    h
}

fn pre(h: &Hierarchy, cells: usize, levels: usize) -> Precomputed {
    precompute(
        h,
        PrecomputeParams {
            cells,
            r1_levels: levels,
        },
        None,
    )
    .unwrap()
}

fn seg(ax: f64, ay: f64, bx: f64, by: f64) -> Segment {
    Segment::new(DVec2::new(ax, ay), DVec2::new(bx, by))
}

/// A seeded generator in [0, 1).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `n` random leaves in `[0, w] × [0, hgt] + offset`, lengths `len·[0.5, 1.5)`.
fn canopy(n: usize, w: f64, hgt: f64, len: f64, offset: DVec2, seed: u64) -> Scene {
    let mut r = Lcg(seed);
    let occluders = (0..n)
        .map(|_| {
            let c = offset + DVec2::new(w * r.next(), hgt * r.next());
            let a = PI * r.next();
            let d = DVec2::new(a.cos(), a.sin()) * (0.5 * len * (0.5 + r.next()));
            Segment::new(c - d, c + d)
        })
        .collect();
    Scene { occluders }
}

fn full_check(scene: &Scene, leaf: usize, cells: usize, levels: usize, what: &str) -> Report {
    let h = build(scene, leaf);
    let p = pre(&h, cells, levels);
    let mut rep = Report::new();
    check_base(&h, &p, 6, &mut rep);
    let cs: Vec<usize> = (0..cells).step_by((cells / 8).max(1)).collect();
    check_r1(&h, &p, &cs, 48, &mut rep);
    eprintln!(
        "{what}: {} checks, {} ties, worst slack/tol [|P|, τ̄, R2, D, R1] {:?}",
        rep.checks, rep.ties, rep.worst
    );
    for w in rep.worst_at.iter().filter(|w| !w.is_empty()) {
        eprintln!("    {w}");
    }
    rep.assert_ok(what);
    rep
}

// ---------------------------------------------------------------- tests

#[test]
fn large_offsets() {
    for (k, off) in [1e3, 1_048_576.0, 1e6, 1e7].into_iter().enumerate() {
        for (dx, dy) in [(1.0, 0.0), (0.0, -1.0), (0.7, 0.7), (-1.0, 1.0)] {
            let scene = canopy(
                24,
                1e-2,
                6e-3,
                2e-3,
                DVec2::new(off * dx, off * dy),
                k as u64 + 3,
            );
            full_check(&scene, 3, 32, 3, &format!("offset {off} dir ({dx},{dy})"));
        }
    }
}

#[test]
fn tiny_leaves_in_big_boxes() {
    for (k, len) in [1e-6, 1e-7, 1e-8, 1e-9].into_iter().enumerate() {
        let mut scene = canopy(20, 1.0, 0.5, len, DVec2::new(-0.3, 2.0), 40 + k as u64);
        // A few big leaves so the big box holds both scales.
        scene.occluders.push(seg(-0.3, 2.0, 0.7, 2.5));
        scene.occluders.push(seg(0.2, 2.4, 0.25, 2.0));
        full_check(&scene, 2, 16, 3, &format!("tiny {len}"));
        // Tiny leaves far away: ulp(1e6) ≈ 1.2e-10.
        let scene = canopy(12, 1e-4, 1e-4, len, DVec2::new(1e6, 1e6), 50 + k as u64);
        full_check(&scene, 1, 16, 2, &format!("tiny {len} at 1e6"));
    }
}

#[test]
fn huge_leaves() {
    let scene = Scene {
        occluders: vec![
            seg(-1e6, -1e6, 1e6, 1e6),
            seg(-1e6, 1e6, 1e6, -0.9e6),
            seg(0.0, -1e6, 1.0, 1e6),
            seg(-1e6, 0.0, 1e6, 1.0),
            seg(3.0, 4.0, 5.0, 6.0),
        ],
    };
    for leaf in [1, 2, 5] {
        full_check(&scene, leaf, 64, 4, &format!("huge leaf {leaf}"));
    }
}

#[test]
fn walls_and_flat_boxes() {
    let mut scenes = Vec::new();
    // Horizontal wall with gaps: a flat box of zero height; τ̄ is constant.
    scenes.push(Scene {
        occluders: (0..12)
            .map(|i| seg(i as f64, 0.0, i as f64 + 0.6, 0.0))
            .collect(),
    });
    // Vertical wall: zero width.
    scenes.push(Scene {
        occluders: (0..12)
            .map(|i| seg(3.0, i as f64 * 0.5, 3.0, i as f64 * 0.5 + 0.3))
            .collect(),
    });
    // Diagonal wall, touching pieces.
    scenes.push(Scene {
        occluders: (0..10)
            .map(|i| seg(i as f64, i as f64, i as f64 + 1.0, i as f64 + 1.0))
            .collect(),
    });
    // Far walls.
    scenes.push(Scene {
        occluders: (0..8)
            .map(|i| {
                seg(
                    1e7 + i as f64 * 1e-3,
                    1e7,
                    1e7 + i as f64 * 1e-3 + 5e-4,
                    1e7,
                )
            })
            .collect(),
    });
    scenes.push(Scene {
        occluders: (0..8)
            .map(|i| {
                seg(
                    -1e7,
                    2e7 + i as f64 * 1e-3,
                    -1e7,
                    2e7 + i as f64 * 1e-3 + 7e-4,
                )
            })
            .collect(),
    });
    for (k, s) in scenes.iter().enumerate() {
        for cells in [1, 2, 4, 16, 64] {
            for leaf in [1, 3, 16] {
                full_check(
                    s,
                    leaf,
                    cells,
                    3,
                    &format!("wall {k} N {cells} leaf {leaf}"),
                );
            }
        }
    }
}

#[test]
fn duplicates_shared_ends_and_single_occluders() {
    let star: Vec<Segment> = (0..9)
        .map(|i| {
            let a = i as f64 * PI / 9.0;
            seg(0.5, 0.5, 0.5 + a.cos(), 0.5 + a.sin())
        })
        .collect();
    let polyline: Vec<Segment> = (0..10)
        .map(|i| {
            let x = i as f64 * 0.3;
            seg(x, (x * 3.0).sin(), x + 0.3, ((x + 0.3) * 3.0).sin())
        })
        .collect();
    let dup = vec![seg(0.0, 0.0, 1.0, 0.3); 9];
    let mut mixed = dup.clone();
    mixed.extend(star.iter().copied());
    let scenes = [
        Scene { occluders: star },
        Scene {
            occluders: polyline,
        },
        Scene { occluders: dup },
        Scene { occluders: mixed },
        Scene {
            occluders: vec![seg(0.2, 0.1, 0.9, 0.7)],
        },
        Scene {
            occluders: vec![seg(0.0, 0.0, 1.0, 0.0)],
        },
        Scene {
            occluders: vec![seg(0.0, 0.0, 0.0, 1.0)],
        },
        Scene {
            occluders: vec![seg(1e7, 1e7, 1e7 + 1e-3, 1e7 + 1e-3)],
        },
    ];
    for (k, s) in scenes.iter().enumerate() {
        for leaf in [1, 2, 4, 16] {
            full_check(s, leaf, 32, 4, &format!("scene {k} leaf {leaf}"));
        }
    }
}

#[test]
fn axis_aligned_on_cell_edges_every_resolution() {
    // Horizontal and vertical occluders (projections degenerate at θ = π/2
    // and 0), and diagonals that degenerate at π/4 and 3π/4 — cell edges for
    // N ≥ 4.
    let scene = Scene {
        occluders: vec![
            seg(0.0, 0.0, 1.0, 0.0),
            seg(0.0, 0.0, 0.0, 1.0),
            seg(1.0, 1.0, 2.0, 2.0),
            seg(2.0, 0.0, 3.0, -1.0),
            seg(0.5, 0.25, 0.5, 0.75),
            seg(1.5, 0.5, 2.5, 0.5),
        ],
    };
    for cells in [1usize, 2, 4, 8, 16, 64, 256, 1024, 4096] {
        let h = build(&scene, 2);
        let p = pre(&h, cells, 2);
        let mut rep = Report::new();
        check_base(&h, &p, if cells > 256 { 1 } else { 3 }, &mut rep);
        let cs: Vec<usize> = [0, cells / 4, cells / 2, 3 * cells / 4, cells - 1]
            .into_iter()
            .map(|c| c.min(cells - 1))
            .collect();
        check_r1(&h, &p, &cs, 32, &mut rep);
        rep.assert_ok(&format!("axis N {cells}"));
    }
}

#[test]
fn refine_top_at_offsets_and_walls() {
    let scenes = [
        canopy(40, 1.0, 0.5, 0.1, DVec2::ZERO, 9),
        canopy(30, 1e-2, 1e-2, 1e-3, DVec2::new(1e7, -1e7), 10),
        Scene {
            occluders: (0..12)
                .map(|i| seg(i as f64, 0.0, i as f64 + 0.6, 0.0))
                .collect(),
        },
    ];
    for (k, s) in scenes.iter().enumerate() {
        let h = build(s, 2);
        let mut p = pre(&h, 8, 0);
        refine_top(
            &h,
            &mut p,
            RefineParams {
                depth: 2,
                factor: 16,
            },
            None,
        )
        .unwrap();
        let mut rep = Report::new();
        check_base(&h, &p, 12, &mut rep);
        rep.assert_ok(&format!("refine {k}"));
    }
}

/// Occluders whose direction is a cell edge `kπ/N` (their projection is a
/// point at the edge `kπ/N + π/2`, where two cells meet), near the origin
/// and at 2^20, N = 256 and 4096; and the same set refined on 16× cells.
#[test]
fn occluders_along_cell_edge_directions() {
    for (cells, off) in [(256usize, 0.0), (256, 1_048_576.0), (4096, 0.0)] {
        let mut r = Lcg(cells as u64);
        let occ: Vec<Segment> = (0..20)
            .map(|_| {
                let k = (r.next() * cells as f64).floor();
                let a = k * (PI / cells as f64);
                let c = DVec2::new(off + r.next(), off + r.next());
                let d = DVec2::new(a.cos(), a.sin()) * (0.05 + 0.2 * r.next());
                Segment::new(c - d, c + d)
            })
            .collect();
        let h = build(
            &Scene {
                occluders: occ.clone(),
            },
            2,
        );
        let p = pre(&h, cells, 2);
        let mut rep = Report::new();
        // Every edge direction of the occluders, ±1 cell.
        let mut cs: Vec<usize> = Vec::new();
        for s in &occ {
            let d = s.b - s.a;
            let t = d.y.atan2(d.x).rem_euclid(PI);
            let e = (t + FRAC_PI_2).rem_euclid(PI);
            let k = p.domain.cell_of_angle(e);
            cs.extend([k, (k + 1) % cells, (k + cells - 1) % cells]);
        }
        cs.sort_unstable();
        cs.dedup();
        for &c in &cs {
            let angles = cell_angles(&p, c, 2, 5);
            for id in 0..h.len() as NodeId {
                check_cell_values(&h, &p, id, c, &angles, &mut rep);
            }
        }
        check_r1(&h, &p, &cs[..cs.len().min(12)], 24, &mut rep);
        rep.assert_ok(&format!("edge directions N {cells} offset {off}"));
    }
}

/// `refine_top` over the whole tree (depth ≥ tree depth), 64 fine cells per
/// cell, on near-duplicates and a far wall.
#[test]
fn refine_whole_tree() {
    let scenes = [
        Scene {
            occluders: shaped(2, 12, 1.0, 0.5, 3),
        },
        Scene {
            occluders: shaped(1, 10, 2.0, 0.7, 4)
                .into_iter()
                .map(|s| Segment::new(s.a + DVec2::splat(1e7), s.b + DVec2::splat(1e7)))
                .collect(),
        },
    ];
    for (k, s) in scenes.iter().enumerate() {
        let h = build(s, 1);
        let mut p = pre(&h, 4, 0);
        refine_top(
            &h,
            &mut p,
            RefineParams {
                depth: 64,
                factor: 64,
            },
            None,
        )
        .unwrap();
        let mut rep = Report::new();
        check_base(&h, &p, 40, &mut rep);
        rep.assert_ok(&format!("refine whole tree {k}"));
    }
}

/// A random scene of one of several shapes: canopy, wall with gaps,
/// near-duplicates, a star of shared end points, a closed box.
fn shaped(kind: u8, n: usize, size: f64, len_frac: f64, seed: u64) -> Vec<Segment> {
    let mut r = Lcg(seed);
    match kind {
        0 => canopy(n, size, 0.6 * size, size * len_frac, DVec2::ZERO, seed).occluders,
        1 => {
            let a = PI * r.next();
            let d = DVec2::new(a.cos(), a.sin()) * size;
            (0..n)
                .map(|k| {
                    let t0 = k as f64 / n as f64;
                    let t1 = t0 + len_frac.max(1e-6) / n as f64;
                    Segment::new(d * t0, d * t1)
                })
                .collect()
        }
        2 => (0..n)
            .map(|_| {
                let e = size * 1e-15 * (r.next() - 0.5);
                seg(e, 0.3 * size, size + e, 0.3 * size * len_frac)
            })
            .collect(),
        3 => (0..n)
            .map(|k| {
                let a = PI * k as f64 / n as f64 + 0.1 * r.next();
                seg(0.0, 0.0, size * a.cos(), size * a.sin())
            })
            .collect(),
        _ => vec![
            seg(0.0, 0.0, size, 0.0),
            seg(size, 0.0, size, size * len_frac),
            seg(size, size * len_frac, 0.0, size * len_frac),
            seg(0.0, size * len_frac, 0.0, 0.0),
        ],
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn random_regimes(
        kind in 0u8..5,
        n in 1usize..24,
        leaf in 1usize..17,
        log_cells in 0u32..9,
        levels in 0usize..7,
        off in prop::sample::select(vec![0.0, 1e3, 1_048_576.0, 1e6, 1e7, 3.3e7]),
        dir in 0.0..(2.0 * PI),
        size_exp in -150i32..3,
        len_frac in 1e-4..1.0f64,
        seed in any::<u64>(),
    ) {
        // Sizes: mostly ordinary, sometimes tiny (down to 1e-150, above the
        // underflow regime of the reproducers below).
        let size = if size_exp < -12 { 10f64.powi(size_exp) } else { 10f64.powf(f64::from(size_exp) / 4.0) };
        let o = DVec2::new(dir.cos(), dir.sin()) * off;
        // Far clusters need a size that survives the offset's rounding.
        let size = size.max(off * 1e-12);
        let scene = Scene { occluders: shaped(kind, n, size, len_frac, seed).into_iter().map(|s| Segment::new(s.a + o, s.b + o)).filter(|s| s.a != s.b).collect() };
        prop_assume!(!scene.occluders.is_empty());
        let h = build(&scene, leaf);
        let cells = 1usize << log_cells;
        let p = pre(&h, cells, levels);
        let mut rep = Report::new();
        check_base(&h, &p, 2, &mut rep);
        let cs: Vec<usize> = (0..cells).step_by((cells / 4).max(1)).collect();
        check_r1(&h, &p, &cs, 16, &mut rep);
        prop_assert!(rep.violations.is_empty(), "{:?}", &rep.violations[..rep.violations.len().min(5)]);
    }
}

/// Scenes scaled up to the overflow of `B·(P − B)` and `|v|`: either an
/// error (bad input, never a panic) or enclosures that hold.
#[test]
fn huge_scales_are_errors_or_valid() {
    let mut valid = 0;
    for scale in [
        1e100, 1e150, 1e153, 1e154, 1e155, 1e160, 1e200, 1e300, 1e307,
    ] {
        let scene = Scene {
            occluders: vec![
                seg(0.0, 0.0, 0.5 * scale, 0.0),
                seg(scale, 0.0, scale, 0.7 * scale),
                seg(0.1 * scale, 0.3 * scale, 0.4 * scale, 0.6 * scale),
            ],
        };
        let h = build(&scene, 1);
        let params = PrecomputeParams {
            cells: 8,
            r1_levels: 2,
        };
        match precompute(&h, params, None) {
            Err(e) => eprintln!("scale {scale:e}: error {e}"),
            Ok(p) => {
                let mut rep = Report::new();
                check_base(&h, &p, 4, &mut rep);
                check_r1(&h, &p, &[0, 3, 7], 16, &mut rep);
                rep.assert_ok(&format!("scale {scale:e}"));
                valid += 1;
            }
        }
    }
    assert!(valid >= 4, "only {valid} scales gave enclosures");
}

/// Many merges near the origin (where the position allowance is smallest,
/// `≈ 24 ε R` per end): 400 near-duplicates and 400 end-to-end pieces
/// whose gaps are a few ulps, leaf size 1 (depth 11), fine cells (the Taylor
/// slack `X h⁴/24` vanishes at N = 4096, so only the allowances protect).
#[test]
fn many_merges_with_ulp_gaps() {
    let mut r = Lcg(77);
    let mut occ = Vec::new();
    for _ in 0..400 {
        let d = 1e-15 * (r.next() - 0.5);
        occ.push(seg(-1.0 + d, 0.25 + d, 1.0 - d, 0.25 - d));
    }
    // End-to-end: piece k is [x_k, x_{k+1} − g], g a few ulps.
    let mut x = -1.0f64;
    for k in 0..400 {
        let w = 2.0 / 400.0;
        let end = x + w;
        let gap = f64::EPSILON * (k % 4) as f64;
        occ.push(seg(x, -0.5, end - gap, -0.5 + 1e-3 * (k % 3) as f64));
        x = end;
    }
    let scene = Scene { occluders: occ };
    let h = build(&scene, 1);
    for cells in [64usize, 4096] {
        let p = pre(&h, cells, 2);
        let mut rep = Report::new();
        // The root and its first levels only (the whole tree is 1600 nodes).
        let cs: Vec<usize> = (0..cells)
            .step_by(cells / 32)
            .chain([cells / 2 - 1, cells / 2, cells - 1])
            .collect();
        for &c in &cs {
            let angles = cell_angles(&p, c, 2, 3);
            for id in 0..7u32 {
                check_cell_values(&h, &p, id, c, &angles, &mut rep);
            }
        }
        eprintln!(
            "many merges N {cells}: {} checks, worst {:?}",
            rep.checks, rep.worst
        );
        for w in rep.worst_at.iter().filter(|w| !w.is_empty()) {
            eprintln!("    {w}");
        }
        rep.assert_ok(&format!("many merges N {cells}"));
    }
}

/// Far clusters up to the overflow of the box centre `(min + max)/2`:
/// either an error or enclosures that hold (a panic fails the test).
#[test]
fn extreme_offsets_are_errors_or_valid() {
    let mut valid = 0;
    for off in [1e15, 1e100, 1e300, 8.9e307, 1.7e308] {
        let scene = Scene {
            occluders: vec![
                seg(off, off, off + 1e-3 * off, off),
                seg(off, off + 2e-3 * off, off + 1e-3 * off, off + 1e-3 * off),
            ],
        };
        let h = build(&scene, 1);
        match precompute(
            &h,
            PrecomputeParams {
                cells: 8,
                r1_levels: 2,
            },
            None,
        ) {
            Err(e) => eprintln!("offset {off:e}: error {e}"),
            Ok(p) => {
                let mut rep = Report::new();
                check_base(&h, &p, 4, &mut rep);
                check_r1(&h, &p, &[0, 3, 7], 16, &mut rep);
                rep.assert_ok(&format!("offset {off:e}"));
                valid += 1;
            }
        }
    }
    assert!(valid >= 2, "only {valid} offsets gave enclosures");
}

/// The scene of [`r2_and_d_upper_bounds_underflow_at_tiny_scale`] scaled by `s`.
fn two_leaves(s: f64) -> Scene {
    Scene {
        occluders: vec![seg(0.0, 0.0, 0.5 * s, 0.0), seg(s, 0.0, s, 0.7 * s)],
    }
}

/// REPRODUCER (fails on 936d9f3/fa57a89). R2 and D are scale covariant
/// (docs/design.md §2.10: R2 ∝ √s, D ∝ s), so a scene scaled by 1e-200 is as
/// legitimate as the original, and its enclosures must contain the scaled
/// values. They do not: `enclosure::r2_squared` computes `B·(P − B)/P`, and
/// `B·(P − B) ≈ 1e-400` underflows to 0, so R2's upper end is
/// `up(√(up(0))) = √MIN_POSITIVE ≈ 1.5e-154` against a true 5e-101; D's
/// upper end is capped by that R2² (precompute.rs, `fmin(d, r2.1 * r2.1)`)
/// and becomes 4.5e-308 against a true 2.8e-201.
#[test]
fn r2_and_d_upper_bounds_underflow_at_tiny_scale() {
    let h = build(&two_leaves(1e-200), 1);
    let p = pre(&h, 8, 1);
    let e = &p.clusters[0];
    for c in 0..8 {
        let (lo, hi) = p.domain.cell_range(c);
        for t in [lo, 0.5 * (lo + hi), hi] {
            let v = truth(&h, 0, t);
            assert!(
                v.r2 <= e.r2.hi()[c],
                "cell {c} θ {t}: R2 {:e} > stored hi {:e}",
                v.r2,
                e.r2.hi()[c]
            );
            assert!(
                v.d <= e.discrepancy.hi()[c],
                "cell {c} θ {t}: D {:e} > stored hi {:e}",
                v.d,
                e.discrepancy.hi()[c]
            );
        }
    }
}

/// REPRODUCER (fails on fa57a89). Partial underflow: at scale 1e-160,
/// `B·(P − B) ≈ 1e-320` is subnormal (≈ 11 significant bits), so
/// `enclosure::r2_squared` loses ~2e-4 relatively, far beyond the `4ε` of
/// `up`: R2's upper end misses the truth by 1.8e-4 relatively (and D's, via
/// the `R2²` cap).
#[test]
fn r2_upper_bound_loses_precision_in_subnormal_products() {
    let h = build(&two_leaves(1e-160), 1);
    let p = pre(&h, 16, 0);
    let e = &p.clusters[0];
    let t = p.domain.cell_range(8).1;
    let v = truth(&h, 0, t);
    assert!(
        v.r2 <= e.r2.hi()[8],
        "θ {t}: R2 {:e} > stored hi {:e}",
        v.r2,
        e.r2.hi()[8]
    );
}

/// REPRODUCER (fails on fa57a89). At scale 1e-170 the static extremes of
/// the projection half-width `r(θ)` are wrong: `sinusoid_range_between`
/// (enclosure.rs) returns `v.length()` for a maximum inside the range, and
/// glam's `length()` is `√(x² + y²)`, which underflows to 0 for
/// `|v| < 1.5e-162`. On the cell holding the stationary angle
/// `atan(e_y/e_x)` the upper end of |P| becomes `2·up(m)` (here a bit under
/// the true |P|), and τ̄'s static upper end `1 − Bi/Pmax` falls below the
/// truth (on one sub-range it is −3.5e14, which `Enclosure::try_new`
/// accepts). Node radii (`0.5·extent().length()`, precompute.rs) are 0 too,
/// so every `ROUNDING · radius` allowance vanishes.
#[test]
fn projection_length_max_underflows_at_tiny_scale() {
    let s = 1e-170;
    let h = build(&two_leaves(s), 1);
    let p = pre(&h, 16, 0);
    let e = &p.clusters[0];
    // The maximum of |P| = e_x|cos θ| + e_y|sin θ| is at atan(e_y/e_x).
    let t = 0.7f64.atan();
    let c = p.domain.cell_of_angle(t);
    let v = truth(&h, 0, t);
    assert!(
        v.plen <= e.projection_len.hi()[c],
        "cell {c} θ {t}: |P| {:e} > stored hi {:e}",
        v.plen,
        e.projection_len.hi()[c]
    );
    let tbar = v.tbar.expect("P > 0");
    assert!(
        e.transmittance.lo()[c] <= tbar && tbar <= e.transmittance.hi()[c],
        "cell {c} θ {t}: τ̄ {tbar} ∉ [{:e}, {:e}]",
        e.transmittance.lo()[c],
        e.transmittance.hi()[c]
    );
}

/// REPRODUCER, unit level (fails on fa57a89): `r2_bounds` with
/// `B ∈ [0.4, 0.5]·s`, `P = s`, whose true maximum of R2 = √(B(P − B)/P)
/// is `√(s/4)`; `B·(P − B)` underflows.
#[test]
fn r2_bounds_underflow_unit() {
    use mrvis::visibility::enclosure::r2_bounds;
    let s = 1e-200;
    let (_, hi) = r2_bounds(0.5 * s, 0.4 * s, s, s);
    let truth = (0.25 * s).sqrt();
    assert!(hi >= truth, "R2 hi {hi:e} < √(s/4) = {truth:e}");
}

/// REPRODUCER, unit level (fails on fa57a89): the exact range of `v·n(θ)`
/// over a range holding its maximum `|v|`; `v.length()` underflows.
#[test]
fn sinusoid_max_underflow_unit() {
    use mrvis::visibility::enclosure::AngleRange;
    let v = DVec2::new(1e-170, 0.7e-170);
    let (_, hi) = AngleRange::new(0.5, 0.7).sinusoid_range(v);
    let truth = v.x.hypot(v.y);
    assert!(hi >= truth, "max of v·n {hi:e} < |v| = {truth:e}");
}

/// The same check over a ladder of scales with the full sampler (prints the
/// first violation of each scale; asserts none).
#[test]
fn tiny_scales_full_check() {
    let mut failed = Vec::new();
    for k in 0..=16 {
        let s = 10f64.powi(-150 - 5 * k);
        let h = build(&two_leaves(s), 1);
        let p = pre(&h, 16, 2);
        let mut rep = Report::new();
        check_base(&h, &p, 3, &mut rep);
        check_r1(&h, &p, &[0, 5, 15], 16, &mut rep);
        if let Some(v) = rep.violations.first() {
            eprintln!("scale {s:e}: {} violations, e.g. {v}", rep.violations.len());
            for f in ["|P|", "τ̄", "R2", "D", "R1"] {
                if let Some(w) = rep
                    .violations
                    .iter()
                    .find(|w| w.contains(&format!(": {f} ")))
                {
                    eprintln!("    {w}");
                }
            }
            failed.push(s);
        }
    }
    assert!(failed.is_empty(), "violations at scales {failed:?}");
}

/// REPRODUCER of a test-oracle bias (fails on fa57a89; not an enclosure
/// violation — the precomputed enclosures hold here). One horizontal
/// occluder 3 ulps long at x = 1e7: at θ = 0 it blocks its whole box, so
/// τ̄ = 0. `functions::exact_values` (the oracle of the library's own
/// enclosure tests) clips the centred blocked set to `[−r, r]` around
/// `c = (min + max)·0.5`, which is rounded (`2e7 + 3u` is not representable,
/// u = ulp(1e7)), so half an ulp of the blocked set falls outside and τ̄
/// comes out 1/6. An oracle that overstates τ̄ weakens every `τ̄ ≤ hi` check
/// at large offsets (tests/visibility_refine.rs at 1e7 uses it).
#[test]
fn exact_values_oracle_clips_to_a_rounded_centre() {
    use mrvis::visibility::functions::exact_values;
    let x0 = 1e7;
    let u = next_up(x0) - x0;
    let scene = Scene {
        occluders: vec![seg(x0, 0.0, x0 + 3.0 * u, 0.0)],
    };
    let h = build(&scene, 1);
    let v = truth(&h, 0, 0.0);
    assert_eq!(v.tbar, Some(0.0));
    let p = pre(&h, 8, 0);
    assert!(p.clusters[0].transmittance.lo()[0] <= 0.0);
    let lib = exact_values(&h, 0, 0.0).transmittance;
    assert!(lib.abs() < 1e-12, "exact_values τ̄ = {lib}, true τ̄ = 0");
}

/// REPRODUCER (fails on fa57a89): R2's LOWER end above the truth at scale
/// 3e-161 (by 1.3 %): `r2_squared(bi, pmin)` in `r2_bounds` rounds a
/// subnormal `B·(P − B)` (a few significant bits) upwards, far beyond the
/// `4ε` of `down`.
#[test]
fn r2_lower_bound_above_truth_at_tiny_scale() {
    let s = 10f64.powf(-160.5);
    let h = build(&canopy(10, s, 0.6 * s, 0.3 * s, DVec2::ZERO, 0), 2);
    let p = pre(&h, 64, 0);
    let (lo, hi) = p.domain.cell_range(0);
    let t = widened_ends(lo, hi).0;
    let v = truth(&h, 1, t);
    let e = &p.clusters[1];
    assert!(
        e.r2.lo()[0] <= v.r2,
        "θ {t}: R2 {:e} < stored lo {:e}",
        v.r2,
        e.r2.lo()[0]
    );
}
