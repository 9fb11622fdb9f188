//! Fixed-width unsigned codes, bit-packed little-endian ([`PackedCodes`]):
//! the random-access form of every quantised sequence.

use crate::error::StorageError;
use serde::{Deserialize, Serialize};

/// Fixed-width unsigned codes, bit-packed little-endian into bytes.
///
/// Width 0 stores nothing (every code is 0). Serialised as the width (1
/// byte), the count (varint) and `⌈count · bits / 8⌉` bytes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PackedCodes {
    bits: u8,
    len: u32,
    bytes: Vec<u8>,
}

impl PackedCodes {
    /// Packs `codes`, each of which must fit in `bits` bits.
    ///
    /// # Errors
    /// [`StorageError::BadParameter`] if `bits > 16` or a code does not fit.
    pub fn pack(bits: u8, codes: &[u32]) -> Result<Self, StorageError> {
        if bits > 16 {
            return Err(StorageError::BadParameter {
                name: "bits",
                reason: format!("must be in 0..=16, found {bits}"),
            });
        }
        let limit = 1u64 << bits;
        let nbits = codes.len() * usize::from(bits);
        let mut bytes = vec![0u8; nbits.div_ceil(8)];
        for (i, &c) in codes.iter().enumerate() {
            if u64::from(c) >= limit {
                return Err(StorageError::BadParameter {
                    name: "codes",
                    reason: format!("code {c} at {i} does not fit in {bits} bits"),
                });
            }
            let bit = i * usize::from(bits);
            for k in 0..usize::from(bits) {
                if (c >> k) & 1 == 1 {
                    let b = bit + k;
                    bytes[b / 8] |= 1 << (b % 8);
                }
            }
        }
        let len = u32::try_from(codes.len()).map_err(|_| StorageError::BadParameter {
            name: "codes",
            reason: format!("at most 2^32 − 1 codes, found {}", codes.len()),
        })?;
        Ok(Self { bits, len, bytes })
    }

    /// Checks a deserialised value.
    ///
    /// # Errors
    /// [`StorageError::Corrupt`] if the width exceeds 16 or the byte count
    /// does not match.
    pub fn validate(&self) -> Result<(), StorageError> {
        let need = (self.len as usize * usize::from(self.bits)).div_ceil(8);
        if self.bits > 16 || self.bytes.len() != need {
            return Err(StorageError::Corrupt {
                offset: 0,
                reason: format!(
                    "packed codes: {} codes of {} bits need {need} bytes, found {}",
                    self.len,
                    self.bits,
                    self.bytes.len()
                ),
            });
        }
        Ok(())
    }

    /// Number of codes.
    #[must_use]
    pub fn len(&self) -> usize {
        self.len as usize
    }

    /// Whether there are no codes.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Code width in bits.
    #[must_use]
    pub fn bits(&self) -> u8 {
        self.bits
    }

    /// Heap bytes held.
    #[must_use]
    pub fn heap_bytes(&self) -> usize {
        self.bytes.capacity()
    }

    /// Releases spare capacity (so that resident sizes are exact and small).
    pub fn shrink(&mut self) {
        self.bytes.shrink_to_fit();
    }

    /// Byte `i` of the packed codes (code `i` when `bits == 8`).
    #[inline]
    #[must_use]
    pub(crate) fn byte(&self, i: usize) -> Option<u8> {
        self.bytes.get(i).copied()
    }

    /// Code `i`; 0 when `i` is out of range (never panics).
    ///
    /// One path for every width: the four bytes from the code's first byte
    /// (a code of ≤ 16 bits at a bit offset ≤ 7 fits in 23 bits), shifted
    /// and masked; only the last codes, whose four bytes would pass the
    /// end, and width 0 (no bytes) take a slower tail path.
    #[inline]
    #[must_use]
    pub fn get(&self, i: usize) -> u32 {
        if i >= self.len as usize {
            return 0;
        }
        // i < len < 2^32 and bits ≤ 16: no overflow.
        let bit = i * usize::from(self.bits);
        let byte = bit / 8;
        match self.bytes.get(byte..byte + 4) {
            Some(w) => {
                let w = u32::from_le_bytes([w[0], w[1], w[2], w[3]]);
                (w >> (bit % 8)) & ((1u32 << self.bits) - 1)
            }
            None => self.get_tail(i),
        }
    }

    /// [`PackedCodes::get`] for a code whose four bytes from its first
    /// byte pass the end of the buffer (missing bytes read as zero).
    #[cold]
    #[inline(never)]
    fn get_tail(&self, i: usize) -> u32 {
        let bits = usize::from(self.bits);
        if bits == 0 || i >= self.len as usize {
            return 0;
        }
        let bit = i * bits;
        let byte = bit / 8;
        let mut w = 0u32;
        for k in 0..3 {
            w |= u32::from(self.bytes.get(byte + k).copied().unwrap_or(0)) << (8 * k);
        }
        (w >> (bit % 8)) & ((1u32 << bits) - 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packed_round_trip_all_widths() {
        for bits in 0..=16u8 {
            let max = if bits == 0 { 0 } else { (1u32 << bits) - 1 };
            let codes: Vec<u32> = (0..97u32).map(|i| (i * 2_654_435_761) & max).collect();
            let p = PackedCodes::pack(bits, &codes).unwrap();
            p.validate().unwrap();
            for (i, &c) in codes.iter().enumerate() {
                assert_eq!(p.get(i), c, "bits {bits} code {i}");
            }
            for i in [codes.len(), codes.len() + 3, usize::MAX / 32] {
                assert_eq!(p.get(i), 0, "bits {bits}: out of range {i}");
            }
        }
        assert!(PackedCodes::pack(3, &[8]).is_err());
        assert!(PackedCodes::pack(17, &[0]).is_err());
    }
}
