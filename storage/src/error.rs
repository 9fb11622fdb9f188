//! Error type of the storage crate, in categories: bad parameter, bad or
//! corrupt format, limits exceeded, unsupported, I/O.

use thiserror::Error;

/// Everything that can go wrong while encoding, decoding or reading stored
/// directional functions.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum StorageError {
    /// A caller-supplied parameter is out of range.
    #[error("bad parameter `{name}`: {reason}")]
    BadParameter {
        /// Which parameter.
        name: &'static str,
        /// What is wrong with it, with the value found.
        reason: String,
    },
    /// Input data (an enclosure) is malformed.
    #[error("bad input: {0}")]
    BadInput(String),
}
