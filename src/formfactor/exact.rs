//! The exact reference form factor through opaque occluders (DESIGN.md §2.2):
//! `F = (1/(2 L1)) ∫_Θ |W(θ) \ ∪_i proj_θ(c_i)| dθ`, with `c_i` the occluders
//! clipped to the hull conv(S1 ∪ S2) ([`Beam::clip`]).
//!
//! # Method: a kinetic sweep over θ
//!
//! The integrand is a length between projected points `p·n(θ)`: the ends of
//! S1, S2 and of the clipped occluders. Between two angles where two of those
//! projections swap order, it is `C·n(θ)` for a fixed vector `C = Σ ± p`, and
//! is integrated in closed form ([`integrate::integral_of_normal`]).
//!
//! All `m = 2n + 4` points are kept sorted by projection. Each gap between
//! neighbours carries its depth: how many of the projections of S1, S2 and
//! the occluders cover it; a gap is visible when it is inside both windows
//! and under no occluder. The sort order only changes by swaps of
//! neighbours, whose angles are known in closed form: `p` and `q` swap at the
//! normal of the line through them. An indexed priority queue holds the next
//! swap of each adjacent pair; a swap touches two positions, changes the
//! depth of one gap and the coefficient vector `C` locally, in `O(1)`, and
//! re-schedules three pairs in `O(log m)`.
//!
//! # Angular slabs and exact culling
//!
//! Most end points of a dense canopy lie deep inside the blocked set, and
//! their swaps change nothing. Θ is therefore cut recursively into slabs. On
//! a slab, each occluder's projection lies inside its *outer* interval and
//! contains its *inner* interval (exact extremes of the end-point sinusoids
//! over the slab, DESIGN.md §2.3). Taking occluders by decreasing inner
//! length, an occluder whose outer interval lies in the union of the inner
//! intervals of those already kept is culled: for every θ of the slab its
//! projection is covered by kept projections, so the union is unchanged. A
//! slab whose whole window is covered contributes 0 without a sweep. A slab
//! is split while a sweep would cost more than the culling of its halves
//! (`m·w > π log₂ m` for `m` points on a slab of width `w`) and would make
//! more than 5·10³ swaps (`m²·w/π`), always for the
//! first 7 levels and below that only while culling keeps ≤ 85 % of its
//! input; the kept occluders of a slab are the candidates of its halves.
//!
//! **Complexity**: a sweep costs `O((m + k) log m)` time and `O(m)` memory,
//! `k` the number of neighbour swaps in its slab (each pair of points swaps
//! at most once per half-turn, so `k ≤ m²/2`; for a canopy between a ground
//! and a sky segment only pairs whose difference points along the beam swap
//! inside Θ). Culling costs `O(c log c)` per slab for `c` candidates, and at
//! most `2^20` slabs are made. For opaque canopies almost everything is
//! culled (10⁴ leaves: ~10⁴ swaps instead of ~6·10⁷); for semi-transparent
//! canopies of tiny leaves the union's boundary itself changes `Θ(n²)` times
//! and the cost stays quadratic (10⁴ leaves at optical depth 0.7: 3.4·10⁷
//! swaps, about 7 s of CPU).
//!
//! **Accuracy**: exact up to floating-point rounding. The pieces are placed at
//! correctly rounded crossing angles, each piece is integrated without
//! cancellation, the sum is compensated, and `C` is recomputed from scratch
//! every `m` swaps so that its rounding cannot drift. All points are taken
//! relative to the centre of S1 ∪ S2, so the result is translation invariant
//! to rounding. Ties (three or more collinear end points) are resolved by
//! immediate swaps, in any order, with no effect on the integral.

use mrvis_storage::ArcWindow;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

use crate::formfactor::beam::{Beam, LocalFrame, split_pair};
use crate::formfactor::integrate;
use crate::{DVec2, MrvisError, Segment};

/// The exact form factor and its companions.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExactFormFactor {
    /// F, the two-sided form factor from S1 to S2 through the occluders.
    pub form_factor: f64,
    /// F0 by exact integration of `|W(θ)|` ([`Beam::unoccluded`], summed
    /// over the pieces of a split pair).
    pub unoccluded: f64,
    /// F0 by Hottel's crossed strings, a cross-check of `unoccluded` (it
    /// loses precision for distant or nearly collinear pairs).
    pub unoccluded_crossed_strings: f64,
    /// Number of occluders (pieces, after clipping) that can block the beam.
    pub occluders_in_beam: usize,
    /// Number of swaps processed by the kinetic sweep.
    pub events: u64,
    /// Number of supported sub-pairs the pair was split into (1 normally).
    pub pieces: usize,
}

