#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod error;
pub mod formfactor;
pub mod geometry;
pub mod hierarchy;
pub mod report;
pub mod scene;
pub mod stored;
pub mod visibility;

pub use error::MrvisError;
pub use geometry::{Aabb, DVec2, Interval, Segment};
pub use scene::Scene;
