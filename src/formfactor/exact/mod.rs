//! The exact reference form factor through opaque occluders (docs/design.md §2.2):
//! `F = (1/(2 L1)) ∫_Θ |W(θ) \ ∪_i proj_θ(c_i)| dθ`, with `c_i` the occluders
//! clipped to the hull conv(S1 ∪ S2) ([`Beam::clip`]).
//!
//! # Method: a kinetic sweep over θ
//!
//! The integrand is a length between projected points `p·n(θ)`: the ends of
//! S1, S2 and of the clipped occluders. Between two angles where two of those
//! projections swap order, it is `C·n(θ)` for a fixed vector `C = Σ ± p`, and
//! is integrated in closed form ([`integrate::integral_of_normal`]).
//!
//! All `m = 2n + 4` points are kept sorted by projection. Each gap between
//! neighbours carries its depth: how many of the projections of S1, S2 and
//! the occluders cover it; a gap is visible when it is inside both windows
//! and under no occluder. The sort order only changes by swaps of
//! neighbours, whose angles are known in closed form: `p` and `q` swap at the
//! normal of the line through them. An indexed priority queue holds the next
//! swap of each adjacent pair; a swap touches two positions, changes the
//! depth of one gap and the coefficient vector `C` locally, in `O(1)`, and
//! re-schedules three pairs in `O(log m)`.
//!
//! # Angular slabs and exact culling
//!
//! Most end points of a dense canopy lie deep inside the blocked set, and
//! their swaps change nothing. Θ is therefore cut recursively into slabs. On
//! a slab, each occluder's projection lies inside its *outer* interval and
//! contains its *inner* interval (exact extremes of the end-point sinusoids
//! over the slab, docs/design.md §2.3). Taking occluders by decreasing inner
//! length, an occluder whose outer interval lies in the union of the inner
//! intervals of those already kept is culled: for every θ of the slab its
//! projection is covered by kept projections, so the union is unchanged. A
//! slab whose whole window is covered contributes 0 without a sweep. A slab
//! is split while a sweep would cost more than the culling of its halves
//! (`m·w > π log₂ m` for `m` points on a slab of width `w`) and would make
//! more than 5·10³ swaps (`m²·w/π`), always for the
//! first 7 levels and below that only while culling keeps ≤ 85 % of its
//! input; the kept occluders of a slab are the candidates of its halves.
//!
//! **Complexity**: a sweep costs `O((m + k) log m)` time and `O(m)` memory,
//! `k` the number of neighbour swaps in its slab (each pair of points swaps
//! at most once per half-turn, so `k ≤ m²/2`; for a canopy between a ground
//! and a sky segment only pairs whose difference points along the beam swap
//! inside Θ). Culling costs `O(c log c)` per slab for `c` candidates, and at
//! most `2^20` slabs are made. For opaque canopies almost everything is
//! culled (10⁴ leaves: ~10⁴ swaps instead of ~6·10⁷); for semi-transparent
//! canopies of tiny leaves the union's boundary itself changes `Θ(n²)` times
//! and the cost stays quadratic (10⁴ leaves at optical depth 0.7: 3.4·10⁷
//! swaps, about 7 s of CPU).
//!
//! **Accuracy**: exact up to floating-point rounding. The pieces are placed at
//! correctly rounded crossing angles, each piece is integrated without
//! cancellation, the sum is compensated, and `C` is recomputed from scratch
//! every `m` swaps so that its rounding cannot drift. All points are taken
//! relative to the centre of S1 ∪ S2, so the result is translation invariant
//! to rounding. Ties (three or more collinear end points) are resolved by
//! immediate swaps, in any order, with no effect on the integral.
//!
//! # Modules
//!
//! - [`beam`]: the validated pair, its hull, Θ and the clipping of occluders;
//!   [`pair`] says which pairs are supported and splits the others, [`frame`]
//!   the local frame every pair is taken in, `clip_long` the clipping of
//!   occluders far longer than the hull;
//! - [`integrate`]: closed-form integration of projected lengths over Θ;
//! - `reference`: the exact form factor and the visible measure;
//!   `slabs` cuts Θ into slabs and culls, `sweep` is the kinetic sweep,
//!   `heap` its indexed priority queue.

pub mod beam;
mod clip_long;
pub mod frame;
mod heap;
pub mod integrate;
pub mod pair;
pub mod reference;
mod slabs;
mod sum;
mod sweep;

pub use beam::{Beam, BoxPlacement};
pub use frame::LocalFrame;
pub use pair::{REL_TOLERANCE, RESOLVABLE_FACTOR, check_resolvable, split_pair};
pub use reference::{
    ExactFormFactor, VisibleOverArcs, exact_form_factor, visible_measure, visible_measure_direct,
    visible_measure_single_sweep,
};