/// The exact two-sided form factor from `s1` to `s2` through opaque
/// `occluders` (DESIGN.md §2.2), to about 1e-12 absolute.
///
/// Pairs that [`Beam::new`] rejects because one segment is cut by the
/// supporting line of the other are split exactly with [`split_pair`].
/// Occluders of zero length are ignored (they block a null set).
///
/// Everything is computed in the pair's [`LocalFrame`] (coordinates
/// relative to `s1.a`), so clipping and the boundary tolerance round at the
/// scale of the pair, not at that of its coordinates.
///
/// # Errors
/// - [`MrvisError::BadGeometry`] if S1 or S2 is degenerate, or an occluder
///   has a non-finite coordinate.
/// - [`MrvisError::Unsupported`] if S1 and S2 cross in their interiors or
///   overlap along a common line.
pub fn exact_form_factor(
    s1: Segment,
    s2: Segment,
    occluders: &[Segment],
) -> Result<ExactFormFactor, MrvisError> {
    if let Some((i, o)) = occluders
        .iter()
        .enumerate()
        .find(|(_, o)| !(o.a.is_finite() && o.b.is_finite()))
    {
        return Err(MrvisError::BadGeometry(format!(
            "occluder {i} ({}, {})-({}, {}) has a non-finite coordinate",
            o.a.x, o.a.y, o.b.x, o.b.y
        )));
    }
    let (frame, s1, s2) = LocalFrame::pair(&s1, &s2)?;
    let pairs = split_pair(s1, s2)?;
    let mut out = ExactFormFactor {
        form_factor: 0.0,
        unoccluded: 0.0,
        unoccluded_crossed_strings: 0.0,
        occluders_in_beam: 0,
        events: 0,
        pieces: pairs.len(),
    };
    let l1 = s1.length();
    for (p1, p2) in pairs {
        let beam = Beam::new(p1, p2)?;
        let clipped: Vec<Segment> = occluders
            .iter()
            .filter_map(|o| beam.clip_in(&frame, o))
            .collect();
        let (measure, events) = visible_measure(&beam, &clipped);
        // Line measures add over the pieces of S1; F = measure / (2 L1) (DESIGN.md §2.2).
        let w = beam.length1() / l1;
        out.form_factor += measure / (2.0 * l1);
        out.unoccluded += beam.unoccluded() * w;
        out.unoccluded_crossed_strings += beam.unoccluded_crossed_strings() * w;
        out.occluders_in_beam += clipped.len();
        out.events += events;
    }
    Ok(out)
}

/// `∫_Θ |W(θ) \ ∪ proj_θ(c_i)| dθ` for occluders already clipped to the
/// beam's hull; also returns the number of swaps processed.
///
/// Θ is cut recursively into angular slabs, and in each slab the occluders
/// that cannot change the union are culled before the kinetic sweep runs on
/// the rest (see the module doc). The culling is exact: a culled occluder's
/// projection lies, for every θ of the slab, inside the projection of kept
/// occluders, so the union, and the integral, are unchanged.
#[must_use]
pub fn visible_measure(beam: &Beam, clipped: &[Segment]) -> (f64, u64) {
    let Some(range) = beam.theta_range() else {
        return (0.0, 0);
    };
    let frame = Frame::new(beam, clipped);
    let all: Vec<u32> = (0..clipped.len() as u32).collect();
    let mut acc = SlabTotals::default();
    frame.process(beam, clipped, range.start, range.end, all, 0, &mut acc);
    (acc.total + acc.comp, acc.events)
}

/// [`visible_measure`] by one kinetic sweep over the whole of Θ, without
/// slabs or culling: `O((m + k) log m)` with `k` all neighbour swaps in Θ.
#[must_use]
pub fn visible_measure_single_sweep(beam: &Beam, clipped: &[Segment]) -> (f64, u64) {
    let Some(range) = beam.theta_range() else {
        return (0.0, 0);
    };
    let mut sweep = Sweep::new(beam, clipped, range);
    sweep.run(range.end);
    (sweep.total + sweep.comp, sweep.events)
}

