//! Rigorous enclosures of the directional functions over an angle range
//! (docs/design.md §2.3, "Angular enclosures").
//!
//! Everything here bounds a function of θ over a closed angle range
//! `Ω = [α, β]` (a cell widened by 1e-12 rad, or by the R1 window), in a
//! cluster's centred frame.
//!
//! # Sinusoids ([`AngleRange::sinusoid_range`])
//! For a point `p` (centred: `v = p − c`), `v·n(θ) = |v| cos(θ − φ)` is a
//! sinusoid. On a sub-range of width `< π` it has at most one stationary
//! point inside, and there is a maximum inside iff the derivative
//! `v·n′(θ) = −v_x sin θ + v_y cos θ` is `> 0` at `α` and `< 0` at `β` (a
//! minimum iff `< 0` then `> 0`); otherwise the extremes are at the ends. So
//! its exact range over `Ω` is `{v·n(α), v·n(β)}` plus `±|v|` when so
//! detected. Wider ranges are cut into at most four pieces of width `< π/2`;
//! a range of width `≥ 2π` gives `[−|v|, |v|]`.
//!
//! # Outer and inner intervals
//! An occluder with centred end points `u`, `v` projects to
//! `[a(θ), b(θ)] = [min(u·n, v·n), max(u·n, v·n)]`. Over `Ω`,
//! - outer: `[a(θ), b(θ)] ⊆ [min(min u·n, min v·n), max(max u·n, max v·n)]`
//!   (exact: a minimum of minima);
//! - inner: `[a(θ), b(θ)] ⊇ [min(max u·n, max v·n), max(min u·n, min v·n)]`,
//!   because `a(θ) ≤ u·n(θ) ≤ max u·n` and `a(θ) ≤ max v·n` likewise, and
//!   symmetrically for `b`. When the order of `u·n` and `v·n` does not change
//!   over `Ω` this is exactly `[max a, min b]`; otherwise it is smaller
//!   (usually empty), still valid.
//!
//! Unions of outer (inner) intervals bound the blocked set from outside
//! (inside) for **every** θ of `Ω`: `Inner(Ω) ⊆ B(θ) ⊆ Outer(Ω)`. A child's
//! lists move into its parent's frame by the shift `s(θ) = (c_child −
//! c_parent)·n(θ) ∈ [s_min, s_max]`: an outer interval `[l, h]` becomes
//! `[l + s_min, h + s_max]`, an inner one `[l + s_max, h + s_min]` (dropped
//! if empty); both keep the inclusions.
//!
//! # Projection length
//! `|P(θ)| = 2 r(θ)`, `r(θ) = (|cos θ| e_x + |sin θ| e_y)/2` is, between
//! consecutive multiples of π/2, the sinusoid `(s_c e_x cos θ + s_s e_y sin θ)/2`
//! with fixed signs, so its exact range over `Ω` is the union of the sinusoid
//! ranges of the quadrant pieces ([`AngleRange::half_width_range`]).
//!
//! # From the bounds to the functions
//! Let `Bo = |Outer|`, `Bi = |Inner|`, `P ∈ [Pmin, Pmax]` over `Ω`; also
//! `B(θ) ≤ P(θ)`, so `B ∈ [Bi, Bo′]`, `Bo′ = min(Bo, Pmax)`.
//! - τ̄ = 1 − B/P ∈ `[1 − Bo′/Pmin, 1 − Bi/Pmax] ∩ [0, 1]`
//!   ([`transmittance_bounds`]; lower end 0 when `Pmin = 0`);
//! - R2² = g(B, P) = B(P − B)/P (opaque identity): `∂g/∂P = B²/P² ≥ 0` and g
//!   is concave in B, so `max = g(clamp(Pmax/2, Bi, Bo′), Pmax)` and
//!   `min ≥ min(g(Bi, Pmin), g(Bo′, Pmin))` (clamped at 0) ([`r2_bounds`]);
//! - D: see [`discrepancy_upper`];
//! - R1(θ; δ)²: for θ₁, θ₂ in the range, `B(θ₁) Δ B(θ₂) ⊆ Outer \ Inner`, so
//!   `|B(θ₁) Δ B(θ₂)| ≤ |Outer| − |Inner|`; the ladder chains these over
//!   consecutive parts of cells ([`super::precompute`], module documentation).
//!
//! # Rounding
//! Every projected value carries a rounding error below `4ε|v|` (ε the
//! machine epsilon; the same centred `v = p − c` is used by the exact
//! functions), so interval ends are pushed outwards (outer) or inwards
//! (inner) by [`ROUNDING`]` · R` with `R` the node's half diagonal, lengths
//! summed over `k` intervals by `(k + 2) · ROUNDING · R`, and final values
//! by a few ulps ([`up`], [`down`], in [`crate::rounding`]).

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use crate::rounding::{down, fmax, fmin, norm, sinusoid_range_between, up};
use crate::{DVec2, Interval};

