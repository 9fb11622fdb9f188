//! Per-cell angular enclosures of every cluster's directional functions
//! (DESIGN.md §2.3 "Computing them" and "Angular enclosures", paper §7.1).
//!
//! # Affine passes
//! Each cell `c = [cπ/N, (c+1)π/N]` of `Circle::half_turn(N)` is cut into
//! [`SUBRANGES`] equal sub-ranges, each widened by [`CELL_WIDENING`] on both
//! sides (so the cell is covered with the widening INTERFACES.md asks for).
//! For each sub-range one bottom-up pass over the hierarchy builds every cluster's ordered outer and inner *affine*
//! lists in its centred frame ([`super::affine`]): leaves from their
//! occluders, a parent by merging its children's lists moved into its frame
//! by the (affine) shift of the centres. Cells are independent and run in
//! parallel (rayon). From the lists, per cluster and sub-range (the cell's
//! enclosure is the hull of its sub-ranges'):
//!
//! - `|B(θ_m + Δ)| ∈ [Bi(Δ), Bo(Δ)]`, both affine in Δ;
//! - τ̄: the static box `[1 − Bo′/P_min, 1 − Bi/P_max]` (DESIGN.md §2.3,
//!   [`super::enclosure::transmittance_bounds`]) intersected with the affine
//!   ratios `1 − Bo(Δ)/P_lo(Δ)`, `1 − Bi(Δ)/P_hi(Δ)`, monotone in Δ so taken
//!   at `±h`;
//! - R2: the maximum / minimum of `B(P − B)/P` over the `(B, P)` box of each
//!   of the cell's [`CHAIN_PARTS`] parts ([`super::enclosure::r2_bounds`]);
//! - D: the maximum-subarray bounds of [`super::enclosure::discrepancy_upper`]
//!   evaluated at both ends of the cell (convex in Δ, [`super::affine`]),
//!   capped by R2²;
//! - |P|: its exact extremes over the cell ([`super::enclosure::AngleRange`]).
//!
//! # The R1 ladder, by chains
//! For θ₁, θ₂ in one part `s` of a cell, `|B(θ₁) Δ B(θ₂)| ≤ H_s` (the hull
//! minus core measure of [`super::affine::part_spread`]), and the symmetric
//! difference obeys the triangle inequality (`A Δ C ⊆ (A Δ B) ∪ (B Δ C)`).
//! So for θ and θ′ joined by a chain of parts, `|B(θ) Δ B(θ′)| ≤ Σ H_s` over
//! the chain. Cells are cut into `P` = [`CHAIN_PARTS`] equal parts (interior
//! part boundaries widened by 1e-12 on both sides, cell ends by the cell's
//! widening, so that rounding of the boundaries cannot open a gap); part
//! `q = cP + i`. Since `δ_j = 2^j π/N` spans `L = P·2^j` parts, θ in part `q`
//! with `|θ′ − θ| ≤ δ_j` is joined to θ′ through parts `q..q + L` (forward)
//! or `q − L..q` (backward). Hence
//!
//! `R1(θ; δ_j)² ≤ max_{q in cell c} max(W_j(q), W_j(q − L))`,
//! `W_j(q) = Σ_{i=q}^{q+L} H_i` (indices mod PN: `B(θ + π)` is the
//! mirror image of `B(θ)`, so the `H`s are π-periodic),
//!
//! capped using `S = |B(θ)| + |B(θ′)| ∈ [s_lo, s_hi]` (from the cells'
//! lower and upper bounds of the blocked length over the cells `c − 2^j..c
//! + 2^j` that θ′ can reach) and the width `p_w` of the largest centred
//! projection there (both sets lie in it): `|B Δ B′| = S − 2|B ∩ B′| ≤ S`
//! and `|B ∩ B′| ≥ S − p_w`, so `|B Δ B′| ≤ min(S, 2p_w − S)`, maximised
//! over `[s_lo, s_hi]`. The first cap matters for sparse clusters, the
//! second for dense ones. The chain is tighter than
//! `|Outer(Ω)| − |Inner(Ω)|` over the whole window `Ω = c ± δ_j` (DESIGN.md
//! §2.3's suggestion), whose width counts the motion over `2δ_j + w` instead
//! of `δ_j`.
//!
//! # Cost and memory
//! [`SUBRANGES`] passes per cell, each linear in the total list length over
//! all levels, i.e. `O(occluders × depth)` per cell; the ladder is `O(N · r1_levels)` per
//! cluster by doubling. Memory: the result, `clusters × (4 + r1_levels) × 2
//! × N` f64 (about 1.3 GB for 10⁵ occluders at `leaf_size` 8, N = 256),
//! the chain data (`clusters × (P + 2) × N` f64 until the ladder is built),
//! plus a bounded batch of per-cell buffers.