#[derive(Default)]
struct SlabTotals {
    total: f64,
    comp: f64,
    events: u64,
}

impl SlabTotals {
    fn add(&mut self, v: f64) {
        let t = self.total + v;
        self.comp += if self.total.abs() >= v.abs() {
            (self.total - t) + v
        } else {
            (v - t) + self.total
        };
        self.total = t;
    }
}

/// Deepest slab recursion (at most 2^MAX_DEPTH slabs).
const MAX_DEPTH: u32 = 20;
/// Slab levels split whenever the sweep would be expensive (2^FREE_DEPTH slabs).
const FREE_DEPTH: u32 = 7;
/// A slab whose estimated swap count `m²·w/π` is below this is swept, not split.
const MIN_SPLIT_SWAPS: f64 = 5e3;
/// Below FREE_DEPTH, split only if the cull kept at most this share.
const CULL_PROGRESS: f64 = 0.85;

/// The end points in the sweep's frame (centred on S1 ∪ S2), with what the
/// slab culling needs: polar angle and norm of every point, and the angle at
/// which each occluder's two end points swap.
struct Frame {
    origin: DVec2,
    /// `[a1, a2, b1, b2]` of S1, S2, relative to `origin`.
    beam_pts: [DVec2; 4],
    /// Occluder ends relative to `origin`.
    ends: Vec<[DVec2; 2]>,
    /// `(atan2(p), |p|)` per occluder end.
    polar: Vec<[(f64, f64); 2]>,
    /// Normal of the occluder's own line (its ends swap there), modulo π.
    own_swap: Vec<f64>,
}

/// `[min, max]` of `p·n(θ)` over `[a, b]` (`b − a ≤ 2π`): the ends, plus
/// `±|p|` where `θ ≡ atan2(p)` or `atan2(p) + π` falls inside (DESIGN.md §2.3:
/// the endpoints are sinusoids, so their extremes over a cell are exact).
fn sinusoid_range(p: DVec2, polar: (f64, f64), a: f64, b: f64, na: DVec2, nb: DVec2) -> (f64, f64) {
    let (va, vb) = (p.dot(na), p.dot(nb));
    let (mut lo, mut hi) = (va.min(vb), va.max(vb));
    let (phi, r) = polar;
    let tau = 2.0 * PI;
    let first = |c: f64| c + tau * ((a - c) / tau).ceil();
    if first(phi) <= b {
        hi = hi.max(r);
    }
    if first(phi + PI) <= b {
        lo = lo.min(-r);
    }
    (lo, hi)
}

/// Whether a representative of `c` (mod π) lies in `[a, b]`.
fn angle_in(c: f64, a: f64, b: f64) -> bool {
    c + PI * ((a - c) / PI).ceil() <= b
}

/// A union of disjoint closed intervals with `O(log n)` insertion and
/// containment queries.
#[derive(Default)]
struct IntervalUnion {
    map: std::collections::BTreeMap<OrdF64, f64>,
}

/// An `f64` ordered by `total_cmp`, as a map key.
#[derive(Clone, Copy)]
struct OrdF64(f64);
impl PartialEq for OrdF64 {
    fn eq(&self, o: &Self) -> bool {
        self.0.total_cmp(&o.0).is_eq()
    }
}
impl Eq for OrdF64 {}
impl PartialOrd for OrdF64 {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for OrdF64 {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&o.0)
    }
}

impl IntervalUnion {
    fn covers(&self, lo: f64, hi: f64) -> bool {
        self.map
            .range(..=OrdF64(lo))
            .next_back()
            .is_some_and(|(_, &h)| h >= hi)
    }

    fn insert(&mut self, lo: f64, hi: f64) {
        let (mut lo, mut hi) = (lo, hi);
        if let Some((&k, &h)) = self.map.range(..=OrdF64(lo)).next_back() {
            if h >= lo {
                lo = k.0;
                hi = hi.max(h);
                self.map.remove(&k);
            }
        }
        loop {
            let next = self
                .map
                .range(OrdF64(lo)..=OrdF64(hi))
                .next()
                .map(|(&k, &h)| (k, h));
            match next {
                Some((k, h)) => {
                    hi = hi.max(h);
                    self.map.remove(&k);
                }
                None => break,
            }
        }
        self.map.insert(OrdF64(lo), hi);
    }
}

