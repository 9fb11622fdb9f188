//! Cumulative blocked profiles of the top clusters (ours, beyond the paper;
//! issue 4 "Known limits" of README).
//!
//! # Why
//! A cluster's `τ̄(θ)` is the mean of `τ` over the whole projection
//! `P(θ)`; a beam window `W(θ)` sees only part of it, and the bound must
//! allow for the worst sub-window (the discrepancy `D`, DESIGN.md §2.6). On
//! a wide canopy the density varies across the box, so even with exact
//! values the root's bound stays near 9 % of `F0` (README) while the true
//! error of `τ̄` is 1.5 %. What a window needs is the blocked measure *up
//! to* each of its two ends. This module stores exactly that, at `K + 1`
//! evenly spaced positions across the projection.
//!
//! # What
//! For a cluster with centred projection `[−r(θ), r(θ)]`, blocked set
//! `B(θ) ⊂ [−r, r]` (centred frame, DESIGN.md §2.3) and `K` bins, the
//! profile is
//!
//! `C_k(θ) = |B(θ) ∩ (−∞, e_k(θ)]|`, with `e_k(θ) = α_k r(θ)`, `α_k = 2k/K − 1`,
//!
//! for `k = 0..=K` (`C_0 = 0`, `C_K = |B|`). It is stored as an enclosure
//! `[lo_jk, hi_jk]` of `C_k` over each fine cell `j` of
//! `Circle::half_turn(factor · N)` (widened by 1e-12 rad like every cell).
//!
//! # Enclosures over a cell (derivation)
//! On each sub-range of a cell the precompute's affine passes give an
//! *outer* ordered list (`B ⊂ ∪ [l_i, u_i]`, disjoint at every Δ) and an
//! *inner* one (`∪ [l_i, u_i] ⊂ B`), every end affine in `Δ = θ − θ_m`
//! (module docs of [`super::affine`]); and affine bounds
//! `r_lo(Δ) ≤ r(Δ) ≤ r_hi(Δ)` of the half-width (`half_width_affine`, with
//! the node's position margin). Hence `e_lo ≤ e_k ≤ e_hi` with
//! `e_hi = α r_hi`, `e_lo = α r_lo` for `α ≥ 0` (swapped for `α < 0`).
//!
//! - **Upper.** `C_k ≤ Σ_i |[l_i, u_i] ∩ (−∞, e_hi]| = Σ_i [min(u_i, e_hi) − l_i]⁺`
//!   (outer list, disjoint). For each `i` pick `A_i = u_i` if `u_i ≤ e_hi`
//!   at both ends of the sub-range (then everywhere: both affine), else
//!   `A_i = e_hi`; either way `min(u_i, e_hi) ≤ A_i`, so
//!   `C_k ≤ Σ_i [A_i − l_i]⁺`. Each term is the positive part of an affine
//!   function, hence convex; so is the sum, and its maximum over the
//!   sub-range is at `Δ = ±h`, where it is evaluated.
//! - **Lower.** `C_k ≥ Σ_i [min(u_i, e_lo) − l_i]⁺` (inner list, disjoint,
//!   inside `B`). `min(u_i, e_lo)` is concave, so it lies above its chord
//!   `m_i` through `Δ = ±h`; and `[x]⁺ ≥ x`, `[x]⁺ ≥ 0`, so for the set `S`
//!   of intervals whose `m_i − l_i` is ≥ 0 at both ends,
//!   `C_k ≥ Σ_{i∈S} (m_i − l_i)`, affine: its minimum is at `±h`.
//!
//! The lists are ordered (`l_i` and `u_i` increase with `i` at every Δ), so
//! the intervals with `u_i ≤ e` at both ends form a prefix and those with
//! `l_i ≥ e` at both ends a suffix; the prefix sums of `u − l` at `±h` give
//! each edge in `O(log n)` plus the few intervals the edge crosses. Rounding:
//! the precompute's allowance `ROUNDING · R · (count + lists + 2)` on
//! blocked lengths, plus `ROUNDING · R` for the edge, is added outward.
//! A cell's enclosure is the hull over its sub-ranges.
//!
//! # Cost
//! One fine pass builds every node's lists (like [`super::refine`]); the
//! profile adds `O((K + n) log n)` per kept node and sub-range. Memory:
//! `2 (K + 1)` f32 per fine cell per profiled cluster.

use mrvis_storage::Circle;
use serde::{Deserialize, Serialize};

