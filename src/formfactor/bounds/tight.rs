//! Bounds on the error of replacing a cluster by its directional
//! transmittance, from stored (conservative) values: the shared piece types
//! and our tight form (docs/design.md §2.4, §2.6, §2.7).
//!
//! # Setting
//!
//! One cluster `C` is the only occluder between `S1` and `S2`, and every beam
//! line meets its box only on the chord between the two surfaces: true for a
//! box inside `conv(S1 ∪ S2)` (docs/design.md §2.2) and, more generally, for a box
//! strictly between the supporting lines of `S1` and `S2`
//! ([`super::pieces::between_supporting_lines`]). Write
//! `τ = τ_C(θ, ρ)` (1 outside `P(θ) = proj_θ box(C)`), `W = W(θ)` the beam
//! window and `A(θ) = |W ∩ P|`. Then (docs/design.md §2.2)
//!
//! ```text
//!   F_C = F0 − (1/2L1) ∫_Θ ∫_{W∩P} (1 − τ) dρ dθ.
//! ```
//!
//! # The estimate (ours: piecewise, docs/design.md §2.4 refined)
//!
//! Cut `Θ` into pieces `π` at cell edges (and wherever the integrator needs).
//! On each piece the store gives an enclosure `τ̄(θ) ∈ [l_π, u_π]`; let
//! `τ̂_π = (l_π + u_π)/2`. The estimate is
//!
//! ```text
//!   F̂_C = F0 − (1/2L1) Σ_π (1 − τ̂_π) ∫_π A(θ) dθ.
//! ```
//!
//! With a single piece and `τ̂ = τ̄(θ*)` this is docs/design.md §2.4's
//! `F0 − (1 − τ̄(θ*)) B_C`; using one value per cell instead of one per beam
//! removes the `B·V` term of §2.6 (the angular variation of the mean is
//! resolved at cell width).
//!
//! # The tight bound (docs/design.md §2.6, with the stored-value terms of §2.7)
//!
//! ```text
//!   F_C − F̂_C = (1/2L1) Σ_π ∫_π [ ∫_{W∩P} (τ − τ̄(θ)) dρ + A(θ) (τ̄(θ) − τ̂_π) ] dθ.
//! ```
//!
//! *Second term.* `|τ̄(θ) − τ̂_π| ≤ (u_π − l_π)/2`, so it is at most
//! `(u_π − l_π)/2 · ∫_π A`.
//!
//! *First term, per angle.* `g = τ − τ̄(θ)` has `∫_P g = 0` (definition of
//! `τ̄`), hence `∫_{W∩P} g = −∫_{P∖W} g`, and with `m = min(|W∩P|, |P∖W|)`:
//! - `|∫_{W∩P} g| ≤ D(θ)`, since `W∩P` is a sub-interval of `P` and `D` bounds
//!   `G(b) − G(a)` for every sub-interval (docs/design.md §2.3);
//! - `≤ √m · R2(θ)`, Cauchy–Schwarz on the smaller of the two sides;
//! - `≤ m · max(τ̄, 1 − τ̄)`, because `τ ∈ [0, 1]` gives `|g| ≤ max(τ̄, 1 − τ̄)`.
//!   (This one matters when `m` is tiny: `√m` would inflate rounding noise.)
//!
//! *First term, per piece.* With the window maxima `D_π`, `R2_π` of the store,
//! `∫_π min(D, √m R2, m·k) ≤ min(D_π |π|, R2_π √(|π| ∫_π m), k_π ∫_π m)` by
//! `∫ min ≤ min ∫` and Cauchy–Schwarz in `θ` (`∫_π √m ≤ √(|π| ∫_π m)`), where
//! `k_π = max(u_π, 1 − l_π)` and `∫_π m ≤ min(∫_π A, ∫_π |P| − ∫_π A)`.
//!
//! *Whole piece, trivially.* `|τ − τ̂_π| ≤ max(τ̂_π, 1 − τ̂_π) ≤ k_π`, so the
//! piece's error is also at most `k_π ∫_π A`.
//!
//! The piece error is the smaller of (first + second) and the trivial term.
//! Every term is non-decreasing in `u_π`, `−l_π`, `D_π`, `R2_π`, so a wider
//! stored envelope never gives a smaller bound (docs/design.md §2.7): the bound
//! from stored values is ≥ the bound from exact enclosures.

