//! Blocked-set bounds whose interval ends move affinely with the angle over
//! a cell (docs/design.md §2.3 "Angular enclosures", refined; ours).
//!
//! # Why
//! Over a cell, a cluster's blocked intervals mostly *translate*: an end
//! point at depth `T` along the lines moves by `T·Δθ`. Static outer/inner
//! intervals ([`super::enclosure`]) count that translation as a change of
//! the blocked set, so `|Outer| − |Inner|` is much larger than the true
//! variation of `|B|`, and moving a child's static lists into its parent's
//! frame adds the spread of the shift at every level. Here every interval
//! end is an affine function of `Δ = θ − θ_m` (θ_m the cell's mid-angle)
//! with a rigorous error, so translations and frame shifts are carried
//! exactly to first order and only `O(|v| h²)` remains, `h` the half-width.
//!
//! # Affine projections ([`CellFrame::project`])
//! For a vector `v` (a point relative to a frame centre),
//! `v·n(θ_m + Δ) = X cos Δ + T sin Δ` with `X = v·n(θ_m)`, `T = v·n′(θ_m)`,
//! `n′ = (−sin, cos)`. Since `cos Δ − 1 ∈ [−Δ²/2, 0]` and
//! `|sin Δ − Δ| ≤ |Δ|³/6`, for all `|Δ| ≤ h`:
//! `v·n ∈ [X + TΔ − e_lo, X + TΔ + e_hi]`, `e_lo = X⁺h²/2 + |T|h³/6`,
//! `e_hi = X⁻h²/2 + |T|h³/6` (`X⁺ = max(X, 0)`, `X⁻ = max(−X, 0)`).
//!
//! # Affine intervals
//! An [`AffineInterval`] `[l(Δ), u(Δ)]` is used in two roles over `|Δ| ≤ h`:
//! *outer* (it contains the blocked part it stands for, at every Δ) or
//! *inner* (it is contained in the blocked set, at every Δ). The chord of
//! the minimum of two affine functions (through its values at `±h`) lies
//! below it (the minimum is concave) and the chord of the maximum lies
//! above it (convex). Hence, for an occluder with end points `u`, `v`:
//! - outer: `[chord min(L_u − e_u,lo, L_v − e_v,lo), chord max(L_u + e_u,hi,
//!   L_v + e_v,hi)]`, exact when the end points do not swap in the cell;
//! - inner: with `u` the lower end at mid-cell, `[L_u + e_u,hi, L_v −
//!   e_v,lo]` (valid whatever the order, since `a(θ) ≤ u·n` and
//!   `b(θ) ≥ v·n`), dropped unless positive at both ends.
//!
//! # Lists and their union ([`push_outer`], [`push_inner`])
//! A list is *ordered*: each interval lies strictly below the next at every
//! Δ of the cell (checked at `±h`, enough for affine functions). Then at
//! every Δ the intervals are disjoint, so `|∪| = Σ (u − l)`, an affine
//! function of Δ whose extremes are at `±h`. Unions are built by pushing
//! intervals in order of `l(0)` onto a stack:
//! - outer: while the top is not strictly below the new interval, pop it and
//!   replace the new one by the chord hull of both (contains both at every
//!   Δ);
//! - inner: while the top is not strictly below: if the two overlap at both
//!   ends (hence at every Δ, so their union is one interval), replace them by
//!   `[one of the two lower ends, one of the two upper ends]` — contained in
//!   the union at every Δ; otherwise (overlap at one end only) raise the new
//!   interval's lower end to the chord of `max(its lower end, top's upper
//!   end)` (above that convex function, so the result is a subset of the new
//!   interval lying strictly above the top), or drop it if nothing remains.
//!
//! A new interval that is not strictly above the top but overlaps an earlier
//! entry `E` at some Δ also fails "strictly above the top" there (the top lies
//! above `E`), so comparing with the top only is enough: the result is
//! ordered. A child's list moves to its parent's frame by adding the affine
//! shift `(c_child − c_parent)·n(θ_m + Δ)` and its error (outer: widened,
//! inner: narrowed, dropped if no longer positive at both ends); the order
//! is kept.
//!
//! # Bounds read from the lists (see [`super::precompute`])
//! - `|B(θ)| ∈ [Bi(Δ), Bo(Δ)]` with `Bo`, `Bi` the affine sums of lengths;
//!   with affine bounds `P_lo ≤ |P| ≤ P_hi` (tangent and chord of the
//!   concave `|P|` inside a quadrant), τ̄ = 1 − B/P lies in
//!   `[1 − max Bo/P_lo, 1 − min Bi/P_hi]`; a ratio of affine functions with a
//!   positive denominator is monotone, so the extremes are at `±h`.
//! - D: for a fixed choice of first and last elementary piece, a window's
//!   integral is an affine function of Δ (piece lengths are affine, the
//!   density bounds are constant over the cell), so the maximum-subarray
//!   value is a maximum of affine functions, convex in Δ: its largest value
//!   over the cell is at `Δ = ±h`, where [`max_window_at`] evaluates it.
//! - R1 chains: for θ₁, θ₂ in a part `[α, β]` of the cell, every outer
//!   interval lies in its hull `[min l, max u]` over the part and every inner
//!   interval contains its core `[max l, min u]` (extremes of affine
//!   functions at `α`, `β`), so `|B(θ₁) Δ B(θ₂)| ≤ Σ hulls − Σ cores`
//!   ([`part_spread`]; the cores are disjoint because the inner list is
//!   ordered).