use super::affine::AffineInterval;
use super::enclosure::{down, fmax, fmin, up};
use crate::MrvisError;
use crate::hierarchy::Hierarchy;

/// Parameters of [`profile_top`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ProfileParams {
    /// Profile the clusters at depth ≤ `depth` (the root has depth 0).
    pub depth: usize,
    /// Bins `K` across the projection (`2 ≤ K ≤ 4096`).
    pub bins: usize,
    /// Fine cells per coarse cell (a power of two ≥ 1; `2 ≤ factor × N ≤ 2^16`,
    /// so that π/2 is a fine cell edge).
    pub factor: usize,
}

impl Default for ProfileParams {
    /// The root only, 512 bins, 32 fine cells per coarse cell (8192 at
    /// N = 256): on the 10⁴-leaf canopy of README's "Speed at tight ε" the
    /// root's bound is then 0.8 % of F0 (256 bins: 0.85 % at factor 64;
    /// 1024 bins: 1.5 % at factor 16; `examples/profile_budget.rs`).
    fn default() -> Self {
        Self {
            depth: 0,
            bins: 512,
            factor: 32,
        }
    }
}

/// The most profile values (lo and hi) one profiling run may hold (1 GiB of f32).
pub const MAX_PROFILE_VALUES: usize = 1 << 28;

impl ProfileParams {
    /// Checks the parameters against a coarse cell count `cells` and the
    /// number of profiled clusters; returns the fine cell count.
    ///
    /// # Errors
    /// [`MrvisError::BadParameter`] naming the parameter.
    pub fn validate(&self, cells: usize, clusters: usize) -> Result<usize, MrvisError> {
        if !(2..=4096).contains(&self.bins) {
            return Err(MrvisError::BadParameter {
                name: "profile bins",
                reason: format!("must be in 2..=4096, found {}", self.bins),
            });
        }
        let f = self.factor;
        if f == 0 || !f.is_power_of_two() {
            return Err(MrvisError::BadParameter {
                name: "profile factor",
                reason: format!("must be a power of two ≥ 1, found {f}"),
            });
        }
        let fine = cells
            .checked_mul(f)
            .filter(|&n| (2..=1 << 16).contains(&n))
            .ok_or_else(|| MrvisError::BadParameter {
                name: "profile factor",
                reason: format!("{cells} cells × {f} must be 2 to 2^16 fine cells"),
            })?;
        let values = clusters
            .checked_mul(fine)
            .and_then(|v| v.checked_mul(2 * (self.bins + 1)));
        if values.is_none_or(|v| v > MAX_PROFILE_VALUES) {
            return Err(MrvisError::BadParameter {
                name: "profile bins",
                reason: format!(
                    "{clusters} clusters × {fine} fine cells × {} edges exceed {} values; \
                     lower the depth, the bins or the factor",
                    self.bins + 1,
                    MAX_PROFILE_VALUES
                ),
            });
        }
        Ok(fine)
    }
}

/// The cumulative blocked profile of one cluster (module docs): row `j`
/// (fine cell `j`) holds `lo` and `hi` of `C_0 ..= C_K`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NodeProfile {
    /// The node id.
    pub node: u32,
    /// Fine cells (`Circle::half_turn(cells)`).
    pub cells: usize,
    /// Bins `K` (`K + 1` edges per row).
    pub bins: usize,
    /// Lower ends, `cells × (K + 1)`, row-major, rounded down to f32.
    pub lo: Vec<f32>,
    /// Upper ends, same layout, rounded up to f32.
    pub hi: Vec<f32>,
}

impl NodeProfile {
    /// Edges per row (`K + 1`).
    #[must_use]
    pub fn edges(&self) -> usize {
        self.bins + 1
    }

    /// `(lo, hi)` of `C_k` over fine cell `cell`.
    #[must_use]
    #[inline]
    pub fn at(&self, cell: usize, k: usize) -> (f64, f64) {
        let i = cell * (self.bins + 1) + k;
        (f64::from(self.lo[i]), f64::from(self.hi[i]))
    }

