//! Limits on every size a container reader takes from a file.

use crate::error::StorageError;

/// Upper bounds on the sizes a [`ContainerReader`](super::ContainerReader)
/// accepts from a file (and a [`ContainerWriter`](super::ContainerWriter)
/// refuses to exceed, so that what it writes can be read back with the same
/// limits). Every size read from a file is checked against these and against
/// the actual file length before anything is allocated for it, so a corrupt
/// or hostile file costs at most about `max_file_bytes + max_frame_bytes`
/// of memory.
///
/// The defaults suit a precomputed object of a few million clusters; raise a
/// field explicitly for larger files.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub struct Limits {
    /// Largest file (total container length) in bytes. Default 1 GiB.
    pub max_file_bytes: u64,
    /// Largest header body in bytes. Default 1 MiB.
    pub max_header_bytes: u32,
    /// Most frames. Default 2²⁰.
    pub max_frames: u32,
    /// Largest uncompressed frame in bytes (the capacity given to zstd).
    /// Default 64 MiB.
    pub max_frame_bytes: u64,
    /// Most records in one frame. Default 2²⁰.
    pub max_records_per_frame: u32,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_file_bytes: 1 << 30,
            max_header_bytes: 1 << 20,
            max_frames: 1 << 20,
            max_frame_bytes: 64 << 20,
            max_records_per_frame: 1 << 20,
        }
    }
}

impl Limits {
    /// Returns `self` with `max_file_bytes` set.
    #[must_use]
    pub fn with_max_file_bytes(mut self, bytes: u64) -> Self {
        self.max_file_bytes = bytes;
        self
    }

    /// Returns `self` with `max_header_bytes` set.
    #[must_use]
    pub fn with_max_header_bytes(mut self, bytes: u32) -> Self {
        self.max_header_bytes = bytes;
        self
    }

    /// Returns `self` with `max_frames` set.
    #[must_use]
    pub fn with_max_frames(mut self, frames: u32) -> Self {
        self.max_frames = frames;
        self
    }

    /// Returns `self` with `max_frame_bytes` set.
    #[must_use]
    pub fn with_max_frame_bytes(mut self, bytes: u64) -> Self {
        self.max_frame_bytes = bytes;
        self
    }

    /// Returns `self` with `max_records_per_frame` set.
    #[must_use]
    pub fn with_max_records_per_frame(mut self, records: u32) -> Self {
        self.max_records_per_frame = records;
        self
    }

    /// `Ok` if `found <= limit`, else [`StorageError::LimitExceeded`].
    pub(crate) fn check(what: &'static str, found: u64, limit: u64) -> Result<(), StorageError> {
        if found > limit {
            Err(StorageError::LimitExceeded { what, limit, found })
        } else {
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_names_the_size_and_the_limit() {
        assert!(Limits::check("x", 5, 5).is_ok());
        let e = Limits::check("frame count", 6, 5).unwrap_err();
        assert!(matches!(
            e,
            StorageError::LimitExceeded {
                what: "frame count",
                limit: 5,
                found: 6
            }
        ));
    }

    #[test]
    fn builders_set_their_field_only() {
        let l = Limits::default().with_max_frames(3);
        assert_eq!(l.max_frames, 3);
        assert_eq!(l.max_file_bytes, Limits::default().max_file_bytes);
    }
}
