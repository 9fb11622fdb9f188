//! Per-cell angular enclosures of every cluster's directional functions
//! (DESIGN.md §2.3 "Computing them" and "Angular enclosures", paper §7.1).
//!
//! For each cell `c = [cπ/N, (c+1)π/N]` of `Circle::half_turn(N)`, widened by
//! [`CELL_WIDENING`] on each side, and for each R1 window `δ_j = 2^j π/N`
//! (the cell widened by `δ_j + CELL_WIDENING`), one bottom-up pass over the
//! hierarchy builds every cluster's outer and inner blocked lists in its
//! centred frame ([`super::enclosure`]): leaves from their occluders, a parent
//! by merging its children's lists moved into its frame. The per-cluster
//! bounds follow from the list lengths and the projection-length range.
//! Cells are independent and run in parallel (rayon).
//!
//! Cost: `(1 + r1_levels)` passes per cell, each linear in the total list
//! length over all levels, i.e. `O(occluders × depth)`; memory: the result,
//! `clusters × (5 + r1_levels) × 2 × N` f64 (about 1.3 GB for 10⁵ occluders
//! at `leaf_size` 8, N = 256), plus a bounded batch of per-cell buffers.

use std::sync::atomic::{AtomicUsize, Ordering};

use mrvis_storage::{Circle, Enclosure};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::enclosure::{
    AngleRange, ROUNDING, discrepancy_upper, down, occluder_outer_inner, r1_upper, r2_bounds,
    transmittance_bounds, up,
};
use super::slice::measure;
use crate::hierarchy::Hierarchy;
use crate::{DVec2, Interval, MrvisError};

/// Default number of cells N on `[0, π)`.
pub const DEFAULT_CELLS: usize = 256;
/// Default number of R1 windows (the ladder `δ_j = 2^j π/N`, `j < R1_LEVELS`).
pub const R1_LEVELS: usize = 6;
/// Each cell is widened by this many radians on both sides (INTERFACES.md).
pub const CELL_WIDENING: f64 = 1e-12;

/// Parameters of [`precompute`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct PrecomputeParams {
    /// Number of cells N, a power of two in `1..=2^20`.
    pub cells: usize,
    /// Number of R1 windows (`0..=24`).
    pub r1_levels: usize,
}

impl Default for PrecomputeParams {
    fn default() -> Self {
        Self {
            cells: DEFAULT_CELLS,
            r1_levels: R1_LEVELS,
        }
    }
}

/// The enclosures of one cluster's directional functions, one interval per cell.
///
/// `r2`'s lower ends are rigorous lower bounds; `discrepancy` and `r1` have
/// the trivially safe lower end 0 (they are upper-only functions).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClusterEnclosures {
    /// τ̄, the directional transmittance.
    pub transmittance: Enclosure<Circle>,
    /// R2 = ‖τ − τ̄‖ on P.
    pub r2: Enclosure<Circle>,
    /// D, the discrepancy.
    pub discrepancy: Enclosure<Circle>,
    /// R1(θ; δ_j) for the ladder `j = 0..r1_levels`, centred frame.
    pub r1: Vec<Enclosure<Circle>>,
    /// |P_C(θ)|.
    pub projection_len: Enclosure<Circle>,
}

/// The precomputed enclosures of every cluster of a hierarchy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Precomputed {
    /// Number of cells N.
    pub cells: usize,
    /// The domain, `Circle::half_turn(N)`.
    pub domain: Circle,
    /// The R1 window half-widths `δ_j = 2^j π/N`.
    pub r1_deltas: Vec<f64>,
    /// Indexed by node id.
    pub clusters: Vec<ClusterEnclosures>,
}

impl Precomputed {
    /// The smallest ladder level `j` with `δ_j ≥ delta` (INTERFACES.md), or
    /// `None` if `delta` exceeds the largest window (or is NaN).
    #[must_use]
    pub fn r1_level_for(&self, delta: f64) -> Option<usize> {
        self.r1_deltas.iter().position(|&d| d >= delta)
    }
}

/// The widened angle range of cell `c` of `domain`, further widened by
/// `delta` on both sides: `[cw − δ − 1e-12, (c+1)w + δ + 1e-12]`.
#[must_use]
pub fn cell_angle_range(domain: &Circle, c: usize, delta: f64) -> AngleRange {
    let (a, b) = domain.cell_range(c);
    AngleRange::new(a - delta - CELL_WIDENING, b + delta + CELL_WIDENING)
}

