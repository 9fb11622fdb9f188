//! The pass engine shared by the precompute, refine and profile drivers
//! (docs/design.md §2.3 "Computing them"): per cell of a domain, per sub-range,
//! one bottom-up walk over the hierarchy building every node's ordered outer
//! and inner affine lists, handed to a driver's hook.
//!
//! - [`geometry`]: per-node geometry, centred occluders, widening, the
//!   half-width's affine bounds;
//! - [`lists`]: building a node's lists from its occluders or its
//!   children's;
//! - [`engine`]: the walk over cells (parallel) and sub-ranges, and the
//!   [`engine::PassHook`] a driver implements;
//! - [`base`]: the base enclosures (τ̄, R2, D, |P|, chain sums) of a node
//!   over a sub-range, which the precompute and refine drivers record.

pub(crate) mod base;
pub(crate) mod engine;
pub(crate) mod geometry;
pub(crate) mod lists;