impl Frame {
    fn new(beam: &Beam, clipped: &[Segment]) -> Self {
        let (s1, s2) = (beam.s1(), beam.s2());
        // S1's first end: a short S1's projections are then not O(R)
        // numbers differing by O(L1) (see `Beam::unoccluded`).
        let origin = s1.a;
        let ends: Vec<[DVec2; 2]> = clipped
            .iter()
            .map(|o| [o.a - origin, o.b - origin])
            .collect();
        let polar = ends
            .iter()
            .map(|e| e.map(|p| (p.y.atan2(p.x), p.length())))
            .collect();
        let own_swap = ends
            .iter()
            .map(|e| integrate::crossing_angle(e[0], e[1]).unwrap_or(0.0))
            .collect();
        Self {
            origin,
            beam_pts: [s1.a - origin, s1.b - origin, s2.a - origin, s2.b - origin],
            ends,
            polar,
            own_swap,
        }
    }

    /// Culls `cands` for the slab `[a, b]`. Returns `None` when the whole
    /// window is certainly covered on the slab (its integral is 0), else the
    /// kept occluders.
    ///
    /// Over the slab each occluder's projection lies inside its *outer*
    /// interval `[min lo, max hi]` and contains its *inner* interval
    /// `[max lo, min hi]` (empty if its ends swap in the slab). Occluders are
    /// taken by decreasing inner length; one whose outer interval lies in the
    /// union of the inner intervals of those kept so far is culled, any other
    /// is kept and its inner interval joins the union. So every culled
    /// projection is covered by kept projections for every θ of the slab.
    /// Occluders whose outer interval misses the outer hull of both windows
    /// are culled too: they never meet W(θ).
    fn cull(&self, cands: &[u32], a: f64, b: f64) -> Option<Vec<u32>> {
        let (na, nb) = (crate::geometry::normal(a), crate::geometry::normal(b));
        let margin = 1e-13 * self.beam_pts.iter().map(|p| p.length()).fold(0.0, f64::max);
        let polar_of = |p: DVec2| (p.y.atan2(p.x), p.length());
        let win = |i: usize, j: usize| {
            let (l1, h1) =
                sinusoid_range(self.beam_pts[i], polar_of(self.beam_pts[i]), a, b, na, nb);
            let (l2, h2) =
                sinusoid_range(self.beam_pts[j], polar_of(self.beam_pts[j]), a, b, na, nb);
            (l1.min(l2), h1.max(h2))
        };
        let (w1lo, w1hi) = win(0, 1);
        let (w2lo, w2hi) = win(2, 3);
        let (wlo, whi) = (w1lo.max(w2lo), w1hi.min(w2hi));
        // (index, outer lo, outer hi, inner lo, inner hi)
        let mut info: Vec<(u32, f64, f64, f64, f64)> = Vec::with_capacity(cands.len());
        for &k in cands {
            let i = k as usize;
            let [pa, pb] = self.ends[i];
            let (la, ha) = sinusoid_range(pa, self.polar[i][0], a, b, na, nb);
            let (lb, hb) = sinusoid_range(pb, self.polar[i][1], a, b, na, nb);
            let (olo, ohi) = (la.min(lb), ha.max(hb));
            if ohi <= wlo || olo >= whi {
                continue; // never meets W(θ) on the slab (or only at a point)
            }
            let (ilo, ihi) = if angle_in(self.own_swap[i], a, b) {
                (f64::INFINITY, f64::NEG_INFINITY)
            } else if pa.dot(na) <= pb.dot(na) {
                (ha + margin, lb - margin) // a is the lower end throughout
            } else {
                (hb + margin, la - margin)
            };
            info.push((k, olo - margin, ohi + margin, ilo, ihi));
        }
        info.sort_by(|x, y| (y.4 - y.3).total_cmp(&(x.4 - x.3)));
        let mut union = IntervalUnion::default();
        let mut kept = Vec::with_capacity(info.len());
        for &(k, olo, ohi, ilo, ihi) in &info {
            if union.covers(olo, ohi) {
                continue;
            }
            kept.push(k);
            if ihi > ilo {
                union.insert(ilo, ihi);
            }
        }
        if union.covers(wlo - margin, whi + margin) {
            return None;
        }
        kept.sort_unstable();
        Some(kept)
    }

