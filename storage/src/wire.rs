//! The one serialisation configuration used by the whole crate: bincode 2
//! with its standard configuration (little-endian, variable-length integers)
//! through serde. `serialized_bytes()` of every stored function is the length
//! of [`to_bytes`] of it, and container records use the same encoding.

use crate::error::StorageError;
use serde::{Serialize, de::DeserializeOwned};

/// Largest single value [`from_bytes`] will decode, in bytes (bincode's own
/// allocation limit, so that a corrupt length prefix cannot allocate more).
pub const MAX_VALUE_BYTES: usize = 256 << 20;

fn config() -> impl bincode::config::Config {
    bincode::config::standard().with_limit::<MAX_VALUE_BYTES>()
}

/// Serialises `value` with the crate's configuration.
///
/// # Errors
/// [`StorageError::BadInput`] if serde refuses the value.
pub fn to_bytes<T: Serialize>(value: &T) -> Result<Vec<u8>, StorageError> {
    bincode::serde::encode_to_vec(value, config())
        .map_err(|e| StorageError::BadInput(format!("cannot serialise: {e}")))
}

/// Deserialises one value from the start of `bytes`, returning it and the
/// number of bytes read.
///
/// # Errors
/// [`StorageError::Corrupt`] if the bytes do not decode.
pub fn from_bytes<T: DeserializeOwned>(bytes: &[u8]) -> Result<(T, usize), StorageError> {
    bincode::serde::decode_from_slice(bytes, config()).map_err(|e| StorageError::Corrupt {
        offset: 0,
        reason: format!("cannot decode: {e}"),
    })
}

/// Bytes of a bincode varint holding `v` (the standard configuration's
/// integer encoding: one byte up to 250, else a tag byte and 2, 4 or 8).
#[must_use]
pub(crate) fn varint_len(v: u64) -> usize {
    match v {
        0..=250 => 1,
        251..=0xFFFF => 3,
        0x1_0000..=0xFFFF_FFFF => 5,
        _ => 9,
    }
}

/// Bytes of a bincode varint holding the signed `k` (zig-zag mapped).
#[must_use]
pub(crate) fn zigzag_len(k: i64) -> usize {
    varint_len(((k << 1) ^ (k >> 63)) as u64)
}
