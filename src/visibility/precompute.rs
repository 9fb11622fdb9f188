//! Per-cell angular enclosures of every cluster's directional functions
//! (DESIGN.md §2.3 "Computing them" and "Angular enclosures", paper §7.1).
//!
//! # Passes
//! Each cell `c = [cπ/N, (c+1)π/N]` of `Circle::half_turn(N)` is cut into
//! `K` equal sub-ranges ([`subcells_for`]: `K = clamp(2048/N, 2, 16)`, 8 at
//! N = 256), each widened by [`CELL_WIDENING`] on both sides (so the first
//! and last cover the widened cell, INTERFACES.md). For each sub-range one
//! bottom-up pass over the hierarchy builds every cluster's outer and inner
//! blocked lists in its centred frame ([`super::enclosure`]): leaves from
//! their occluders, a parent by merging its children's lists moved into its
//! frame. τ̄, R2, D and |P| are bounded on each sub-range from the list
//! lengths ([`super::enclosure`]), and the cell's enclosure is the hull of
//! its sub-ranges' (the width of outer minus inner grows linearly with the
//! range's width, so sub-ranges make τ̄ about `K` times tighter than one
//! pass over the whole cell). Cells are independent and run in parallel.
//!
//! # The R1 ladder, by chains
//! For θ₁, θ₂ in one sub-range `s`, `|B(θ₁) Δ B(θ₂)| ≤ Δ_s = |Outer_s| −
//! |Inner_s|`, and the symmetric difference obeys the triangle inequality
//! (`A Δ C ⊆ (A Δ B) ∪ (B Δ C)`). So for θ and θ′ joined by a chain of
//! sub-ranges, `|B(θ) Δ B(θ′)| ≤ Σ Δ_s` over the chain. Cut each cell into
//! `P` equal chain parts ([`CHAIN_PARTS`] = 4, or `K` if smaller), part
//! `q = cP + i` holding `H_q = Σ Δ_s` over its `K/P` sub-ranges. Since
//! `δ_j = 2^j π/N` spans `L = P·2^j` parts, θ in part `q` with
//! `|θ′ − θ| ≤ δ_j` is joined to θ′ through parts `q..q + L` (forward) or
//! `q − L..q` (backward), the 1e-12 widening of every sub-range absorbing
//! the rounding of the boundaries. Hence
//!
//! `R1(θ; δ_j)² ≤ max_{q in cell c} max(W_j(q), W_j(q − L))`,
//! `W_j(q) = Σ_{i=q}^{q+L} H_i` (indices mod PN: `B(θ + π)` is the
//! mirror image of `B(θ)`, so the `Δ`s are π-periodic),
//!
//! capped using `S = |B(θ)| + |B(θ′)| ∈ [s_lo, s_hi]` (from the cells'
//! lower and upper bounds of the blocked length over the cells `c − 2^j..c
//! + 2^j` that θ′ can reach) and the width `p_w` of the largest centred
//! projection there (both sets lie in it): `|B Δ B′| = S − 2|B ∩ B′| ≤ S`
//! and `|B ∩ B′| ≥ S − p_w`, so `|B Δ B′| ≤ min(S, 2p_w − S)`, maximised
//! over `[s_lo, s_hi]`. The first cap matters for sparse clusters, the
//! second for dense ones. The chain is tighter than
//! `|Outer(Ω)| − |Inner(Ω)|` over the whole window `Ω = c ± δ_j`, whose
//! width counts the motion over `2δ_j + w` instead of `δ_j`.
//!
//! # Cost and memory
//! `K` passes per cell, each linear in the total list length over all
//! levels, i.e. `O(occluders × depth)`; the ladder is `O(N · r1_levels)` per
//! cluster by doubling. Memory: the result, `clusters × (5 + r1_levels) × 2 ×
//! N` f64 (about 1.3 GB for 10⁵ occluders at `leaf_size` 8, N = 256; the
//! chain data live in the R1 lower-end arrays until the ladder is built),
//! plus a bounded batch of per-cell buffers.

use std::sync::atomic::{AtomicUsize, Ordering};

use mrvis_storage::{Circle, Enclosure};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::enclosure::{
    AngleRange, ROUNDING, discrepancy_upper, down, fmax, fmin, occluder_outer_inner, r2_bounds,
    transmittance_bounds, up,
};
use crate::hierarchy::Hierarchy;
use crate::{DVec2, Interval, MrvisError};