    /// Checks the shape and the values a reader relies on: sizes, finite
    /// values, `0 ≤ lo ≤ hi` (what the evaluator's bound assumes).
    ///
    /// # Errors
    /// A description of the first defect.
    pub fn check(&self) -> Result<(), String> {
        let n = self
            .cells
            .checked_mul(self.bins + 1)
            .ok_or_else(|| "profile size overflows".to_string())?;
        if !self.cells.is_power_of_two() || self.cells < 2 || self.bins < 2 {
            return Err(format!(
                "profile of node {} has {} cells and {} bins",
                self.node, self.cells, self.bins
            ));
        }
        if self.lo.len() != n || self.hi.len() != n {
            return Err(format!(
                "profile of node {} holds {} / {} values, expected {n}",
                self.node,
                self.lo.len(),
                self.hi.len()
            ));
        }
        if let Some(i) = (0..n).find(|&i| {
            let (l, h) = (self.lo[i], self.hi[i]);
            !(l.is_finite() && h.is_finite() && l >= 0.0 && l <= h)
        }) {
            return Err(format!(
                "profile of node {} has a bad enclosure [{}, {}] at cell {}, edge {}",
                self.node,
                self.lo[i],
                self.hi[i],
                i / (self.bins + 1),
                i % (self.bins + 1)
            ));
        }
        Ok(())
    }

    /// Serialised size of the profile's values (8 bytes per edge and cell).
    #[must_use]
    pub fn value_bytes(&self) -> usize {
        4 * (self.lo.len() + self.hi.len())
    }
}

/// Affine bounds of the half-width, `r_lo(Δ) = l0 + l1 Δ`, `r_hi(Δ) = h0 + h1 Δ`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct HalfWidth {
    pub l0: f64,
    pub l1: f64,
    pub h0: f64,
    pub h1: f64,
}

/// Prefix sums of `u − l` at `−h` and at `h` (`sums[i]` = the first `i`).
fn prefix_lengths(list: &[AffineInterval], h: f64, out: &mut Vec<[f64; 2]>) {
    out.clear();
    out.push([0.0, 0.0]);
    let mut s = [0.0, 0.0];
    for iv in list {
        s[0] += iv.hi(-h) - iv.lo(-h);
        s[1] += iv.hi(h) - iv.lo(h);
        out.push(s);
    }
}

/// Scratch space of [`edge_bounds`].
#[derive(Default)]
pub(crate) struct ProfileScratch {
    outer: Vec<[f64; 2]>,
    inner: Vec<[f64; 2]>,
}

/// `(lo, hi)` of every `C_k` over one sub-range `|Δ| ≤ h` (module docs),
/// written to `lo[k]`, `hi[k]` for `k = 0..=K` (`K = lo.len() − 1`).
/// `slack` is the blocked-length rounding allowance, `radius` the node's
/// half diagonal.
pub(crate) fn edge_bounds(
    outer: &[AffineInterval],
    inner: &[AffineInterval],
    r: HalfWidth,
    h: f64,
    slack: f64,
    radius: f64,
    scratch: &mut ProfileScratch,
    lo: &mut [f64],
    hi: &mut [f64],
) {
    let bins = lo.len() - 1;
    prefix_lengths(outer, h, &mut scratch.outer);
    prefix_lengths(inner, h, &mut scratch.inner);
    let ends = [-h, h];
    let eslack = slack + super::enclosure::ROUNDING * radius;
    for k in 0..=bins {
        // e_k = α_k r(Δ), α_k = 2k/K − 1 (module docs).
        let a = 2.0 * k as f64 / bins as f64 - 1.0;
        let (rl, rh) = (
            [r.l0 - r.l1 * h, r.l0 + r.l1 * h],
            [r.h0 - r.h1 * h, r.h0 + r.h1 * h],
        );
        let (e_hi, e_lo) = if a >= 0.0 {
            ([a * rh[0], a * rh[1]], [a * rl[0], a * rl[1]])
        } else {
            ([a * rl[0], a * rl[1]], [a * rh[0], a * rh[1]])
        };
        // Upper: prefix fully below e_hi, then the crossing ones with A = e_hi.
        let below = outer.partition_point(|iv| iv.hi(-h) <= e_hi[0] && iv.hi(h) <= e_hi[1]);
        let above = outer.partition_point(|iv| iv.lo(-h) < e_hi[0] || iv.lo(h) < e_hi[1]);
        let mut up_ends = scratch.outer[below];
        for iv in &outer[below..above.max(below)] {
            for (s, (&d, &e)) in up_ends.iter_mut().zip(ends.iter().zip(&e_hi)) {
                *s += (e - iv.lo(d)).max(0.0);
            }
        }
        hi[k] = up(fmax(up_ends[0], up_ends[1]) + eslack);
        // Lower: prefix fully below e_lo, then chords of min(u, e_lo) kept
        // where non-negative at both ends.
        let below = inner.partition_point(|iv| iv.hi(-h) <= e_lo[0] && iv.hi(h) <= e_lo[1]);
        let above = inner.partition_point(|iv| iv.lo(-h) < e_lo[0] || iv.lo(h) < e_lo[1]);
        let mut lo_ends = scratch.inner[below];
        for iv in &inner[below..above.max(below)] {
            let t = [
                fmin(iv.hi(-h), e_lo[0]) - iv.lo(-h),
                fmin(iv.hi(h), e_lo[1]) - iv.lo(h),
            ];
            if t[0] >= 0.0 && t[1] >= 0.0 {
                lo_ends[0] += t[0];
                lo_ends[1] += t[1];
            }
        }
        lo[k] = down(fmin(lo_ends[0], lo_ends[1]) - eslack).max(0.0);
    }
    // C_0 = 0 exactly (nothing is blocked below −r); C is non-decreasing in k.
    lo[0] = 0.0;
    for k in 1..=bins {
        lo[k] = fmax(lo[k], lo[k - 1]);
    }
    for k in (0..bins).rev() {
        hi[k] = fmin(hi[k], hi[k + 1]);
    }
}

