//! The profile form: a cluster's form factor from its cumulative blocked
//! profile ([`crate::visibility::profile`]; ours, beyond the paper).
//!
//! # The identity
//! For a cluster `C` whose box lies between the supporting lines of S1 and
//! S2 (every beam line meets it on its chord, [`super::query::between_supporting_lines`]),
//! with blocked set `B(θ)` in its centred frame and beam window
//! `W(θ) = [w0(θ), w1(θ)]` (centred: `w = ρ − c·n(θ)`),
//!
//! `F_C = F0 − (1/(2 L1)) ∫_Θ |B(θ) ∩ W(θ)| dθ`, and
//! `|B ∩ W| = C(θ, w1) − C(θ, w0)`, `C(θ, x) = |B(θ) ∩ (−∞, x]|`
//!
//! (DESIGN.md §2.2 with `τ = 1 − 1_B` for opaque occluders; `B ⊂ P`).
//!
//! # Bounds of `C(θ, x)` from the profile (derivation)
//! The profile stores, per fine cell `j` and edge `k = 0..=K`, an enclosure
//! `[lo_k, hi_k]` of `C_k(θ) = C(θ, e_k(θ))`, `e_k = α_k r(θ)`,
//! `α_k = 2k/K − 1`, valid for every θ of the (widened) cell. In bin units
//! `s(θ, x) = (K/2)(1 + x/r(θ))` (so `x = e_s`), with `x ∈ [x_lo, x_hi]` and
//! `r ∈ [r_lo, r_hi]` over a piece of the cell:
//! - `s ≤ s_max = (K/2)(1 + x_hi/r_lo)` if `x_hi ≥ 0`, else `(K/2)(1 + x_hi/r_hi)`.
//!   With `k = ⌊s_max⌋`: `x < e_{k+1}` so `C ≤ hi_{k+1}`; and since the
//!   blocked density is at most 1, `C(x) ≤ C(e_k) + (x − e_k)⁺ ≤
//!   hi_k + (s_max − k)·2 r_hi/K`. Beyond the box (`s_max ≥ K`) `C ≤ hi_K`;
//!   below it (`s_max < 0`) `C = 0`.
//! - `s ≥ s_min = (K/2)(1 + x_lo/r_hi)` if `x_lo ≥ 0`, else `(K/2)(1 + x_lo/r_lo)`.
//!   With `k = ⌊s_min⌋`: `x ≥ e_k` so `C ≥ lo_k`; and
//!   `C(x) ≥ C(e_{k+1}) − (e_{k+1} − x)⁺ ≥ lo_{k+1} − (k + 1 − s_min)·2 r_hi/K`.
//!   `s_min ≥ K` gives `C = |B| ≥ lo_K`; `s_min ≤ 0` gives `C ≥ 0`.
//!
//! `w0`, `w1` are a max of minima and a min of maxima of end-point
//! projections, so their ranges over a piece follow from the exact ranges of
//! each end point's sinusoid ([`AngleRange::sinusoid_range`]), and `r`'s
//! from [`AngleRange::half_width_range`]. Hence on each piece `π`
//! `|B ∩ W| ∈ [max(0, L(w1) − U(w0)), U(w1) − L(w0)]`, and its integral lies
//! in `[|π|·lower, min(|π|·upper, ∫_π |W ∩ P|)]` (the last term exact from
//! the integrator, and `|B ∩ W| ≤ |W ∩ P|`). The estimate is the midpoint of
//! the summed interval and the error its half-width.
//!
//! # What limits it
//! The bin length `2r/K`, the motion of the window's ends over a fine cell
//! (`≈ distance × cell width`) and the profile's own enclosure widths. The
//! bound does not shrink below their sum however small the cluster's true
//! error is; the evaluator takes the smaller of this and the tight form.

use mrvis_storage::{ArcWindow, Circle};

use super::beam::Beam;
use super::bound::ClusterBound;
use super::query::Pieces;
use crate::visibility::enclosure::{down, sinusoid_range_between, up};
use crate::{Aabb, DVec2, MrvisError};

/// One fine cell's profile row: `lo` and `hi` of `C_0 ..= C_K`.
pub(crate) struct ProfileRow<'a> {
    pub lo: &'a [f32],
    pub hi: &'a [f32],
}