/// Relative rounding allowance, in units of a node's half diagonal.
pub const ROUNDING: f64 = 16.0 * f64::EPSILON;

/// One sub-range of width `< π/2`, with the cosines and sines of its ends.
#[derive(Clone, Copy, Debug, Default)]
struct Piece {
    cs: f64,
    ss: f64,
    ce: f64,
    se: f64,
}

impl Piece {
    fn new(a: f64, b: f64) -> Self {
        let (ss, cs) = a.sin_cos();
        let (se, ce) = b.sin_cos();
        Self { cs, ss, ce, se }
    }

    /// Exact range of `v·n(θ)` over the piece (see the module documentation).
    #[inline]
    fn range(&self, v: DVec2) -> (f64, f64) {
        sinusoid_range_between(v, (self.cs, self.ss), (self.ce, self.se))
    }
}

/// A closed angle range `[start, end]` prepared for exact extremes of
/// sinusoids and of the projection half-width over it.
#[derive(Clone, Debug)]
pub struct AngleRange {
    start: f64,
    end: f64,
    full: bool,
    pieces: [Piece; 4],
    count: usize,
    /// Quadrant pieces of `r(θ)`: (piece, sign of cos, sign of sin).
    quadrants: Vec<(Piece, f64, f64)>,
}

impl AngleRange {
    /// The range `[start, end]` (swapped if reversed).
    ///
    /// # Panics
    /// If an end is not finite (a caller bug: ranges come from cell indices).
    #[must_use]
    pub fn new(start: f64, end: f64) -> Self {
        assert!(
            start.is_finite() && end.is_finite(),
            "angle range [{start}, {end}] must be finite"
        );
        let (start, end) = if end >= start {
            (start, end)
        } else {
            (end, start)
        };
        let width = end - start;
        let full = width >= TAU;
        let mut pieces = [Piece::default(); 4];
        let mut count = 0;
        if !full {
            // Pieces of width < π/2 (width < 2π gives at most 4).
            let k = ((width / FRAC_PI_2).floor() as usize + 1).min(4);
            for (i, p) in pieces.iter_mut().enumerate().take(k) {
                let a = start + width * (i as f64) / (k as f64);
                let b = if i + 1 == k {
                    end
                } else {
                    start + width * ((i + 1) as f64) / (k as f64)
                };
                *p = Piece::new(a, b);
            }
            count = k;
        }
        // r(θ) is π-periodic: a range of width ≥ π sees all of [0, π].
        let (qa, qb) = if width >= PI { (0.0, PI) } else { (start, end) };
        let mut quadrants = Vec::with_capacity(4);
        let mut a = qa;
        while a < qb {
            let mut next_multiple = ((a / FRAC_PI_2).floor() + 1.0) * FRAC_PI_2;
            if next_multiple <= a {
                next_multiple += FRAC_PI_2;
            }
            let b = next_multiple.min(qb);
            let mid = 0.5 * (a + b);
            let (sm, cm) = mid.sin_cos();
            quadrants.push((Piece::new(a, b), cm.signum(), sm.signum()));
            a = b;
        }
        if quadrants.is_empty() {
            // A single angle.
            let (sm, cm) = qa.sin_cos();
            quadrants.push((Piece::new(qa, qa), cm.signum(), sm.signum()));
        }
        Self {
            start,
            end,
            full,
            pieces,
            count,
            quadrants,
        }
    }

