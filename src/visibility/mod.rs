//! Exact per-direction visibility and per-cluster directional functions
//! (docs/design.md §2.3, the paper's §7.1 and §8.1).
//!
//! - [`slice`](mod@slice): blocked sets at a fixed direction, in a cluster's centred
//!   frame, and their bottom-up merge;
//! - [`functions`]: τ̄, R2, D, |P| and the R1 pair distance at one direction
//!   ([`functions::exact_values`], [`functions::r1_pair`]), the oracle of
//!   every enclosure;
//! - [`enclosure`]: exact sinusoid and projection-length extremes over an
//!   angle range, and the formulas turning blocked-length and projection
//!   bounds into bounds of τ̄, R2 and D (with their derivations);
//! - [`affine`]: outer / inner blocked lists whose ends move affinely with
//!   the angle over a cell, with rigorous errors — what the precomputation
//!   propagates bottom-up;
//! - `pass`: the pass engine — per cell and sub-range, one bottom-up walk
//!   building every cluster's affine lists, handed to a driver's hook —
//!   and the base enclosures (τ̄, R2, D, |P|) of a cluster from its lists;
//! - [`precompute`]: the driver computing per-cell angular enclosures of
//!   every cluster, parallel over cells, including the R1 ladder by chains;
//! - [`precomputed`]: its result, which [`refine`] tightens;
//! - [`refine`]: the driver computing tighter enclosures of the top
//!   clusters on finer cells;
//! - [`profile`]: the driver computing cumulative blocked profiles of the
//!   top clusters across their projection, on fine cells.
//!
//! Conventions (docs/design.md §6): lines `L(θ, ρ) = {x : x·n(θ) = ρ}`,
//! `n(θ) = (cos θ, sin θ)`; per-cluster functions in the frame centred at
//! the cluster's box centre `c` (`ρ_local = ρ − c·n(θ)`); cells of
//! `Circle::half_turn(N)` widened by 1e-12 rad; R1 ladder
//! `δ_j = 2^j π/N`. Angles are used unwrapped (`n(θ)` for any real θ), which
//! is the continuous parametrisation of lines across θ = 0 and θ = π.

pub mod affine;
pub mod enclosure;
pub mod functions;
pub(crate) mod pass;
pub mod precompute;
pub mod precomputed;
pub mod profile;
pub mod refine;
pub mod slice;
