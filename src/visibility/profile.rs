//! Cumulative blocked profiles of the top clusters (ours, beyond the paper;
//! README "Known limits").
//!
//! # Why
//! A cluster's `τ̄(θ)` is the mean of `τ` over the whole projection
//! `P(θ)`; a beam window `W(θ)` sees only part of it, and the bound must
//! allow for the worst sub-window (the discrepancy `D`, docs/design.md §2.6). On
//! a wide canopy the density varies across the box, so even with exact
//! values the root's bound stays near 9 % of `F0` (README) while the true
//! error of `τ̄` is 1.5 %. What a window needs is the blocked measure *up
//! to* each of its two ends. This module stores exactly that, at `K + 1`
//! evenly spaced positions across the projection.
//!
//! # What
//! For a cluster with centred projection `[−r(θ), r(θ)]`, blocked set
//! `B(θ) ⊂ [−r, r]` (centred frame, docs/design.md §2.3) and `K` bins, the
//! edges are `e_k(θ) = α_k r(θ)`, `α_k = 2k/K − 1`, `k = 0..=K`, and the
//! quantity of interest is `C_k(θ) = |B(θ) ∩ (−∞, e_k(θ)]|`. A window
//! `[w0, w1]` needs `C(w1) − C(w0)`; bounding each end separately would pay
//! twice for everything uncertain below `w0`. So the profile keeps, per
//! fine cell `j` of `Circle::half_turn(factor · N)` (widened by 1e-12 rad),
//! two cumulative measures of sets that sandwich `B`:
//!
//! - `O_k = |Out(θ) ∩ (−∞, e_k]|` with `Out(θ) ⊇ B(θ)` a disjoint union of
//!   intervals, and `I_k = |In(θ) ∩ (−∞, e_k]|` with `In(θ) ⊆ B(θ)` likewise,
//!   where `Out`, `In` are the precompute's outer and inner lists of the
//!   sub-range of the cell that holds θ;
//! - enclosures `[O_k^lo, O_k^hi]`, `[I_k^lo, I_k^hi]` valid for every θ of
//!   the cell.
//!
//! **The window law** (what the evaluator uses): for every θ of the cell
//! and edges `k0 ≤ k1`,
//! `I_{k1}^lo − I_{k0}^hi ≤ |B(θ) ∩ (e_{k0}, e_{k1}]| ≤ O_{k1}^hi − O_{k0}^lo`,
//! because `B ∩ (x, y] ⊂ Out ∩ (x, y]` and `In ∩ (x, y] ⊂ B ∩ (x, y]` for
//! the same θ, whose measures are `O(y) − O(x)` and `I(y) − I(x)`. The
//! uncertainty of a window is then only the outer/inner gap *inside* it.
//! In particular `C_k ∈ [I_k^lo, O_k^hi]`. `O` and `I` have density at
//! most 1 in `x` (disjoint intervals), which the evaluator uses between
//! edges.
//!
//! # Enclosures over a sub-range (derivation)
//! On each sub-range of a cell the precompute's affine passes give the
//! *outer* ordered list and the *inner* one (every end affine in
//! `Δ = θ − θ_m`, module docs of [`super::affine`]) and affine bounds
//! `r_lo(Δ) ≤ r(Δ) ≤ r_hi(Δ)` of the half-width (`half_width_affine`, with
//! the node's position margin). Hence `e_lo ≤ e_k ≤ e_hi` with
//! `e_hi = α r_hi`, `e_lo = α r_lo` for `α ≥ 0` (swapped for `α < 0`). For
//! either list `X(Δ) = Σ_i [min(u_i, e_k) − l_i]⁺` (disjoint intervals):
//!
//! - **Upper.** `X ≤ Σ_i [min(u_i, e_hi) − l_i]⁺`. For each `i` pick
//!   `A_i = u_i` if `u_i ≤ e_hi` at both ends of the sub-range (then
//!   everywhere: both affine), else `A_i = e_hi`; either way
//!   `min(u_i, e_hi) ≤ A_i`, so `X ≤ Σ_i [A_i − l_i]⁺`. Each term is the
//!   positive part of an affine function, hence convex; so is the sum, and
//!   its maximum over the sub-range is at `Δ = ±h`, where it is evaluated.
//! - **Lower.** `X ≥ Σ_i [min(u_i, e_lo) − l_i]⁺`. `min(u_i, e_lo)` is
//!   concave, so it lies above its chord `m_i` through `Δ = ±h`; and
//!   `[x]⁺ ≥ x`, `[x]⁺ ≥ 0`, so for the set `S` of intervals whose
//!   `m_i − l_i` is ≥ 0 at both ends, `X ≥ Σ_{i∈S} (m_i − l_i)`, affine:
//!   its minimum is at `±h`.
//!
//! The lists are ordered (`l_i` and `u_i` increase with `i` at every Δ), so
//! the intervals with `u_i ≤ e` at both ends form a prefix and those with
//! `l_i ≥ e` at both ends a suffix; the prefix sums of `u − l` at `±h` give
//! each edge in `O(log n)` plus the few intervals the edge crosses.
//! Pointwise `I ≤ O` and both grow with `k`, which tightens the bounds
//! (`O^lo ≥ I^lo`, `I^hi ≤ O^hi`, monotone in `k`). Rounding: the
//! precompute's allowance `ROUNDING · R · (count + lists + 2)` on blocked
//! lengths, plus `ROUNDING · R` for the edge, is added outward. A cell's
//! enclosure is the hull over its sub-ranges (θ lies in one of them, whose
//! lists are `Out`, `In` for that θ).
//!
//! # Cost
//! One fine pass builds every node's lists (like [`super::refine`]); the
//! profile adds `O((K + n) log n)` per kept node and sub-range. Memory:
//! `4 (K + 1)` f32 per fine cell per profiled cluster.