    /// First angle.
    #[must_use]
    pub fn start(&self) -> f64 {
        self.start
    }

    /// Last angle.
    #[must_use]
    pub fn end(&self) -> f64 {
        self.end
    }

    /// Exact `[min, max]` of `v·n(θ)` over the range (up to rounding).
    #[must_use]
    #[inline]
    pub fn sinusoid_range(&self, v: DVec2) -> (f64, f64) {
        if self.full {
            let l = norm(v);
            return (-l, l);
        }
        let (mut lo, mut hi) = self.pieces[0].range(v);
        for p in &self.pieces[1..self.count] {
            let (l, h) = p.range(v);
            lo = fmin(lo, l);
            hi = fmax(hi, h);
        }
        (lo, hi)
    }

    /// Exact `[min, max]` over the range of the projection half-width
    /// `r(θ) = (|cos θ| e_x + |sin θ| e_y)/2` of a box of extent `extent`.
    #[must_use]
    pub fn half_width_range(&self, extent: DVec2) -> (f64, f64) {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for (p, sc, ss) in &self.quadrants {
            let (l, h) = p.range(DVec2::new(0.5 * sc * extent.x, 0.5 * ss * extent.y));
            lo = lo.min(l);
            hi = hi.max(h);
        }
        (lo.max(0.0), hi.max(0.0))
    }
}

/// The outer and inner intervals of one occluder with centred end points
/// `u`, `v` over `range`, with rounding allowance `margin` (see the module
/// documentation). The inner interval may be empty (`lo ≥ hi`).
#[must_use]
#[inline]
pub fn occluder_outer_inner(
    range: &AngleRange,
    u: DVec2,
    v: DVec2,
    margin: f64,
) -> (Interval, Interval) {
    let (ul, uh) = range.sinusoid_range(u);
    let (vl, vh) = range.sinusoid_range(v);
    (
        Interval::new(fmin(ul, vl) - margin, fmax(uh, vh) + margin),
        Interval::new(fmin(uh, vh) + margin, fmax(ul, vl) - margin),
    )
}

/// Bounds `[lo, hi]` of τ̄ = 1 − B/P given `B ∈ [bi, bo]`, `P ∈ [pmin, pmax]`
/// and `B ≤ P` (module documentation; docs/design.md §2.3).
#[must_use]
pub fn transmittance_bounds(bo: f64, bi: f64, pmin: f64, pmax: f64) -> (f64, f64) {
    let bo = bo.min(pmax);
    let lo = if pmin > 0.0 {
        down(1.0 - bo / pmin).max(0.0)
    } else {
        0.0
    };
    let hi = if pmax > 0.0 {
        up(1.0 - bi.max(0.0) / pmax).min(1.0)
    } else {
        1.0
    };
    (lo.min(hi), hi)
}

/// `g(B, P) = B (P − B)/P`, the opaque R2² (docs/design.md §2.3), as
/// `B · ((P − B)/P)`: the quotient lies in `[0, 1]` and is either 0 or at
/// least `2⁻⁵³` (`P − B ≥ ulp(P)`), so the product rounds by `ε/2`
/// relative, or, if it underflows, by less than `MIN_POSITIVE`, which
/// [`up`]/[`down`] add. The plain `B (P − B)` underflows for boxes below
/// ≈ 10⁻¹⁵⁴, and R2's upper end (and D, capped by R2²) then fell short of
/// the truth (regression tests `r2_and_d_upper_bounds_underflow_at_tiny_scale`
/// and `r2_upper_bound_loses_precision_in_subnormal_products` in
/// tests/visibility_enclosures_vs_truth.rs).
#[inline]
fn r2_squared(b: f64, p: f64) -> f64 {
    if p > 0.0 { b * ((p - b) / p) } else { 0.0 }
}

