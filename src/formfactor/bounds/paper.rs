//! The paper's bound (Soler & Sillion §8.1; docs/design.md §2.5), with constants
//! derived for our measure `dρ dθ` (no Jacobian) and generalised to partial
//! coverage.
//!
//! # Derivation
//!
//! Setting as in [`super::tight`]: one cluster met by beam lines only on their chords, `A(θ) =
//! W(θ) ∩ P(θ)`. Work in the frame centred at the box centre `c`
//! (docs/design.md §6): `s = ρ − c·n(θ)`, `τ_θ(s) = τ(θ, c·n(θ) + s)`, so the
//! box projection is `[−r(θ), r(θ)]` with `r(θ) = (e_x|cos θ| + e_y|sin θ|)/2`,
//! and `A_loc(θ) = A(θ) − c·n(θ) ⊆ [−r(θ), r(θ)]`. Let `θ*` be the middle of
//! `Θ`, `δ = |Θ|/2 = max_Θ |θ − θ*|`, and `τ̂` the midpoint of the stored
//! enclosure `[l*, u*]` of `τ̄(θ*)`. The estimate is the paper's, with the
//! coverage of docs/design.md §2.4: `F̃ = F0 − (1 − τ̂) B`, `B = (1/2L1)∫_Θ |A|`
//! (when `W ⊆ P` on `Θ`, `B = F0` and `F̃ = τ̂ F0`, the paper's formula).
//!
//! For each `θ`, split `A_loc` at `P*_loc = [−r*, r*]` (`r* = r(θ*)`):
//!
//! ```text
//!  ∫_{A_loc}(τ_θ − τ̂) = ∫_{A_loc}(τ_θ − τ_θ*)                 (a)
//!                     + ∫_{A_loc ∩ P*}(τ_θ* − τ̄(θ*))          (b)
//!                     + |A_loc ∩ P*| (τ̄(θ*) − τ̂)              (c)
//!                     + ∫_{A_loc ∖ P*}(1 − τ̂)                  (d)
//! ```
//!
//! (on `A_loc ∖ P*` the line at `θ*` misses the box, so `τ_θ* = 1`).
//! - (a) `≤ √|A| · ‖τ_θ − τ_θ*‖_{L2(ℝ)} ≤ √|A| · R1(θ*; δ)` (Cauchy–Schwarz; R1
//!   in the centred frame, the smallest ladder level `δ_j ≥ δ`, docs/design.md §2.3);
//! - (b) `≤ √|A| · R2(θ*)` (Cauchy–Schwarz on `P*`);
//! - (c) `≤ |A| (u* − l*)/2`;
//! - (d) `≤ (1 − l*) · x(θ)`, `x(θ) = |A_loc ∖ P*| ≤ min(|A|, 2 max(0, r(θ) − r*))`.
//!
//! Integrating over `Θ` and using `∫_Θ √|A| ≤ √(|Θ| ∫_Θ |A|)` (Cauchy–Schwarz
//! in `θ`; never larger than the paper's `|Θ| √(max |W|)`):
//!
//! ```text
//!  |F − F̃| ≤ (1/2L1) [ (R1 + R2) √(|Θ| · 2L1·B) + 2L1·B (u* − l*)/2 + (1 − l*) ∫_Θ x ].
//! ```
//!
//! When the cluster covers the beam (`W ⊆ P`), this is the paper's bound with
//! our constants `√(|Θ| 2L1 F0)/(2L1)` in place of `2 Δθ J12 √Δρ /(L1 r_min) T`
//! plus the stored-value term (c) and the term (d), which is 0 unless the box
//! projection grows away from `θ*`. When coverage fails the same derivation
//! holds unchanged (nothing above assumed `W ⊆ P`): the form stays valid, and
//! only the estimate `F0 − (1 − τ̂)B` replaces `τ̂ F0`.
//!
//! *R1 beyond the ladder.* If `δ` exceeds the largest stored `δ_j`, use
//! `‖τ_θ − τ_θ*‖² ≤ ∫|τ_θ − τ_θ*| ≤ ∫(1 − τ_θ) + ∫(1 − τ_θ*) =
//! (1 − τ̄(θ))|P(θ)| + (1 − τ̄*)|P*|` (values in `[0, 1]`), bounded with the
//! stored minimum of `τ̄` over `Θ` and the box diagonal.
//!
//! Every term is non-decreasing in `u*`, `−l*`, `R1`, `R2` and in the window
//! minimum of `τ̄`'s lower envelope taken negatively, so stored values never
//! give a smaller bound than exact enclosures.

use super::tight::ClusterBound;

/// What the paper form needs, all conservative.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperInputs {
    /// `|Θ|`, the angular width of the beam's direction set.
    pub theta_width: f64,
    /// `∫_Θ |W ∩ P| dθ` (= `2 L1 · B`).
    pub beam_in_box: f64,
    /// An upper bound of `∫_Θ x(θ) dθ` (see [`excess_on_piece`]).
    pub excess: f64,
    /// Lower envelope of `τ̄` at `θ*`, clamped to `[0, 1]`.
    pub tau_lo: f64,
    /// Upper envelope of `τ̄` at `θ*`, clamped to `[0, 1]`.
    pub tau_hi: f64,
    /// Upper envelope of `R2(θ*)`.
    pub r2: f64,
    /// Upper envelope of `R1(θ*; δ_j)` for the smallest ladder `δ_j ≥ δ`, or
    /// the fallback of the module docs when the ladder is too short.
    pub r1: f64,
}