use std::sync::atomic::{AtomicUsize, Ordering};

use mrvis_storage::{Circle, Enclosure};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::affine::{
    AffineInterval, CellFrame, max_window_at, measure_affine, part_spread, push_inner, push_outer,
};
use super::enclosure::{AngleRange, ROUNDING, r2_bounds, transmittance_bounds};
use super::profile::{HalfWidth, ProfileScratch, edge_bounds};
use crate::hierarchy::Hierarchy;
use crate::rounding::{down, fmax, fmin, norm, up};
use crate::{DVec2, MrvisError};

/// Default number of cells N on `[0, π)`.
pub const DEFAULT_CELLS: usize = 256;
/// Default number of R1 windows (the ladder `δ_j = 2^j π/N`, `j < R1_LEVELS`).
pub const R1_LEVELS: usize = 6;
/// Each cell (and each interior chain-part boundary) is widened by this many radians on
/// both sides (INTERFACES.md).
pub const CELL_WIDENING: f64 = 1e-12;

/// The most f64 values [`precompute`] allocates for its results (4 GiB): a
/// product of cells, R1 levels and clusters above it is refused before
/// allocating (an independent review asked for 14.5 GB with `--cells
/// 1048576 --r1-levels 24 --leaf-size 1` on 16 leaves). 10⁵ occluders at
/// N = 256 need about a third of it.
pub const MAX_PRECOMPUTE_VALUES: usize = 1 << 29;

/// The largest scene coordinate [`precompute`] accepts: its enclosures
/// multiply coordinates (projections, squared lengths, products of
/// measures), which overflow just above 10¹⁵⁴ (found by an independent review:
/// "non-finite bound [0, inf]" at scales of 10¹⁵⁵).
pub const MAX_SCENE_COORDINATE: f64 = 1e154;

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

/// Affine passes per cell: each covers one of this many equal sub-ranges
/// (each widened by 1e-12 rad on both sides), which quarters the second-order
/// errors and halves the motion that forces merges.
pub const SUBRANGES: usize = 2;

/// The number of chain parts per cell (a power of two): the resolution of the R1 chains and of the R2 boxes.
pub const CHAIN_PARTS: usize = 4;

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
    /// The absolute position allowance of the node's lists ([`position_margin`]).
    margin: f64,
}

/// The absolute allowance on the positions of a node's lists: the relative
/// [`ROUNDING`] of its size, plus the rounding of coordinates: every centred
/// point `p − c` and every frame shift `c_child − c` is rounded to within an
/// ulp of the coordinates, the box centre itself may sit an ulp off the true
/// midpoint (so the exact functions' `[−r, r]` can miss an occluder by that
/// much), and a node's lists carry one shift per level below it. With
/// `a = |c.x| + |c.y| + radius` bounding the coordinates involved, this is
/// `2 (height + 2) ε a` — negligible for coordinates of order the scene size,
/// decisive at offsets ~10⁷ where an ulp (≈ 2e-9) exceeds `ROUNDING · radius`.
fn position_margin(centre: DVec2, radius: f64, height: usize) -> f64 {
    let a = centre.x.abs() + centre.y.abs() + radius;
    ROUNDING * radius + 2.0 * (height as f64 + 2.0) * f64::EPSILON * a
}

/// A stack of ordered affine lists in one buffer (children before parents).
#[derive(Default)]
struct ListStack {
    data: Vec<AffineInterval>,
    starts: Vec<usize>,
}

impl ListStack {
    fn clear(&mut self) {
        self.data.clear();
        self.starts.clear();
    }

    fn push(&mut self, list: &[AffineInterval]) {
        self.starts.push(self.data.len());
        self.data.extend_from_slice(list);
    }

    fn top(&self) -> &[AffineInterval] {
        &self.data[*self.starts.last().expect("non-empty stack")..]
    }

    /// Replaces the two top lists (top = left child, below = right child) by
    /// their union: each interval is mapped by `map_l` / `map_r` (the frame
    /// shift; `None` drops it) and pushed in order of its mid-cell lower end
    /// with `push`.
    fn merge_top_two(
        &mut self,
        map_l: impl Fn(&AffineInterval) -> Option<AffineInterval>,
        map_r: impl Fn(&AffineInterval) -> Option<AffineInterval>,
        push: impl Fn(&mut Vec<AffineInterval>, AffineInterval),
        scratch: &mut Vec<AffineInterval>,
    ) {
        let sl = self.starts.pop().expect("left list");
        let sr = self.starts.pop().expect("right list");
        let (right, left) = self.data[sr..].split_at(sl - sr);
        scratch.clear();
        let mut li = left.iter().filter_map(&map_l).peekable();
        let mut ri = right.iter().filter_map(&map_r).peekable();
        loop {
            let next = match (li.peek(), ri.peek()) {
                (Some(x), Some(y)) => {
                    if x.lo0 <= y.lo0 {
                        li.next()
                    } else {
                        ri.next()
                    }
                }
                (Some(_), None) => li.next(),
                (None, Some(_)) => ri.next(),
                (None, None) => break,
            };
            push(scratch, next.expect("peeked"));
        }
        self.data.truncate(sr);
        self.starts.push(sr);
        self.data.extend_from_slice(scratch);
    }
}

