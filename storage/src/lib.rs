//! # mrvis-storage
//!
//! Conservative storage of directional functions. This crate knows nothing of
//! geometry: its input is an [`Enclosure`], a function known only up to an
//! interval `[lo, hi]` on each cell of an angular [`Domain`], and its output
//! is a stored function that answers upper and lower envelopes and window
//! extremes that are guaranteed to contain the enclosure (DESIGN.md §2.7, §4).
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod atomic;
pub mod backend;
pub mod codec;
pub mod container;
pub mod domain;
pub mod enclosure;
pub mod error;
pub mod ext;
pub mod function;
pub mod quantize;
pub mod report;
pub mod synthetic;
pub mod wire;

pub use codec::{
    AnyFunction, CodecSpec, Envelope, Plan, Precision, Target, encode, plan, plan_budget,
};
pub use domain::{ArcWindow, CellSpan, Circle, Domain};
pub use enclosure::Enclosure;
pub use error::StorageError;
pub use ext::DirectionalFunctionExt;
pub use function::DirectionalFunction;
