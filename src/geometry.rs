//! 2D geometry in f64: segments, axis-aligned boxes, and their line-space
//! projections `proj_θ` (docs/design.md §2.1).

pub use glam::DVec2;
use serde::{Deserialize, Serialize};

use crate::MrvisError;

/// The unit normal `n(θ) = (cos θ, sin θ)` of the lines `L(θ, ρ) = {x : x·n(θ) = ρ}` (docs/design.md §2.1).
#[must_use]
#[inline]
pub fn normal(theta: f64) -> DVec2 {
    let (s, c) = theta.sin_cos();
    DVec2::new(c, s)
}

/// A closed interval `[lo, hi]` of the real line; empty when `lo > hi`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
}

impl Interval {
    /// The interval `[lo, hi]` (empty if `lo > hi`).
    #[must_use]
    pub const fn new(lo: f64, hi: f64) -> Self {
        Self { lo, hi }
    }

    /// Length, 0 for an empty interval.
    #[must_use]
    #[inline]
    pub fn len(&self) -> f64 {
        (self.hi - self.lo).max(0.0)
    }

    /// Whether the interval is empty (`lo > hi`). A single point is not empty.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.lo > self.hi
    }

    /// Intersection (possibly empty).
    #[must_use]
    #[inline]
    pub fn intersect(&self, other: &Interval) -> Interval {
        Interval::new(self.lo.max(other.lo), self.hi.min(other.hi))
    }

    /// Smallest interval containing both.
    #[must_use]
    pub fn hull(&self, other: &Interval) -> Interval {
        Interval::new(self.lo.min(other.lo), self.hi.max(other.hi))
    }

    /// Whether `x` lies in the closed interval.
    #[must_use]
    pub fn contains(&self, x: f64) -> bool {
        self.lo <= x && x <= self.hi
    }
}

/// A segment from `a` to `b`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    /// First end point.
    pub a: DVec2,
    /// Second end point.
    pub b: DVec2,
}

impl Segment {
    /// A segment, without checks (for generated, known-good geometry).
    #[must_use]
    pub const fn new(a: DVec2, b: DVec2) -> Self {
        Self { a, b }
    }

    /// A checked segment: finite coordinates and non-zero length.
    ///
    /// # Errors
    /// [`MrvisError::BadGeometry`] for NaN or infinite coordinates or a
    /// zero-length segment.
    pub fn try_new(a: DVec2, b: DVec2) -> Result<Self, MrvisError> {
        if !(a.is_finite() && b.is_finite()) {
            return Err(MrvisError::BadGeometry(format!(
                "segment ({}, {}) - ({}, {}) has a non-finite coordinate",
                a.x, a.y, b.x, b.y
            )));
        }
        if a == b {
            return Err(MrvisError::BadGeometry(format!(
                "segment ({}, {}) - ({}, {}) has zero length",
                a.x, a.y, b.x, b.y
            )));
        }
        Ok(Self { a, b })
    }

    /// Length `|b − a|`.
    #[must_use]
    pub fn length(&self) -> f64 {
        (self.b - self.a).length()
    }

    /// Midpoint.
    #[must_use]
    pub fn midpoint(&self) -> DVec2 {
        (self.a + self.b) * 0.5
    }

    /// `proj_θ` of the segment: the interval of `ρ` for which `L(θ, ρ)` meets it (docs/design.md §2.1).
    #[must_use]
    #[inline]
    pub fn projection(&self, theta: f64) -> Interval {
        let n = normal(theta);
        let (pa, pb) = (self.a.dot(n), self.b.dot(n));
        Interval::new(pa.min(pb), pa.max(pb))
    }

    /// The tight box of the segment.
    #[must_use]
    pub fn bounding_box(&self) -> Aabb {
        Aabb::new(self.a.min(self.b), self.a.max(self.b))
    }
}

/// An axis-aligned box `[min, max]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    /// Lower-left corner.
    pub min: DVec2,
    /// Upper-right corner.
    pub max: DVec2,
}

impl Aabb {
    /// The box with the given corners (`min ≤ max` componentwise expected).
    #[must_use]
    pub const fn new(min: DVec2, max: DVec2) -> Self {
        Self { min, max }
    }

    /// The empty box, the identity of [`Aabb::union`].
    #[must_use]
    pub const fn empty() -> Self {
        Self {
            min: DVec2::splat(f64::INFINITY),
            max: DVec2::splat(f64::NEG_INFINITY),
        }
    }

    /// Smallest box containing both.
    #[must_use]
    pub fn union(&self, other: &Aabb) -> Aabb {
        Aabb::new(self.min.min(other.min), self.max.max(other.max))
    }

    /// Whether `other` lies inside this box (closed).
    #[must_use]
    pub fn contains_box(&self, other: &Aabb) -> bool {
        self.min.x <= other.min.x
            && self.min.y <= other.min.y
            && other.max.x <= self.max.x
            && other.max.y <= self.max.y
    }

    /// Centre.
    #[must_use]
    pub fn center(&self) -> DVec2 {
        (self.min + self.max) * 0.5
    }

    /// Side lengths.
    #[must_use]
    pub fn extent(&self) -> DVec2 {
        self.max - self.min
    }

    /// The four corners, counter-clockwise from `min`.
    #[must_use]
    pub fn corners(&self) -> [DVec2; 4] {
        [
            self.min,
            DVec2::new(self.max.x, self.min.y),
            self.max,
            DVec2::new(self.min.x, self.max.y),
        ]
    }

    /// `P_C(θ) = proj_θ box(C)` (docs/design.md §2.2): the projection of the box,
    /// `c·n ± (|n_x| e_x + |n_y| e_y)/2` with centre `c` and extent `e`.
    #[must_use]
    #[inline]
    pub fn projection(&self, theta: f64) -> Interval {
        let n = normal(theta);
        let c = self.center().dot(n);
        let e = self.extent();
        let r = 0.5 * (n.x.abs() * e.x + n.y.abs() * e.y);
        Interval::new(c - r, c + r)
    }
}