use mrvis_storage::Circle;
use serde::{Deserialize, Serialize};

use super::affine::AffineInterval;
use super::enclosure::ROUNDING;
use super::pass::engine::{NodeLists, Pass, PassHook, Subrange};
use super::pass::geometry::half_width_affine;
use crate::MrvisError;
use crate::hierarchy::Hierarchy;
use crate::rounding::{down, fmax, fmin, up};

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
    /// The root only, 1024 bins, 32 fine cells per coarse cell (8192 at
    /// N = 256): on the 10⁴-leaf canopy of README's "Speed at tight ε" the
    /// root's bound is then 0.45 % of F0 for a 2-wide ground/sky pair and
    /// at most 1.24 % for the evaluator bench's narrower pairs (512 bins:
    /// 0.62 / 1.73 %; factor 16: 0.77 / 2.0 %;
    /// `cargo run --release --example profile_budget`).
    fn default() -> Self {
        Self {
            depth: 0,
            bins: 1024,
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
            .and_then(|v| v.checked_mul(4 * (self.bins + 1)));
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
/// (fine cell `j`) of `lo` and of `hi` holds `O_0 ..= O_K`, then
/// `I_0 ..= I_K` (`2 (K + 1)` values).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NodeProfile {
    /// The node id.
    pub node: u32,
    /// Fine cells (`Circle::half_turn(cells)`).
    pub cells: usize,
    /// Bins `K` (`K + 1` edges, `2 (K + 1)` values per row).
    pub bins: usize,
    /// Lower ends, `cells × 2 (K + 1)`, row-major, rounded down to f32.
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

    /// `[O^lo, O^hi, I^lo, I^hi]` of edge `k` over fine cell `cell`.
    #[must_use]
    #[inline]
    pub fn at(&self, cell: usize, k: usize) -> [f64; 4] {
        let e = self.edges();
        let (o, i) = (cell * 2 * e + k, cell * 2 * e + e + k);
        [
            f64::from(self.lo[o]),
            f64::from(self.hi[o]),
            f64::from(self.lo[i]),
            f64::from(self.hi[i]),
        ]
    }

    /// The laws of the module docs at angle `theta` of fine cell `cell`,
    /// judged with the exact blocked set of `h`'s node: `C_k ∈ [I_k^lo,
    /// O_k^hi]` at every edge, and the window law on every pair of
    /// consecutive edges, on `(0, K)` and on `pairs`. Returns a description
    /// of each broken law (empty if none). For tests and `mrvis validate`.
    ///
    /// # Panics
    /// If the node is not in `h`, or `cell`/`pairs` are out of range.
    #[must_use]
    pub fn violations_at(
        &self,
        h: &Hierarchy,
        cell: usize,
        theta: f64,
        pairs: &[(usize, usize)],
    ) -> Vec<String> {
        let blocked = super::slice::node_blocked_set(h, self.node, theta);
        let r = super::functions::projection_half_width(h.node(self.node).bbox.extent(), theta);
        let c: Vec<f64> = (0..=self.bins)
            .map(|k| {
                let e = (2.0 * k as f64 / self.bins as f64 - 1.0) * r;
                blocked
                    .iter()
                    .map(|iv| (iv.hi.min(e) - iv.lo).max(0.0))
                    .sum()
            })
            .collect();
        let mut bad = Vec::new();
        for (k, &v) in c.iter().enumerate() {
            let [_, o_hi, i_lo, _] = self.at(cell, k);
            if !(i_lo <= v && v <= o_hi) {
                bad.push(format!(
                    "node {} cell {cell} θ {theta} edge {k}: C = {v} ∉ [{i_lo}, {o_hi}]",
                    self.node
                ));
            }
        }
        let consecutive = (0..self.bins).map(|k| (k, k + 1));
        for (k0, k1) in consecutive
            .chain([(0, self.bins)])
            .chain(pairs.iter().copied())
        {
            let (a, b) = (self.at(cell, k0), self.at(cell, k1));
            let w = c[k1] - c[k0];
            // Window law: I_{k1}^lo − I_{k0}^hi ≤ C_{k1} − C_{k0} ≤ O_{k1}^hi − O_{k0}^lo.
            if !(b[2] - a[3] <= w && w <= b[1] - a[0]) {
                bad.push(format!(
                    "node {} cell {cell} θ {theta} window ({k0}, {k1}]: {w} ∉ [{}, {}]",
                    self.node,
                    b[2] - a[3],
                    b[1] - a[0]
                ));
            }
        }
        bad
    }

    /// Checks the shape and the values a reader relies on: sizes, finite
    /// values, `0 ≤ lo ≤ hi` (what the evaluator's bound assumes).
    ///
    /// # Errors
    /// A description of the first defect.
    pub fn check(&self) -> Result<(), String> {
        let n = self
            .cells
            .checked_mul(2 * (self.bins + 1))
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
                i / (2 * (self.bins + 1)),
                i % (2 * (self.bins + 1))
            ));
        }
        Ok(())
    }
}