/// `(lower of C at s ≥ s_min, upper of C at s ≤ s_max)` in bin units (module docs).
fn cumulative_bounds(row: &ProfileRow<'_>, s_min: f64, s_max: f64, bin_hi: f64) -> (f64, f64) {
    let k_max = row.lo.len() - 1;
    let kf = k_max as f64;
    let lower = if s_min.is_nan() || s_min <= 0.0 {
        0.0
    } else if s_min >= kf {
        f64::from(row.lo[k_max])
    } else {
        // s_min > 0: truncation is the floor.
        let k = s_min as usize;
        let a = f64::from(row.lo[k]);
        let b = f64::from(row.lo[k + 1]) - (k as f64 + 1.0 - s_min) * bin_hi;
        a.max(b)
    };
    let upper = if s_max.is_nan() || s_max >= kf {
        f64::from(row.hi[k_max])
    } else if s_max < 0.0 {
        0.0
    } else {
        // s_max ≥ 0: truncation is the floor.
        let k = s_max as usize;
        let a = f64::from(row.hi[k + 1]);
        let b = f64::from(row.hi[k]) + (s_max - k as f64) * bin_hi;
        a.min(b)
    };
    (lower.max(0.0), upper)
}

/// `(s_min, s_max)` of `x ∈ [x_lo, x_hi]` with `r ∈ [r_lo, r_hi]` (module docs),
/// rounded outward; `r_lo = 0` gives the whole range `[0, K]` where needed.
fn bin_range(x_lo: f64, x_hi: f64, r_lo: f64, r_hi: f64, bins: f64) -> (f64, f64) {
    let half = 0.5 * bins;
    let s_min = if x_lo >= 0.0 {
        half * (1.0 + x_lo / r_hi)
    } else if r_lo > 0.0 {
        half * (1.0 + x_lo / r_lo)
    } else {
        0.0
    };
    let s_max = if x_hi < 0.0 {
        half * (1.0 + x_hi / r_hi)
    } else if r_lo > 0.0 {
        half * (1.0 + x_hi / r_lo)
    } else {
        bins
    };
    (down(s_min), up(s_max))
}

/// The ranges of `w0` and `w1` from the ranges `p` of the four end points'
/// projections (S1's two, then S2's).
fn window_ranges(p: [(f64, f64); 4]) -> ((f64, f64), (f64, f64)) {
    let min_of = |a: (f64, f64), b: (f64, f64)| (a.0.min(b.0), a.1.min(b.1));
    let max_of = |a: (f64, f64), b: (f64, f64)| (a.0.max(b.0), a.1.max(b.1));
    // w0 = max(min proj S1, min proj S2), w1 = min(max proj S1, max proj S2).
    let w0 = max_of(min_of(p[0], p[1]), min_of(p[2], p[3]));
    let w1 = min_of(max_of(p[0], p[1]), max_of(p[2], p[3]));
    (w0, w1)
}

