//! The library's error type, in categories: bad parameter, bad input file,
//! unsupported configuration, storage, I/O.

use std::path::PathBuf;
use thiserror::Error;

/// Everything that can go wrong in the `mrvis` crate.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum MrvisError {
    /// A caller-supplied parameter is out of range.
    #[error("bad parameter `{name}`: {reason}")]
    BadParameter {
        /// Which parameter.
        name: &'static str,
        /// What is wrong with it, with the value found.
        reason: String,
    },
    /// Degenerate or non-finite geometry.
    #[error("bad geometry: {0}")]
    BadGeometry(String),
    /// A scene file could not be parsed.
    #[error("{path}:{line}: {reason}")]
    SceneSyntax {
        /// The file.
        path: PathBuf,
        /// 1-based line number (0 when the error concerns the whole file).
        line: usize,
        /// What is wrong, with what was found.
        reason: String,
    },
    /// A configuration the exact machinery cannot handle; never a wrong number.
    #[error("unsupported configuration: {0}")]
    Unsupported(String),
    /// Storage (encoding, decoding, container) failed.
    #[error(transparent)]
    Storage(#[from] mrvis_storage::StorageError),
    /// A check found a violation (a stored function below its exact
    /// enclosure, an error above its bound); the message is the report.
    #[error("validation failed: {0}")]
    Validation(String),
    /// I/O failed on a named file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
}