use crate::DVec2;

use crate::rounding::{fmax, fmin};

/// An interval `[l(Δ), u(Δ)] = [lo0 + lo1·Δ, hi0 + hi1·Δ]` over a cell.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AffineInterval {
    /// Lower end at mid-cell.
    pub lo0: f64,
    /// Slope of the lower end.
    pub lo1: f64,
    /// Upper end at mid-cell.
    pub hi0: f64,
    /// Slope of the upper end.
    pub hi1: f64,
}

impl AffineInterval {
    /// Lower end at `d`.
    #[must_use]
    #[inline(always)]
    pub fn lo(&self, d: f64) -> f64 {
        self.lo0 + self.lo1 * d
    }

    /// Upper end at `d`.
    #[must_use]
    #[inline(always)]
    pub fn hi(&self, d: f64) -> f64 {
        self.hi0 + self.hi1 * d
    }

    /// Whether `self` lies strictly below `next` at both `−h` and `h`
    /// (hence at every Δ between).
    #[must_use]
    #[inline(always)]
    pub fn strictly_below(&self, next: &AffineInterval, h: f64) -> bool {
        self.hi(-h) < next.lo(-h) && self.hi(h) < next.lo(h)
    }

    /// Whether the length is positive at both `−h` and `h`.
    #[must_use]
    #[inline(always)]
    pub fn positive(&self, h: f64) -> bool {
        self.hi(-h) > self.lo(-h) && self.hi(h) > self.lo(h)
    }
}

/// The line through `(−h, a)` and `(h, b)`, as `(value at 0, slope)`.
#[inline(always)]
fn chord(a: f64, b: f64, h: f64) -> (f64, f64) {
    (0.5 * (a + b), (b - a) / (2.0 * h))
}

/// A cell `[θ_m − h, θ_m + h]` prepared for affine projections.
#[derive(Clone, Copy, Debug)]
pub struct CellFrame {
    /// cos θ_m.
    pub cos_m: f64,
    /// sin θ_m.
    pub sin_m: f64,
    /// Half-width h > 0.
    pub h: f64,
    h2: f64,
    h3: f64,
}

impl CellFrame {
    /// The cell of mid-angle `mid` and half-width `h`.
    #[must_use]
    pub fn new(mid: f64, h: f64) -> Self {
        let (sin_m, cos_m) = mid.sin_cos();
        Self {
            cos_m,
            sin_m,
            h,
            h2: 0.5 * h * h,
            h3: h * h * h / 6.0,
        }
    }

    /// `(X, T, e_lo, e_hi)`: `v·n(θ_m + Δ) ∈ [X + TΔ − e_lo, X + TΔ + e_hi]`
    /// for `|Δ| ≤ h` (module documentation), before rounding allowances.
    #[must_use]
    #[inline(always)]
    pub fn project(&self, v: DVec2) -> (f64, f64, f64, f64) {
        let x = v.x * self.cos_m + v.y * self.sin_m;
        let t = -v.x * self.sin_m + v.y * self.cos_m;
        let cubic = t.abs() * self.h3;
        (
            x,
            t,
            fmax(x, 0.0) * self.h2 + cubic,
            fmax(-x, 0.0) * self.h2 + cubic,
        )
    }