/// Bounds `[lo, hi]` of R2 = √(B(P − B)/P) given `B ∈ [bi, bo]`,
/// `P ∈ [pmin, pmax]`, `B ≤ P` (module documentation).
#[must_use]
pub fn r2_bounds(bo: f64, bi: f64, pmin: f64, pmax: f64) -> (f64, f64) {
    let bo = bo.min(pmax).max(0.0);
    let bi = bi.max(0.0).min(bo);
    let bstar = (0.5 * pmax).clamp(bi, bo);
    let hi = up(up(r2_squared(bstar, pmax).max(0.0)).sqrt());
    let lo_sq = if pmin > 0.0 {
        r2_squared(bi, pmin).min(r2_squared(bo, pmin)).max(0.0)
    } else {
        0.0
    };
    let lo = down(down(lo_sq).max(0.0).sqrt()).max(0.0);
    (lo.min(hi), hi)
}

/// The largest value of `∫_w density` over windows `w ⊆ [lo, hi]` (the empty
/// window included, so the result is ≥ 0), where the density is
/// `in_density` on the interval list `list` and `out_density` elsewhere.
///
/// The integral is linear inside each elementary piece (a piece of `list` or
/// a gap), so an optimal window starts and ends at piece ends: Kadane's
/// maximum-subarray scan over the pieces is exact.
#[must_use]
pub fn max_window_integral(
    list: &[Interval],
    lo: f64,
    hi: f64,
    in_density: f64,
    out_density: f64,
) -> f64 {
    let mut best = 0.0f64;
    let mut cur = 0.0f64;
    let mut pos = lo;
    let step = |value: f64, cur: &mut f64, best: &mut f64| {
        *cur = fmax(*cur, 0.0) + value;
        *best = fmax(*best, *cur);
    };
    for iv in list {
        let a = fmax(iv.lo, pos);
        let b = fmin(iv.hi, hi);
        if b <= a {
            continue;
        }
        if a > pos {
            step(out_density * (a - pos), &mut cur, &mut best);
        }
        step(in_density * (b - a), &mut cur, &mut best);
        pos = b;
    }
    if hi > pos {
        step(out_density * (hi - pos), &mut cur, &mut best);
    }
    best
}

