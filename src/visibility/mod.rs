//! Exact per-direction visibility and per-cluster directional functions
//! (DESIGN.md §2.3, the paper's §7.1 and §8.1).
//!
//! - [`slice`]: blocked sets at a fixed direction, in a cluster's centred
//!   frame, and their bottom-up merge;
//! - [`functions`]: τ̄, R2, D, |P| and the R1 pair distance at one direction;
//! - [`enclosure`]: rigorous bounds of those functions over an angle range;
//! - [`precompute`]: per-cell angular enclosures for every cluster, parallel
//!   over cells.

pub mod affine;
pub mod enclosure;
pub mod functions;
pub mod precompute;
pub mod slice;