    /// The outer and inner affine intervals of an occluder with centred end
    /// points `u`, `v`, widened (outer) or narrowed (inner) by `margin`.
    /// The inner interval is `None` unless positive at both ends.
    #[must_use]
    #[inline]
    pub fn occluder(
        &self,
        u: DVec2,
        v: DVec2,
        margin: f64,
    ) -> (AffineInterval, Option<AffineInterval>) {
        let h = self.h;
        let (xu, tu, ulo, uhi) = self.project(u);
        let (xv, tv, vlo, vhi) = self.project(v);
        // Lower envelope: chord of min(L_u − e_u,lo, L_v − e_v,lo).
        let lm = fmin(xu - tu * h - ulo, xv - tv * h - vlo);
        let lp = fmin(xu + tu * h - ulo, xv + tv * h - vlo);
        let (lo0, lo1) = chord(lm, lp, h);
        // Upper envelope: chord of max(L_u + e_u,hi, L_v + e_v,hi).
        let um = fmax(xu - tu * h + uhi, xv - tv * h + vhi);
        let up = fmax(xu + tu * h + uhi, xv + tv * h + vhi);
        let (hi0, hi1) = chord(um, up, h);
        let outer = AffineInterval {
            lo0: lo0 - margin,
            lo1,
            hi0: hi0 + margin,
            hi1,
        };
        // Inner: [L_low + e_hi, L_high − e_lo], the lower end point at mid-cell first.
        let ((xa, ta, ahi), (xb, tb, blo)) = if xu <= xv {
            ((xu, tu, uhi), (xv, tv, vlo))
        } else {
            ((xv, tv, vhi), (xu, tu, ulo))
        };
        let inner = AffineInterval {
            lo0: xa + ahi + margin,
            lo1: ta,
            hi0: xb - blo - margin,
            hi1: tb,
        };
        (outer, inner.positive(h).then_some(inner))
    }
}

/// Pushes an outer interval onto an ordered outer list (module documentation).
#[inline]
pub fn push_outer(list: &mut Vec<AffineInterval>, mut x: AffineInterval, h: f64) {
    while let Some(top) = list.last() {
        if top.strictly_below(&x, h) {
            break;
        }
        let top = list.pop().expect("non-empty");
        let (lo0, lo1) = chord(fmin(top.lo(-h), x.lo(-h)), fmin(top.lo(h), x.lo(h)), h);
        let (hi0, hi1) = chord(fmax(top.hi(-h), x.hi(-h)), fmax(top.hi(h), x.hi(h)), h);
        x = AffineInterval { lo0, lo1, hi0, hi1 };
    }
    list.push(x);
}

/// Pushes an inner interval onto an ordered inner list (module
/// documentation); `margin` shrinks a merged interval against rounding.
#[inline]
pub fn push_inner(list: &mut Vec<AffineInterval>, mut x: AffineInterval, h: f64, margin: f64) {
    while let Some(top) = list.last() {
        if top.strictly_below(&x, h) {
            break;
        }
        let overlap_everywhere = top.lo(-h) <= x.hi(-h)
            && x.lo(-h) <= top.hi(-h)
            && top.lo(h) <= x.hi(h)
            && x.lo(h) <= top.hi(h);
        if overlap_everywhere {
            let top = list.pop().expect("non-empty");
            let (lo0, lo1) = if top.lo0 <= x.lo0 {
                (top.lo0, top.lo1)
            } else {
                (x.lo0, x.lo1)
            };
            let (hi0, hi1) = if top.hi0 >= x.hi0 {
                (top.hi0, top.hi1)
            } else {
                (x.hi0, x.hi1)
            };
            let merged = AffineInterval {
                lo0: lo0 + margin,
                lo1,
                hi0: hi0 - margin,
                hi1,
            };
            if !merged.positive(h) {
                // Keep the longer of the two at mid-cell instead.
                x = if top.hi0 - top.lo0 >= x.hi0 - x.lo0 {
                    top
                } else {
                    x
                };
                continue;
            }
            x = merged;
        } else {
            // Overlap at one end only: raise the new interval's lower end above
            // the top's upper end (chord of the convex max, which lies above
            // it); the result is a subset of the new interval, strictly above
            // the top. Dropped if nothing positive remains.
            let (lo0, lo1) = chord(fmax(x.lo(-h), top.hi(-h)), fmax(x.lo(h), top.hi(h)), h);
            let raised = AffineInterval {
                lo0: lo0 + margin,
                lo1,
                hi0: x.hi0,
                hi1: x.hi1,
            };
            if raised.positive(h) && top.strictly_below(&raised, h) {
                x = raised;
                break;
            }
            return;
        }
    }
    list.push(x);
}