/// Affine bounds of the half-width, `r_lo(Δ) = l0 + l1 Δ`, `r_hi(Δ) = h0 + h1 Δ`.
#[derive(Clone, Copy, Debug)]
struct HalfWidth {
    l0: f64,
    l1: f64,
    h0: f64,
    h1: f64,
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
struct ProfileScratch {
    outer: Vec<[f64; 2]>,
    inner: Vec<[f64; 2]>,
}

/// Bounds over `|Δ| ≤ h` of `X(Δ) = Σ_i |[l_i, u_i] ∩ (−∞, e_k]|` for one
/// ordered list (module docs): `(lower, upper)` with the edge's affine
/// bounds `e_lo`, `e_hi` at `(−h, h)` and the prefix sums of `u − l`.
fn list_bounds(
    list: &[AffineInterval],
    prefix: &[[f64; 2]],
    e_lo: [f64; 2],
    e_hi: [f64; 2],
    h: f64,
) -> (f64, f64) {
    let ends = [-h, h];
    // Upper: the prefix fully below e_hi, then the crossing ones with A = e_hi.
    let below = list.partition_point(|iv| iv.hi(-h) <= e_hi[0] && iv.hi(h) <= e_hi[1]);
    let above = list.partition_point(|iv| iv.lo(-h) < e_hi[0] || iv.lo(h) < e_hi[1]);
    let mut up_ends = prefix[below];
    for iv in &list[below..above.max(below)] {
        for (s, (&d, &e)) in up_ends.iter_mut().zip(ends.iter().zip(&e_hi)) {
            *s += (e - iv.lo(d)).max(0.0);
        }
    }
    // Lower: the prefix fully below e_lo, then chords of min(u, e_lo) kept
    // where non-negative at both ends.
    let below = list.partition_point(|iv| iv.hi(-h) <= e_lo[0] && iv.hi(h) <= e_lo[1]);
    let above = list.partition_point(|iv| iv.lo(-h) < e_lo[0] || iv.lo(h) < e_lo[1]);
    let mut lo_ends = prefix[below];
    for iv in &list[below..above.max(below)] {
        let t = [
            fmin(iv.hi(-h), e_lo[0]) - iv.lo(-h),
            fmin(iv.hi(h), e_lo[1]) - iv.lo(h),
        ];
        if t[0] >= 0.0 && t[1] >= 0.0 {
            lo_ends[0] += t[0];
            lo_ends[1] += t[1];
        }
    }
    (fmin(lo_ends[0], lo_ends[1]), fmax(up_ends[0], up_ends[1]))
}

/// The bounds of every `O_k` and `I_k` over one sub-range `|Δ| ≤ h`
/// (module docs): with `E = K + 1`, `lo[..E]`/`hi[..E]` receive `O`'s and
/// `lo[E..]`/`hi[E..]` `I`'s. `slack` is the blocked-length rounding
/// allowance, `radius` the node's half diagonal.
#[allow(clippy::too_many_arguments)]
fn edge_bounds(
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
    let edges = lo.len() / 2;
    let bins = edges - 1;
    prefix_lengths(outer, h, &mut scratch.outer);
    prefix_lengths(inner, h, &mut scratch.inner);
    let eslack = slack + ROUNDING * radius;
    let (rl, rh) = (
        [r.l0 - r.l1 * h, r.l0 + r.l1 * h],
        [r.h0 - r.h1 * h, r.h0 + r.h1 * h],
    );
    for k in 0..edges {
        // e_k = α_k r(Δ), α_k = 2k/K − 1 (module docs).
        let a = 2.0 * k as f64 / bins as f64 - 1.0;
        let (e_hi, e_lo) = if a >= 0.0 {
            ([a * rh[0], a * rh[1]], [a * rl[0], a * rl[1]])
        } else {
            ([a * rl[0], a * rl[1]], [a * rh[0], a * rh[1]])
        };
        let (o_lo, o_hi) = list_bounds(outer, &scratch.outer, e_lo, e_hi, h);
        let (i_lo, i_hi) = list_bounds(inner, &scratch.inner, e_lo, e_hi, h);
        lo[k] = down(o_lo - eslack).max(0.0);
        hi[k] = up(o_hi + eslack);
        lo[edges + k] = down(i_lo - eslack).max(0.0);
        hi[edges + k] = up(i_hi + eslack);
    }
    // Pointwise I ≤ C ≤ O (the inner union lies in B, B in the outer one),
    // and each is non-decreasing in k (e_k increases with k).
    for k in 0..edges {
        lo[k] = fmax(lo[k], lo[edges + k]);
        hi[edges + k] = fmin(hi[edges + k], hi[k]);
    }
    for seq in [0, edges] {
        for k in seq + 1..seq + edges {
            lo[k] = fmax(lo[k], lo[k - 1]);
        }
        for k in (seq..seq + edges - 1).rev() {
            hi[k] = fmin(hi[k], hi[k + 1]);
        }
    }
}

/// The next f32 above (`up`) or below finite `y` (`f32::next_up` and
/// `next_down` are newer than the crate's MSRV).
fn f32_step(y: f32, up: bool) -> f32 {
    if y == 0.0 {
        let tiny = f32::from_bits(1);
        return if up { tiny } else { -tiny };
    }
    let b = y.to_bits();
    // Away from zero is bits + 1 for either sign.
    if (y > 0.0) == up {
        f32::from_bits(b + 1)
    } else {
        f32::from_bits(b - 1)
    }
}

/// `x` as f32, rounded down (`up = false`) or up.
pub(crate) fn to_f32(x: f64, up: bool) -> f32 {
    let y = x as f32;
    let yd = f64::from(y);
    match (up, yd < x, yd > x) {
        (true, true, _) => f32_step(y, true),
        (false, _, true) => f32_step(y, false),
        _ => y,
    }
}

/// The per-cell profile enclosures of the kept nodes of one cell
/// (module docs), combined over the cell's sub-ranges.
struct ProfileSink<'a> {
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

/// The profile driver of the pass engine: the profile enclosures of the
/// kept nodes on every fine cell, from the lists of each sub-range.
struct ProfileHook<'a> {
    /// Node id → slot in `keep`, `usize::MAX` if not profiled.
    slot: &'a [usize],
    kept: usize,
    edges: usize,
    /// Per kept node, `(lo, hi)` with `cells × edges` values.
    out: Vec<(Vec<f64>, Vec<f64>)>,
}

