//! Error type of the storage crate, in categories: bad parameter, bad input,
//! corrupt format, limits exceeded, unsupported, I/O.

use std::path::PathBuf;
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
    /// A file or byte stream is not what it claims to be.
    #[error("corrupt data at byte {offset}: {reason}")]
    Corrupt {
        /// Byte offset in the file or stream where the problem was found.
        offset: u64,
        /// What was expected and what was found.
        reason: String,
    },
    /// A size read from a file, or requested by a caller, exceeds a limit.
    #[error("limit exceeded: {what} is {found}, the limit is {limit}")]
    LimitExceeded {
        /// What was being sized.
        what: &'static str,
        /// The limit in force.
        limit: u64,
        /// The size found.
        found: u64,
    },
    /// A feature or version this build does not support.
    #[error("unsupported: {0}")]
    Unsupported(String),
    /// I/O failed on a named file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
}
