//! RFormFactor: the error-driven evaluation of Soler & Sillion §6
//! (docs/design.md §2.9) over a [`StoredHierarchy`](crate::stored::StoredHierarchy), generic over the storage
//! backend.
//!
//! # Algorithm
//!
//! `refine(C, ε)` returns `(F̂_C, e_C)` with `|F̂_C − F_C| ≤ e_C ≤ ε`, where `F_C`
//! is the form factor with only `C`'s occluders (clipped to the hull):
//!
//! 1. `box(C)` outside the hull: `F_C = F0` exactly, error 0.
//! 2. `box(C)` strictly between the supporting lines of S1 and S2 (every beam
//!    line meets it on its chord; [`between_supporting_lines`](crate::formfactor::bounds::pieces::between_supporting_lines), which accepts
//!    every box inside the hull and more) and `BVE(C) ≤ ε`: the estimate of the chosen
//!    bound form ([`BoundForm::Tight`]: [`crate::formfactor::bounds::tight`], [`BoundForm::Paper`]:
//!    [`crate::formfactor::bounds::paper`]). With the tight form, a cluster that has a
//!    cumulative blocked profile and whose §2.6 bound exceeds ε also gets
//!    the profile form ([`crate::formfactor::bounds::profile`]), and the smaller is used.
//!    If neither fits ε, the profile's widest pieces of Θ are swept exactly
//!    until the rest fits, when that costs less than a full sweep
//!    ([`MAX_SWEPT_SHARE`]; `exact_pieces`, docs/design.md §8.4).
//! 3. A leaf (BVE too large, or straddling a supporting line): exact, with the
//!    exact reference's sweep on the leaf's occluders clipped to the hull.
//! 4. Otherwise (inside, or straddling: BVE is not applicable there) if the
//!    correlation interval `ε12 ∈ [ε̲12, ε̂12]` is narrow enough,
//!    `(ε̂12 − ε̲12)/2 ≤ share·ε` ([`crate::formfactor::bounds::correlation`]): recombine
//!    `F̂ = F̂1 + F̂2 − F0 + (ε̲12 + ε̂12)/2`. The budget left,
//!    `ε − (ε̂12 − ε̲12)/2`, is shared greedily (paper §6): the child with the smaller
//!    bound goes first with a share proportional to its bound, and the error
//!    it actually used is taken back, the rest going to the second child.
//! 5. Otherwise HFormFactor (`hform`), whose bound is proven and
//!    always fits (it refines down to exact leaves if it must).
//!
//! The errors add up: `e_C = e_1 + e_2 + (ε̂12 − ε̲12)/2 ≤ ε`. Every bound is proven
//! (derivations in the bound modules); what is not interval arithmetic is
//! floating-point rounding, which is covered by a documented allowance
//! ([`ROUNDING_PER_TERM`]) added to the reported bound. That allowance is
//! scaled by the pair (`U = R |Θ| / (2 L1)`), so the rounding it covers must
//! be too: the pair, the node boxes and the occluders are taken in the
//! pair's [`LocalFrame`](crate::formfactor::LocalFrame) (relative to `s1.a`, as the exact reference does),
//! and F0 is integrated rather than taken from crossed strings
//! ([`Beam::unoccluded`](crate::formfactor::Beam::unoccluded)). Without the frame, at offsets of 10⁷ a clipped
//! end rounded at the offset's scale; with crossed strings, for a pair 10⁵
//! apart F0 lost 1.6·10⁻³ (eval_tight_bound_regimes.rs,
//! `offset_leaf_crossing_s1_is_clipped_at_the_offset` and
//! `far_pair_estimate_inherits_the_cancellation_of_crossed_strings`).
//!
//! # Pairs the beam does not support directly
//!
//! Pairs that [`Beam::new`](crate::formfactor::Beam::new) rejects because one segment is cut by the
//! supporting line of the other are split exactly ([`split_pair`](crate::formfactor::split_pair)); the
//! sub-pairs are combined with the weights `w = L1'/L1` (`2 L1 F = Σ 2 L1' F'`),
//! so the combined bound is `Σ w·e'`. Splitting S1 gives weights summing to
//! 1, splitting S2 gives weight 1 to every piece: each sub-pair therefore
//! gets the budget `ε / Σ w`, which keeps `Σ w·e' ≤ ε` in both cases.
//!
//! # Modules
//!
//! One query context (`context`) carries what a query of one supported
//! (sub-)pair knows; each operation is an `impl` of it in its own file:
//! `node` (a node's per-query data and bounds), `refine` (RFormFactor),
//! `recombine` (the correlation interval of two siblings), `hform`
//! (HFormFactor), `product` (the product integral of a cut), `leaf`
//! (exact evaluation) and `exact_pieces` (a profile whose worst angular
//! pieces are swept exactly). `evaluate` is the entry point,
//! `probes` the single-cluster entry points of validation and reports,
//! `tightness` the tightness report, `params` the public parameter and
//! result types.

mod context;
mod evaluate;
mod exact_pieces;
mod hform;
mod leaf;
mod node;
mod params;
mod probes;
mod product;
mod recombine;
mod refine;
pub mod tightness;

pub use context::ROUNDING_PER_TERM;
pub use evaluate::{BUDGET_RESERVE, evaluate};
pub use exact_pieces::MAX_SWEPT_SHARE;
pub use hform::{H_HOPELESS, H_MAX_POINTS};
pub use params::{BoundForm, EvalParams, EvalResult, EvalStats};
pub use probes::{cluster_bound, profile_bound, recombination_bound};
pub use tightness::{TRUE_ERROR_FLOOR, TightnessRow, tightness};
