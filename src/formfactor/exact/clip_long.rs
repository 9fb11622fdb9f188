//! Clipping a segment far longer than the hull it crosses
//! ([`super::beam::Beam::clip`]).
//!
//! # Why
//! Cyrus–Beck clips `a + t·d` in the parameter `t`. Along a segment `2^k`
//! times longer than the hull, `t` is resolved to `2^−53` of the segment,
//! i.e. `2^(k−53)` hull sizes, and the clipped ends `a + t·d` round by an ulp
//! of `|a|`: for `k ≳ 50` the hull's entry and exit round to the same `t`
//! and the occluder vanishes (a wall from `x = −10¹⁶` to `x = 2` across a
//! unit beam would be clipped away, `F = F0` "certified":
//! exact_long_occluders.rs, `long_diagonal_wall_equals_its_precut_piece`).
//!
//! # How
//! The clipped ends are computed from the hull's side instead: the line of
//! the segment meets the supporting line of hull edge `v → v + e` at
//! `q = v + s·e` with `s = (d × (a − v)) / (d × e)`. `q` rounds at the
//! scale of the edge as long as `s` is accurate to a few ulps, and `s` is:
//! - `a − v` and `d = b − a` are formed exactly as double-doubles
//!   (`two_sum`, Knuth), so no rounding at the scale of `|a|` enters;
//! - the numerator `d × (a − v)` cancels from `|d||a − v|` down to
//!   `|d|·dist(v, line)`; its leading products are exact (`two_prod` by
//!   FMA) and every remaining term is at most `≈ ε|d||a − v|` with its
//!   own rounding `ε²|d||a − v|`, so the numerator is accurate to a few
//!   ulps of itself plus `≈ 4ε²|d||a − v|`, which for `|a − v| ≤ 2^52` hull
//!   sizes is below an ulp of `|d|·hull size`;
//! - the denominator `d × e` does not cancel (unless the segment is
//!   parallel to the edge, which is skipped).
//!
//! The clipped piece runs between the extreme such points with `s ∈ [0, 1]`
//! and any end of the segment inside the hull, ordered along `d` by their
//! position from a hull vertex (all of them are near the hull).

use crate::DVec2;

/// `a + b` exactly as `(sum, error)` (Knuth's two-sum).
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// `a · b` exactly as `(product, error)` (by a fused multiply-add).
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    (p, a.mul_add(b, -p))
}

/// A double-double vector: each coordinate as `(hi, lo)`.
type Dd2 = [(f64, f64); 2];

/// `p − q` exactly.
fn diff(p: DVec2, q: DVec2) -> Dd2 {
    [two_sum(p.x, -q.x), two_sum(p.y, -q.y)]
}

/// `(p − o) − v` as a double-double: `p − o` exactly, then `v` taken off
/// its high part exactly; the two low parts add with one rounding, at the
/// scale of the low parts (`ε²` of the whole).
fn diff_from(p: DVec2, o: DVec2, v: DVec2) -> Dd2 {
    let [(x, xl), (y, yl)] = diff(p, o);
    let (hx, lx) = two_sum(x, -v.x);
    let (hy, ly) = two_sum(y, -v.y);
    [(hx, lx + xl), (hy, ly + yl)]
}

/// `u × w = u.x w.y − u.y w.x` of double-double vectors, to a few ulps of
/// the result plus `≈ 4ε²|u||w|` (module docs).
fn cross(u: Dd2, w: Dd2) -> f64 {
    let [(ux, uxl), (uy, uyl)] = u;
    let [(wx, wxl), (wy, wyl)] = w;
    let (p1, e1) = two_prod(ux, wy);
    let (p2, e2) = two_prod(uy, wx);
    let (s, es) = two_sum(p1, -p2);
    let rest =
        (e1 - e2) + es + (ux * wyl + uxl * wy - uy * wxl - uyl * wx) + (uxl * wyl - uyl * wxl);
    s + rest
}

