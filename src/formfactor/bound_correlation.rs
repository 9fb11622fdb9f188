//! The correlation bound of recombination (Soler & Sillion §5, eq. 3;
//! DESIGN.md §2.8).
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
//!   integral bounded as the tight form's first term ([`super::bound::slice_discrepancy_bound`]).
//!
//! On a piece `π`, `∫_π min(…) ≤ min(∫_π …)`, with `1 − τ̄_i ≤ 1 − l_{i,π}`
//! (the safe end of the stored enclosure). Hence `0 ≤ ε12 ≤ ε̂12`, and the
//! midpoint `ε̂12/2` is within `ε̂12/2` of `ε12`. The bound is non-decreasing
//! in `−l`, `D`, `R2`, so stored values never give a smaller `ε̂12`.

use super::bound::{PieceGeometry, PieceValues, slice_discrepancy_bound};

/// An upper bound of `∫_π ∫_{W∩P_i} (1 − τ_i)` for one child on one piece.
#[must_use]
pub fn blocked_upper(g: &PieceGeometry, v: &PieceValues) -> f64 {
    let open = 1.0 - v.tau_lo;
    // DESIGN.md §2.8: (1 − τ̄)|P|, or (1 − τ̄)|W∩P| + the §2.6 slice term.
    let whole_box = open * g.box_len.max(0.0);
    let in_beam = open * g.beam_in_box.max(0.0) + slice_discrepancy_bound(g, v);
    whole_box.min(in_beam)
}

/// The correlation bound on one piece, before the factor `1/(2 L1)`:
/// `min(∫_π |W∩P1∩P2|, blocked_upper(child 1), blocked_upper(child 2))`.
/// `both` is `∫_π |W ∩ P1 ∩ P2|`; the two geometries must be on the same piece.
#[must_use]
pub fn correlation_piece(
    both: f64,
    c1: (&PieceGeometry, &PieceValues),
    c2: (&PieceGeometry, &PieceValues),
) -> f64 {
    both.max(0.0)
        .min(blocked_upper(c1.0, c1.1))
        .min(blocked_upper(c2.0, c2.1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn opaque_child_bounds_by_overlap() {
        let g = PieceGeometry {
            theta0: 0.0,
            theta1: 0.1,
            beam_in_box: 0.05,
            box_len: 0.08,
        };
        let opaque = PieceValues {
            tau_lo: 0.0,
            tau_hi: 0.0,
            r2_max: 0.0,
            d_max: 0.0,
        };
        let empty = PieceValues {
            tau_lo: 1.0,
            tau_hi: 1.0,
            r2_max: 0.0,
            d_max: 0.0,
        };
        assert!((correlation_piece(0.02, (&g, &opaque), (&g, &opaque)) - 0.02).abs() < 1e-15);
        assert_eq!(correlation_piece(0.02, (&g, &opaque), (&g, &empty)), 0.0);
    }
}
