//! Outward rounding and conservative quantisation (DESIGN.md §2.7, §4).
//!
//! Every conversion here rounds in the safe direction: a value that must stay
//! an upper bound is rounded up, one that must stay a lower bound is rounded
//! down. The decoders are plain IEEE-754 expressions (`base + code · step`,
//! no fused multiply-add, which Rust never introduces on its own), so the
//! value an encoder checks is bit-for-bit the value a query returns.

use crate::StorageError;
use serde::{Deserialize, Serialize};

/// The smallest `f64` strictly above `x` (`+∞` and NaN are returned as is).
#[must_use]
pub fn next_up(x: f64) -> f64 {
    if x.is_nan() || x == f64::INFINITY {
        return x;
    }
    if x == 0.0 {
        return f64::from_bits(1);
    }
    let b = x.to_bits();
    if x > 0.0 {
        f64::from_bits(b + 1)
    } else {
        f64::from_bits(b - 1)
    }
}

/// The largest `f64` strictly below `x` (`-∞` and NaN are returned as is).
#[must_use]
pub fn next_down(x: f64) -> f64 {
    -next_up(-x)
}

fn next_up_f32(x: f32) -> f32 {
    if x.is_nan() || x == f32::INFINITY {
        return x;
    }
    if x == 0.0 {
        return f32::from_bits(1);
    }
    let b = x.to_bits();
    if x > 0.0 {
        f32::from_bits(b + 1)
    } else {
        f32::from_bits(b - 1)
    }
}

/// `x` as an `f32` that is `≥ x` (overflow goes to `+∞`).
#[must_use]
pub fn f32_up(x: f64) -> f32 {
    let y = x as f32;
    if f64::from(y) >= x { y } else { next_up_f32(y) }
}

/// `x` as an `f32` that is `≤ x` (overflow goes to `-∞`).
#[must_use]
pub fn f32_down(x: f64) -> f32 {
    -f32_up(-x)
}

/// `x − y` rounded up: a float `≥` the exact real difference (the rounded
/// difference is within half an ulp, so one step up covers it).
#[must_use]
pub fn sub_up(x: f64, y: f64) -> f64 {
    next_up(x - y)
}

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

    /// Code `i`; 0 when `i` is out of range (never panics).
    #[inline]
    #[must_use]
    pub fn get(&self, i: usize) -> u32 {
        let bits = usize::from(self.bits);
        if bits == 0 {
            return 0;
        }
        let bit = i * bits;
        let byte = bit / 8;
        let shift = bit % 8;
        let mask = (1u32 << bits) - 1;
        // Fast path: four whole bytes available (shift ≤ 7, bits ≤ 16 → 23 bits).
        if let Some(w) = self.bytes.get(byte..byte + 4) {
            let w = u32::from_le_bytes([w[0], w[1], w[2], w[3]]);
            return (w >> shift) & mask;
        }
        let mut w = 0u32;
        for k in 0..3 {
            w |= u32::from(self.bytes.get(byte + k).copied().unwrap_or(0)) << (8 * k);
        }
        (w >> shift) & mask
    }
}

/// Affine quantisation `value(i) = base + code(i) · step` with codes of a
/// fixed width, built so that every decoded value is on the safe side of
/// the value it stands for ([`Quantized::upper`] / [`Quantized::lower`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quantized {
    base: f64,
    step: f64,
    codes: PackedCodes,
}

impl Quantized {
    fn grid(values: &[f64], bits: u8, base: f64) -> Result<(f64, u32), StorageError> {
        let (vmin, vmax) = min_max(values);
        if bits == 0 || vmax <= vmin {
            return Ok((0.0, 0));
        }
        if bits > 16 {
            return Err(StorageError::BadParameter {
                name: "bits",
                reason: format!("must be in 0..=16, found {bits}"),
            });
        }
        let levels = (1u32 << bits) - 1;
        let mut step = next_up((vmax - vmin) / f64::from(levels));
        if !step.is_finite() {
            return Err(StorageError::BadInput(format!(
                "value range [{vmin}, {vmax}] too wide to quantise"
            )));
        }
        // Make the top code reach past the far end of the range.
        let far = if base == vmin { vmax } else { vmin };
        let mut guard = 0;
        while (base == vmin && base + f64::from(levels) * step < far)
            || (base != vmin && base - f64::from(levels) * step > far)
        {
            step = next_up(step * (1.0 + 4.0 * f64::EPSILON));
            guard += 1;
            if guard > 64 || !step.is_finite() {
                return Err(StorageError::BadInput(format!(
                    "cannot build a quantisation grid over [{vmin}, {vmax}]"
                )));
            }
        }
        Ok((step, levels))
    }

