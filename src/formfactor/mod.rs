//! Form factors between two segments through occluders (docs/design.md §2.2, §2.4–2.9).
//!
//! - [`exact`]: the beam, the exact integrator, the clipping of long
//!   occluders and the exact reference (§2.2);
//! - [`bounds`]: the per-query pieces of Θ and the bound forms (tight,
//!   paper, profile, correlation, product) as pure functions of piece data;
//! - [`eval`]: the evaluator, one query context whose operations are
//!   RFormFactor, recombination and HFormFactor (§2.9), and the tightness
//!   report.
//!
//! The public items are re-exported here flat.

pub mod bounds;
pub mod eval;
pub mod exact;

pub use bounds::{ClusterBound, PieceBound, PieceGeometry, PieceValues, Pieces};
pub use eval::{
    BUDGET_RESERVE, BoundForm, EvalParams, EvalResult, EvalStats, H_HOPELESS, H_MAX_POINTS,
    ROUNDING_PER_TERM, TRUE_ERROR_FLOOR, TightnessRow, cluster_bound, evaluate, profile_bound,
    recombination_bound, tightness,
};
pub use exact::{
    Beam, BoxPlacement, ExactFormFactor, LocalFrame, REL_TOLERANCE, RESOLVABLE_FACTOR,
    check_resolvable, exact_form_factor, split_pair, visible_measure, visible_measure_direct,
    visible_measure_single_sweep,
};
