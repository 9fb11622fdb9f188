//! The bound forms (docs/design.md §2.4–2.8) as pure functions of per-piece data:
//! what replacing a cluster by its stored transmittance costs, and what two
//! siblings' correlation is, for one query.
//!
//! - [`pieces`]: the query's direction set Θ cut into pieces at cell edges,
//!   with the exact per-piece integrals the forms take as input;
//! - [`tight`]: the shared piece types and our tight form (§2.6);
//! - [`paper`]: the paper's form (§2.5);
//! - [`profile`]: the profile form from cumulative blocked profiles (§2.7);
//! - [`correlation`]: the correlation interval of two siblings (§2.8);
//! - [`product`]: the error of one factor of HFormFactor's product.

pub mod correlation;
pub mod paper;
pub mod pieces;
pub mod product;
pub mod profile;
pub mod tight;

pub use pieces::{Pieces, between_supporting_lines};
pub use tight::{ClusterBound, PieceBound, PieceGeometry, PieceValues, tight_form};