    /// Codes every value so that `decode(i) ≥ values[i]`. The grid runs from
    /// the minimum to the maximum of `values` in `2^bits − 1` steps; `bits = 0`
    /// (or a constant input) stores the maximum alone.
    ///
    /// # Errors
    /// [`StorageError::BadParameter`] for `bits > 16`, [`StorageError::BadInput`]
    /// for non-finite values or a range too wide to quantise.
    pub fn upper(values: &[f64], bits: u8) -> Result<Self, StorageError> {
        check_finite(values)?;
        let (vmin, vmax) = min_max(values);
        let (step, levels) = Self::grid(values, bits, vmin)?;
        if levels == 0 {
            return Ok(Self {
                base: if values.is_empty() { 0.0 } else { vmax },
                step: 0.0,
                codes: PackedCodes::pack(0, &vec![0; values.len()])?,
            });
        }
        let base = vmin;
        let mut codes = Vec::with_capacity(values.len());
        for &v in values {
            let mut q = ((v - base) / step).ceil().clamp(0.0, f64::from(levels)) as u32;
            while q < levels && base + f64::from(q) * step < v {
                q += 1;
            }
            codes.push(q);
        }
        Ok(Self {
            base,
            step,
            codes: PackedCodes::pack(bits, &codes)?,
        })
    }

    /// Codes every value so that `decode(i) ≤ values[i]` (the mirror of
    /// [`Quantized::upper`]: the grid runs down from the maximum).
    ///
    /// # Errors
    /// As [`Quantized::upper`].
    pub fn lower(values: &[f64], bits: u8) -> Result<Self, StorageError> {
        check_finite(values)?;
        let (vmin, vmax) = min_max(values);
        let (step, levels) = Self::grid(values, bits, vmax)?;
        if levels == 0 {
            return Ok(Self {
                base: if values.is_empty() { 0.0 } else { vmin },
                step: 0.0,
                codes: PackedCodes::pack(0, &vec![0; values.len()])?,
            });
        }
        // decode = base + q·step with a negative step: the grid descends.
        let base = vmax;
        let step = -step;
        let mut codes = Vec::with_capacity(values.len());
        for &v in values {
            let mut q = ((v - base) / step).ceil().clamp(0.0, f64::from(levels)) as u32;
            while q < levels && base + f64::from(q) * step > v {
                q += 1;
            }
            codes.push(q);
        }
        Ok(Self {
            base,
            step,
            codes: PackedCodes::pack(bits, &codes)?,
        })
    }

    /// Decoded value `i` (`base` when `i` is out of range).
    #[inline]
    #[must_use]
    pub fn decode(&self, i: usize) -> f64 {
        self.base + f64::from(self.codes.get(i)) * self.step
    }

    /// Number of values.
    #[must_use]
    pub fn len(&self) -> usize {
        self.codes.len()
    }

    /// Whether there are no values.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.codes.is_empty()
    }

    /// Code width.
    #[must_use]
    pub fn bits(&self) -> u8 {
        self.codes.bits()
    }

    /// Quantisation step (negative for a [`Quantized::lower`] grid).
    #[must_use]
    pub fn step(&self) -> f64 {
        self.step
    }

    /// Heap bytes held.
    #[must_use]
    pub fn heap_bytes(&self) -> usize {
        self.codes.heap_bytes()
    }

    /// Releases spare capacity.
    pub fn shrink(&mut self) {
        self.codes.shrink();
    }

    /// Checks a deserialised value: finite base and step, consistent codes.
    ///
    /// # Errors
    /// [`StorageError::Corrupt`].
    pub fn validate(&self) -> Result<(), StorageError> {
        self.codes.validate()?;
        let top = self.base + f64::from((1u32 << self.codes.bits()) - 1) * self.step;
        if !(self.base.is_finite() && self.step.is_finite() && top.is_finite()) {
            return Err(StorageError::Corrupt {
                offset: 0,
                reason: format!(
                    "quantiser base {} / step {} not finite",
                    self.base, self.step
                ),
            });
        }
        Ok(())
    }
}

/// Quantised coefficients `value(i) = k[i] · step` (`k` serialised as
/// zig-zag varints: one byte while `|k| ≤ 125`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct QuantCoeffs {
    step: f64,
    k: Vec<i32>,
}

