//! Conveniences over the storage contract, as an extension trait with a
//! blanket impl (STYLE.md: keep the swap-point trait small).

use crate::domain::Circle;
use crate::enclosure::Enclosure;
use crate::function::DirectionalFunction;

/// Conveniences for every [`DirectionalFunction`].
pub trait DirectionalFunctionExt: DirectionalFunction {
    /// `(lower(p), upper(p))`: an interval containing the function on `p`'s
    /// cell.
    #[must_use]
    fn interval(&self, p: <Self::Domain as crate::domain::Domain>::Point) -> (f64, f64) {
        (self.lower(p), self.upper(p))
    }

    /// The midpoint of [`interval`](Self::interval) — the estimate the
    /// evaluator uses for τ̄ (docs/design.md §2.7). Infinite when an end is.
    #[must_use]
    fn midpoint(&self, p: <Self::Domain as crate::domain::Domain>::Point) -> f64 {
        let (l, u) = self.interval(p);
        0.5 * l + 0.5 * u
    }

    /// The error of using [`midpoint`](Self::midpoint) (docs/design.md §2.7):
    /// `h = max(upper − m, m − lower)`, each difference rounded up, so that
    /// `[m − h, m + h] ⊇ [lower, upper]` exactly, whatever the rounding of
    /// `m`.
    #[must_use]
    fn half_width(&self, p: <Self::Domain as crate::domain::Domain>::Point) -> f64 {
        let (l, u) = self.interval(p);
        let m = 0.5 * l + 0.5 * u;
        crate::quantize::sub_up(u, m).max(crate::quantize::sub_up(m, l))
    }
}

impl<F: DirectionalFunction + ?Sized> DirectionalFunctionExt for F {}

/// The largest one-sided slack of `f` against `enc` at the cell centres:
/// `max(upper − hi)` and, if `two_sided`, `max(lo − lower)`.
#[must_use]
pub fn max_slack_at_centres<F: DirectionalFunction<Domain = Circle> + ?Sized>(
    f: &F,
    enc: &Enclosure<Circle>,
    two_sided: bool,
) -> f64 {
    let w = enc.domain().cell_width();
    (0..enc.len())
        .map(|c| {
            let t = (c as f64 + 0.5) * w;
            let mut s = f.upper(t) - enc.hi()[c];
            if two_sided {
                s = s.max(enc.lo()[c] - f.lower(t));
            }
            s
        })
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::Circle;

    #[test]
    fn midpoint_and_half_width_cover_the_interval() {
        let d = Circle::half_turn(8).unwrap();
        let e = Enclosure::try_new(d, vec![0.1; 8], vec![0.3; 8]).unwrap();
        let m = e.midpoint(0.2);
        let h = e.half_width(0.2);
        assert!(m - h <= 0.1 && m + h >= 0.3);
        // Awkward ends whose midpoint rounds.
        for (l, u) in [
            (0.1f64, 0.7f64),
            (1.0, 1.0 + 3.0 * f64::EPSILON),
            (-3.3, 1e-300),
        ] {
            let e = Enclosure::try_new(d, vec![l; 8], vec![u; 8]).unwrap();
            let (m, h) = (e.midpoint(0.0), e.half_width(0.0));
            assert!(m - h <= l && m + h >= u, "{l} {u}");
        }
        assert_eq!(max_slack_at_centres(&e, &e, true), 0.0);
        let dynf: &dyn DirectionalFunction<Domain = Circle> = &e;
        assert_eq!(dynf.interval(0.2), (0.1, 0.3));
    }
}
