//! The correlation bound of recombination (Soler & Sillion §5, eq. 3;
//! docs/design.md §2.8).
//!
//! # Derivation
//!
//! Let `τ1`, `τ2` be the transmittances of two sibling clusters along the
//! chord between `S1` and `S2` (1 where the chord misses the cluster). The
//! parent's is `τ = τ1 τ2`, and `1 − τ1τ2 = (1 − τ1) + (1 − τ2) − (1 − τ1)(1 − τ2)`
//! (inclusion–exclusion of the blocked line sets), so
//!
//! ```text
//!   F = F1 + F2 − F0 + ε12,   ε12 = (1/2L1) ∫_Θ ∫_W (1 − τ1)(1 − τ2) dρ dθ ≥ 0,
//! ```
//!
//! for any placement of the children (nothing here needs them inside the
//! hull: chord-restricted transmittances satisfy the identity as they are).
//! Per angle, the integrand is 0 outside `P1 ∩ P2` and at most
//! `min(1 − τ1, 1 − τ2) ≤ 1`, so `∫_W (1 − τ1)(1 − τ2) ≤ min(|W∩P1∩P2|, ∫_{W∩P_i}(1 − τ_i))`,
//! and for each child `i` (full-line `τ_i ≤` chord `τ_i`):
//! - `∫_{W∩P_i}(1 − τ_i) ≤ ∫_{P_i}(1 − τ_i) = (1 − τ̄_i)|P_i|`;
//! - `∫_{W∩P_i}(1 − τ_i) = (1 − τ̄_i)|W∩P_i| − ∫_{W∩P_i}(τ_i − τ̄_i)`, the last
//!   integral bounded as the tight form's first term ([`super::tight::slice_discrepancy_bound`]).
//!
//! Sharper (ours): with `Q = W ∩ P1 ∩ P2`, an interval inside both boxes'
//! projections, `∫_Q (1 − τ_i) = (1 − τ̄_i)|Q| − ∫_Q (τ_i − τ̄_i)`, and the last
//! integral is bounded by the tight form's slice term with `Q` as the
//! sub-window (`D_i`, or `√m R2_i` with `m = min(|Q|, |P_i ∖ Q|)`).
//!
//! *Lower bound (Fréchet, ours).* For `a, b ∈ [0, 1]`, `ab ≥ a + b − 1`, so
//! `∫_Q (1 − τ1)(1 − τ2) ≥ max(0, ∫_Q(1 − τ1) + ∫_Q(1 − τ2) − |Q|)`, with each
//! `∫_Q (1 − τ_i) ≥ (1 − u_i)|Q| − slice_i` for a child whose box beam lines
//! meet only on their chords (there the chord transmittance is the full-line
//! one the store describes). For a child straddling a supporting line the
//! chord can block less than the full line, so its lower end is taken as 0.
//! Dense siblings one behind the other (the paper's Fig. 2) thus get an
//! interval `[ε̲12, ε̂12]` narrower than `[0, ε̂12]`.
//!
//! On a piece `π`, `∫_π min(…) ≤ min(∫_π …)` and `∫_π max(0, …) ≥ max(0, ∫_π …)`,
//! with `1 − τ̄_i ≤ 1 − l_{i,π}` and `≥ 1 − u_{i,π}` (the safe ends of the
//! stored enclosure). Hence `ε̲12 ≤ ε12 ≤ ε̂12`, and the midpoint is within
//! half the width of `ε12`. The upper end is non-decreasing and the lower end
//! non-increasing in `−l`, `u`, `D`, `R2`, so stored values never give a
//! narrower interval than exact enclosures.

use super::tight::{PieceGeometry, PieceValues, slice_discrepancy_bound};

/// An interval `[lower, upper]` of `∫_π ∫_W (1 − τ1)(1 − τ2)` on one piece,
/// before the factor `1/(2 L1)` (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CorrelationPiece {
    /// Lower end (Fréchet).
    pub lower: f64,
    /// Upper end.
    pub upper: f64,
}