/// Default number of cells N on `[0, π)`.
pub const DEFAULT_CELLS: usize = 256;
/// Default number of R1 windows (the ladder `δ_j = 2^j π/N`, `j < R1_LEVELS`).
pub const R1_LEVELS: usize = 6;
/// Each cell (and each of its sub-ranges) is widened by this many radians on
/// both sides (INTERFACES.md).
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
/// `transmittance`, `r2` and `projection_len` have rigorous lower and upper
/// ends; `discrepancy` and `r1` have the trivially safe lower end 0 (they are
/// upper-only functions).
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

/// The number `K` of sub-ranges per cell for `cells` cells:
/// `clamp(2048 / cells, 2, 16)` (a power of two).
#[must_use]
pub fn subcells_for(cells: usize) -> usize {
    (2048 / cells.max(1)).clamp(2, 16)
}

/// The `k` sub-ranges of cell `c`, each widened by [`CELL_WIDENING`] on both sides.
#[must_use]
pub fn cell_subranges(domain: &Circle, c: usize, k: usize) -> Vec<AngleRange> {
    let (a, b) = domain.cell_range(c);
    let step = (b - a) / k as f64;
    (0..k)
        .map(|s| {
            let lo = if s == 0 { a } else { a + step * s as f64 };
            let hi = if s + 1 == k {
                b
            } else {
                a + step * (s + 1) as f64
            };
            AngleRange::new(lo - CELL_WIDENING, hi + CELL_WIDENING)
        })
        .collect()
}

// Slots of the per-node, per-cell output row.
const TAU_LO: usize = 0;
const TAU_HI: usize = 1;
const R2_LO: usize = 2;
const R2_HI: usize = 3;
const D_HI: usize = 4;
const P_LO: usize = 5;
const P_HI: usize = 6;
const BO_MAX: usize = 7;
const BI_MIN: usize = 8;
/// First of the `parts` chain sums `H_q` of the cell.
const H_BASE: usize = 9;

/// The number of chain parts per cell (a power of two dividing `K`).
const CHAIN_PARTS: usize = 4;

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
        let mut total = 0.0;
        let map = |iv: &Interval, d: (f64, f64)| {
            Interval::new(fmax(iv.lo + d.0, clip.lo), fmin(iv.hi + d.1, clip.hi))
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
                total += last.hi - last.lo;
            }
            scratch.push(next);
        }
        self.data.truncate(sr);
        self.starts.push(sr);
        self.data.extend_from_slice(scratch);
        if let Some(last) = scratch.last() {
            total += last.hi - last.lo;
        }
        total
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

/// Computes one cell over its sub-ranges: `out` has `nodes × (H_BASE + parts)`
/// entries; sub-range `k` adds its spread to chain part `k·parts/K`.
fn compute_cell(
    geom: &[NodeGeom],
    points: &[(DVec2, DVec2)],
    ranges: &[AngleRange],
    parts: usize,
    out: &mut [f64],
    ws: &mut Workspace,
) {
    let row = H_BASE + parts;
    let per_part = ranges.len() / parts;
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
                        insert_sorted(
                            &mut ws.leaf_outer,
                            Interval::new(fmax(o.lo, hull.lo), fmin(o.hi, hull.hi)),
                        );
                        insert_sorted(
                            &mut ws.leaf_inner,
                            Interval::new(fmax(i.lo, core.lo), fmin(i.hi, core.hi)),
                        );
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
            let bo = up(bo + slack).min(up(2.0 * (rmax + m)));
            let bi = down(bi - slack).max(0.0);
            let pmin = down(2.0 * (rmin - m)).max(0.0);
            let pmax = up(2.0 * (rmax + m));
            let tau = transmittance_bounds(bo, bi, pmin, pmax);
            let r2 = r2_bounds(bo, bi, pmin, pmax);
            let d = discrepancy_upper(outer, inner, rmax + m, tau, r2.1 * r2.1, slack);
            let spread = up((bo - bi).max(0.0));
            let o = &mut out[id * row..(id + 1) * row];
            if k == 0 {
                o[TAU_LO] = tau.0;
                o[TAU_HI] = tau.1;
                o[R2_LO] = r2.0;
                o[R2_HI] = r2.1;
                o[D_HI] = d;
                o[P_LO] = pmin;
                o[P_HI] = pmax;
                o[H_BASE..].fill(0.0);
                o[BO_MAX] = bo;
                o[BI_MIN] = bi;
            } else {
                o[TAU_LO] = o[TAU_LO].min(tau.0);
                o[TAU_HI] = o[TAU_HI].max(tau.1);
                o[R2_LO] = o[R2_LO].min(r2.0);
                o[R2_HI] = o[R2_HI].max(r2.1);
                o[D_HI] = o[D_HI].max(d);
                o[P_LO] = o[P_LO].min(pmin);
                o[P_HI] = o[P_HI].max(pmax);
                o[BO_MAX] = o[BO_MAX].max(bo);
                o[BI_MIN] = o[BI_MIN].min(bi);
            }
            let part = H_BASE + k / per_part;
            o[part] = up(o[part] + spread);
        }
    }
}

