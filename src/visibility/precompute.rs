//! Per-cell angular enclosures of every cluster's directional functions
//! (docs/design.md §2.3 "Computing them" and "Angular enclosures", paper §7.1).
//!
//! # Affine passes
//! Each cell `c = [cπ/N, (c+1)π/N]` of `Circle::half_turn(N)` is cut into
//! [`SUBRANGES`] equal sub-ranges, each widened by [`CELL_WIDENING`] on both
//! sides (so the cell is covered with the widening docs/design.md §6 asks for).
//! For each sub-range one bottom-up pass over the hierarchy builds every cluster's ordered outer and inner *affine*
//! lists in its centred frame ([`super::affine`]): leaves from their
//! occluders, a parent by merging its children's lists moved into its frame
//! by the (affine) shift of the centres. Cells are independent and run in
//! parallel (rayon). The walk is the pass engine (`super::pass`), shared
//! with [`super::refine`] and [`super::profile`]; this module is its
//! precompute driver. From the lists, per cluster and sub-range (the cell's
//! enclosure is the hull of its sub-ranges'; `super::pass::base`):
//!
//! - `|B(θ_m + Δ)| ∈ [Bi(Δ), Bo(Δ)]`, both affine in Δ;
//! - τ̄: the static box `[1 − Bo′/P_min, 1 − Bi/P_max]` (docs/design.md §2.3,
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
//! `|Outer(Ω)| − |Inner(Ω)|` over the whole window `Ω = c ± δ_j` (docs/design.md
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

use mrvis_storage::{Circle, Enclosure};
use rayon::prelude::*;

use super::pass::base::{
    BI_MIN, BO_MAX, BaseCell, D_HI, H_BASE, P_HI, P_LO, R2_HI, R2_LO, TAU_HI, TAU_LO,
};
use super::pass::engine::{NodeLists, Pass, PassHook, Subrange};
use crate::MrvisError;
use crate::hierarchy::Hierarchy;
use crate::rounding::{down, fmax, fmin, up};

pub use super::pass::geometry::{CELL_WIDENING, SUBRANGES};
pub use super::precomputed::{
    ClusterEnclosures, DEFAULT_CELLS, PrecomputeParams, Precomputed, R1_LEVELS,
};

/// The most f64 values [`precompute`] allocates for its results (4 GiB): a
/// product of cells, R1 levels and clusters above it is refused before
/// allocating (`--cells 1048576 --r1-levels 24 --leaf-size 1` on 16 leaves
/// would ask for 14.5 GB: regression test
/// `precompute_and_eval_refuse_parameters_whose_product_needs_gigabytes` in
/// tests/cli_hostile_arguments.rs). 10⁵ occluders at N = 256 need about a
/// third of it.
pub const MAX_PRECOMPUTE_VALUES: usize = 1 << 29;

/// The largest scene coordinate [`precompute`] accepts: its enclosures
/// multiply coordinates (projections, squared lengths, products of
/// measures), which overflow just above 10¹⁵⁴ (at scales of 10¹⁵⁵ a bound
/// came out "non-finite [0, inf]": regression test
/// `huge_scales_are_errors_or_valid` in tests/visibility_enclosures_vs_truth.rs).
pub const MAX_SCENE_COORDINATE: f64 = 1e154;

/// The number of chain parts per cell (a power of two): the resolution of the R1 chains and of the R2 boxes.
pub const CHAIN_PARTS: usize = 4;

/// The precompute driver of the pass engine: every node's base row on
/// every cell ([`BaseCell::record`] with [`CHAIN_PARTS`] chain parts),
/// scattered into the per-node result arrays.
struct PrecomputeHook<'a> {
    nodes: usize,
    levels: usize,
    lo: &'a mut [Vec<Vec<f64>>],
    hi: &'a mut [Vec<Vec<f64>>],
    chains: &'a mut [Vec<f64>],
    bo_max: &'a mut [Vec<f64>],
    bi_min: &'a mut [Vec<f64>],
}

impl PassHook for PrecomputeHook<'_> {
    type Cell = BaseCell;

    fn begin_cell(&self, _c: usize) -> BaseCell {
        BaseCell::new(self.nodes, CHAIN_PARTS)
    }

    fn begin_subrange(&self, cell: &mut BaseCell, sub: &Subrange<'_>) {
        cell.begin_subrange(sub);
    }

    fn visit(&self, cell: &mut BaseCell, sub: &Subrange<'_>, node: &NodeLists<'_>) {
        cell.record(node.id, sub, node);
    }

    fn collect(&mut self, first: usize, rows: Vec<BaseCell>) {
        let parts = CHAIN_PARTS;
        let levels = self.levels;
        // Node-major scatter: each destination vector is written contiguously.
        for id in 0..self.nodes {
            let (l, u) = (&mut self.lo[id], &mut self.hi[id]);
            for (ci, cell) in rows.iter().enumerate() {
                let c = first + ci;
                let o = cell.row(id);
                l[0][c] = o[TAU_LO];
                u[0][c] = o[TAU_HI];
                l[1][c] = o[R2_LO];
                u[1][c] = o[R2_HI];
                u[2][c] = o[D_HI];
                l[3][c] = o[P_LO];
                u[3][c] = o[P_HI];
                if levels > 0 {
                    self.chains[id][c * parts..(c + 1) * parts].copy_from_slice(&o[H_BASE..]);
                    self.bo_max[id][c] = o[BO_MAX];
                    self.bi_min[id][c] = o[BI_MIN];
                }
            }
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

/// Precomputes the enclosures of every cluster of `h` over the cells of
/// `Circle::half_turn(params.cells)` (docs/design.md §2.3), in parallel over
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
    // R1 ladder δ_j = 2^j · π/N (docs/design.md §6).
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
    let pass = Pass::new(h);
    let mut lo: Vec<Vec<Vec<f64>>> = (0..nn)
        .map(|_| (0..slots).map(|_| vec![0.0; n]).collect())
        .collect();
    let mut hi: Vec<Vec<Vec<f64>>> = (0..nn)
        .map(|_| (0..slots).map(|_| vec![0.0; n]).collect())
        .collect();
    // Chain data per node: parts (parts·N), Bo max (N); |P| max is in hi[3].
    let parts = CHAIN_PARTS;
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
    let mut hook = PrecomputeHook {
        nodes: pass.nodes(),
        levels,
        lo: &mut lo,
        hi: &mut hi,
        chains: &mut chains,
        bo_max: &mut bo_max,
        bi_min: &mut bi_min,
    };
    pass.run(&domain, progress, &mut hook);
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