/// The part of segment `a → b` inside the convex polygon `hull`
/// (counter-clockwise), as its two ends in the direction of `b − a`, or
/// `None` if the segment misses it or meets it in a single point. For
/// segments much longer than the polygon (module docs); ends inside the
/// polygon are tested with `inside`.
///
/// `a` and `b` are in the original coordinates and `hull` in the frame of
/// origin `origin` (`hull` ≈ its points `− origin`): the segment is
/// translated inside the double-double arithmetic, so its far ends never
/// round at their own scale (translating them first moves a long
/// diagonal's line next to the pair by up to an ulp of its ends, 0.16 of F:
/// exact_long_occluders.rs, `long_diagonal_wall_equals_its_precut_piece`
/// and its control `long_diagonal_wall_control_with_exact_translation`).
/// The ends returned are in the hull's frame.
pub(crate) fn clip_long(
    hull: &[DVec2],
    a: DVec2,
    b: DVec2,
    origin: DVec2,
    inside: impl Fn(DVec2) -> bool,
) -> Option<(DVec2, DVec2)> {
    let d = diff(b, a);
    let dir = b - a;
    // The ends in the hull's frame (rounded: only compared, or used where
    // they are near the hull, where the rounding is at the hull's scale).
    let (la, lb) = (a - origin, b - origin);
    let n = hull.len();
    // Candidate points with their position along the segment measured from
    // a hull vertex, `(q − r)·d`: every candidate is near the hull, so the
    // differences round at the hull's scale (from `a` they would round at
    // `|a|`'s and tie).
    let r = hull.first().copied()?;
    let mut pts: Vec<(f64, DVec2)> = Vec::with_capacity(n + 2);
    for i in 0..n {
        let v = hull[i];
        let e = hull[(i + 1) % n] - v;
        let den = cross(d, [(e.x, 0.0), (e.y, 0.0)]);
        if den == 0.0 || !den.is_finite() {
            continue;
        }
        let s = cross(d, diff_from(a, origin, v)) / den;
        if !(0.0..=1.0).contains(&s) {
            continue;
        }
        let q = v + e * s;
        // Within the segment (its ends are tested below): each test is
        // accurate where its end is near and cannot fail where it is far.
        if (q - la).dot(dir) >= 0.0 && (lb - q).dot(dir) >= 0.0 {
            pts.push(((q - r).dot(dir), q));
        }
    }
    for p in [la, lb] {
        if inside(p) {
            pts.push(((p - r).dot(dir), p));
        }
    }
    let first = pts.iter().copied().min_by(|x, y| x.0.total_cmp(&y.0))?;
    let last = pts.iter().copied().max_by(|x, y| x.0.total_cmp(&y.0))?;
    (first.1 != last.1).then_some((first.1, last.1))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Vec<DVec2> {
        vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(0.0, 1.0),
        ]
    }

    fn in_square(p: DVec2) -> bool {
        (0.0..=1.0).contains(&p.x) && (0.0..=1.0).contains(&p.y)
    }

    #[test]
    fn a_wall_across_the_square_is_kept_at_the_square_scale() {
        for (a, b) in [
            (DVec2::new(-1e16, 0.5), DVec2::new(2.0, 0.5)),
            (DVec2::new(-1e17, 0.25), DVec2::new(1e17, 0.25)),
            (DVec2::new(1e16, 1e16), DVec2::new(-1e16, -1e16)),
        ] {
            let (p, q) = clip_long(&square(), a, b, DVec2::ZERO, in_square).expect("crosses");
            // The ends lie on the square's boundary, on the wall's line.
            for r in [p, q] {
                let on_edge = r.x.abs() < 1e-15
                    || (r.x - 1.0).abs() < 1e-15
                    || r.y.abs() < 1e-15
                    || (r.y - 1.0).abs() < 1e-15;
                assert!(on_edge, "{r:?} for {a:?} → {b:?}");
            }
            // In the segment's direction.
            assert!((q - p).dot(b - a) > 0.0);
            if a.y == b.y {
                assert_eq!((p.y, q.y), (a.y, a.y));
                assert!((p.x, q.x) == (0.0, 1.0) || (p.x, q.x) == (1.0, 0.0));
            } else {
                assert!((p - q).length() > 1.41, "diagonal {p:?} {q:?}");
            }
        }
    }

    #[test]
    fn misses_and_inner_ends() {
        // Parallel to an edge and outside, and passing beside the square.
        assert!(
            clip_long(
                &square(),
                DVec2::new(-1e16, 2.0),
                DVec2::new(1e16, 2.0),
                DVec2::ZERO,
                in_square
            )
            .is_none()
        );
        assert!(
            clip_long(
                &square(),
                DVec2::new(-1e16, 0.0),
                DVec2::new(-1e16 + 1.0, 1e16),
                DVec2::ZERO,
                in_square
            )
            .is_none()
        );
        // One end inside: the piece runs from the entry to that end.
        let (p, q) = clip_long(
            &square(),
            DVec2::new(-1e16, 0.5),
            DVec2::new(0.5, 0.5),
            DVec2::ZERO,
            in_square,
        )
        .expect("enters");
        assert_eq!((p, q), (DVec2::new(0.0, 0.5), DVec2::new(0.5, 0.5)));
    }

    #[test]
    fn the_translation_happens_inside_the_exact_arithmetic() {
        // The diagonal y = 2x with exact ends ±(2^52 + 1)·(1, 2), the square
        // [0.1, 1.1]² seen from the origin (0.1, 0.1): translating the ends
        // first would round them by units and move the line by ~1 here.
        let k = 2f64.powi(52) + 1.0;
        let (a, b) = (DVec2::new(-k, -2.0 * k), DVec2::new(k, 2.0 * k));
        let o = DVec2::new(0.1, 0.1);
        let hull = square();
        let (p, q) = clip_long(&hull, a, b, o, in_square).expect("crosses");
        // In the frame, the line is y + 0.1 = 2 (x + 0.1), i.e. y = 2x + 0.1.
        for r in [p, q] {
            assert!(
                (r.y - (2.0 * r.x + 0.1)).abs() < 1e-15,
                "{r:?} off the line"
            );
        }
        // It enters at y = 0 (x = −0.05, outside) → at x = 0, y = 0.1, and
        // leaves through y = 1 at x = 0.45.
        assert!((p - DVec2::new(0.0, 0.1)).length() < 1e-15, "{p:?}");
        assert!((q - DVec2::new(0.45, 1.0)).length() < 1e-15, "{q:?}");
    }

    #[test]
    fn the_cross_product_survives_the_cancellation() {
        // d × (a − v) for a line through (0, 0.5) with a at −1e16: the exact
        // value is |d| · 0.5 for v = (0, 0), d = (1e16 + 2, 0).
        let a = DVec2::new(-1e16, 0.5);
        let b = DVec2::new(2.0, 0.5);
        let v = DVec2::new(0.0, 0.0);
        let c = cross(diff(b, a), diff(a, v));
        assert_eq!(c, (1e16 + 2.0) * 0.5);
    }
}
