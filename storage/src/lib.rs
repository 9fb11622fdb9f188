#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod atomic;
pub mod backend;
pub mod codec;
mod coding;
pub mod container;
pub mod domain;
pub mod enclosure;
pub mod error;
pub mod ext;
pub mod function;
pub mod quantize;
pub mod report;
mod slack;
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
