//! The bound of HFormFactor: the product of approximate transmittances over a
//! cut of the hierarchy (Soler & Sillion §5–6; docs/design.md §2.9, made rigorous).
//!
//! # Derivation
//!
//! Let `K` be a cut under cluster `C` (every occluder of `C` lies in exactly
//! one `k ∈ K`); then `τ_C = Π_k τ_k` along every chord. Replace each
//! non-leaf `τ_k` by `τ̂_k(θ, ρ) = τ̂_{k,π}` on `P_k(θ)` (the midpoint of the
//! stored enclosure on piece `π`) and 1 outside; leaves keep their exact
//! `τ_k`. For numbers in `[0, 1]`, `|Π a_k − Π b_k| ≤ Σ |a_k − b_k|`
//! (telescoping), so
//!
//! ```text
//!   |F_C − F_H| ≤ (1/2L1) Σ_{k ∈ K} ∫_Θ ∫_{W∩P_k} |τ_k − τ̂_k| dρ dθ,
//! ```
//!
//! where `F_H = (1/2L1) ∫∫_W Π τ̂_k` is integrated exactly. Per angle and
//! non-leaf `k`, `∫_{W∩P}|τ − τ̂| ≤ ∫_{W∩P}|τ − τ̄| + |W∩P| |τ̄ − τ̂|` and
//! - `∫_{W∩P}|τ − τ̄| ≤ ∫_P |τ − τ̄| ≤ 2|P| τ̄(1 − τ̄)` — for `X ∈ [0, 1]` with
//!   mean `μ`, `E|X − μ| = 2E(X − μ)⁺ ≤ 2μ(1 − μ)` because
//!   `(X − μ)⁺ ≤ (1 − μ)X` (for opaque occluders it is `2 R2²/…`, equality);
//! - `∫_{W∩P}|τ − τ̄| ≤ √|W∩P| · R2` (Cauchy–Schwarz);
//! - `|τ̄ − τ̂| ≤ (u − l)/2`;
//! - and trivially `|τ − τ̂| ≤ max(u, 1 − l)`.
//!
//! On a piece, with `t(1−t)` maximised over `[l, u]` and Cauchy–Schwarz in `θ`
//! as in the tight form, the per-node error is [`product_piece`]. Leaves
//! contribute 0, so refining the cut down to the leaves drives the bound to 0
//! (up to rounding): the refinement loop always terminates within budget.

use super::tight::{PieceGeometry, PieceValues};

/// `max_{t ∈ [lo, hi]} t (1 − t)`.
#[must_use]
pub fn max_variance_factor(lo: f64, hi: f64) -> f64 {
    if lo <= 0.5 && 0.5 <= hi {
        0.25
    } else {
        (lo * (1.0 - lo)).max(hi * (1.0 - hi)).max(0.0)
    }
}

/// The bound of `∫_π ∫_{W∩P_k} |τ_k − τ̂_{k,π}|` for one approximated node on
/// one piece (module docs), before the factor `1/(2 L1)`.
#[must_use]
pub fn product_piece(g: &PieceGeometry, v: &PieceValues) -> f64 {
    let a = g.beam_in_box.max(0.0);
    if a <= 0.0 {
        return 0.0;
    }
    let spread = 2.0 * max_variance_factor(v.tau_lo, v.tau_hi) * g.box_len.max(0.0);
    let cauchy = v.r2_max * (g.width() * a).sqrt();
    let split = spread.min(cauchy) + a * 0.5 * (v.tau_hi - v.tau_lo);
    split.min(a * v.deviation_cap())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn variance_factor() {
        assert_eq!(max_variance_factor(0.2, 0.7), 0.25);
        assert!((max_variance_factor(0.0, 0.1) - 0.09).abs() < 1e-15);
        assert!((max_variance_factor(0.8, 1.0) - 0.16).abs() < 1e-15);
    }

    #[test]
    fn opaque_and_empty_nodes_cost_only_slack() {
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
        assert_eq!(product_piece(&g, &opaque), 0.0);
    }
}