impl<'a> PassHook for ProfileHook<'a> {
    type Cell = ProfileSink<'a>;

    fn wants(&self, id: usize) -> bool {
        self.slot[id] != usize::MAX
    }

    fn begin_cell(&self, _c: usize) -> ProfileSink<'a> {
        ProfileSink {
            slot: self.slot,
            edges: self.edges,
            lo: vec![0.0; self.kept * self.edges],
            hi: vec![0.0; self.kept * self.edges],
            tmp_lo: Vec::new(),
            tmp_hi: Vec::new(),
            scratch: ProfileScratch::default(),
        }
    }

    fn visit(&self, cell: &mut ProfileSink<'a>, sub: &Subrange<'_>, node: &NodeLists<'_>) {
        let (frame, range) = (sub.frame, sub.range);
        let h = frame.h;
        let g = node.geom;
        let m = g.margin;
        let (outer, inner) = (node.outer, node.inner);
        let slack = node.slack();
        // The half-width's bounds: affine over the sub-range (None only for
        // N = 1), else its static extremes.
        let (rmin, rmax) = range.half_width_range(g.extent);
        let half_aff = half_width_affine(frame, range, g.extent);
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
        cell.record(node.id, sub.first(), |lo, hi, scratch| {
            edge_bounds(outer, inner, r, h, slack, g.radius, scratch, lo, hi);
        });
    }

    fn collect(&mut self, first: usize, cells: Vec<ProfileSink<'a>>) {
        let edges = self.edges;
        for (ci, sink) in cells.iter().enumerate() {
            let c = first + ci;
            for (s, (dl, dh)) in self.out.iter_mut().enumerate() {
                dl[c * edges..(c + 1) * edges]
                    .copy_from_slice(&sink.lo[s * edges..(s + 1) * edges]);
                dh[c * edges..(c + 1) * edges]
                    .copy_from_slice(&sink.hi[s * edges..(s + 1) * edges]);
            }
        }
    }
}