#[derive(Default)]
struct Workspace {
    outer: ListStack,
    inner: ListStack,
    scratch: Vec<AffineInterval>,
    leaf: Vec<(AffineInterval, Option<AffineInterval>)>,
    leaf_outer: Vec<AffineInterval>,
    leaf_inner: Vec<AffineInterval>,
    leaf_sorted: Vec<AffineInterval>,
}

/// Affine bounds `(lo0, lo1, hi0, hi1)` of the projection half-width
/// `r(θ_m + Δ)` of a box of extent `e` over the cell, or `None` if a
/// quadrant boundary lies inside the cell (only for N = 1).
///
/// Inside a quadrant `r = (s_c e_x cos θ + s_s e_y sin θ)/2` is a sinusoid,
/// bounded by [`CellFrame::project`]; the cell's 1e-12 widening may cross a
/// quadrant boundary, where `r` differs from that sinusoid by at most
/// `(e_x + e_y)·1e-12`, which is added.
fn half_width_affine(
    frame: &CellFrame,
    range: &AngleRange,
    e: DVec2,
) -> Option<(f64, f64, f64, f64)> {
    let q = std::f64::consts::FRAC_PI_2;
    let inner_start = range.start() + 2.0 * CELL_WIDENING;
    let inner_end = range.end() - 2.0 * CELL_WIDENING;
    let k = (inner_start / q).floor();
    if (k + 1.0) * q < inner_end {
        return None;
    }
    let v = DVec2::new(
        0.5 * frame.cos_m.signum() * e.x,
        0.5 * frame.sin_m.signum() * e.y,
    );
    let (x, t, elo, ehi) = frame.project(v);
    let allowance = (e.x + e.y) * 2.0 * CELL_WIDENING;
    Some((x - elo - allowance, t, x + ehi + allowance, t))
}

/// Computes one cell: `out` has `nodes × (H_BASE + parts)` entries. With
/// `keep`, only the rows of nodes `keep[id]` are computed (every node's lists
/// are still built: parents need them).
#[allow(clippy::too_many_arguments)]
fn compute_cell(
    geom: &[NodeGeom],
    points: &[(DVec2, DVec2)],
    domain: &Circle,
    c: usize,
    parts: usize,
    keep: Option<&[bool]>,
    out: &mut [f64],
    ws: &mut Workspace,
    mut prof: Option<&mut ProfileSink<'_>>,
) {
    let (a, b) = domain.cell_range(c);
    let step = (b - a) / SUBRANGES as f64;
    for sub in 0..SUBRANGES {
        let lo = if sub == 0 { a } else { a + step * sub as f64 };
        let hi = if sub + 1 == SUBRANGES {
            b
        } else {
            a + step * (sub + 1) as f64
        };
        let frame = CellFrame::new(0.5 * (lo + hi), 0.5 * (hi - lo) + CELL_WIDENING);
        let range = AngleRange::new(lo - CELL_WIDENING, hi + CELL_WIDENING);
        let per = parts / SUBRANGES;
        compute_subrange(
            geom,
            points,
            &frame,
            &range,
            per,
            sub * per,
            parts,
            sub == 0,
            keep,
            out,
            ws,
            prof.as_deref_mut(),
        );
    }
}

