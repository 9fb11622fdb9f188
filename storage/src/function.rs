//! The storage contract: what a stored directional function promises
//! (docs/design.md §2.7, §4).

use crate::domain::Domain;

/// A stored, possibly compressed, directional function that remains a
/// conservative envelope of the [`Enclosure`](crate::Enclosure) it was
/// encoded from.
///
/// # Laws
/// For the enclosure `(lo, hi)` the function was built from, for **every**
/// point `p` of the domain (not only cell centres; cell edges and the
/// wrap-around included), after all rounding and quantisation:
///
/// 1. `upper(p) ≥ hi[cell_of(p)]`;
/// 2. `lower(p) ≤ lo[cell_of(p)]`;
/// 3. `max_over(w) ≥ hi[c]` for every cell `c` that window `w` touches;
/// 4. `min_over(w) ≤ lo[c]` for every cell `c` that `w` touches;
/// 5. `serialized_bytes()` is the exact length of the function's serialised
///    form, and `resident_bytes()` the exact heap plus inline size it holds
///    in memory.
///
/// Every value returned is finite or `±∞` in the safe direction (`+∞` for
/// upper envelopes, `-∞` for lower ones), never NaN.
pub trait DirectionalFunction: Send + Sync {
    /// The domain the function lives on.
    type Domain: Domain;

    /// The domain.
    fn domain(&self) -> &Self::Domain;

    /// An upper envelope at `p` (law 1).
    fn upper(&self, p: <Self::Domain as Domain>::Point) -> f64;

    /// A lower envelope at `p` (law 2).
    fn lower(&self, p: <Self::Domain as Domain>::Point) -> f64;

    /// An upper bound of the function over window `w` (law 3).
    fn max_over(&self, w: <Self::Domain as Domain>::Window) -> f64;

    /// A lower bound of the function over window `w` (law 4).
    fn min_over(&self, w: <Self::Domain as Domain>::Window) -> f64;

    /// Exact size of the serialised form, in bytes (law 5).
    fn serialized_bytes(&self) -> usize;

    /// Exact resident size in memory, in bytes (law 5).
    fn resident_bytes(&self) -> usize;
}