/// The profile form of a cluster with box `bbox` (module docs), over the
/// pieces of `Θ` cut at the profile's fine cells; `row(j)` gives fine cell
/// `j`'s row, `coverage` is passed through. Returns the bound and the
/// number of pieces (for the rounding allowance).
///
/// Per piece the ranges are exact extremes of sinusoids: the piece lies in
/// one fine cell, hence (cells being a power of two ≥ 2) in one quadrant,
/// where `r(θ) = v_r·n(θ)` with `v_r = (±e_x/2, ±e_y/2)`. They are widened
/// by `8 ε` times the largest vector length involved (rounding of the dot
/// products and of `sin`/`cos`). `|B ∩ W| ≤ |W ∩ P| ≤
/// (min(w1, r) − max(w0, −r))⁺` caps the upper end.
///
/// # Errors
/// `row`'s (a damaged profile chunk).
pub(crate) fn profile_form<'a>(
    beam: &Beam,
    theta: ArcWindow,
    bbox: &Aabb,
    fine: &Circle,
    f0: f64,
    coverage: f64,
    mut row: impl FnMut(usize) -> Result<ProfileRow<'a>, MrvisError>,
) -> Result<(ClusterBound, usize), MrvisError> {
    let c = bbox.center();
    let pieces = Pieces::new(theta, fine, c);
    let (s1, s2) = (beam.s1(), beam.s2());
    let ends = [s1.a - c, s1.b - c, s2.a - c, s2.b - c];
    let half = 0.5 * bbox.extent();
    let reach = ends
        .iter()
        .map(|v| v.length())
        .fold(half.length(), f64::max);
    let tol = 8.0 * f64::EPSILON * reach;
    let w = fine.cell_width();
    let cells = fine.cells();
    let (mut lo_sum, mut hi_sum) = (0.0, 0.0);
    let mut prev = pieces.edges[0].sin_cos();
    for i in 0..pieces.len() {
        let (t0, t1) = (pieces.edges[i], pieces.edges[i + 1]);
        let next = t1.sin_cos();
        let (a, b) = ((prev.1, prev.0), (next.1, next.0));
        prev = next;
        let width = t1 - t0;
        if width <= 0.0 {
            continue;
        }
        // The piece's fine cell (Θ may pass beyond π: n(θ + π) = −n(θ) is
        // the same line with ρ mirrored, so the cell is taken modulo N and
        // every projection is negated on odd half-turns).
        let unwrapped = (pieces.middle(i) / w).floor();
        let turns = (unwrapped / cells as f64).floor();
        let j = (unwrapped - turns * cells as f64) as usize % cells;
        let flip = turns.rem_euclid(2.0) != 0.0;
        let range = |v: DVec2| {
            let (l, h) = sinusoid_range_between(v, a, b);
            if flip {
                (-h - tol, -l + tol)
            } else {
                (l - tol, h + tol)
            }
        };
        let (w0, w1) = window_ranges(ends.map(range));
        if w1.1 <= w0.0 {
            continue;
        }
        // r(θ) on the piece's quadrant (of the reduced angle, where r is the same).
        // For cells ≥ 2, π/2 is a cell edge: the quadrant is cell j's half.
        let cos_sign = if 2 * j < cells { 1.0 } else { -1.0 };
        let vr = DVec2::new(cos_sign * half.x, half.y);
        // On odd half-turns `range` gives −v_r·n(θ) = v_r·n(θ − π) = r.
        let (r_lo, r_hi) = range(vr);
        let (r_lo, r_hi) = (down(r_lo - tol).max(0.0), up(r_hi + tol));
        let r = row(j)?;
        let bins = (r.lo.len() - 1) as f64;
        let bin_hi = up(2.0 * r_hi / bins);
        let (s0_min, s0_max) = bin_range(w0.0, w0.1, r_lo, r_hi, bins);
        let (s1_min, s1_max) = bin_range(w1.0, w1.1, r_lo, r_hi, bins);
        let (l0, u0) = cumulative_bounds(&r, s0_min, s0_max, bin_hi);
        let (l1, u1) = cumulative_bounds(&r, s1_min, s1_max, bin_hi);
        let cap = (w1.1.min(r_hi) - w0.0.max(-r_hi)).max(0.0);
        let lower = down((l1 - u0).max(0.0) * width);
        let upper = up((u1 - l0).min(cap) * width).max(lower);
        lo_sum += lower;
        hi_sum += upper;
    }
    let scale = 1.0 / (2.0 * beam.length1());
    Ok((
        ClusterBound {
            estimate: f0 - 0.5 * (lo_sum + hi_sum) * scale,
            error: 0.5 * (hi_sum - lo_sum) * scale,
            coverage,
        },
        pieces.len(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cumulative_bounds_interpolate_inside_a_bin() {
        // C_k = k/4 exactly (density 1/2 over bins of length 1/2).
        let lo: Vec<f32> = (0..=4).map(|k| k as f32 * 0.25).collect();
        let row = ProfileRow { lo: &lo, hi: &lo };
        // At s = 2.5, C ∈ [0.5, 0.75] and the bin-length terms tighten it.
        let (l, u) = cumulative_bounds(&row, 2.5, 2.5, 0.5);
        assert!(
            (l - 0.5).abs() < 1e-12 && (u - 0.75).abs() < 1e-12,
            "{l} {u}"
        );
        let (l, u) = cumulative_bounds(&row, 2.9, 2.9, 0.5);
        assert!(
            (l - 0.7).abs() < 1e-12 && (u - 0.75).abs() < 1e-12,
            "{l} {u}"
        );
        assert_eq!(cumulative_bounds(&row, -1.0, -0.5, 0.5), (0.0, 0.0));
        assert_eq!(cumulative_bounds(&row, 5.0, 6.0, 0.5), (1.0, 1.0));
        assert_eq!(cumulative_bounds(&row, f64::NAN, f64::NAN, 0.5), (0.0, 1.0));
    }

    #[test]
    fn bin_range_is_outward() {
        let (a, b) = bin_range(-0.5, 0.5, 1.0, 1.0, 8.0);
        assert!(a <= 2.0 && b >= 6.0 && a > 1.99 && b < 6.01);
        // A degenerate width covers everything that may be above the box.
        assert_eq!(bin_range(-0.5, 0.5, 0.0, 1.0, 8.0).1, up(8.0));
    }
}