/// The cumulative blocked profiles (module docs) of the nodes `keep` with
/// `bins` bins over the cells of `domain`, from the same affine passes as
/// the precompute: per kept node, `(lo, hi)` with `cells × 2 (bins + 1)`
/// values, row-major by cell (each row: `O_0..=O_K`, then `I_0..=I_K`).
/// Values that are not finite are kept (the caller checks).
fn profile_rows(
    h: &Hierarchy,
    domain: &Circle,
    keep: &[u32],
    bins: usize,
    progress: Option<&(dyn Fn(usize, usize) + Sync)>,
) -> Vec<(Vec<f64>, Vec<f64>)> {
    let n = domain.cells();
    let pass = Pass::new(h);
    // Per edge: O and I ([`edge_bounds`]).
    let edges = 2 * (bins + 1);
    let mut slot = vec![usize::MAX; pass.nodes()];
    for (s, &id) in keep.iter().enumerate() {
        slot[id as usize] = s;
    }
    let mut hook = ProfileHook {
        slot: &slot,
        kept: keep.len(),
        edges,
        out: keep
            .iter()
            .map(|_| (vec![0.0; n * edges], vec![0.0; n * edges]))
            .collect(),
    };
    pass.run(domain, progress, &mut hook);
    hook.out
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
    let keep = h.top_nodes(params.depth);
    let fine = params.validate(cells, keep.len())?;
    let domain = Circle::half_turn(fine)?;
    let rows = profile_rows(h, &domain, &keep, params.bins, progress);
    let values = 2 * (params.bins + 1);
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
            debug_assert_eq!(p.lo.len(), fine * values);
            p.check().map_err(MrvisError::BadGeometry)?;
            Ok(p)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f32_steps_are_the_neighbours() {
        for y in [1.0f32, -1.0, 0.3, -7.5e-3, 1e30, 0.0] {
            let (u, d) = (f32_step(y, true), f32_step(y, false));
            assert!(u > y && d < y, "{y}: {d} {u}");
            assert!(f32_step(u, false) == y || y == 0.0);
        }
    }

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