/// Inserts a non-empty interval into a list sorted by lower end
/// (insertion sort step); empty intervals are skipped.
#[inline]
fn insert_sorted(v: &mut Vec<Interval>, iv: Interval) {
    if iv.hi <= iv.lo {
        return;
    }
    let mut j = v.len();
    v.push(iv);
    while j > 0 && v[j - 1].lo > iv.lo {
        v[j] = v[j - 1];
        j -= 1;
    }
    v[j] = iv;
}

/// Joins a list sorted by lower end into an interval list in place and
/// returns its measure.
fn small_union(v: &mut Vec<Interval>) -> f64 {
    let mut w = 0usize;
    let mut total = 0.0;
    for r in 0..v.len() {
        let iv = v[r];
        if w > 0 && iv.lo <= v[w - 1].hi {
            if iv.hi > v[w - 1].hi {
                v[w - 1].hi = iv.hi;
            }
        } else {
            if w > 0 {
                total += v[w - 1].hi - v[w - 1].lo;
            }
            v[w] = iv;
            w += 1;
        }
    }
    if w > 0 {
        total += v[w - 1].hi - v[w - 1].lo;
    }
    v.truncate(w);
    total
}

/// Per-cell data of one cluster from which its R1 ladder is built.
struct ChainData<'a> {
    /// `H_q` for the `parts·N` chain parts.
    chain: &'a [f64],
    /// Chain parts per cell.
    parts: usize,
    /// Per cell, an upper bound of `|B(θ)|` over the cell.
    bo_max: &'a [f64],
    /// Per cell, a lower bound of `|B(θ)|` over the cell.
    bi_min: &'a [f64],
    /// Per cell, an upper bound of `|P(θ)|` over the cell.
    p_max: &'a [f64],
}