use mrvis_storage::{ArcWindow, Circle, DirectionalFunction};

/// Geometry of one cluster on one angular piece `π = [theta0, theta1]` of the
/// beam's direction set; the integrals are over the piece, not yet divided by
/// `2 L1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PieceGeometry {
    /// First angle of the piece.
    pub theta0: f64,
    /// Last angle of the piece (≥ `theta0`).
    pub theta1: f64,
    /// `∫_π |W(θ) ∩ P(θ)| dθ` (exact, from the integrator).
    pub beam_in_box: f64,
    /// `∫_π |P(θ)| dθ` (exact, closed form for a box).
    pub box_len: f64,
}

impl PieceGeometry {
    /// `|π|`, the angular width of the piece.
    #[must_use]
    pub fn width(&self) -> f64 {
        (self.theta1 - self.theta0).max(0.0)
    }

    /// An upper bound of `∫_π m`, `m = min(|W∩P|, |P∖W|)` (docs/design.md §2.6).
    #[must_use]
    pub fn smaller_side(&self) -> f64 {
        let a = self.beam_in_box.max(0.0);
        a.min((self.box_len - a).max(0.0))
    }

    /// The piece's middle angle.
    #[must_use]
    pub fn middle(&self) -> f64 {
        0.5 * (self.theta0 + self.theta1)
    }
}

/// Conservative stored values of one cluster over one piece: an enclosure
/// `[tau_lo, tau_hi]` of `τ̄` and upper envelopes of `R2` and `D`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PieceValues {
    /// Lower end of the enclosure of `τ̄` on the piece, clamped to `[0, 1]`.
    pub tau_lo: f64,
    /// Upper end of the enclosure of `τ̄` on the piece, clamped to `[0, 1]`.
    pub tau_hi: f64,
    /// Upper bound of `R2` on the piece (≥ 0).
    pub r2_max: f64,
    /// Upper bound of `D` on the piece (≥ 0).
    pub d_max: f64,
}

/// Clamps an enclosure of a transmittance mean into `[0, 1]` (valid: `τ̄ ∈ [0, 1]`).
fn clamp_unit(lo: f64, hi: f64) -> (f64, f64) {
    let lo = if lo.is_nan() { 0.0 } else { lo.clamp(0.0, 1.0) };
    let hi = if hi.is_nan() { 1.0 } else { hi.clamp(0.0, 1.0) };
    if lo <= hi { (lo, hi) } else { (hi, lo) }
}

/// A non-negative upper envelope value; NaN (never returned by a lawful
/// backend) is mapped to `+∞`, the safe direction.
fn upper_nonneg(v: f64) -> f64 {
    if v.is_nan() {
        f64::INFINITY
    } else {
        v.max(0.0)
    }
}

impl PieceValues {
    /// Values for a piece that lies inside one cell, read at the piece's
    /// middle angle: law 1/2 of the storage contract give envelopes of the
    /// cell's enclosure, which holds on the whole (widened) cell.
    #[must_use]
    pub fn at<F: DirectionalFunction<Domain = Circle> + ?Sized>(
        tau: &F,
        r2: &F,
        d: &F,
        theta: f64,
    ) -> Self {
        Self::from_stored(
            (tau.lower(theta), tau.upper(theta)),
            r2.upper(theta),
            d.upper(theta),
        )
    }

    /// Values over a window that may span several cells (laws 3/4).
    #[must_use]
    pub fn over<F: DirectionalFunction<Domain = Circle> + ?Sized>(
        tau: &F,
        r2: &F,
        d: &F,
        window: ArcWindow,
    ) -> Self {
        Self::from_stored(
            (tau.min_over(window), tau.max_over(window)),
            r2.max_over(window),
            d.max_over(window),
        )
    }