/// The paper form (module docs). Returns the estimate `F0 − (1 − τ̂)B` and its bound.
#[must_use]
pub fn paper_form(unoccluded: f64, length1: f64, p: &PaperInputs) -> ClusterBound {
    let scale = 1.0 / (2.0 * length1);
    let a = p.beam_in_box.max(0.0);
    let tau_hat = 0.5 * (p.tau_lo + p.tau_hi);
    // docs/design.md §2.5 with our constants: (R1 + R2) √(|Θ| ∫|A|) + ∫|A| (u−l)/2 + (1 − l) ∫x.
    let error = (p.r1.max(0.0) + p.r2.max(0.0)) * (p.theta_width.max(0.0) * a).sqrt()
        + a * 0.5 * (p.tau_hi - p.tau_lo)
        + (1.0 - p.tau_lo) * p.excess.max(0.0);
    ClusterBound {
        estimate: unoccluded - scale * (1.0 - tau_hat) * a,
        error: scale * error,
        coverage: scale * a,
    }
}

/// The smallest ladder level `j` with `deltas[j] ≥ delta`, or `None` if the
/// ladder is too short (docs/design.md §6: "a query uses the smallest δ_j ≥ needed δ").
#[must_use]
pub fn r1_level(deltas: &[f64], delta: f64) -> Option<usize> {
    deltas.iter().position(|&d| d >= delta)
}

/// The R1 fallback of the module docs: `√((1 − l_Θ)·diag + (1 − l*)·|P*|)`,
/// with `l_Θ` a lower bound of `τ̄` over `Θ` and `diag ≥ max |P|`.
#[must_use]
pub fn r1_fallback(tau_lo_over_beam: f64, diagonal: f64, tau_lo_star: f64, proj_star: f64) -> f64 {
    let l = tau_lo_over_beam.clamp(0.0, 1.0);
    let ls = tau_lo_star.clamp(0.0, 1.0);
    ((1.0 - l) * diagonal.max(0.0) + (1.0 - ls) * proj_star.max(0.0)).sqrt()
}

/// Half-width `r(θ) = (e_x |cos θ| + e_y |sin θ|)/2` of a box projection.
#[must_use]
pub fn half_width(ex: f64, ey: f64, theta: f64) -> f64 {
    0.5 * (ex * theta.cos().abs() + ey * theta.sin().abs())
}

/// `max_{θ ∈ [a, b]} r(θ)`, exact: on each quadrant `r` is a positive
/// sinusoid of amplitude `|e|/2` whose peak `kπ ± atan2(e_y, e_x)` lies in the
/// quadrant, so the maximum is the amplitude if a peak lies in `[a, b]`, and
/// otherwise at an end (between peaks `r` only has quadrant-edge minima).
#[must_use]
pub fn half_width_max(ex: f64, ey: f64, a: f64, b: f64) -> f64 {
    use std::f64::consts::PI;
    let ends = half_width(ex, ey, a).max(half_width(ex, ey, b));
    let phi = ey.atan2(ex);
    let k0 = ((a - phi) / PI).floor() as i64 - 1;
    for k in k0..=k0 + 4 {
        let kp = k as f64 * PI;
        for peak in [kp + phi, kp - phi] {
            if peak >= a && peak <= b {
                return 0.5 * ex.hypot(ey);
            }
        }
    }
    ends
}

/// An upper bound of `∫_π x(θ) dθ` on one piece (module docs, term (d)):
/// `min(∫_π |A|, 2|π| max(0, max_π r − r*))`.
#[must_use]
pub fn excess_on_piece(
    ex: f64,
    ey: f64,
    theta0: f64,
    theta1: f64,
    beam_in_box: f64,
    r_star: f64,
) -> f64 {
    let grow = (half_width_max(ex, ey, theta0, theta1) - r_star).max(0.0);
    beam_in_box
        .max(0.0)
        .min(2.0 * (theta1 - theta0).max(0.0) * grow)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ladder_level() {
        let d = [0.1, 0.2, 0.4];
        assert_eq!(r1_level(&d, 0.05), Some(0));
        assert_eq!(r1_level(&d, 0.2), Some(1));
        assert_eq!(r1_level(&d, 0.3), Some(2));
        assert_eq!(r1_level(&d, 0.5), None);
    }

    #[test]
    fn half_width_max_matches_sampling() {
        for &(ex, ey) in &[(1.0, 0.3), (0.2, 2.0), (1.0, 1.0), (0.0, 1.0)] {
            for &(a, b) in &[
                (0.0, 0.1),
                (0.2, 1.4),
                (1.5, 1.7),
                (-0.5, 0.3),
                (2.9, 3.4),
                (0.0, 3.1),
            ] {
                let mut m: f64 = 0.0;
                let n = 20_000;
                for i in 0..=n {
                    let t = a + (b - a) * i as f64 / n as f64;
                    m = m.max(half_width(ex, ey, t));
                }
                let c = half_width_max(ex, ey, a, b);
                assert!(
                    c >= m - 1e-12 && c <= m + 1e-6,
                    "{ex},{ey} [{a},{b}]: {c} vs {m}"
                );
            }
        }
    }

    #[test]
    fn covering_cluster_reduces_to_tau_f0() {
        let p = PaperInputs {
            theta_width: 0.5,
            beam_in_box: 2.0 * 0.3,
            excess: 0.0,
            tau_lo: 0.4,
            tau_hi: 0.4,
            r2: 0.0,
            r1: 0.0,
        };
        let b = paper_form(0.3, 1.0, &p);
        assert!((b.estimate - 0.4 * 0.3).abs() < 1e-15);
        assert_eq!(b.error, 0.0);
    }
}