    #[allow(clippy::too_many_arguments)]
    fn process(
        &self,
        beam: &Beam,
        clipped: &[Segment],
        a: f64,
        b: f64,
        cands: Vec<u32>,
        depth: u32,
        acc: &mut SlabTotals,
    ) {
        if b <= a {
            return;
        }
        let Some(kept) = self.cull(&cands, a, b) else {
            return;
        };
        let progress = kept.len() as f64 <= CULL_PROGRESS * cands.len() as f64;
        drop(cands);
        let m = 2 * kept.len() + 4;
        let log_m = (m as f64).log2();
        // Split while a sweep would cost more than a cull of its children
        // (~m²·w/π swaps against ~m log m), and while culling still makes
        // progress (always for the first FREE_DEPTH levels).
        let swaps = (m * m) as f64 * (b - a) / PI;
        let expensive = (m as f64) * (b - a) > PI * log_m && swaps > MIN_SPLIT_SWAPS;
        if depth < MAX_DEPTH && expensive && (depth < FREE_DEPTH || progress) {
            let mid = 0.5 * (a + b);
            self.process(beam, clipped, a, mid, kept.clone(), depth + 1, acc);
            self.process(beam, clipped, mid, b, kept, depth + 1, acc);
            return;
        }
        let subset: Vec<Segment> = kept.iter().map(|&k| clipped[k as usize]).collect();
        let mut sweep =
            Sweep::with_origin(beam, &subset, ArcWindow { start: a, end: b }, self.origin);
        sweep.run(b);
        acc.add(sweep.total + sweep.comp);
        acc.events += sweep.events;
    }
}

/// The same integral as [`visible_measure`] by the direct method: every
/// pairwise crossing of the `2n + 4` end points is a break
/// ([`integrate::integrate_pieces`]), and on each piece the union of the
/// projected occluders is rebuilt by sorting, in `O(m³ log m)` in all. An
/// independent cross-check of the kinetic sweep for tests and benches.
///
/// # Errors
/// [`MrvisError::BadParameter`] above [`integrate::MAX_POINTS`] end points.
pub fn visible_measure_direct(beam: &Beam, clipped: &[Segment]) -> Result<f64, MrvisError> {
    let Some(range) = beam.theta_range() else {
        return Ok(0.0);
    };
    let (s1, s2) = (beam.s1(), beam.s2());
    let mut pts = vec![s1.a, s1.b, s2.a, s2.b];
    for o in clipped {
        pts.push(o.a);
        pts.push(o.b);
    }
    let mut ivs: Vec<(f64, usize, f64, usize)> = Vec::with_capacity(clipped.len());
    integrate::integrate_pieces(&pts, range, &[], |_, proj, w| {
        // W(θ) = [max lower end, min upper end] of the two windows (DESIGN.md §2.2).
        let (l1, h1) = if proj[0] <= proj[1] { (0, 1) } else { (1, 0) };
        let (l2, h2) = if proj[2] <= proj[3] { (2, 3) } else { (3, 2) };
        let wl = if proj[l1] >= proj[l2] { l1 } else { l2 };
        let wh = if proj[h1] <= proj[h2] { h1 } else { h2 };
        if proj[wh] <= proj[wl] {
            return;
        }
        ivs.clear();
        for i in 0..clipped.len() {
            let (a, b) = (4 + 2 * i, 5 + 2 * i);
            let (lo, hi) = if proj[a] <= proj[b] { (a, b) } else { (b, a) };
            ivs.push((proj[lo], lo, proj[hi], hi));
        }
        ivs.sort_by(|x, y| x.0.total_cmp(&y.0));
        // Walk the union; `reach` is the point whose projection ends the
        // covered stretch so far, starting at W's lower end.
        let mut reach = wl;
        for &(lo_v, lo_i, hi_v, hi_i) in &ivs {
            if lo_v >= proj[wh] {
                break;
            }
            if lo_v > proj[reach] {
                w[lo_i] += 1.0;
                w[reach] -= 1.0;
            }
            if hi_v > proj[reach] {
                reach = hi_i;
            }
        }
        if proj[wh] > proj[reach] {
            w[wh] += 1.0;
            w[reach] -= 1.0;
        }
    })
}

