//! The Rice code of non-negative residuals: a unary quotient `z >> k`
//! (ones closed by a zero), then the `k` low bits, least significant bit
//! first, packed little-endian; signed residuals go through the zig-zag map
//! first. Used by the Rice-coded grids of [`crate::quantize::RiceCoded`].

/// Largest unary quotient a decoder accepts before it calls the stream
/// corrupt (a bound on the work one hostile code can cause).
const MAX_QUOTIENT: u64 = 1 << 20;

/// Bit writer, least significant bit of each byte first.
struct BitWriter {
    bytes: Vec<u8>,
    bit: usize,
}

impl BitWriter {
    fn push(&mut self, v: bool) {
        if self.bit % 8 == 0 {
            self.bytes.push(0);
        }
        if v {
            let last = self.bytes.len() - 1;
            self.bytes[last] |= 1 << (self.bit % 8);
        }
        self.bit += 1;
    }
    fn push_bits(&mut self, v: u32, n: u8) {
        for k in 0..n {
            self.push((v >> k) & 1 == 1);
        }
    }
}

/// Bit reader; every read is bounds-checked.
struct BitReader<'a> {
    bytes: &'a [u8],
    bit: usize,
}

impl BitReader<'_> {
    fn pull(&mut self) -> Option<bool> {
        let b = self.bytes.get(self.bit / 8)?;
        let v = (b >> (self.bit % 8)) & 1 == 1;
        self.bit += 1;
        Some(v)
    }
    fn pull_bits(&mut self, n: u8) -> Option<u32> {
        let mut v = 0u32;
        for k in 0..n {
            if self.pull()? {
                v |= 1 << k;
            }
        }
        Some(v)
    }
}

/// Zig-zag map of a signed residual: 0, −1, 1, −2, … to 0, 1, 2, 3, ….
pub(crate) fn zigzag(r: i64) -> u64 {
    ((r << 1) ^ (r >> 63)) as u64
}

pub(crate) fn unzigzag(z: u64) -> i64 {
    ((z >> 1) as i64) ^ -((z & 1) as i64)
}

/// The parameter `k ∈ 0..=16` with the fewest coded bits for `res`
/// (`None` only for an empty range, never in practice).
pub(crate) fn best_k(res: &[u64]) -> Option<u8> {
    let (k, _) = (0..=16u8)
        .map(|k| {
            let cost: u64 = res.iter().map(|&z| (z >> k) + 1 + u64::from(k)).sum();
            (k, cost)
        })
        .min_by_key(|&(_, c)| c)?;
    Some(k)
}

/// Rice codes `res` with parameter `k`.
pub(crate) fn encode(res: &[u64], k: u8) -> Vec<u8> {
    let mut w = BitWriter {
        bytes: Vec::new(),
        bit: 0,
    };
    for &z in res {
        for _ in 0..(z >> k) {
            w.push(true);
        }
        w.push(false);
        w.push_bits((z & ((1u64 << k) - 1)) as u32, k);
    }
    w.bytes
}

/// Reads Rice-coded values one at a time.
pub(crate) struct Reader<'a> {
    bits: BitReader<'a>,
    k: u8,
}

impl<'a> Reader<'a> {
    /// A reader of `payload` with parameter `k`.
    pub(crate) fn new(payload: &'a [u8], k: u8) -> Self {
        Self {
            bits: BitReader {
                bytes: payload,
                bit: 0,
            },
            k,
        }
    }

    /// The next value; the error says why the payload cannot hold one.
    pub(crate) fn next(&mut self) -> Result<u64, &'static str> {
        let mut q = 0u64;
        while self.bits.pull().ok_or("truncated")? {
            q += 1;
            if q > MAX_QUOTIENT {
                return Err("residual too large");
            }
        }
        let low = self.bits.pull_bits(self.k).ok_or("truncated")?;
        Ok((q << self.k) | u64::from(low))
    }

    /// Whether every byte of the payload has been read (no trailing bytes).
    pub(crate) fn at_end(&self) -> bool {
        self.bits.bit.div_ceil(8) == self.bits.bytes.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every value comes back, for every `k`, and the reader ends exactly
    /// at the end of the payload.
    #[test]
    fn round_trip_every_k() {
        let res: Vec<u64> = (0..200u64).map(|i| (i * 37) % 91).collect();
        for k in 0..=16u8 {
            let bytes = encode(&res, k);
            let mut r = Reader::new(&bytes, k);
            for &z in &res {
                assert_eq!(r.next(), Ok(z), "k {k}");
            }
            assert!(r.at_end(), "k {k}");
        }
        assert_eq!(best_k(&[0, 0, 1, 0]), Some(0));
        for r in [-3i64, -1, 0, 1, 2, i64::MAX / 2] {
            assert_eq!(unzigzag(zigzag(r)), r);
        }
    }

    /// A truncated payload is an error, never a panic or a default value.
    #[test]
    fn truncated_payload_is_an_error() {
        let bytes = encode(&[1000], 2);
        let mut r = Reader::new(&bytes[..bytes.len() - 1], 2);
        assert_eq!(r.next(), Err("truncated"));
    }
}
