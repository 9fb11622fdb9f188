//! The local frame a pair and everything it meets are taken in.

use super::pair::check_resolvable;
use crate::{Aabb, DVec2, MrvisError, Segment};

/// Coordinates relative to an origin: the frame every exact computation of
/// a pair runs in (the exact reference and the evaluator take the pair's
/// first end point, [`LocalFrame::of`]).
///
/// Why: clipping (`a + t·d`), the side tests and the boundary tolerance
/// ([`Beam::tolerance`](crate::formfactor::Beam::tolerance), relative to the largest coordinate) round at the
/// scale of the coordinates. For a pair of size `L` at distance `X ≫ L`
/// from the origin that is `ε X`, which can exceed everything else the pair
/// rounds by (plates `2⁻²⁰` apart at `(−10⁷, 10⁷)` lost 10⁻⁴ of F to one
/// clipped end, and a slat 8 ulps above S1 was dropped as lying on it:
/// eval_tight_bound_regimes.rs,
/// `offset_leaf_crossing_s1_is_clipped_at_the_offset` and
/// `offset_slat_near_s1_is_dropped_by_the_coordinate_tolerance`). In the local frame the same operations
/// round at the scale of the pair.
///
/// Translation `p ↦ fl(p − o)` is exact when each coordinate of `p` is
/// within a factor 2 of `o`'s (Sterbenz), and otherwise moves `p` by at most
/// half an ulp of `|p − o|` per coordinate. It is monotone in each
/// coordinate (rounding is), so a translated box still contains the
/// translated points it contained.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalFrame {
    origin: DVec2,
}

impl LocalFrame {
    /// The frame with origin `s.a` (a point of the input, so that the pair's
    /// own coordinates translate exactly wherever Sterbenz applies).
    #[must_use]
    pub fn of(s: &Segment) -> Self {
        Self { origin: s.a }
    }

    /// The frame of the pair `(s1, s2)` and the pair in it, refused if f64
    /// cannot resolve it there ([`check_resolvable`]): how the exact
    /// reference and the evaluator take every pair.
    ///
    /// # Errors
    /// As [`check_resolvable`].
    pub fn pair(s1: &Segment, s2: &Segment) -> Result<(Self, Segment, Segment), MrvisError> {
        let frame = Self::of(s1);
        let (a, b) = (frame.segment(s1), frame.segment(s2));
        check_resolvable(&a, &b)?;
        Ok((frame, a, b))
    }

    /// The origin, in the original coordinates.
    #[must_use]
    pub fn origin(&self) -> DVec2 {
        self.origin
    }

    /// `p` in this frame.
    #[must_use]
    #[inline]
    pub fn point(&self, p: DVec2) -> DVec2 {
        p - self.origin
    }

    /// `s` in this frame.
    #[must_use]
    #[inline]
    pub fn segment(&self, s: &Segment) -> Segment {
        Segment::new(self.point(s.a), self.point(s.b))
    }

    /// `b` in this frame (it contains the translated points `b` contained).
    #[must_use]
    #[inline]
    pub fn aabb(&self, b: &Aabb) -> Aabb {
        Aabb::new(self.point(b.min), self.point(b.max))
    }
}