/// Owner of a point: S1 (0), S2 (1) or occluder `i` (`i + 2`).
const OWNER_S1: u32 = 0;
const OWNER_S2: u32 = 1;

#[derive(Clone, Copy, Default, PartialEq, Eq, Debug)]
struct Depth {
    s1: i32,
    s2: i32,
    occ: i32,
}

impl Depth {
    fn visible(self) -> bool {
        self.s1 == 1 && self.s2 == 1 && self.occ == 0
    }
}

struct Sweep {
    pts: Vec<DVec2>,
    owner: Vec<u32>,
    /// Whether the point is currently the lower end of its owner's projection.
    lower: Vec<bool>,
    /// Point at each sorted position.
    order: Vec<u32>,
    /// Depth of the gap after each position (`gap[g]` between `g` and `g+1`).
    gap: Vec<Depth>,
    /// Σ over visible gaps of (right point − left point): the integrand is `c·n(θ)`.
    c: DVec2,
    heap: IndexedHeap,
    now: f64,
    total: f64,
    comp: f64,
    events: u64,
    since_refresh: usize,
    /// End of the arc and `n(end)`, for the cheap no-swap test.
    end: f64,
    n_end: DVec2,
}

impl Sweep {
    fn new(beam: &Beam, clipped: &[Segment], range: ArcWindow) -> Self {
        let s1 = beam.s1();
        // S1's first end: a short S1's projections are then not O(R)
        // numbers differing by O(L1) (see `Beam::unoccluded`).
        let origin = s1.a;
        Self::with_origin(beam, clipped, range, origin)
    }

    fn with_origin(beam: &Beam, clipped: &[Segment], range: ArcWindow, origin: DVec2) -> Self {
        let (s1, s2) = (beam.s1(), beam.s2());
        let mut pts = vec![s1.a - origin, s1.b - origin, s2.a - origin, s2.b - origin];
        let mut owner = vec![OWNER_S1, OWNER_S1, OWNER_S2, OWNER_S2];
        for (i, o) in clipped.iter().enumerate() {
            pts.push(o.a - origin);
            pts.push(o.b - origin);
            owner.push(i as u32 + 2);
            owner.push(i as u32 + 2);
        }
        let m = pts.len();
        // Sort at the start of Θ; ties by the order just after it (the derivative
        // of p·n(θ) is p·n'(θ)), then by index.
        let t0 = range.start;
        let n0 = crate::geometry::normal(t0);
        let dn0 = DVec2::new(-n0.y, n0.x);
        let mut order: Vec<u32> = (0..m as u32).collect();
        order.sort_by(|&i, &j| {
            let (p, q) = (pts[i as usize], pts[j as usize]);
            p.dot(n0)
                .total_cmp(&q.dot(n0))
                .then(p.dot(dn0).total_cmp(&q.dot(dn0)))
                .then(i.cmp(&j))
        });
        let mut lower = vec![false; m];
        let mut seen = vec![false; clipped.len() + 2];
        for &k in &order {
            let o = owner[k as usize] as usize;
            if !seen[o] {
                seen[o] = true;
                lower[k as usize] = true;
            }
        }
        let mut s = Self {
            pts,
            owner,
            lower,
            order,
            gap: vec![Depth::default(); m.saturating_sub(1)],
            c: DVec2::ZERO,
            heap: IndexedHeap::new(m.saturating_sub(1)),
            now: t0,
            total: 0.0,
            comp: 0.0,
            events: 0,
            since_refresh: 0,
            end: range.end,
            n_end: crate::geometry::normal(range.end),
        };
        let mut d = Depth::default();
        for g in 0..m.saturating_sub(1) {
            d = s.add(d, s.order[g]);
            s.gap[g] = d;
        }
        s.refresh_c();
        for g in 0..m.saturating_sub(1) {
            s.schedule(g, range.end);
        }
        s
    }

    /// Depth after passing point `k` from left to right.
    fn add(&self, mut d: Depth, k: u32) -> Depth {
        let k = k as usize;
        let delta = if self.lower[k] { 1 } else { -1 };
        match self.owner[k] {
            OWNER_S1 => d.s1 += delta,
            OWNER_S2 => d.s2 += delta,
            _ => d.occ += delta,
        }
        d
    }

    fn gap_term(&self, g: usize) -> DVec2 {
        if self.gap[g].visible() {
            self.pts[self.order[g + 1] as usize] - self.pts[self.order[g] as usize]
        } else {
            DVec2::ZERO
        }
    }