    /// The values from stored envelopes: τ̄'s enclosure clamped to `[0, 1]`,
    /// the upper envelopes of R2 and D floored at 0.
    fn from_stored((lo, hi): (f64, f64), r2_upper: f64, d_upper: f64) -> Self {
        let (tau_lo, tau_hi) = clamp_unit(lo, hi);
        Self {
            tau_lo,
            tau_hi,
            r2_max: upper_nonneg(r2_upper),
            d_max: upper_nonneg(d_upper),
        }
    }

    /// The piece's estimate `τ̂_π`, the midpoint of the enclosure (docs/design.md §2.7).
    #[must_use]
    pub fn tau_hat(&self) -> f64 {
        0.5 * (self.tau_lo + self.tau_hi)
    }

    /// `k_π = max(u_π, 1 − l_π)`, a bound of `|τ − τ̄|` and of `|τ − τ̂|`.
    #[must_use]
    pub fn deviation_cap(&self) -> f64 {
        self.tau_hi.max(1.0 - self.tau_lo)
    }
}

/// One piece's contribution: the blocked share of the estimate and its error
/// bound, both before the factor `1/(2 L1)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PieceBound {
    /// `(1 − τ̂_π) ∫_π A`, subtracted from `F0` (times `1/2L1`).
    pub blocked: f64,
    /// The bound of `|∫_π ∫_{W∩P} (τ − τ̂_π)|` (the module's derivation).
    pub error: f64,
}

/// The slice-discrepancy part of the tight form on one piece:
/// `min(D_π |π|, R2_π √(|π| ∫m), k_π ∫m)` — a bound of
/// `|∫_π ∫_{W∩P} (τ − τ̄(θ)) dρ dθ|` (module docs, "first term").
#[must_use]
pub fn slice_discrepancy_bound(g: &PieceGeometry, v: &PieceValues) -> f64 {
    let width = g.width();
    let m = g.smaller_side();
    if m <= 0.0 {
        // P ⊆ W or W ∩ P = ∅ on the whole piece: ∫_{W∩P} g is ∫_P g = 0 or 0.
        return 0.0;
    }
    let by_d = v.d_max * width;
    let by_r2 = v.r2_max * (width * m).sqrt();
    let by_cap = v.deviation_cap() * m;
    by_d.min(by_r2).min(by_cap)
}

/// The tight form on one piece (docs/design.md §2.6 with §2.7's stored terms).
#[must_use]
pub fn tight_piece(g: &PieceGeometry, v: &PieceValues) -> PieceBound {
    let a = g.beam_in_box.max(0.0);
    let tau_hat = v.tau_hat();
    // docs/design.md §2.6 first term + §2.7 midpoint term, capped by the trivial bound.
    let split = slice_discrepancy_bound(g, v) + a * 0.5 * (v.tau_hi - v.tau_lo);
    let trivial = a * v.deviation_cap();
    PieceBound {
        blocked: (1.0 - tau_hat) * a,
        error: split.min(trivial),
    }
}

/// A cluster's estimate and bound, already divided by `2 L1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClusterBound {
    /// `F̂_C`, the form factor with the cluster replaced by its stored `τ̄`.
    pub estimate: f64,
    /// A proven bound of `|F_C − F̂_C|` (up to floating-point rounding).
    pub error: f64,
    /// `B_C = (1/2L1) ∫_Θ |W ∩ P|` (docs/design.md §2.4).
    pub coverage: f64,
}

/// Sums the tight form over the pieces of `Θ` (docs/design.md §2.6): the pieces
/// must partition `Θ` (each angle in exactly one piece, up to a null set).
#[must_use]
pub fn tight_form(
    unoccluded: f64,
    length1: f64,
    pieces: &[(PieceGeometry, PieceValues)],
) -> ClusterBound {
    let scale = 1.0 / (2.0 * length1);
    let (mut blocked, mut error, mut cover) = (0.0, 0.0, 0.0);
    for (g, v) in pieces {
        let p = tight_piece(g, v);
        blocked += p.blocked;
        error += p.error;
        cover += g.beam_in_box.max(0.0);
    }
    ClusterBound {
        estimate: unoccluded - scale * blocked,
        error: scale * error,
        coverage: scale * cover,
    }
}