/// The child's geometry seen through the window `Q = W ∩ P1 ∩ P2` on a
/// piece: `∫_π |Q|` in place of `∫_π |W ∩ P_i|`.
fn through_overlap(g: &PieceGeometry, both: f64) -> PieceGeometry {
    PieceGeometry {
        beam_in_box: both,
        ..*g
    }
}

/// Bounds of `∫_π ∫_Q (1 − τ_i)` for one child: `((1 − u)|Q| − s, min((1 − l)|Q| + s, (1 − l)|P|))`.
fn blocked_range(g: &PieceGeometry, v: &PieceValues, both: f64) -> (f64, f64) {
    let q = through_overlap(g, both);
    let slice = slice_discrepancy_bound(&q, v);
    let lo = ((1.0 - v.tau_hi) * both - slice).max(0.0);
    let hi = ((1.0 - v.tau_lo) * both + slice)
        .min((1.0 - v.tau_lo) * g.box_len.max(0.0))
        .min(both);
    (lo, hi.max(lo))
}

/// One child as seen by [`correlation_piece`]: its piece geometry, stored
/// values, and whether beam lines meet its box only on their chords (then the
/// chord transmittance equals the full-line one the store describes, and the
/// lower end applies; for a child straddling a supporting line only the upper
/// end does, since chord-restricted blocking can be smaller than full-line
/// blocking).
pub type Child<'a> = (&'a PieceGeometry, &'a PieceValues, bool);

/// The correlation interval on one piece (module docs). `both` is
/// `∫_π |W ∩ P1 ∩ P2|`; the two geometries must be on the same piece.
#[must_use]
pub fn correlation_piece(both: f64, c1: Child<'_>, c2: Child<'_>) -> CorrelationPiece {
    let both = both.max(0.0);
    if both <= 0.0 {
        return CorrelationPiece {
            lower: 0.0,
            upper: 0.0,
        };
    }
    let (l1, h1) = blocked_range(c1.0, c1.1, both);
    let (l2, h2) = blocked_range(c2.0, c2.1, both);
    // Full-line lower ends are lower ends on the chord only for chord-exact children.
    let l1 = if c1.2 { l1 } else { 0.0 };
    let l2 = if c2.2 { l2 } else { 0.0 };
    // docs/design.md §2.8 upper end (with Q as the window); Fréchet lower end (ours).
    let upper = both.min(h1).min(h2);
    let lower = (l1 + l2 - both).max(0.0).min(upper);
    CorrelationPiece { lower, upper }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn g() -> PieceGeometry {
        PieceGeometry {
            theta0: 0.0,
            theta1: 0.1,
            beam_in_box: 0.05,
            box_len: 0.08,
        }
    }

    fn v(t: f64) -> PieceValues {
        PieceValues {
            tau_lo: t,
            tau_hi: t,
            r2_max: 0.0,
            d_max: 0.0,
        }
    }

    #[test]
    fn opaque_children_are_exactly_correlated() {
        let c = correlation_piece(0.02, (&g(), &v(0.0), true), (&g(), &v(0.0), true));
        assert!((c.upper - 0.02).abs() < 1e-15 && (c.lower - 0.02).abs() < 1e-15);
        let e = correlation_piece(0.02, (&g(), &v(0.0), true), (&g(), &v(1.0), true));
        assert_eq!((e.lower, e.upper), (0.0, 0.0));
    }

    #[test]
    fn dense_children_get_a_positive_lower_end() {
        // Uniform slices (R2 = D = 0): ∫_Q(1 − τ_i) = 0.7|Q| exactly.
        let c = correlation_piece(0.02, (&g(), &v(0.3), true), (&g(), &v(0.3), true));
        assert!((c.lower - 0.4 * 0.02).abs() < 1e-15);
        assert!((c.upper - 0.7 * 0.02).abs() < 1e-15);
        // A straddling child gives no lower end.
        let s = correlation_piece(0.02, (&g(), &v(0.3), false), (&g(), &v(0.3), true));
        assert_eq!(s.lower, 0.0);
        assert!((s.upper - 0.7 * 0.02).abs() < 1e-15);
    }
}