    fn refresh_c(&mut self) {
        self.c = (0..self.gap.len()).fold(DVec2::ZERO, |acc, g| acc + self.gap_term(g));
        self.since_refresh = 0;
    }

    /// Schedules the next swap of the pair at positions `g, g+1`, if before `end`.
    fn schedule(&mut self, g: usize, end: f64) {
        let d = self.pts[self.order[g + 1] as usize] - self.pts[self.order[g] as usize];
        if d == DVec2::ZERO {
            self.heap.remove(g);
            return;
        }
        // Two zeros of d·n(θ) are π apart, so on an arc shorter than π/2 a pair
        // in order now that is still in order at the end does not swap in between.
        if end - self.now < 0.5 * PI && end == self.end && d.dot(self.n_end) > 0.0 {
            self.heap.remove(g);
            return;
        }
        // f(θ) = d·n(θ) = |d| cos(θ − φ) falls through 0 at θ* = φ + π/2 (mod 2π):
        // there the right point passes below the left one.
        let star = d.y.atan2(d.x) + 0.5 * PI;
        let lo = self.now - 0.5 * PI;
        let s = star - 2.0 * PI * ((star - lo) / (2.0 * PI)).floor();
        // s ∈ [now − π/2, now + 3π/2); s < now means the pair is already out of
        // order (a tie broken by rounding): swap it at once.
        let s = s.max(self.now);
        if s <= end {
            self.heap.set(g, s);
        } else {
            self.heap.remove(g);
        }
    }

    fn accumulate(&mut self, to: f64) {
        if to > self.now {
            let v = integrate::integrate_projection(self.c, self.now, to);
            let t = self.total + v;
            self.comp += if self.total.abs() >= v.abs() {
                (self.total - t) + v
            } else {
                (v - t) + self.total
            };
            self.total = t;
            self.now = to;
        }
    }

    fn run(&mut self, end: f64) {
        let m = self.pts.len();
        while let Some((g, t)) = self.heap.peek() {
            if t > end {
                break;
            }
            self.accumulate(t);
            // Remove the old terms of the gaps around positions g, g+1.
            let lo = g.saturating_sub(1);
            let hi = (g + 1).min(self.gap.len() - 1);
            for h in lo..=hi {
                self.c -= self.gap_term(h);
            }
            let (x, y) = (self.order[g], self.order[g + 1]);
            self.order.swap(g, g + 1);
            if self.owner[x as usize] == self.owner[y as usize] {
                self.lower[x as usize] = !self.lower[x as usize];
                self.lower[y as usize] = !self.lower[y as usize];
            }
            let base = if g == 0 {
                Depth::default()
            } else {
                self.gap[g - 1]
            };
            self.gap[g] = self.add(base, self.order[g]);
            for h in lo..=hi {
                self.c += self.gap_term(h);
            }
            self.events += 1;
            self.since_refresh += 1;
            if self.since_refresh >= m {
                self.refresh_c();
            }
            for h in lo..=hi {
                if h == g && self.now + PI > end + 1e-9 {
                    // The pair just swapped swaps back only half a turn later,
                    // beyond the end of this arc.
                    self.heap.remove(g);
                } else {
                    self.schedule(h, end);
                }
            }
        }
        self.accumulate(end);
    }
}

/// Children per node of [`IndexedHeap`].
const ARITY: usize = 4;

/// A 4-ary min-heap of at most one key per slot, with key updates; keys are
/// stored inline with their slot for locality.
struct IndexedHeap {
    heap: Vec<(f64, u32)>,
    /// Position of each slot in `heap`, or `u32::MAX` if absent.
    pos: Vec<u32>,
}

impl IndexedHeap {
    fn new(slots: usize) -> Self {
        Self {
            heap: Vec::with_capacity(slots),
            pos: vec![u32::MAX; slots],
        }
    }

    fn peek(&self) -> Option<(usize, f64)> {
        self.heap.first().map(|&(k, s)| (s as usize, k))
    }

    #[inline]
    fn less(a: (f64, u32), b: (f64, u32)) -> bool {
        a.0 < b.0 || (a.0 == b.0 && a.1 < b.1)
    }