impl QuantCoeffs {
    /// Rounds each value to the nearest multiple of `step` (`step > 0`).
    ///
    /// # Errors
    /// [`StorageError::BadParameter`] if `step` is not finite and positive or
    /// a quotient exceeds the `i32` range.
    pub fn quantize(values: &[f64], step: f64) -> Result<Self, StorageError> {
        if !(step.is_finite() && step > 0.0) {
            return Err(StorageError::BadParameter {
                name: "coeff_step",
                reason: format!("must be finite and positive, found {step}"),
            });
        }
        let mut k = Vec::with_capacity(values.len());
        for &v in values {
            let q = (v / step).round();
            if q.is_nan() || q.abs() >= f64::from(i32::MAX) {
                return Err(StorageError::BadParameter {
                    name: "coeff_step",
                    reason: format!("step {step} too small for coefficient {v}"),
                });
            }
            k.push(q as i32);
        }
        Ok(Self { step, k })
    }

    /// The step.
    #[must_use]
    pub fn step(&self) -> f64 {
        self.step
    }

    /// Number of coefficients.
    #[must_use]
    pub fn len(&self) -> usize {
        self.k.len()
    }

    /// Whether there are none.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.k.is_empty()
    }

    /// Dequantised coefficient `i`.
    #[must_use]
    pub fn value(&self, i: usize) -> f64 {
        f64::from(self.k.get(i).copied().unwrap_or(0)) * self.step
    }

    /// Heap bytes held.
    #[must_use]
    pub fn heap_bytes(&self) -> usize {
        self.k.capacity() * std::mem::size_of::<i32>()
    }

    /// Releases spare capacity.
    pub fn shrink(&mut self) {
        self.k.shrink_to_fit();
    }

    /// All dequantised coefficients.
    #[must_use]
    pub fn values(&self) -> Vec<f64> {
        (0..self.k.len()).map(|i| self.value(i)).collect()
    }

    /// Checks a deserialised value.
    ///
    /// # Errors
    /// [`StorageError::Corrupt`] if the step is not finite and positive.
    pub fn validate(&self) -> Result<(), StorageError> {
        if !(self.step.is_finite() && self.step > 0.0) {
            return Err(StorageError::Corrupt {
                offset: 0,
                reason: format!("coefficient step {} not finite and positive", self.step),
            });
        }
        Ok(())
    }
}

/// Minimum and maximum of a slice (`(+∞, −∞)` when empty).
#[must_use]
pub fn min_max(values: &[f64]) -> (f64, f64) {
    values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        })
}

fn check_finite(values: &[f64]) -> Result<(), StorageError> {
    if let Some((i, v)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(StorageError::BadInput(format!(
            "value {i} is not finite: {v}"
        )));
    }
    Ok(())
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
        }
        assert!(PackedCodes::pack(3, &[8]).is_err());
        assert!(PackedCodes::pack(17, &[0]).is_err());
    }

    #[test]
    fn quantized_is_outward() {
        let vals: Vec<f64> = (0..200)
            .map(|i| ((i as f64) * 0.37).sin() * 3.0 + 0.1)
            .collect();
        for bits in 0..=16u8 {
            let u = Quantized::upper(&vals, bits).unwrap();
            let l = Quantized::lower(&vals, bits).unwrap();
            u.validate().unwrap();
            l.validate().unwrap();
            for (i, &v) in vals.iter().enumerate() {
                assert!(u.decode(i) >= v, "bits {bits}: {} < {v}", u.decode(i));
                assert!(l.decode(i) <= v, "bits {bits}: {} > {v}", l.decode(i));
                if bits >= 4 {
                    let w = 6.0 / f64::from((1u32 << bits) - 1);
                    assert!(u.decode(i) - v <= w * 1.01 && v - l.decode(i) <= w * 1.01);
                }
            }
        }
        assert!(Quantized::upper(&[f64::MAX, -f64::MAX], 4).is_err());
        assert!(Quantized::upper(&[f64::NAN], 4).is_err());
    }

    #[test]
    fn outward_helpers() {
        for x in [0.1f64, -0.1, 1e-40, -1e-40, 3.4e38, 1e39, -1e39, 0.0, 1.0] {
            assert!(f64::from(f32_up(x)) >= x);
            assert!(f64::from(f32_down(x)) <= x);
            assert!(next_up(x) > x && next_down(x) < x);
        }
        let (a, b) = (0.1f64, 0.3f64);
        assert!(sub_up(b, a) >= 0.2);
    }
}
