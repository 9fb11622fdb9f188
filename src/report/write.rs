//! Atomic writes of report files (tables, CSV, SVG charts).

use crate::MrvisError;
use std::path::Path;

/// Writes a text file atomically (temporary file, then rename).
///
/// # Errors
/// [`MrvisError::Storage`] wrapping the I/O error, which names the path.
pub fn write_text(path: &Path, text: &str) -> Result<(), MrvisError> {
    mrvis_storage::write_atomic(path, text.as_bytes())?;
    Ok(())
}