// Slots of the per-node, per-cell output row.
const TAU_LO: usize = 0;
const TAU_HI: usize = 1;
const R2_LO: usize = 2;
const R2_HI: usize = 3;
const D_HI: usize = 4;
const P_LO: usize = 5;
const P_HI: usize = 6;
const R1_0: usize = 7;

#[derive(Clone, Copy)]
struct NodeGeom {
    extent: DVec2,
    radius: f64,
    count: f64,
    children: Option<[u32; 2]>,
    /// `c_left − c` and `c_right − c` for an internal node (zero for a leaf).
    to_left: DVec2,
    to_right: DVec2,
    start: usize,
    end: usize,
}

/// A stack of interval lists in one buffer (children before parents).
#[derive(Default)]
struct ListStack {
    data: Vec<Interval>,
    starts: Vec<usize>,
}

impl ListStack {
    fn clear(&mut self) {
        self.data.clear();
        self.starts.clear();
    }

    fn push(&mut self, list: &[Interval]) {
        self.starts.push(self.data.len());
        self.data.extend_from_slice(list);
    }

    fn top(&self) -> &[Interval] {
        &self.data[*self.starts.last().expect("non-empty stack")..]
    }

    /// Replaces the two top lists (top = left child, below = right child)
    /// by their union, each interval `[l, h]` of the left list mapped to
    /// `[l + dl.0, h + dl.1]` and of the right list to `[l + dr.0, h + dr.1]`,
    /// clipped to `clip`; empty intervals are dropped. Returns the measure
    /// of the merged list.
    fn merge_top_two(
        &mut self,
        dl: (f64, f64),
        dr: (f64, f64),
        clip: Interval,
        scratch: &mut Vec<Interval>,
    ) -> f64 {
        let sl = self.starts.pop().expect("left list");
        let sr = self.starts.pop().expect("right list");
        let (right, left) = self.data[sr..].split_at(sl - sr);
        scratch.clear();
        let map = |iv: &Interval, d: (f64, f64)| {
            Interval::new((iv.lo + d.0).max(clip.lo), (iv.hi + d.1).min(clip.hi))
        };
        let (mut i, mut j) = (0usize, 0usize);
        loop {
            let next = match (left.get(i), right.get(j)) {
                (Some(x), Some(y)) => {
                    let (mx, my) = (map(x, dl), map(y, dr));
                    if mx.lo <= my.lo {
                        i += 1;
                        mx
                    } else {
                        j += 1;
                        my
                    }
                }
                (Some(x), None) => {
                    i += 1;
                    map(x, dl)
                }
                (None, Some(y)) => {
                    j += 1;
                    map(y, dr)
                }
                (None, None) => break,
            };
            if next.hi <= next.lo {
                continue;
            }
            if let Some(last) = scratch.last_mut() {
                if next.lo <= last.hi {
                    if next.hi > last.hi {
                        last.hi = next.hi;
                    }
                    continue;
                }
            }
            scratch.push(next);
        }
        self.data.truncate(sr);
        self.starts.push(sr);
        self.data.extend_from_slice(scratch);
        measure(scratch)
    }
}

#[derive(Default)]
struct Workspace {
    outer: ListStack,
    inner: ListStack,
    scratch: Vec<Interval>,
    leaf_outer: Vec<Interval>,
    leaf_inner: Vec<Interval>,
}