/// An upper bound of D = max G − min G over an angle range.
///
/// # Derivation
/// With `f = 1 − τ = 1_B` and `f̄ = 1 − τ̄ = |B|/|P|`, `τ − τ̄ = f̄ − f`, and
/// since `G` vanishes at both ends of `P(θ)`,
/// `D(θ) = sup_{w ⊆ P(θ)} |∫_w (τ − τ̄)|` over sub-windows `w`. For every θ of
/// the range, `Inner ⊆ B(θ) ⊆ Outer`, `f̄ ∈ [f̄_lo, f̄_hi]` and
/// `P(θ) ⊆ H = [−r_max, r_max]`, so
///
/// - `∫_w (f̄ − f) = f̄|w| − |w ∩ B| ≤ f̄_hi|w| − |w ∩ Inner|`,
/// - `∫_w (f − f̄) = |w ∩ B| − f̄|w| ≤ |w ∩ Outer| − f̄_lo|w|`,
///
/// and `D ≤ max( sup_{w⊆H} [f̄_hi|w| − |w ∩ Inner|], sup_{w⊆H} [|w ∩ Outer| −
/// f̄_lo|w|] )`: two maximum-subarray problems over the elementary pieces
/// ([`max_window_integral`]; densities `f̄_hi − 1` on Inner and `f̄_hi` off it;
/// `1 − f̄_lo` on Outer and `−f̄_lo` off it). When the lists and f̄ are exact
/// and `P` is fixed this is exactly D.
///
/// Also `∫_w (f̄ − f) ≤ f̄|P \ B| = B(P − B)/P` and `∫_w (f − f̄) ≤ (1 − f̄)|B|`,
/// the same value, so `D ≤ R2²` and the result is capped by `r2sq_hi`.
///
/// `slack` is the caller's rounding allowance for the lists' lengths.
#[must_use]
pub fn discrepancy_upper(
    outer: &[Interval],
    inner: &[Interval],
    r_max: f64,
    transmittance: (f64, f64),
    r2sq_hi: f64,
    slack: f64,
) -> f64 {
    let fbar_hi = 1.0 - transmittance.0;
    let fbar_lo = 1.0 - transmittance.1;
    let above = max_window_integral(inner, -r_max, r_max, fbar_hi - 1.0, fbar_hi);
    let below = max_window_integral(outer, -r_max, r_max, 1.0 - fbar_lo, -fbar_lo);
    up(above.max(below).min(r2sq_hi) + slack)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sinusoid_range_matches_sampling() {
        let vs = [
            DVec2::new(1.0, 0.0),
            DVec2::new(-0.3, 2.0),
            DVec2::new(0.0, -1.5),
            DVec2::new(0.7, 0.7),
        ];
        let ranges = [
            (0.0, 0.1),
            (-0.5, 0.3),
            (1.0, 2.9),
            (3.0, 6.0),
            (-1.0, 4.5),
            (0.2, 7.0),
        ];
        for v in vs {
            for &(a, b) in &ranges {
                let r = AngleRange::new(a, b);
                let (lo, hi) = r.sinusoid_range(v);
                let mut slo = f64::INFINITY;
                let mut shi = f64::NEG_INFINITY;
                for k in 0..=10_000 {
                    let t = a + (b - a) * f64::from(k) / 10_000.0;
                    let f = v.dot(DVec2::new(t.cos(), t.sin()));
                    slo = slo.min(f);
                    shi = shi.max(f);
                }
                assert!(lo <= slo + 1e-12 && hi >= shi - 1e-12, "{v:?} [{a},{b}]");
                assert!(
                    slo - lo < 1e-6 && hi - shi < 1e-6,
                    "{v:?} [{a},{b}]: not tight"
                );
                let e = DVec2::new(v.x.abs(), v.y.abs() + 0.1);
                let (plo, phi) = r.half_width_range(e);
                let mut qlo = f64::INFINITY;
                let mut qhi = f64::NEG_INFINITY;
                let kinks = (-4..=8)
                    .map(|k| f64::from(k) * FRAC_PI_2)
                    .filter(|t| (a..=b).contains(t));
                let grid = (0..=10_000).map(|k| a + (b - a) * f64::from(k) / 10_000.0);
                for t in grid.chain(kinks) {
                    let q = 0.5 * (t.cos().abs() * e.x + t.sin().abs() * e.y);
                    qlo = qlo.min(q);
                    qhi = qhi.max(q);
                }
                assert!(plo <= qlo + 1e-12 && phi >= qhi - 1e-12, "r over [{a},{b}]");
                assert!(
                    qlo - plo < 1e-6 && phi - qhi < 1e-6,
                    "r over [{a},{b}] not tight: {plo} {qlo} {phi} {qhi} {e:?}"
                );
            }
        }
    }

    #[test]
    fn kadane_exact_on_fixed_slice() {
        // B = [−1, 0] in P = [−1, 1]: D = 0.5.
        let b = [Interval::new(-1.0, 0.0)];
        let above = max_window_integral(&b, -1.0, 1.0, 0.5 - 1.0, 0.5);
        let below = max_window_integral(&b, -1.0, 1.0, 1.0 - 0.5, -0.5);
        assert!((above - 0.5).abs() < 1e-15 && (below - 0.5).abs() < 1e-15);
    }
}