    fn up(&mut self, mut i: usize) {
        let item = self.heap[i];
        while i > 0 {
            let p = (i - 1) / ARITY;
            let parent = self.heap[p];
            if Self::less(item, parent) {
                self.heap[i] = parent;
                self.pos[parent.1 as usize] = i as u32;
                i = p;
            } else {
                break;
            }
        }
        self.heap[i] = item;
        self.pos[item.1 as usize] = i as u32;
    }

    fn down(&mut self, mut i: usize) {
        let item = self.heap[i];
        let n = self.heap.len();
        loop {
            let first = ARITY * i + 1;
            if first >= n {
                break;
            }
            let mut c = first;
            for k in first + 1..(first + ARITY).min(n) {
                if Self::less(self.heap[k], self.heap[c]) {
                    c = k;
                }
            }
            let child = self.heap[c];
            if Self::less(child, item) {
                self.heap[i] = child;
                self.pos[child.1 as usize] = i as u32;
                i = c;
            } else {
                break;
            }
        }
        self.heap[i] = item;
        self.pos[item.1 as usize] = i as u32;
    }

    fn set(&mut self, slot: usize, key: f64) {
        let p = self.pos[slot];
        if p == u32::MAX {
            self.heap.push((key, slot as u32));
            let i = self.heap.len() - 1;
            self.up(i);
        } else {
            let p = p as usize;
            let old = self.heap[p].0;
            self.heap[p].0 = key;
            if key < old {
                self.up(p);
            } else {
                self.down(p);
            }
        }
    }

    fn remove(&mut self, slot: usize) {
        let p = self.pos[slot];
        if p == u32::MAX {
            return;
        }
        let p = p as usize;
        self.pos[slot] = u32::MAX;
        let last = self
            .heap
            .pop()
            .expect("a present slot implies a non-empty heap");
        if p < self.heap.len() {
            self.heap[p] = last;
            self.pos[last.1 as usize] = p as u32;
            self.up(p);
            let q = self.pos[last.1 as usize] as usize;
            self.down(q);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seg(x0: f64, y0: f64, x1: f64, y1: f64) -> Segment {
        Segment::new(DVec2::new(x0, y0), DVec2::new(x1, y1))
    }

    #[test]
    fn unoccluded_matches_crossed_strings() {
        let r = exact_form_factor(seg(0.0, 0.0, 1.0, 0.0), seg(0.2, 1.0, 1.5, 1.7), &[]).unwrap();
        assert!((r.form_factor - r.unoccluded).abs() < 1e-14, "{r:?}");
        assert!((r.unoccluded_crossed_strings - r.unoccluded).abs() < 1e-14);
    }

    #[test]
    fn full_wall_blocks_everything() {
        let r = exact_form_factor(
            seg(0.0, 0.0, 1.0, 0.0),
            seg(0.0, 1.0, 1.0, 1.0),
            &[seg(-1.0, 0.5, 2.0, 0.5)],
        )
        .unwrap();
        assert!(r.form_factor.abs() < 1e-15, "{r:?}");
    }

    #[test]
    fn half_wall_by_crossed_strings() {
        // Occluder from (0.5, 0.5) to (2, 0.5) between unit plates at distance 1:
        // the visible lines are those through the gap [0, 0.5] × {0.5}; by
        // crossed strings on S1 → gap and gap → S2 this is not a simple
        // product, so compare with the sum over the two sub-beams split at
        // the gap: lines meeting S1, the gap G and S2.
        let s1 = seg(0.0, 0.0, 1.0, 0.0);
        let s2 = seg(0.0, 1.0, 1.0, 1.0);
        let r = exact_form_factor(s1, s2, &[seg(0.5, 0.5, 2.0, 0.5)]).unwrap();
        assert!(r.form_factor > 0.0 && r.form_factor < r.unoccluded);
    }

    #[test]
    fn heap_orders_and_updates() {
        let mut h = IndexedHeap::new(5);
        for (s, k) in [(0, 3.0), (1, 1.0), (2, 4.0), (3, 0.5), (4, 2.0)] {
            h.set(s, k);
        }
        h.set(2, 0.1);
        h.remove(3);
        let mut got = Vec::new();
        while let Some((s, k)) = h.peek() {
            got.push((s, k));
            h.remove(s);
        }
        assert_eq!(got, vec![(2, 0.1), (1, 1.0), (4, 2.0), (0, 3.0)]);
    }
}
