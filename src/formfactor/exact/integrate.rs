//! Exact integration of piecewise-sinusoidal interval lengths over an arc of
//! line directions (docs/design.md §2.2: "between the angles where two projected
//! endpoints swap order, the integrand has the form a cos θ + b sin θ").
//!
//! # Representation of angles
//!
//! A direction θ is the normal angle of the lines `L(θ, ρ) = {x : x·n(θ) = ρ}`
//! (docs/design.md §2.1). Lines θ and θ + π are the same line with ρ → −ρ, so every
//! *length* of a projected set is π-periodic in θ. This module therefore
//! integrates over a plain real interval `[start, end]` (an
//! [`ArcWindow`]) that may pass beyond π: `n(θ)` is used as it is, with no
//! wrapping, and the projections `p·n(θ)` are continuous on the whole arc. A
//! window that "wraps around 0/π", such as `[0.9π, 1.2π]`, is integrated
//! directly as that interval; do not split it. Break angles given modulo π
//! (as by [`crossing_angle`]) are placed at every representative `c + kπ`
//! inside the arc.
//!
//! # The integrand
//!
//! Given points `p_k`, on every piece between consecutive breaks (all pairwise
//! crossings `p_i·n(θ) = p_j·n(θ)`, plus the caller's extra breaks) the order
//! of the projections is constant. A caller closure inspects the piece (at its
//! midpoint) and chooses weights `w_k`, so that the integrand on the piece is
//! `Σ_k w_k p_k·n(θ)`; that is integrated in closed form with
//! `∫_α^β p·n(θ) dθ = p.x (sin β − sin α) − p.y (cos β − cos α)`.

use mrvis_storage::ArcWindow;
use std::f64::consts::PI;

use super::sum::CompensatedSum;
use crate::{DVec2, MrvisError};

/// Longest arc accepted by [`integrate_pieces`] (two full turns of lines).
pub const MAX_ARC: f64 = 4.0 * PI;

/// Largest number of points accepted by [`integrate_pieces`]: it creates all
/// `m(m−1)/2` pairwise breaks, so it is meant for small point sets.
pub const MAX_POINTS: usize = 1024;

/// `∫_α^β n(θ) dθ = (sin β − sin α, cos α − cos β)`, evaluated without
/// cancellation as `2 sin(h) (cos c, sin c)` with `h = (β − α)/2`,
/// `c = (α + β)/2` (docs/design.md §2.2, closed form of a sinusoid).
#[must_use]
#[inline]
pub fn integral_of_normal(alpha: f64, beta: f64) -> DVec2 {
    let h = 0.5 * (beta - alpha);
    let c = 0.5 * (alpha + beta);
    let s = 2.0 * h.sin();
    let (sc, cc) = c.sin_cos();
    DVec2::new(s * cc, s * sc)
}

/// `∫_α^β p·n(θ) dθ = p.x (sin β − sin α) − p.y (cos β − cos α)` (docs/design.md §2.2).
#[must_use]
#[inline]
pub fn integrate_projection(p: DVec2, alpha: f64, beta: f64) -> f64 {
    p.dot(integral_of_normal(alpha, beta))
}

/// The direction `θ ∈ [0, π)` at which the projections of `p` and `q` are
/// equal, `(p − q)·n(θ) = 0`, i.e. the normal of the line through `p` and `q`.
/// `None` when `p == q` (the projections are then equal for every θ).
#[must_use]
pub fn crossing_angle(p: DVec2, q: DVec2) -> Option<f64> {
    let d = p - q;
    if d == DVec2::ZERO {
        return None;
    }
    // n(θ) ⊥ d  ⇔  θ = atan2(d) + π/2 (mod π).
    Some(wrap_half_turn(d.y.atan2(d.x) + 0.5 * PI))
}

/// `theta` reduced into `[0, π)`.
#[must_use]
pub fn wrap_half_turn(theta: f64) -> f64 {
    let r = theta.rem_euclid(PI);
    if r >= PI { 0.0 } else { r }
}