/// Computes one cell: `out` has `nodes × row` entries.
fn compute_cell(
    geom: &[NodeGeom],
    points: &[(DVec2, DVec2)],
    ranges: &[AngleRange],
    row: usize,
    out: &mut [f64],
    ws: &mut Workspace,
) {
    for (k, range) in ranges.iter().enumerate() {
        ws.outer.clear();
        ws.inner.clear();
        for id in (0..geom.len()).rev() {
            let g = &geom[id];
            let (rmin, rmax) = range.half_width_range(g.extent);
            let m = ROUNDING * g.radius;
            // B(θ) ⊆ P(θ) ⊆ [−r_max, r_max]; Inner ⊆ ∩_θ P(θ) = [−r_min, r_min].
            let hull = Interval::new(-rmax - m, rmax + m);
            let core = Interval::new(-rmin + m, rmin - m);
            let (bo, bi) = match g.children {
                None => {
                    ws.leaf_outer.clear();
                    ws.leaf_inner.clear();
                    for &(u, v) in &points[g.start..g.end] {
                        let (o, i) = occluder_outer_inner(range, u, v, m);
                        ws.leaf_outer.push(o.intersect(&hull));
                        ws.leaf_inner.push(i.intersect(&core));
                    }
                    let bo = small_union(&mut ws.leaf_outer);
                    let bi = small_union(&mut ws.leaf_inner);
                    ws.outer.push(&ws.leaf_outer);
                    ws.inner.push(&ws.leaf_inner);
                    (bo, bi)
                }
                Some(_) => {
                    // Shift of a child's frame: s(θ) = (c_child − c)·n(θ) ∈ [s_lo, s_hi].
                    let (ll, lh) = range.sinusoid_range(g.to_left);
                    let (rl, rh) = range.sinusoid_range(g.to_right);
                    let bo = ws.outer.merge_top_two(
                        (ll - m, lh + m),
                        (rl - m, rh + m),
                        hull,
                        &mut ws.scratch,
                    );
                    let bi = ws.inner.merge_top_two(
                        (lh + m, ll - m),
                        (rh + m, rl - m),
                        core,
                        &mut ws.scratch,
                    );
                    (bo, bi)
                }
            };
            let outer = ws.outer.top();
            let inner = ws.inner.top();
            let slack =
                ROUNDING * g.radius * (outer.len() as f64 + inner.len() as f64 + g.count + 2.0);
            let bo = up(bo + slack);
            let bi = down(bi - slack).max(0.0);
            let o = &mut out[id * row..(id + 1) * row];
            if k == 0 {
                let pmin = down(2.0 * (rmin - m)).max(0.0);
                let pmax = up(2.0 * (rmax + m));
                let tau = transmittance_bounds(bo, bi, pmin, pmax);
                let r2 = r2_bounds(bo, bi, pmin, pmax);
                o[TAU_LO] = tau.0;
                o[TAU_HI] = tau.1;
                o[R2_LO] = r2.0;
                o[R2_HI] = r2.1;
                o[D_HI] = discrepancy_upper(outer, inner, rmax + m, tau, r2.1 * r2.1, slack);
                o[P_LO] = pmin;
                o[P_HI] = pmax;
            } else {
                o[R1_0 + k - 1] = r1_upper(bo, bi);
            }
        }
    }
}

/// Union of a few intervals in place (insertion sort by lower end, then
/// join); empty ones are dropped. Returns the measure.
fn small_union(v: &mut Vec<Interval>) -> f64 {
    v.retain(|iv| iv.hi > iv.lo);
    for i in 1..v.len() {
        let x = v[i];
        let mut j = i;
        while j > 0 && v[j - 1].lo > x.lo {
            v[j] = v[j - 1];
            j -= 1;
        }
        v[j] = x;
    }
    let mut w = 0usize;
    for r in 0..v.len() {
        let iv = v[r];
        if w > 0 && iv.lo <= v[w - 1].hi {
            if iv.hi > v[w - 1].hi {
                v[w - 1].hi = iv.hi;
            }
        } else {
            v[w] = iv;
            w += 1;
        }
    }
    v.truncate(w);
    measure(v)
}