/// One affine pass over the sub-range `frame` of a cell: writes (`first`) or
/// combines into the cell's row, and fills chain parts `part0..part0 + per`.
#[allow(clippy::too_many_arguments)]
fn compute_subrange(
    geom: &[NodeGeom],
    points: &[(DVec2, DVec2)],
    frame: &CellFrame,
    range: &AngleRange,
    per: usize,
    part0: usize,
    parts: usize,
    first: bool,
    keep: Option<&[bool]>,
    out: &mut [f64],
    ws: &mut Workspace,
    mut prof: Option<&mut ProfileSink<'_>>,
) {
    let row = H_BASE + parts;
    let h = frame.h;
    // Chain part boundaries; interior ones widened by 1e-12 on both sides.
    let bounds: Vec<(f64, f64)> = (0..per)
        .map(|k| {
            let a = if k == 0 {
                -h
            } else {
                -h + 2.0 * h * k as f64 / per as f64 - CELL_WIDENING
            };
            let b = if k + 1 == per {
                h
            } else {
                -h + 2.0 * h * (k + 1) as f64 / per as f64 + CELL_WIDENING
            };
            (a, b)
        })
        .collect();
    ws.outer.clear();
    ws.inner.clear();
    for id in (0..geom.len()).rev() {
        let g = &geom[id];
        let m = g.margin;
        match g.children {
            None => {
                ws.leaf.clear();
                for &(u, v) in &points[g.start..g.end] {
                    ws.leaf.push(frame.occluder(u, v, m));
                }
                ws.leaf.sort_unstable_by(|p, q| p.0.lo0.total_cmp(&q.0.lo0));
                ws.leaf_outer.clear();
                for (o, _) in &ws.leaf {
                    push_outer(&mut ws.leaf_outer, *o, h);
                }
                ws.leaf_sorted.clear();
                ws.leaf_sorted.extend(ws.leaf.iter().filter_map(|p| p.1));
                ws.leaf_sorted
                    .sort_unstable_by(|p, q| p.lo0.total_cmp(&q.lo0));
                ws.leaf_inner.clear();
                for &i in &ws.leaf_sorted {
                    push_inner(&mut ws.leaf_inner, i, h, m);
                }
                ws.outer.push(&ws.leaf_outer);
                ws.inner.push(&ws.leaf_inner);
            }
            Some(_) => {
                // Shift of a child's frame: s(Δ) = (c_child − c)·n(θ_m + Δ).
                let (xl, tl, ll, lh) = frame.project(g.to_left);
                let (xr, tr, rl, rh) = frame.project(g.to_right);
                let widen = |x: f64, t: f64, elo: f64, ehi: f64| {
                    move |iv: &AffineInterval| {
                        Some(AffineInterval {
                            lo0: iv.lo0 + x - elo - m,
                            lo1: iv.lo1 + t,
                            hi0: iv.hi0 + x + ehi + m,
                            hi1: iv.hi1 + t,
                        })
                    }
                };
                let narrow = |x: f64, t: f64, elo: f64, ehi: f64| {
                    move |iv: &AffineInterval| {
                        let j = AffineInterval {
                            lo0: iv.lo0 + x + ehi + m,
                            lo1: iv.lo1 + t,
                            hi0: iv.hi0 + x - elo - m,
                            hi1: iv.hi1 + t,
                        };
                        j.positive(h).then_some(j)
                    }
                };
                ws.outer.merge_top_two(
                    widen(xl, tl, ll, lh),
                    widen(xr, tr, rl, rh),
                    |l, x| push_outer(l, x, h),
                    &mut ws.scratch,
                );
                ws.inner.merge_top_two(
                    narrow(xl, tl, ll, lh),
                    narrow(xr, tr, rl, rh),
                    |l, x| push_inner(l, x, h, m),
                    &mut ws.scratch,
                );
            }
        }
        if keep.is_some_and(|k| !k[id]) {
            continue;
        }
        let outer = ws.outer.top();
        let inner = ws.inner.top();
        let slack = ROUNDING * g.radius * (outer.len() as f64 + inner.len() as f64 + g.count + 2.0);
        // Static projection bounds (exact extremes) and affine ones.
        let (rmin, rmax) = range.half_width_range(g.extent);
        let pmin = down(2.0 * (rmin - m)).max(0.0);
        let pmax = up(2.0 * (rmax + m));
        // Blocked-length bounds: affine in Δ, extremes at ±h.
        let (bo0, bo1) = measure_affine(outer);
        let (bi0, bi1) = measure_affine(inner);
        let bo_ends = [up(bo0 - bo1 * h + slack), up(bo0 + bo1 * h + slack)];
        let bi_ends = [
            down(bi0 - bi1 * h - slack).max(0.0),
            down(bi0 + bi1 * h - slack).max(0.0),
        ];
        let bo_max = fmin(fmax(bo_ends[0], bo_ends[1]), pmax);
        let bi_min = fmin(bi_ends[0], bi_ends[1]);
        // Affine bounds of |P(θ_m + Δ)| (None only for N = 1).
        let half_aff = half_width_affine(frame, range, g.extent);
        let p_aff = half_aff.map(|(l0, l1, h0, h1)| {
            (
                move |d: f64| 2.0 * (l0 + l1 * d) - 2.0 * m,
                move |d: f64| 2.0 * (h0 + h1 * d) + 2.0 * m,
            )
        });
        // τ̄: static box bounds, tightened by the affine ratios (monotone in Δ).
        let (mut tau_lo, mut tau_hi) = transmittance_bounds(bo_max, bi_min, pmin, pmax);
        if let Some((plo, phi)) = &p_aff {
            let (plo, phi) = ([plo(-h), plo(h)], [phi(-h), phi(h)]);
            if plo[0] > 0.0 && plo[1] > 0.0 {
                let ratio = fmax(bo_ends[0] / plo[0], bo_ends[1] / plo[1]);
                tau_lo = fmax(tau_lo, down(1.0 - ratio).max(0.0));
            }
            if phi[0] > 0.0 && phi[1] > 0.0 {
                let ratio = fmin(bi_ends[0] / phi[0], bi_ends[1] / phi[1]);
                tau_hi = fmin(tau_hi, up(1.0 - ratio).min(1.0));
            }
            tau_lo = fmin(tau_lo, tau_hi);
        }
        // R2 over each chain part: the (B, P) box of the part (affine extremes at its ends).
        let mut r2 = (f64::INFINITY, 0.0f64);
        for &(a, b) in &bounds {
            let bo_p = fmin(
                fmax(up(bo0 + bo1 * a + slack), up(bo0 + bo1 * b + slack)),
                pmax,
            );
            let bi_p = fmin(
                down(bi0 + bi1 * a - slack).max(0.0),
                down(bi0 + bi1 * b - slack).max(0.0),
            );
            let (plo_p, phi_p) = match &p_aff {
                Some((plo, phi)) => (
                    fmax(fmin(plo(a), plo(b)), pmin),
                    fmin(fmax(phi(a), phi(b)), pmax),
                ),
                None => (pmin, pmax),
            };
            let part = r2_bounds(bo_p, bi_p, plo_p, phi_p);
            r2 = (fmin(r2.0, part.0), fmax(r2.1, part.1));
        }
        // D: Kadane at both ends of the cell (convex in Δ, module docs of affine).
        let fbar_hi = 1.0 - tau_lo;
        let fbar_lo = 1.0 - tau_hi;
        let rm = rmax + m;
        let mut d = 0.0f64;
        for e in [-h, h] {
            d = fmax(
                d,
                max_window_at(inner, e, Some((-rm, rm)), fbar_hi - 1.0, fbar_hi),
            );
            d = fmax(d, max_window_at(outer, e, None, 1.0 - fbar_lo, -fbar_lo));
        }
        let d = up(fmin(d, r2.1 * r2.1) + slack);
        if let Some(ps) = prof.as_deref_mut() {
            let r = match half_aff {
                Some((l0, l1, h0, h1)) => HalfWidth {
                    l0: l0 - m,
                    l1,
                    h0: h0 + m,
                    h1,
                },
                None => HalfWidth {
                    l0: rmin - m,
                    l1: 0.0,
                    h0: rmax + m,
                    h1: 0.0,
                },
            };
            ps.record(id, first, |lo, hi, scratch| {
                edge_bounds(outer, inner, r, h, slack, g.radius, scratch, lo, hi);
            });
        }
        let o = &mut out[id * row..(id + 1) * row];
        if first {
            o[TAU_LO] = tau_lo;
            o[TAU_HI] = tau_hi;
            o[R2_LO] = r2.0;
            o[R2_HI] = r2.1;
            o[D_HI] = d;
            o[P_LO] = pmin;
            o[P_HI] = pmax;
            o[BO_MAX] = bo_max;
            o[BI_MIN] = bi_min;
        } else {
            o[TAU_LO] = fmin(o[TAU_LO], tau_lo);
            o[TAU_HI] = fmax(o[TAU_HI], tau_hi);
            o[R2_LO] = fmin(o[R2_LO], r2.0);
            o[R2_HI] = fmax(o[R2_HI], r2.1);
            o[D_HI] = fmax(o[D_HI], d);
            o[P_LO] = fmin(o[P_LO], pmin);
            o[P_HI] = fmax(o[P_HI], pmax);
            o[BO_MAX] = fmax(o[BO_MAX], bo_max);
            o[BI_MIN] = fmin(o[BI_MIN], bi_min);
        }
        for (k, &(a, b)) in bounds.iter().enumerate() {
            o[H_BASE + part0 + k] = up(part_spread(outer, inner, a, b) + 2.0 * slack);
        }
    }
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

/// `i mod n` for `i < 2n`.
#[inline(always)]
fn wrap(i: usize, n: usize) -> usize {
    if i >= n { i - n } else { i }
}

/// Replaces `x` by its window extremes `pick(x[c − h], x[c + h])` (periodic).
fn window_step(x: &mut Vec<f64>, tmp: &mut Vec<f64>, h: usize, pick: fn(f64, f64) -> f64) {
    let n = x.len();
    tmp.clear();
    tmp.extend((0..n).map(|c| pick(x[wrap(c + n - h, n)], x[wrap(c + h, n)])));
    std::mem::swap(x, tmp);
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
    let mut tmp = Vec::with_capacity(n);
    let window3 = |x: &[f64], pick: fn(f64, f64) -> f64| -> Vec<f64> {
        (0..n)
            .map(|c| pick(pick(x[wrap(c + n - 1, n)], x[c]), x[wrap(c + 1, n)]))
            .collect::<Vec<f64>>()
    };
    let mut mbo = window3(d.bo_max, fmax);
    let mut mbi = window3(d.bi_min, fmin);
    let mut mp = window3(d.p_max, fmax);
    for (j, dst) in out.iter_mut().enumerate() {
        if j > 0 {
            let h = (1usize << (j - 1)) % n;
            window_step(&mut mbo, &mut tmp, h, fmax);
            window_step(&mut mbi, &mut tmp, h, fmin);
            window_step(&mut mp, &mut tmp, h, fmax);
        }
        // δ_j spans L = parts·2^j chain parts; bring t up to T_{log2 L}:
        // T_{p+1}(q) = T_p(q) + T_p(q + 2^p).
        while p < j + log_parts {
            let step = (1usize << p) % m;
            for q in 0..m {
                t_next[q] = up(t[q] + t[wrap(q + step, m)]);
            }
            std::mem::swap(&mut t, &mut t_next);
            p += 1;
        }
        // W_j(q) = T_{log2 L}(q) + H_{q + L}: the L + 1 parts from q.
        let len = (parts << j) % m;
        let w = |q: usize| up(t[q] + chain[wrap(q + len, m)]);
        for c in 0..n {
            let mut bound = 0.0f64;
            for q in c * parts..(c + 1) * parts {
                bound = fmax(fmax(bound, w(q)), w(wrap(q + m - len, m)));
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
            let r1sq = fmin(bound, cap);
            dst[c] = up(up(fmax(r1sq, 0.0)).sqrt());
        }
    }
}

/// The per-node geometry of the affine passes and the centred end points of
/// every occluder in its leaf's frame, computed as `p − c` exactly as the
/// exact functions do ([`super::slice::centred_projection`]).
fn node_geometry(h: &Hierarchy) -> (Vec<NodeGeom>, Vec<(DVec2, DVec2)>) {
    let nodes = h.nodes();
    // Subtree heights (preorder: children have larger ids than their parent).
    let mut height = vec![0usize; nodes.len()];
    for id in (0..nodes.len()).rev() {
        if let Some([l, r]) = nodes[id].children {
            height[id] = 1 + height[l as usize].max(height[r as usize]);
        }
    }
    let geom: Vec<NodeGeom> = nodes
        .iter()
        .zip(&height)
        .map(|(nd, &ht)| {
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
                radius: 0.5 * norm(nd.bbox.extent()),
                count: nd.len() as f64,
                children: nd.children,
                to_left,
                to_right,
                start: nd.range.start as usize,
                end: nd.range.end as usize,
                margin: position_margin(c, 0.5 * norm(nd.bbox.extent()), ht),
            }
        })
        .collect();
    let mut points = vec![(DVec2::ZERO, DVec2::ZERO); h.occluders().len()];
    for nd in nodes.iter().filter(|nd| nd.is_leaf()) {
        let c = nd.bbox.center();
        let r = nd.range.start as usize..nd.range.end as usize;
        for (p, s) in points[r.clone()].iter_mut().zip(&h.occluders()[r]) {
            *p = (s.a - c, s.b - c);
        }
    }
    (geom, points)
}

/// Runs `cell(ws, c)` for every cell `c < n` in parallel batches (bounded
/// memory: one batch of results at a time), reports `progress(done, n)`
/// after each cell, and hands each batch to `sink(first, results)` in order.
fn for_cell_batches<T: Send>(
    n: usize,
    progress: Option<&(dyn Fn(usize, usize) + Sync)>,
    cell: impl Fn(&mut Workspace, usize) -> T + Sync + Send,
    mut sink: impl FnMut(usize, &[T]),
) {
    let done = AtomicUsize::new(0);
    let batch = (4 * rayon::current_num_threads()).clamp(8, 64);
    let mut first = 0usize;
    while first < n {
        let last = (first + batch).min(n);
        let rows: Vec<T> = (first..last)
            .into_par_iter()
            .map_init(Workspace::default, |ws, c| {
                let r = cell(ws, c);
                let k = done.fetch_add(1, Ordering::Relaxed) + 1;
                if let Some(p) = progress {
                    p(k, n);
                }
                r
            })
            .collect();
        sink(first, &rows);
        first = last;
    }
}

/// The base enclosures `(τ̄, R2, D, |P|)` of the nodes `keep` over the cells
/// of `domain`, from the same affine passes as [`precompute`] (no R1 ladder):
/// `out[k]` holds, for `keep[k]`, the per-cell rows
/// `[τ̄ lo, τ̄ hi, R2 lo, R2 hi, D hi, |P| lo, |P| hi]`. Every node's lists
/// are still built (parents merge their children's), so the cost is that of
/// a full pass per cell; only the kept rows are stored. `progress(done,
/// total)` is called after each cell.
pub(crate) fn base_rows(
    h: &Hierarchy,
    domain: &Circle,
    keep: &[u32],
    progress: Option<&(dyn Fn(usize, usize) + Sync)>,
) -> Vec<[Vec<f64>; 7]> {
    let n = domain.cells();
    let (geom, points) = node_geometry(h);
    // One chain part per sub-range: the chain sums are not used here, and R2
    // (hence D's cap) is boxed over 2 parts per cell instead of
    // CHAIN_PARTS — valid, marginally looser (0.03 % on R2 in review).
    let parts = SUBRANGES;
    let row = H_BASE + parts;
    let mut mask = vec![false; geom.len()];
    for &id in keep {
        mask[id as usize] = true;
    }
    let mut out: Vec<[Vec<f64>; 7]> = keep
        .iter()
        .map(|_| std::array::from_fn(|_| vec![0.0; n]))
        .collect();
    for_cell_batches(
        n,
        progress,
        |ws, c| {
            let mut all = vec![0.0; geom.len() * row];
            compute_cell(
                &geom,
                &points,
                domain,
                c,
                parts,
                Some(&mask),
                &mut all,
                ws,
                None,
            );
            keep.iter()
                .flat_map(|&id| {
                    let o = &all[id as usize * row..(id as usize + 1) * row];
                    [
                        o[TAU_LO], o[TAU_HI], o[R2_LO], o[R2_HI], o[D_HI], o[P_LO], o[P_HI],
                    ]
                })
                .collect::<Vec<f64>>()
        },
        |first, rows| {
            for (ci, r) in rows.iter().enumerate() {
                for (k, dst) in out.iter_mut().enumerate() {
                    for (slot, v) in dst.iter_mut().enumerate() {
                        v[first + ci] = r[k * 7 + slot];
                    }
                }
            }
        },
    );
    out
}

/// The per-cell profile enclosures of the kept nodes of one cell
/// ([`super::profile`]), combined over the cell's sub-ranges.
pub(crate) struct ProfileSink<'a> {
    /// Node id → slot in `lo`/`hi`, `usize::MAX` if not profiled.
    slot: &'a [usize],
    edges: usize,
    lo: Vec<f64>,
    hi: Vec<f64>,
    tmp_lo: Vec<f64>,
    tmp_hi: Vec<f64>,
    scratch: ProfileScratch,
}

