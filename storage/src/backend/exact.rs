//! The exact, uncompressed baseline: an [`Enclosure<Circle>`] answers the
//! storage contract itself (zero slack), which is what "bound inflation" is
//! measured against (docs/design.md §5).
//!
//! - **Stores:** the domain and two `f64` per cell.
//! - **Bytes:** serialised `≈ 11 + 2 · (1..5) + 16 N`; resident
//!   `size_of::<Enclosure>() + 16 N` — counted from the lengths, because
//!   [`Enclosure`] does not expose its vectors' capacities (a deserialised
//!   or freshly built enclosure has capacity = length unless the caller
//!   handed over vectors with spare room).
//! - **Access:** one load per point; a window loops over its cells (O(len)).
//! - **Fails:** never loses precision; it is simply the largest.

use crate::domain::{ArcWindow, Circle};
use crate::enclosure::Enclosure;
use crate::function::DirectionalFunction;

impl DirectionalFunction for Enclosure<Circle> {
    type Domain = Circle;

    fn domain(&self) -> &Circle {
        Enclosure::domain(self)
    }

    fn upper(&self, theta: f64) -> f64 {
        let c = Enclosure::domain(self).cell_of_angle(theta);
        // Deserialised enclosures are validated (a missing cell would be +∞).
        self.hi().get(c).copied().unwrap_or(f64::INFINITY)
    }

    fn lower(&self, theta: f64) -> f64 {
        let c = Enclosure::domain(self).cell_of_angle(theta);
        self.lo().get(c).copied().unwrap_or(f64::NEG_INFINITY)
    }

    fn max_over(&self, w: ArcWindow) -> f64 {
        let d = Enclosure::domain(self);
        d.span(w)
            .cells(d.cells())
            .map(|c| self.hi().get(c).copied().unwrap_or(f64::INFINITY))
            .fold(f64::NEG_INFINITY, f64::max)
    }

    fn min_over(&self, w: ArcWindow) -> f64 {
        let d = Enclosure::domain(self);
        d.span(w)
            .cells(d.cells())
            .map(|c| self.lo().get(c).copied().unwrap_or(f64::NEG_INFINITY))
            .fold(f64::INFINITY, f64::min)
    }

    fn serialized_bytes(&self) -> usize {
        crate::wire::to_bytes(self).map_or(0, |b| b.len())
    }

    fn resident_bytes(&self) -> usize {
        std::mem::size_of::<Self>() + (self.lo().len() + self.hi().len()) * 8
    }
}
