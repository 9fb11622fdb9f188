//! Angular slabs and exact culling ([`super`] module docs): Θ cut
//! recursively into slabs, the occluders that cannot change the union culled
//! on each, and the kinetic sweep run on the rest.

use mrvis_storage::ArcWindow;
use std::f64::consts::PI;

use super::beam::Beam;
use super::integrate;
use super::sum::CompensatedSum;
use super::sweep::Sweep;
use crate::{DVec2, Segment};

/// A compensated sum of the slabs' integrals, and their swap count.
#[derive(Default)]
pub(super) struct SlabTotals {
    pub(super) sum: CompensatedSum,
    pub(super) events: u64,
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
pub(super) struct SlabFrame {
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
/// `±|p|` where `θ ≡ atan2(p)` or `atan2(p) + π` falls inside (docs/design.md §2.3:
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

impl SlabFrame {
    pub(super) fn new(beam: &Beam, clipped: &[Segment]) -> Self {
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
    pub(super) fn process(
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
        acc.sum.add(sweep.sum.value());
        acc.events += sweep.events;
    }

    /// [`SlabFrame::process`] restricted to `arcs` (sorted, disjoint, each
    /// `[start, end]`) inside `[a, b]`: the slab is culled once for all the
    /// arcs it holds and split at its middle while it holds more than one,
    /// so the culls of the upper levels are shared; a slab within one arc is
    /// processed as usual. Culling over a slab keeps the union exact for
    /// every θ of it, hence of any arc inside it.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn process_arcs(
        &self,
        beam: &Beam,
        clipped: &[Segment],
        a: f64,
        b: f64,
        arcs: &[(f64, f64)],
        cands: Vec<u32>,
        depth: u32,
        acc: &mut SlabTotals,
    ) {
        let inside: Vec<(f64, f64)> = arcs
            .iter()
            .map(|&(s, e)| (s.max(a), e.min(b)))
            .filter(|(s, e)| s < e)
            .collect();
        match inside.as_slice() {
            [] => {}
            [(s, e)] => self.process(beam, clipped, *s, *e, cands, depth, acc),
            _ => {
                let Some(kept) = self.cull(&cands, a, b) else {
                    return;
                };
                drop(cands);
                if depth >= MAX_DEPTH {
                    for &(s, e) in &inside {
                        self.process(beam, clipped, s, e, kept.clone(), depth, acc);
                    }
                    return;
                }
                let mid = 0.5 * (a + b);
                self.process_arcs(beam, clipped, a, mid, &inside, kept.clone(), depth + 1, acc);
                self.process_arcs(beam, clipped, mid, b, &inside, kept, depth + 1, acc);
            }
        }
    }
}