/// `Σ (u − l)` over an ordered list, as `(value at 0, slope)`.
#[must_use]
pub fn measure_affine(list: &[AffineInterval]) -> (f64, f64) {
    let mut m0 = 0.0;
    let mut m1 = 0.0;
    for iv in list {
        m0 += iv.hi0 - iv.lo0;
        m1 += iv.hi1 - iv.lo1;
    }
    (m0, m1)
}

/// Maximum over windows `w ⊆ [a, b]` of `∫_w density`, with density
/// `in_density` on the list evaluated at `d` and `out_density` elsewhere
/// (Kadane over the elementary pieces, as
/// [`super::enclosure::max_window_integral`]). With `domain = None` the
/// domain is the span of the list (valid when `out_density ≤ 0`: windows
/// never gain by reaching past the list).
#[must_use]
pub fn max_window_at(
    list: &[AffineInterval],
    d: f64,
    domain: Option<(f64, f64)>,
    in_density: f64,
    out_density: f64,
) -> f64 {
    let (Some(first), Some(last)) = (list.first(), list.last()) else {
        return match domain {
            Some((a, b)) => fmax(out_density * (b - a), 0.0),
            None => 0.0,
        };
    };
    let (start, end) = domain.unwrap_or((first.lo(d), last.hi(d)));
    let mut best = 0.0f64;
    let mut cur = 0.0f64;
    let mut pos = start;
    for iv in list {
        let a = fmax(iv.lo(d), pos);
        let b = fmin(iv.hi(d), end);
        if b <= a {
            continue;
        }
        if a > pos {
            cur = fmax(cur, 0.0) + out_density * (a - pos);
            best = fmax(best, cur);
        }
        cur = fmax(cur, 0.0) + in_density * (b - a);
        best = fmax(best, cur);
        pos = b;
    }
    if end > pos {
        cur = fmax(cur, 0.0) + out_density * (end - pos);
        best = fmax(best, cur);
    }
    best
}

/// `Σ hulls − Σ cores` over the part `[a, b]` of the cell: an upper bound of
/// `|B(θ₁) Δ B(θ₂)|` for θ₁, θ₂ in the part (module documentation).
#[must_use]
pub fn part_spread(outer: &[AffineInterval], inner: &[AffineInterval], a: f64, b: f64) -> f64 {
    let mut hulls = 0.0;
    for iv in outer {
        hulls += fmax(iv.hi(a), iv.hi(b)) - fmin(iv.lo(a), iv.lo(b));
    }
    let mut cores = 0.0;
    for iv in inner {
        cores += fmax(fmin(iv.hi(a), iv.hi(b)) - fmax(iv.lo(a), iv.lo(b)), 0.0);
    }
    fmax(hulls - cores, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_error_bounds_hold() {
        let f = CellFrame::new(0.7, 0.05);
        for v in [
            DVec2::new(1.0, 0.0),
            DVec2::new(-2.0, 3.0),
            DVec2::new(0.1, -0.4),
        ] {
            let (x, t, elo, ehi) = f.project(v);
            for k in 0..=100 {
                let d = -0.05 + 0.1 * f64::from(k) / 100.0;
                let exact = v.dot(DVec2::new((0.7 + d).cos(), (0.7 + d).sin()));
                assert!(exact >= x + t * d - elo - 1e-15 && exact <= x + t * d + ehi + 1e-15);
            }
        }
    }

    #[test]
    fn outer_union_is_ordered_and_covers() {
        let h = 0.1;
        let mut list = Vec::new();
        let ivs = [
            AffineInterval {
                lo0: 0.0,
                lo1: 1.0,
                hi0: 1.0,
                hi1: 1.0,
            },
            AffineInterval {
                lo0: 1.05,
                lo1: -1.0,
                hi0: 2.0,
                hi1: -1.0,
            },
            AffineInterval {
                lo0: 3.0,
                lo1: 0.0,
                hi0: 4.0,
                hi1: 0.0,
            },
        ];
        for iv in ivs {
            push_outer(&mut list, iv, h);
        }
        // The first two cross at Δ = h: merged; the third stays apart.
        assert_eq!(list.len(), 2);
        for d in [-h, 0.0, h] {
            assert!(list[0].lo(d) <= ivs[0].lo(d).min(ivs[1].lo(d)) + 1e-15);
            assert!(list[0].hi(d) >= ivs[0].hi(d).max(ivs[1].hi(d)) - 1e-15);
        }
        let mut inner = Vec::new();
        for iv in ivs {
            push_inner(&mut inner, iv, h, 0.0);
        }
        // Mixed overlap: the shorter is dropped, so the inner stays ordered and inside.
        assert!(inner.windows(2).all(|w| w[0].strictly_below(&w[1], h)));
    }
}