/// `x` as f32, rounded down (`up = false`) or up.
pub(crate) fn to_f32(x: f64, up: bool) -> f32 {
    let y = x as f32;
    let yd = f64::from(y);
    match (up, yd < x, yd > x) {
        (true, true, _) => y.next_up(),
        (false, _, true) => y.next_down(),
        _ => y,
    }
}

/// The ids of the nodes at depth ≤ `depth`, sorted.
pub(crate) fn top_nodes(h: &Hierarchy, depth: usize) -> Vec<u32> {
    let mut out = Vec::new();
    let mut stack = vec![(h.root(), 0usize)];
    while let Some((id, d)) = stack.pop() {
        out.push(id);
        if d < depth {
            if let Some([a, b]) = h.node(id).children {
                stack.push((b, d + 1));
                stack.push((a, d + 1));
            }
        }
    }
    out.sort_unstable();
    out
}

/// Profiles the clusters at depth ≤ `params.depth` of `h` on
/// `params.factor × cells` fine cells (module docs). `progress(done, total)`
/// counts fine cells.
///
/// # Errors
/// [`MrvisError::BadParameter`] for parameters [`ProfileParams::validate`]
/// refuses; [`MrvisError::BadGeometry`] if an enclosure came out non-finite
/// or empty (a bug, or geometry beyond f64).
pub fn profile_top(
    h: &Hierarchy,
    cells: usize,
    params: ProfileParams,
    progress: Option<&(dyn Fn(usize, usize) + Sync)>,
) -> Result<Vec<NodeProfile>, MrvisError> {
    let keep = top_nodes(h, params.depth);
    let fine = params.validate(cells, keep.len())?;
    let domain = Circle::half_turn(fine)?;
    let rows = super::precompute::profile_rows(h, &domain, &keep, params.bins, progress);
    let edges = params.bins + 1;
    keep.iter()
        .zip(rows)
        .map(|(&node, (lo, hi))| {
            let p = NodeProfile {
                node,
                cells: fine,
                bins: params.bins,
                lo: lo.iter().map(|&x| to_f32(x, false)).collect(),
                hi: hi.iter().map(|&x| to_f32(x, true)).collect(),
            };
            debug_assert_eq!(p.lo.len(), fine * edges);
            p.check().map_err(MrvisError::BadGeometry)?;
            Ok(p)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f32_rounding_is_outward() {
        for x in [0.1f64, 1.0 / 3.0, 7.25, 1e-9, 123_456.789] {
            assert!(f64::from(to_f32(x, false)) <= x);
            assert!(f64::from(to_f32(x, true)) >= x);
        }
        assert_eq!(to_f32(0.5, true), 0.5);
    }

    #[test]
    fn parameters_are_checked() {
        let ok = ProfileParams::default();
        assert_eq!(ok.validate(256, 1).unwrap(), 8192);
        for bad in [
            ProfileParams { bins: 1, ..ok },
            ProfileParams { factor: 3, ..ok },
            ProfileParams { factor: 0, ..ok },
            ProfileParams {
                factor: 1 << 10,
                ..ok
            },
        ] {
            assert!(bad.validate(256, 1).is_err(), "{bad:?}");
        }
        assert!(ok.validate(256, 1 << 20).is_err());
    }
}