/// Precomputes the enclosures of every cluster of `h` over the cells of
/// `Circle::half_turn(params.cells)` (DESIGN.md §2.3), in parallel over
/// cells. `progress`, if given, is called as `progress(done, total)` after
/// each finished cell (from worker threads, in no particular order).
///
/// # Errors
/// [`MrvisError::BadParameter`] if `cells` is not a power of two in
/// `1..=2^20` or `r1_levels > 24`; [`MrvisError::Storage`] if an enclosure
/// fails its checks (a bug: never expected).
pub fn precompute(
    h: &Hierarchy,
    params: PrecomputeParams,
    progress: Option<&(dyn Fn(usize, usize) + Sync)>,
) -> Result<Precomputed, MrvisError> {
    let n = params.cells;
    if n == 0 || !n.is_power_of_two() || n > (1 << 20) {
        return Err(MrvisError::BadParameter {
            name: "cells",
            reason: format!("must be a power of two in 1..=1048576, found {n}"),
        });
    }
    if params.r1_levels > 24 {
        return Err(MrvisError::BadParameter {
            name: "r1_levels",
            reason: format!("must be at most 24, found {}", params.r1_levels),
        });
    }
    let domain = Circle::half_turn(n)?;
    let width = domain.cell_width();
    // R1 ladder δ_j = 2^j · π/N (INTERFACES.md).
    let r1_deltas: Vec<f64> = (0..params.r1_levels)
        .map(|j| (1u64 << j) as f64 * width)
        .collect();
    let nodes = h.nodes();
    let geom: Vec<NodeGeom> = nodes
        .iter()
        .map(|nd| {
            let c = nd.bbox.center();
            let (to_left, to_right) = match nd.children {
                Some([l, r]) => (
                    nodes[l as usize].bbox.center() - c,
                    nodes[r as usize].bbox.center() - c,
                ),
                None => (DVec2::ZERO, DVec2::ZERO),
            };
            NodeGeom {
                extent: nd.bbox.extent(),
                radius: 0.5 * nd.bbox.extent().length(),
                count: nd.len() as f64,
                children: nd.children,
                to_left,
                to_right,
                start: nd.range.start as usize,
                end: nd.range.end as usize,
            }
        })
        .collect();
    // Centred end points of every occluder in its leaf's frame, computed as
    // `p − c` exactly as the exact functions do ([`super::slice::centred_projection`]).
    let mut points = vec![(DVec2::ZERO, DVec2::ZERO); h.occluders().len()];
    for nd in nodes.iter().filter(|nd| nd.is_leaf()) {
        let c = nd.bbox.center();
        let r = nd.range.start as usize..nd.range.end as usize;
        for (p, s) in points[r.clone()].iter_mut().zip(&h.occluders()[r]) {
            *p = (s.a - c, s.b - c);
        }
    }
    let nn = geom.len();
    let row = R1_0 + params.r1_levels;
    // Result arrays: per node, per function, lo and hi over cells.
    let slots = 4 + params.r1_levels + 1;
    let mut lo: Vec<Vec<Vec<f64>>> = (0..nn)
        .map(|_| (0..slots).map(|_| vec![0.0; n]).collect())
        .collect();
    let mut hi: Vec<Vec<Vec<f64>>> = (0..nn)
        .map(|_| (0..slots).map(|_| vec![0.0; n]).collect())
        .collect();
    let done = AtomicUsize::new(0);
    let batch = (4 * rayon::current_num_threads()).clamp(8, 64);
    let mut first = 0usize;
    while first < n {
        let last = (first + batch).min(n);
        let rows: Vec<Vec<f64>> = (first..last)
            .into_par_iter()
            .map_init(Workspace::default, |ws, c| {
                let ranges: Vec<AngleRange> = std::iter::once(0.0)
                    .chain(r1_deltas.iter().copied())
                    .map(|d| cell_angle_range(&domain, c, d))
                    .collect();
                let mut out = vec![0.0; nn * row];
                compute_cell(&geom, &points, &ranges, row, &mut out, ws);
                let k = done.fetch_add(1, Ordering::Relaxed) + 1;
                if let Some(p) = progress {
                    p(k, n);
                }
                out
            })
            .collect();
        // Node-major scatter: each destination vector is written contiguously.
        for id in 0..nn {
            let (l, u) = (&mut lo[id], &mut hi[id]);
            for (ci, out) in rows.iter().enumerate() {
                let c = first + ci;
                let o = &out[id * row..(id + 1) * row];
                // Slot order: τ̄, R2, D, |P|, R1_0.. .
                l[0][c] = o[TAU_LO];
                u[0][c] = o[TAU_HI];
                l[1][c] = o[R2_LO];
                u[1][c] = o[R2_HI];
                u[2][c] = o[D_HI];
                l[3][c] = o[P_LO];
                u[3][c] = o[P_HI];
                for j in 0..params.r1_levels {
                    u[4 + j][c] = o[R1_0 + j];
                }
            }
        }
        first = last;
    }
    let mut clusters = Vec::with_capacity(nn);
    for (l, u) in lo.into_iter().zip(hi) {
        let mut pairs = l
            .into_iter()
            .zip(u)
            .map(|(l, u)| Enclosure::try_new(domain, l, u));
        let mut next = || pairs.next().expect("slot count");
        let transmittance = next()?;
        let r2 = next()?;
        let discrepancy = next()?;
        let projection_len = next()?;
        let mut r1 = Vec::with_capacity(params.r1_levels);
        for _ in 0..params.r1_levels {
            r1.push(next()?);
        }
        clusters.push(ClusterEnclosures {
            transmittance,
            r2,
            discrepancy,
            r1,
            projection_len,
        });
    }
    Ok(Precomputed {
        cells: n,
        domain,
        r1_deltas,
        clusters,
    })
}