/// Every representative `c + kπ` of the direction `c` (taken modulo π) that
/// lies strictly inside `(start, end)`, appended to `out`.
pub fn representatives_in(c: f64, start: f64, end: f64, out: &mut Vec<f64>) {
    let c = wrap_half_turn(c);
    let mut k = ((start - c) / PI).floor();
    loop {
        let t = c + k * PI;
        if t >= end {
            break;
        }
        if t > start {
            out.push(t);
        }
        k += 1.0;
    }
}

/// One piece `[start, end]` of the arc between consecutive breaks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Piece {
    /// First angle of the piece.
    pub start: f64,
    /// Last angle of the piece.
    pub end: f64,
    /// Midpoint, where the caller's closure evaluates the configuration.
    pub mid: f64,
}

/// Checks an integration arc: finite, `end ≥ start`, not longer than [`MAX_ARC`].
///
/// # Errors
/// [`MrvisError::BadParameter`] naming the arc otherwise.
pub fn check_arc(range: ArcWindow) -> Result<(), MrvisError> {
    if !(range.start.is_finite() && range.end.is_finite()) {
        return Err(MrvisError::BadParameter {
            name: "range",
            reason: format!("arc [{}, {}] is not finite", range.start, range.end),
        });
    }
    if range.end < range.start || range.end - range.start > MAX_ARC {
        return Err(MrvisError::BadParameter {
            name: "range",
            reason: format!(
                "arc [{}, {}] must have end ≥ start and length ≤ 4π",
                range.start, range.end
            ),
        });
    }
    Ok(())
}

/// The sorted breaks of `range`: its two ends, every pairwise crossing of the
/// projections of `points`, and every representative of `extra_breaks` (taken
/// modulo π) inside the arc. Duplicates are removed.
#[must_use]
pub fn breaks(points: &[DVec2], range: ArcWindow, extra_breaks: &[f64]) -> Vec<f64> {
    let mut out = vec![range.start];
    for i in 0..points.len() {
        for j in i + 1..points.len() {
            if let Some(c) = crossing_angle(points[i], points[j]) {
                representatives_in(c, range.start, range.end, &mut out);
            }
        }
    }
    for &e in extra_breaks {
        if e.is_finite() {
            representatives_in(e, range.start, range.end, &mut out);
        }
    }
    out.push(range.end);
    out.sort_by(f64::total_cmp);
    out.dedup();
    out
}

