#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod auto;
pub mod batch;
pub mod error;
pub mod formfactor;
pub mod geometry;
pub mod hierarchy;
pub mod report;
pub mod rounding;
pub mod scene;
pub mod stored;
pub mod visibility;

pub use error::MrvisError;
pub use geometry::{Aabb, DVec2, Interval, Segment};
pub use scene::Scene;

// The workflow, flat (README "Entry points").
pub use auto::{Auto, AutoBuild, build_auto};
pub use batch::{Pair, evaluate_many, exact_many};
pub use formfactor::{BoundForm, EvalParams, EvalResult, EvalStats, evaluate};
pub use formfactor::{ExactFormFactor, exact_form_factor};
pub use mrvis_storage::{AnyFunction, CodecSpec};
pub use report::choose::{Choice, Constraint, Quantity, choose};
pub use report::measure::measure_all;
pub use scene::generate::{
    CanopyParams, PaperParams, PaperSetup, PeriodicParams, canopy, paper, periodic,
};
pub use scene::load_scene;
pub use stored::{StoreParams, StoredHierarchy, build_stored};