impl ProfileSink<'_> {
    /// Computes node `id`'s bounds on one sub-range with `f(lo, hi, scratch)`
    /// and writes (`first`) or hulls them into the cell's.
    fn record(
        &mut self,
        id: usize,
        first: bool,
        f: impl FnOnce(&mut [f64], &mut [f64], &mut ProfileScratch),
    ) {
        let s = self.slot[id];
        if s == usize::MAX {
            return;
        }
        let e = self.edges;
        self.tmp_lo.resize(e, 0.0);
        self.tmp_hi.resize(e, 0.0);
        f(&mut self.tmp_lo, &mut self.tmp_hi, &mut self.scratch);
        let (lo, hi) = (
            &mut self.lo[s * e..(s + 1) * e],
            &mut self.hi[s * e..(s + 1) * e],
        );
        if first {
            lo.copy_from_slice(&self.tmp_lo);
            hi.copy_from_slice(&self.tmp_hi);
        } else {
            for (d, &v) in lo.iter_mut().zip(&self.tmp_lo) {
                *d = fmin(*d, v);
            }
            for (d, &v) in hi.iter_mut().zip(&self.tmp_hi) {
                *d = fmax(*d, v);
            }
        }
    }
}

/// The cumulative blocked profiles ([`super::profile`]) of the nodes `keep`
/// with `bins` bins over the cells of `domain`, from the same affine passes
/// as [`precompute`]: per kept node, `(lo, hi)` with `cells × 2 (bins + 1)`
/// values, row-major by cell (each row: `O_0..=O_K`, then `I_0..=I_K`). Values that are not finite are kept (the
/// caller checks).
pub(crate) fn profile_rows(
    h: &Hierarchy,
    domain: &Circle,
    keep: &[u32],
    bins: usize,
    progress: Option<&(dyn Fn(usize, usize) + Sync)>,
) -> Vec<(Vec<f64>, Vec<f64>)> {
    let n = domain.cells();
    let (geom, points) = node_geometry(h);
    let parts = SUBRANGES;
    let row = H_BASE + parts;
    // Per edge: O and I ([`super::profile::edge_bounds`]).
    let edges = 2 * (bins + 1);
    let mut mask = vec![false; geom.len()];
    let mut slot = vec![usize::MAX; geom.len()];
    for (s, &id) in keep.iter().enumerate() {
        mask[id as usize] = true;
        slot[id as usize] = s;
    }
    let mut out: Vec<(Vec<f64>, Vec<f64>)> = keep
        .iter()
        .map(|_| (vec![0.0; n * edges], vec![0.0; n * edges]))
        .collect();
    for_cell_batches(
        n,
        progress,
        |ws, c| {
            let mut all = vec![0.0; geom.len() * row];
            let mut sink = ProfileSink {
                slot: &slot,
                edges,
                lo: vec![0.0; keep.len() * edges],
                hi: vec![0.0; keep.len() * edges],
                tmp_lo: Vec::new(),
                tmp_hi: Vec::new(),
                scratch: ProfileScratch::default(),
            };
            compute_cell(
                &geom,
                &points,
                domain,
                c,
                parts,
                Some(&mask),
                &mut all,
                ws,
                Some(&mut sink),
            );
            (sink.lo, sink.hi)
        },
        |first, rows| {
            for (ci, (lo, hi)) in rows.iter().enumerate() {
                let c = first + ci;
                for (s, (dl, dh)) in out.iter_mut().enumerate() {
                    dl[c * edges..(c + 1) * edges].copy_from_slice(&lo[s * edges..(s + 1) * edges]);
                    dh[c * edges..(c + 1) * edges].copy_from_slice(&hi[s * edges..(s + 1) * edges]);
                }
            }
        },
    );
    out
}