/// Integrates exactly, over the arc `range`, the piecewise-sinusoidal function
/// whose value on each piece is `Σ_k w_k p_k·n(θ)`, the weights being chosen by
/// `weights(piece, projections_at_mid, w)` (`w` arrives zeroed, one slot per
/// point; `projections_at_mid[k] = p_k·n(piece.mid)`).
///
/// The pieces are delimited by [`breaks`]: every angle where two projections
/// swap order, plus `extra_breaks` (e.g. cell edges; any real, taken modulo π).
/// On each piece the order of the projections is fixed, so a closure that
/// decides from the order (max/min of projections, overlaps) picks the correct
/// formula for the whole piece. Cost: `O(m² log m)` for the breaks, plus one
/// closure call and `O(m)` work per piece.
///
/// # Errors
/// [`MrvisError::BadParameter`] if the arc is invalid (see [`check_arc`]), a
/// point is not finite, or there are more than [`MAX_POINTS`] points.
pub fn integrate_pieces<F>(
    points: &[DVec2],
    range: ArcWindow,
    extra_breaks: &[f64],
    mut weights: F,
) -> Result<f64, MrvisError>
where
    F: FnMut(&Piece, &[f64], &mut [f64]),
{
    check_arc(range)?;
    if points.len() > MAX_POINTS {
        return Err(MrvisError::BadParameter {
            name: "points",
            reason: format!("at most {MAX_POINTS} points, found {}", points.len()),
        });
    }
    if let Some(p) = points.iter().find(|p| !p.is_finite()) {
        return Err(MrvisError::BadParameter {
            name: "points",
            reason: format!("point ({}, {}) is not finite", p.x, p.y),
        });
    }
    let cuts = breaks(points, range, extra_breaks);
    let mut proj = vec![0.0; points.len()];
    let mut w = vec![0.0; points.len()];
    let mut total = CompensatedSum::default();
    for pair in cuts.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        if b <= a {
            continue;
        }
        let piece = Piece {
            start: a,
            end: b,
            mid: 0.5 * (a + b),
        };
        let n = crate::geometry::normal(piece.mid);
        for (pk, p) in proj.iter_mut().zip(points) {
            *pk = p.dot(n);
        }
        w.iter_mut().for_each(|x| *x = 0.0);
        weights(&piece, &proj, &mut w);
        let combined = points
            .iter()
            .zip(&w)
            .fold(DVec2::ZERO, |acc, (p, &wk)| acc + *p * wk);
        total.add(integrate_projection(combined, a, b));
    }
    Ok(total.value())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_form_matches_quadrature() {
        let p = DVec2::new(0.7, -1.3);
        let (a, b) = (0.3, 2.9);
        let n = 20000;
        let h = (b - a) / n as f64;
        // Simpson's rule.
        let mut s = 0.0;
        for i in 0..=n {
            let t = a + i as f64 * h;
            let wgt = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            s += wgt * p.dot(crate::geometry::normal(t));
        }
        s *= h / 3.0;
        assert!((s - integrate_projection(p, a, b)).abs() < 1e-12);
    }

    #[test]
    fn crossing_angle_equalises_projections() {
        let p = DVec2::new(1.0, 2.0);
        let q = DVec2::new(-0.5, 0.25);
        let c = crossing_angle(p, q).unwrap();
        assert!((0.0..PI).contains(&c));
        let n = crate::geometry::normal(c);
        assert!((p.dot(n) - q.dot(n)).abs() < 1e-14);
        assert!(crossing_angle(p, p).is_none());
    }

    #[test]
    fn representatives_cover_wrapping_arcs() {
        let mut v = Vec::new();
        representatives_in(0.1, 3.0, 3.0 + PI, &mut v);
        assert_eq!(v.len(), 1);
        assert!((v[0] - (0.1 + PI)).abs() < 1e-15);
        v.clear();
        representatives_in(0.1, -4.0, 4.0, &mut v);
        assert_eq!(v.len(), 3);
    }

    #[test]
    fn length_of_projected_segment_integrates_to_twice_its_length() {
        // ∫_0^π |proj_θ S| dθ = 2|S| (docs/design.md §2.1).
        let pts = [DVec2::new(0.2, 0.1), DVec2::new(1.1, -0.6)];
        let total = integrate_pieces(&pts, ArcWindow::new(0.0, PI), &[], |_, proj, w| {
            let (lo, hi) = if proj[0] <= proj[1] { (0, 1) } else { (1, 0) };
            w[hi] += 1.0;
            w[lo] -= 1.0;
        })
        .unwrap();
        let len = (pts[1] - pts[0]).length();
        assert!(
            (total - 2.0 * len).abs() < 1e-13,
            "{total} vs {}",
            2.0 * len
        );
        // Also on a shifted arc that wraps past π.
        let shifted =
            integrate_pieces(&pts, ArcWindow::new(2.0, 2.0 + PI), &[0.5], |_, proj, w| {
                let (lo, hi) = if proj[0] <= proj[1] { (0, 1) } else { (1, 0) };
                w[hi] += 1.0;
                w[lo] -= 1.0;
            })
            .unwrap();
        assert!((shifted - 2.0 * len).abs() < 1e-13);
    }

    #[test]
    fn bad_arcs_are_errors() {
        let pts = [DVec2::ZERO];
        assert!(
            integrate_pieces(
                &pts,
                ArcWindow {
                    start: 1.0,
                    end: 0.0
                },
                &[],
                |_, _, _| {}
            )
            .is_err()
        );
        assert!(integrate_pieces(&pts, ArcWindow::new(0.0, f64::NAN), &[], |_, _, _| {}).is_err());
        assert!(integrate_pieces(&pts, ArcWindow::new(0.0, 20.0), &[], |_, _, _| {}).is_err());
    }
}