/// The antiderivative of `|cos x|`: `2k + 1 + (−1)^k sin x` on
/// `[kπ − π/2, kπ + π/2]`, continuous and increasing.
#[must_use]
fn abs_cos_antiderivative(x: f64) -> f64 {
    use std::f64::consts::{FRAC_PI_2, PI};
    let k = ((x + FRAC_PI_2) / PI).floor();
    let sign = if (k as i64).rem_euclid(2) == 0 {
        1.0
    } else {
        -1.0
    };
    2.0 * k + 1.0 + sign * x.sin()
}

/// `∫_a^b |P(θ)| dθ` for the box of side lengths `(ex, ey)`:
/// `|P(θ)| = ex |cos θ| + ey |sin θ|` (the projection of an axis-aligned box,
/// docs/design.md §2.1), integrated in closed form. `a ≤ b`, any reals.
#[must_use]
pub fn box_projection_integral(ex: f64, ey: f64, a: f64, b: f64) -> f64 {
    use std::f64::consts::FRAC_PI_2;
    if b <= a {
        return 0.0;
    }
    let cos_part = abs_cos_antiderivative(b) - abs_cos_antiderivative(a);
    // |sin θ| = |cos(θ − π/2)|.
    let sin_part = abs_cos_antiderivative(b - FRAC_PI_2) - abs_cos_antiderivative(a - FRAC_PI_2);
    (ex * cos_part.max(0.0) + ey * sin_part.max(0.0)).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geom(w: f64, a: f64, p: f64) -> PieceGeometry {
        PieceGeometry {
            theta0: 0.0,
            theta1: w,
            beam_in_box: a,
            box_len: p,
        }
    }

    fn vals(lo: f64, hi: f64, r2: f64, d: f64) -> PieceValues {
        PieceValues {
            tau_lo: lo,
            tau_hi: hi,
            r2_max: r2,
            d_max: d,
        }
    }

    #[test]
    fn full_cover_has_only_midpoint_error() {
        // P ⊆ W on the whole piece: A = ∫|P|, so m = 0.
        let b = tight_piece(&geom(0.1, 0.2, 0.2), &vals(0.4, 0.5, 1.0, 1.0));
        assert!((b.error - 0.2 * 0.05).abs() < 1e-15);
        assert!((b.blocked - 0.2 * 0.55).abs() < 1e-15);
    }

    #[test]
    fn trivial_cap_applies() {
        // Huge R2 and D: the trivial bound k·A wins.
        let b = tight_piece(&geom(0.1, 0.1, 1.0), &vals(0.2, 0.3, 1e9, 1e9));
        assert!((b.error - 0.1 * 0.8).abs() < 1e-15);
    }

    #[test]
    fn monotone_in_stored_values() {
        let g = geom(0.05, 0.03, 0.2);
        let exact = tight_piece(&g, &vals(0.3, 0.32, 0.1, 0.02));
        let wider = tight_piece(&g, &vals(0.28, 0.35, 0.12, 0.03));
        assert!(wider.error >= exact.error);
    }

    #[test]
    fn box_integral_matches_quadrature() {
        let (ex, ey) = (1.3, 0.4);
        for &(a, b) in &[
            (0.0, 3.0),
            (-0.7, 0.9),
            (1.0, 1.2),
            (2.0, 5.5),
            (-4.0, -1.0),
        ] {
            let n = 200_000;
            let h = (b - a) / n as f64;
            let mut s = 0.0;
            for i in 0..n {
                let t: f64 = a + (i as f64 + 0.5) * h;
                s += ex * t.cos().abs() + ey * t.sin().abs();
            }
            s *= h;
            let c = box_projection_integral(ex, ey, a, b);
            assert!((c - s).abs() < 1e-8, "[{a},{b}]: {c} vs {s}");
        }
    }

    #[test]
    fn slice_bound_zero_when_window_misses_box() {
        let g = geom(0.1, 0.0, 0.3);
        assert_eq!(slice_discrepancy_bound(&g, &vals(0.0, 1.0, 1.0, 1.0)), 0.0);
    }
}
