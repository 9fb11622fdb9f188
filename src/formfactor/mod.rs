//! Form factors between two segments through occluders (DESIGN.md §2.2, §2.4–2.9).

pub mod beam;
mod clip_long;
pub mod exact;
pub mod integrate;

pub mod bound;
pub mod bound_correlation;
pub mod bound_paper;
pub mod bound_product;
pub mod bound_profile;
pub mod hform;
pub mod query;
pub mod recursive;
pub mod report;