/// Precomputes the enclosures of every cluster of `h` over the cells of
/// `Circle::half_turn(params.cells)` (DESIGN.md §2.3), in parallel over
/// cells. `progress`, if given, is called as `progress(done, total)` after
/// each finished cell (from worker threads, in no particular order).
///
/// # Errors
/// [`MrvisError::BadParameter`] if `cells` is not a power of two in
/// `1..=2^20` or `r1_levels > 24`; [`MrvisError::BadGeometry`] if the
/// scene's coordinates exceed [`MAX_SCENE_COORDINATE`];
/// [`MrvisError::Storage`] if an enclosure fails its checks (a bug: never
/// expected).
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
    let root = h.node(h.root()).bbox;
    let reach = [root.min.x, root.min.y, root.max.x, root.max.y]
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()));
    if reach.is_nan() || reach > MAX_SCENE_COORDINATE {
        return Err(MrvisError::BadGeometry(format!(
            "the scene reaches coordinate {reach:e}, beyond {MAX_SCENE_COORDINATE:e}: the \
             enclosures' products of coordinates would overflow; scale the scene down"
        )));
    }
    let levels = params.r1_levels;
    let domain = Circle::half_turn(n)?;
    let width = domain.cell_width();
    // R1 ladder δ_j = 2^j · π/N (INTERFACES.md).
    let r1_deltas: Vec<f64> = (0..levels).map(|j| (1u64 << j) as f64 * width).collect();
    // Result arrays: per node, per function (τ̄, R2, D, |P|, R1_0..), lo and
    // hi over cells, plus the R1 chain data; refused before allocating.
    let nn = h.len();
    let slots = 4 + levels;
    let per_cell = 2 * slots + if levels > 0 { CHAIN_PARTS + 2 } else { 0 };
    let values = nn.checked_mul(per_cell).and_then(|v| v.checked_mul(n));
    if values.is_none_or(|v| v > MAX_PRECOMPUTE_VALUES) {
        return Err(MrvisError::BadParameter {
            name: "cells",
            reason: format!(
                "{nn} clusters × {n} cells × {per_cell} values per cell (with {levels} R1 levels) \
                 exceed the limit of {MAX_PRECOMPUTE_VALUES} f64 values ({} GiB): use fewer cells \
                 or R1 levels, or a larger leaf size",
                (MAX_PRECOMPUTE_VALUES * 8) >> 30
            ),
        });
    }
    let (geom, points) = node_geometry(h);
    let mut lo: Vec<Vec<Vec<f64>>> = (0..nn)
        .map(|_| (0..slots).map(|_| vec![0.0; n]).collect())
        .collect();
    let mut hi: Vec<Vec<Vec<f64>>> = (0..nn)
        .map(|_| (0..slots).map(|_| vec![0.0; n]).collect())
        .collect();
    // Chain data per node: parts (parts·N), Bo max (N); |P| max is in hi[3].
    let parts = CHAIN_PARTS;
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
    for_cell_batches(
        n,
        progress,
        |ws, c| {
            let mut out = vec![0.0; nn * row];
            compute_cell(&geom, &points, &domain, c, parts, None, &mut out, ws, None);
            out
        },
        |first, rows| {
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
        },
    );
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
