//! The error of a damaged stored hierarchy or profile chunk.

use crate::MrvisError;

/// A [`mrvis_storage::StorageError::Corrupt`] with `reason` (the offset is
/// unknown at this level: the container has already checked its frames).
pub(crate) fn corrupt(reason: String) -> MrvisError {
    MrvisError::Storage(mrvis_storage::StorageError::Corrupt { offset: 0, reason })
}