/// The R1 ladder of one cluster (module documentation); writes upper
/// bounds of R1(·; δ_j) into `out[j][c]`.
fn r1_ladder(d: &ChainData<'_>, out: &mut [&mut Vec<f64>]) {
    let n = d.bo_max.len();
    let chain = d.chain;
    let parts = d.parts;
    let m = chain.len();
    let log_parts = parts.trailing_zeros() as usize;
    // t = T_p: sums of 2^p consecutive parts starting at q (periodic), by doubling.
    let mut t: Vec<f64> = chain.to_vec();
    let mut t_next = vec![0.0; m];
    let mut p = 0usize;
    // Window extremes over cells c − 2^j..c + 2^j, by doubling from c − 1..c + 1.
    let window3 = |x: &[f64], pick: fn(f64, f64) -> f64| -> Vec<f64> {
        (0..n)
            .map(|c| pick(pick(x[(c + n - 1) % n], x[c]), x[(c + 1) % n]))
            .collect::<Vec<f64>>()
    };
    let mut mbo = window3(d.bo_max, f64::max);
    let mut mbi = window3(d.bi_min, f64::min);
    let mut mp = window3(d.p_max, f64::max);
    for (j, dst) in out.iter_mut().enumerate() {
        if j > 0 {
            let h = (1usize << (j - 1)) % n;
            let next = |x: &[f64], pick: fn(f64, f64) -> f64| -> Vec<f64> {
                (0..n)
                    .map(|c| pick(x[(c + n - h) % n], x[(c + h) % n]))
                    .collect::<Vec<f64>>()
            };
            mbo = next(&mbo, f64::max);
            mbi = next(&mbi, f64::min);
            mp = next(&mp, f64::max);
        }
        // δ_j spans L = parts·2^j chain parts; bring t up to T_{log2 L}:
        // T_{p+1}(q) = T_p(q) + T_p(q + 2^p).
        while p < j + log_parts {
            let step = (1usize << p) % m;
            for q in 0..m {
                t_next[q] = up(t[q] + t[(q + step) % m]);
            }
            std::mem::swap(&mut t, &mut t_next);
            p += 1;
        }
        // W_j(q) = T_{log2 L}(q) + H_{q + L}: the L + 1 parts from q.
        let len = (parts << j) % m;
        let w = |q: usize| up(t[q] + chain[(q + len) % m]);
        for c in 0..n {
            let mut bound = 0.0f64;
            for q in c * parts..(c + 1) * parts {
                bound = bound.max(w(q)).max(w((q + m - len) % m));
            }
            // Caps: with S = |B| + |B′| ∈ [s_lo, s_hi] and both sets in a
            // centred hull of width pw, |B Δ B′| ≤ min(S, 2·pw − S).
            let s_hi = up(d.bo_max[c] + mbo[c]);
            let s_lo = down(d.bi_min[c] + mbi[c]).max(0.0);
            let pw = mp[c];
            let cap = if s_lo >= pw {
                up(2.0 * pw - s_lo)
            } else if s_hi <= pw {
                s_hi
            } else {
                pw
            };
            let r1sq = bound.min(cap);
            dst[c] = up(up(r1sq.max(0.0)).sqrt());
        }
    }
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
    let levels = params.r1_levels;
    let domain = Circle::half_turn(n)?;
    let width = domain.cell_width();
    // R1 ladder δ_j = 2^j · π/N (INTERFACES.md).
    let r1_deltas: Vec<f64> = (0..levels).map(|j| (1u64 << j) as f64 * width).collect();
    let k_sub = subcells_for(n);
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
    // Result arrays: per node, per function (τ̄, R2, D, |P|, R1_0..), lo and hi over cells.
    let slots = 4 + levels;
    let mut lo: Vec<Vec<Vec<f64>>> = (0..nn)
        .map(|_| (0..slots).map(|_| vec![0.0; n]).collect())
        .collect();
    let mut hi: Vec<Vec<Vec<f64>>> = (0..nn)
        .map(|_| (0..slots).map(|_| vec![0.0; n]).collect())
        .collect();
    // Chain data per node: parts (parts·N), Bo max (N); |P| max is in hi[3].
    let parts = CHAIN_PARTS.min(k_sub);
    let row = H_BASE + parts;
    let mut chains: Vec<Vec<f64>> = if levels > 0 {
        (0..nn).map(|_| vec![0.0; parts * n]).collect()
    } else {
        Vec::new()
    };
    let mut bo_max: Vec<Vec<f64>> = if levels > 0 {
        (0..nn).map(|_| vec![0.0; n]).collect()
    } else {
        Vec::new()
    };
    let mut bi_min: Vec<Vec<f64>> = if levels > 0 {
        (0..nn).map(|_| vec![0.0; n]).collect()
    } else {
        Vec::new()
    };
    let done = AtomicUsize::new(0);
    let batch = (4 * rayon::current_num_threads()).clamp(8, 64);
    let mut first = 0usize;
    while first < n {
        let last = (first + batch).min(n);
        let rows: Vec<Vec<f64>> = (first..last)
            .into_par_iter()
            .map_init(Workspace::default, |ws, c| {
                let ranges = cell_subranges(&domain, c, k_sub);
                let mut out = vec![0.0; nn * row];
                compute_cell(&geom, &points, &ranges, parts, &mut out, ws);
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
                l[0][c] = o[TAU_LO];
                u[0][c] = o[TAU_HI];
                l[1][c] = o[R2_LO];
                u[1][c] = o[R2_HI];
                u[2][c] = o[D_HI];
                l[3][c] = o[P_LO];
                u[3][c] = o[P_HI];
                if levels > 0 {
                    chains[id][c * parts..(c + 1) * parts].copy_from_slice(&o[H_BASE..]);
                    bo_max[id][c] = o[BO_MAX];
                    bi_min[id][c] = o[BI_MIN];
                }
            }
        }
        first = last;
    }
    if levels > 0 {
        hi.par_iter_mut()
            .zip(chains.par_iter())
            .zip(bo_max.par_iter().zip(bi_min.par_iter()))
            .for_each(|((u, ch), (bm, bmin))| {
                let (head, tail) = u.split_at_mut(4);
                let mut dst: Vec<&mut Vec<f64>> = tail.iter_mut().collect();
                let data = ChainData {
                    chain: ch,
                    parts,
                    bo_max: bm,
                    bi_min: bmin,
                    p_max: &head[3],
                };
                r1_ladder(&data, &mut dst);
            });
    }
    drop(chains);
    drop(bo_max);
    drop(bi_min);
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
        let mut r1 = Vec::with_capacity(levels);
        for _ in 0..levels {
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
