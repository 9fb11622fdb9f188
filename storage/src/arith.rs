//! Dense codes, range coded: the `dense-arith` backend (issue 3, size
//! goal on step-rich functions).
//!
//! - **Stores:** like `dense-rice`, one code per cell on an ascending
//!   `bits`-wide grid `base + q · step` (one grid for both envelopes),
//!   each code chosen *inside its cell's slack band* — `[hi_c, hi_c + s_c]`
//!   for the upper envelope, `[lo_c − s_c, lo_c]` for the lower one — as
//!   close as possible to its prediction ("lazy" quantisation). The
//!   prediction residuals are coded with an adaptive binary range coder
//!   ([`coder`]), both envelopes in one stream.
//!   - Upper codes `U`: the first raw (`bits` bits), then predicted as
//!     `U_{c−1} + round(a · (U_{c−1} − U_{c−2}))` with `a ∈ {0, ¼, ½, ¾, 1}`
//!     (order 1 … order 2; the encoder tries all five and keeps the shortest).
//!   - Lower codes `L` (two-sided): predicted from the *upper* codes of the
//!     neighbouring cells, `min(U_{c−1}, U_c, U_{c+1}) − k` (`k ∈ 0..=3`,
//!     periodic indices), or from the previous gap
//!     `U_c − (U_{c−1} − L_{c−1})`, or from `L_{c−1}`. The edge predictor is
//!     the point: adjacent closed cells share their edge, so where `f` is
//!     monotone `lo_{c+1} = f(e_{c+1}) = hi_c` (increasing) or
//!     `lo_c = hi_{c+1}` (decreasing), and `lo_c ≈ min(hi_{c−1}, hi_{c+1})`
//!     except at an interior minimum. The lower envelope then costs a
//!     fraction of a bit per cell instead of as much as the upper one.
//! - **Bytes (serialised):** domain (4 for the half turn) + base and step
//!   (f32, 8) + bits (1) + predictor byte (1) + payload (length varint +
//!   bytes) + floor (1, or 5 for upper-only). The payload is what the
//!   range coder produced; there is no per-cell index.
//! - **Resident:** decoded at load time to bit-packed codes (as
//!   `dense-packed`: `⌈N · bits / 8⌉` per envelope), plus the payload,
//!   the [`WindowIndex`] (2 f32 per 16 cells) and `size_of::<Self>()`.
//! - **Access:** as bit-packed dense (`cell_of_angle`, one unaligned 4-byte
//!   read, shift, mask, one multiply-add). Decoding is sequential, once, at
//!   load.
//! - **Fails (loses):** the residuals of kink-rich functions grow like
//!   `|Δ hi| / s`, so at tight slack the upper envelope still costs
//!   `≈ log₂(|Δ hi| / s) + 2` bits per cell; no cell merging; random access
//!   needs the load-time decode.
//!
//! Every build is re-checked: the codes are decoded back from the bytes
//! and compared with the encoder's, then every cell's laws are verified via
//! the query path; a failure is an error, never a wrong function.

pub mod coder;

use crate::backend::{WindowIndex, check_circle, corrupt, floor_of, verify_cells};
use crate::codec::Envelope;
use crate::quantize::{Quantized, f32_down, feasible_codes, min_max};
use crate::{Circle, Enclosure, StorageError};
use coder::{Decoder, Encoder, ResidualModel};
use serde::{Deserialize, Serialize};

/// Number of upper-envelope predictors (`a = k/4`, `k = 0..=4`).
pub const UPPER_PREDICTORS: u8 = 5;
/// Number of lower-envelope predictors: edge minus `0..=3`, gap, order 1.
pub const LOWER_PREDICTORS: u8 = 6;

/// The serialised form of an [`ArithFunction`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArithWire {
    #[serde(with = "crate::backend::circle_wire")]
    domain: Circle,
    #[serde(with = "crate::quantize::f32_wire")]
    base: f64,
    #[serde(with = "crate::quantize::f32_wire")]
    step: f64,
    bits: u8,
    /// Upper predictor in the low nibble, lower predictor in the high one.
    predictors: u8,
    payload: Vec<u8>,
    /// `Some(min lo)` for an upper-only function (its `lower`).
    #[serde(with = "crate::quantize::opt_f32_wire")]
    floor: Option<f64>,
}

/// Range-coded dense storage; see the module documentation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ArithWire", into = "ArithWire")]
pub struct ArithFunction {
    width: f64,
    wire: ArithWire,
    hi: Quantized,
    lo: Option<Quantized>,
    index: WindowIndex,
}

impl From<ArithFunction> for ArithWire {
    fn from(f: ArithFunction) -> Self {
        f.wire
    }
}

/// Prediction of upper code `c` (`c ≥ 1`) with predictor `mode` (`a = mode/4`).
fn predict_upper(mode: u8, u: &[i64], c: usize) -> i64 {
    if c < 2 {
        return u[c - 1];
    }
    let d = u[c - 1] - u[c - 2];
    // round(mode · d / 4), ties up; `>>` on i64 is floor division by 4.
    u[c - 1] + ((i64::from(mode) * d + 2) >> 2)
}

/// Prediction of lower code `c` from all upper codes `u` and the lower
/// codes `l[..c]` with predictor `mode` (module docs).
fn predict_lower(mode: u8, u: &[i64], l: &[i64], c: usize) -> i64 {
    let n = u.len();
    match mode {
        0..=3 => {
            let prev = u[(c + n - 1) % n];
            let next = u[(c + 1) % n];
            prev.min(u[c]).min(next) - i64::from(mode)
        }
        4 if c > 0 => u[c] - (u[c - 1] - l[c - 1]),
        _ if c > 0 => l[c - 1],
        _ => u[0],
    }
}

/// The codes of the lazy path: each the prediction clamped into its band.
fn lazy_upper(mode: u8, bands: &[(i64, i64)]) -> Vec<i64> {
    let mut u = Vec::with_capacity(bands.len());
    for (c, &(a, b)) in bands.iter().enumerate() {
        let p = if c == 0 {
            a
        } else {
            predict_upper(mode, &u, c)
        };
        u.push(p.clamp(a, b));
    }
    u
}

fn lazy_lower(mode: u8, u: &[i64], bands: &[(i64, i64)]) -> Vec<i64> {
    let mut l = Vec::with_capacity(bands.len());
    for (c, &(a, b)) in bands.iter().enumerate() {
        let p = predict_lower(mode, u, &l, c);
        l.push(p.clamp(a, b));
    }
    l
}

/// Codes the upper (and lower) codes into one range-coded stream.
fn encode_stream(
    bits: u8,
    umode: u8,
    u: &[i64],
    lower: Option<(u8, &[i64])>,
) -> Result<Vec<u8>, StorageError> {
    let mut e = Encoder::new();
    let mut m = ResidualModel::default();
    if let Some(&first) = u.first() {
        e.direct_bits(first as u64, u32::from(bits));
    }
    for c in 1..u.len() {
        m.encode(&mut e, u[c] - predict_upper(umode, u, c))?;
    }
    if let Some((lmode, l)) = lower {
        let mut m = ResidualModel::default();
        for c in 0..l.len() {
            m.encode(&mut e, l[c] - predict_lower(lmode, u, l, c))?;
        }
    }
    Ok(e.finish())
}

type Codes = (Vec<i64>, Option<Vec<i64>>);

/// Decodes the codes of a wire form (every check of the module docs).
fn decode_stream(w: &ArithWire, n: usize) -> Result<Codes, StorageError> {
    let bad = |r: String| corrupt(format!("dense-arith: {r}"));
    if !(1..=16).contains(&w.bits) {
        return Err(bad(format!("grid bits {} outside 1..=16", w.bits)));
    }
    let (umode, lmode) = (w.predictors & 0x0F, w.predictors >> 4);
    let two = w.floor.is_none();
    if umode >= UPPER_PREDICTORS || lmode >= LOWER_PREDICTORS || (!two && lmode != 0) {
        return Err(bad(format!("predictor byte {:#04x}", w.predictors)));
    }
    // Every symbol costs more than 1/1024 of a byte (the most skewed
    // adaptive probability is 2033/2048, ≈ 0.0106 bits), so a stream of
    // `b` bytes cannot hold more than ≈ 755 b symbols: refuse larger cell
    // counts before allocating.
    let symbols = n * if two { 2 } else { 1 };
    if symbols > 1024 * (w.payload.len() + coder::MAX_PAD + 4) {
        return Err(bad(format!(
            "{symbols} codes cannot fit in {} payload bytes",
            w.payload.len()
        )));
    }
    let levels = (1i64 << w.bits) - 1;
    let on_grid = |v: i64| {
        if (0..=levels).contains(&v) {
            Ok(v)
        } else {
            Err(bad(format!("code {v} off the {}-bit grid", w.bits)))
        }
    };
    let mut d = Decoder::new(&w.payload)?;
    let mut m = ResidualModel::default();
    let mut u = Vec::with_capacity(n);
    u.push(d.direct_bits(u32::from(w.bits))? as i64);
    for c in 1..n {
        let r = m.decode(&mut d)?;
        u.push(on_grid(predict_upper(umode, &u, c) + r)?);
    }
    let l = if two {
        let mut m = ResidualModel::default();
        let mut l = Vec::with_capacity(n);
        for c in 0..n {
            let r = m.decode(&mut d)?;
            l.push(on_grid(predict_lower(lmode, &u, &l, c) + r)?);
        }
        Some(l)
    } else {
        None
    };
    if !d.consumed_all() {
        return Err(bad("unread payload bytes".into()));
    }
    Ok((u, l))
}

impl TryFrom<ArithWire> for ArithFunction {
    type Error = StorageError;

    fn try_from(mut wire: ArithWire) -> Result<Self, StorageError> {
        let domain = check_circle(&wire.domain)?;
        if let Some(f) = wire.floor {
            if f.is_nan() {
                return Err(corrupt("dense-arith floor is NaN".into()));
            }
        }
        let n = domain.cells();
        let (u, l) = decode_stream(&wire, n)?;
        let as_u32 = |v: &[i64]| v.iter().map(|&x| x as u32).collect::<Vec<_>>();
        let hi = Quantized::from_codes(wire.base, wire.step, wire.bits, &as_u32(&u))?;
        let lo = match &l {
            Some(l) => Some(Quantized::from_codes(
                wire.base,
                wire.step,
                wire.bits,
                &as_u32(l),
            )?),
            None => None,
        };
        wire.payload.shrink_to_fit();
        let mut f = Self {
            width: domain.cell_width(),
            wire,
            hi,
            lo,
            index: WindowIndex::default(),
        };
        f.index = WindowIndex::build(n, |c| f.upper_cell(c), |c| f.lower_cell(c));
        Ok(f)
    }
}

/// The quantisation grid of an [`ArithFunction`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum ArithGrid {
    /// `2^bits − 1` equal steps over the values' range (1..=16 bits), as
    /// bit-packed dense.
    Bits(u8),
    /// This step (rounded down to `f32`) from the smallest value, with the
    /// fewest bits (≤ 16) whose top reaches the largest: a step just below
    /// the slack, whatever the range (`Ok(None)` if 16 bits do not reach).
    Step(f64),
}

impl ArithFunction {
    /// Encodes `enc` on `grid` with the per-cell slack `allowed` (module
    /// docs).
    ///
    /// Returns `Ok(None)` if the grid is too coarse for some cell's band
    /// (or, for [`ArithGrid::Step`], needs more than 16 bits).
    ///
    /// # Errors
    /// [`StorageError::BadParameter`] for bits outside 1..=16, a step that
    /// is not finite and positive, or an `allowed` of the wrong length;
    /// [`StorageError::BadInput`] for values the quantiser refuses, or (an
    /// internal failure) if the decoded function breaks a law.
    pub fn build(
        enc: &Enclosure<Circle>,
        envelope: Envelope,
        grid: ArithGrid,
        allowed: &[f64],
    ) -> Result<Option<Self>, StorageError> {
        if allowed.len() != enc.len() {
            return Err(StorageError::BadParameter {
                name: "allowed",
                reason: format!("{} slacks for {} cells", allowed.len(), enc.len()),
            });
        }
        let two = envelope == Envelope::TwoSided;
        let (lo, hi) = (enc.lo(), enc.hi());
        let up_top: Vec<f64> = hi.iter().zip(allowed).map(|(h, s)| h + s).collect();
        let lo_bot: Vec<f64> = lo.iter().zip(allowed).map(|(l, s)| l - s).collect();
        // One ascending grid for both envelopes, from the bottom of the
        // lowest lower band (so that an enclosure with `lo = hi` still has
        // a grid point in every lower band) to the largest `hi`.
        let span = [min_max(&lo_bot).0, min_max(hi).1];
        let values: &[f64] = if two { &span } else { hi };
        let (bits, grid) = match grid {
            ArithGrid::Bits(bits) => {
                if !(1..=16).contains(&bits) {
                    return Err(StorageError::BadParameter {
                        name: "bits",
                        reason: format!("dense-arith needs 1..=16 bits, found {bits}"),
                    });
                }
                (bits, Quantized::upper(values, bits)?)
            }
            ArithGrid::Step(step) => {
                let step = if step.is_finite() && step > 0.0 {
                    f64::from(f32_down(step))
                } else {
                    0.0
                };
                if !(step.is_finite() && step > 0.0) {
                    return Err(StorageError::BadParameter {
                        name: "step",
                        reason: format!(
                            "grid step must be finite and positive (f32), found {step}"
                        ),
                    });
                }
                let (vmin, vmax) = min_max(values);
                let base = f64::from(f32_down(vmin));
                if !base.is_finite() || !vmax.is_finite() {
                    return Err(StorageError::BadInput(format!(
                        "values [{vmin}, {vmax}] outside the f32 range of grids"
                    )));
                }
                // The fewest bits whose top code reaches vmax (exact decoder).
                let Some(bits) =
                    (1..=16u8).find(|&b| base + f64::from((1u32 << b) - 1) * step >= vmax)
                else {
                    return Ok(None);
                };
                (bits, Quantized::from_codes(base, step, bits, &[])?)
            }
        };
        let Some(ub) = feasible_codes(&grid, hi, &up_top) else {
            return Ok(None);
        };
        let mut best_u: Option<(Vec<u8>, u8, Vec<i64>)> = None;
        for mode in 0..UPPER_PREDICTORS {
            let u = lazy_upper(mode, &ub);
            let s = encode_stream(bits, mode, &u, None)?;
            if best_u.as_ref().is_none_or(|b| s.len() < b.0.len()) {
                best_u = Some((s, mode, u));
            }
        }
        let Some((mut payload, umode, u)) = best_u else {
            return Ok(None);
        };
        let mut lmode = 0u8;
        let mut lcodes = None;
        if two {
            let Some(lb) = feasible_codes(&grid, &lo_bot, lo) else {
                return Ok(None);
            };
            let mut best: Option<(Vec<u8>, u8, Vec<i64>)> = None;
            for mode in 0..LOWER_PREDICTORS {
                let l = lazy_lower(mode, &u, &lb);
                let s = encode_stream(bits, umode, &u, Some((mode, &l)))?;
                if best.as_ref().is_none_or(|b| s.len() < b.0.len()) {
                    best = Some((s, mode, l));
                }
            }
            if let Some((s, mode, l)) = best {
                payload = s;
                lmode = mode;
                lcodes = Some(l);
            }
        }
        let f = Self::try_from(ArithWire {
            domain: *enc.domain(),
            base: grid.base(),
            step: grid.step(),
            bits,
            predictors: umode | (lmode << 4),
            payload,
            floor: (!two).then(|| floor_of(lo)),
        })?;
        // Defence in depth: the bytes decode to the chosen codes, and the
        // decoded function meets the laws at every cell.
        let same = |q: &Quantized, v: &[i64]| {
            v.iter()
                .enumerate()
                .all(|(i, &x)| i64::from(q.code(i)) == x)
        };
        let codes_ok = same(&f.hi, &u)
            && match (&f.lo, &lcodes) {
                (Some(q), Some(l)) => same(q, l),
                (None, None) => true,
                _ => false,
            };
        if !codes_ok {
            return Err(StorageError::BadInput(
                "internal: dense-arith stream does not decode to the chosen codes".into(),
            ));
        }
        verify_cells(&f, enc, two)?;
        Ok(Some(f))
    }

    /// Grid bits.
    #[must_use]
    pub fn bits(&self) -> u8 {
        self.wire.bits
    }

    /// Range-coded payload bytes.
    #[must_use]
    pub fn payload_len(&self) -> usize {
        self.wire.payload.len()
    }

    /// Whether `lower` is the trivially safe global floor.
    #[must_use]
    pub fn upper_only(&self) -> bool {
        self.wire.floor.is_some()
    }

    #[inline]
    fn upper_cell(&self, c: usize) -> f64 {
        if c < self.hi.len() {
            self.hi.decode(c)
        } else {
            f64::INFINITY
        }
    }

    #[inline]
    fn lower_cell(&self, c: usize) -> f64 {
        if let Some(f) = self.wire.floor {
            return f;
        }
        match &self.lo {
            Some(q) if c < q.len() => q.decode(c),
            _ => f64::NEG_INFINITY,
        }
    }

    /// Heap bytes held (the resident size less `size_of::<Self>()`).
    fn heap_bytes(&self) -> usize {
        self.wire.payload.capacity()
            + self.hi.heap_bytes()
            + self.lo.as_ref().map_or(0, Quantized::heap_bytes)
            + self.index.heap_bytes()
    }
}

crate::backend::cell_backend_function!(ArithFunction);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::DirectionalFunction;
    use crate::synthetic::canopy;

    #[test]
    fn predictors_are_exact_integer_arithmetic() {
        let u = [10i64, 14, 20];
        assert_eq!(predict_upper(0, &u, 2), 14);
        assert_eq!(predict_upper(4, &u, 2), 18);
        assert_eq!(predict_upper(2, &u, 2), 16);
        assert_eq!(predict_upper(1, &u, 2), 15);
        let d = [10i64, 6];
        assert_eq!(predict_upper(3, &d, 2), 6 - 3);
        let l = [7i64];
        assert_eq!(predict_lower(0, &u, &l, 1), 10);
        assert_eq!(predict_lower(2, &u, &l, 1), 8);
        assert_eq!(predict_lower(4, &u, &l, 1), 14 - (10 - 7));
        assert_eq!(predict_lower(5, &u, &l, 1), 7);
        assert_eq!(predict_lower(5, &u, &[], 0), 10);
    }

    #[test]
    fn resident_and_serialised_bytes_are_exact() {
        let e = canopy(300, 256, 11).unwrap();
        let allowed = vec![0.004; 256];
        for env in [Envelope::TwoSided, Envelope::UpperOnly] {
            let f = ArithFunction::build(&e, env, ArithGrid::Bits(9), &allowed)
                .unwrap()
                .unwrap();
            let bytes = crate::wire::to_bytes(&f).unwrap();
            assert_eq!(f.serialized_bytes(), bytes.len());
            let (g, used): (ArithFunction, usize) = crate::wire::from_bytes(&bytes).unwrap();
            assert_eq!(used, bytes.len());
            assert_eq!(g, f);
            let sides = if env == Envelope::TwoSided { 2 } else { 1 };
            let want = std::mem::size_of::<ArithFunction>()
                + f.payload_len()
                + sides * (256 * 9usize).div_ceil(8)
                + (256 / 16) * 2 * 4;
            assert_eq!(g.resident_bytes(), want);
            assert_eq!(f.resident_bytes(), want);
        }
    }

    #[test]
    fn too_coarse_grid_is_none_and_bad_bits_an_error() {
        let e = canopy(300, 64, 2).unwrap();
        let allowed = vec![1e-4; 64];
        assert!(
            ArithFunction::build(&e, Envelope::TwoSided, ArithGrid::Bits(2), &allowed)
                .unwrap()
                .is_none()
        );
        assert!(
            ArithFunction::build(&e, Envelope::TwoSided, ArithGrid::Bits(0), &allowed).is_err()
        );
        assert!(
            ArithFunction::build(&e, Envelope::TwoSided, ArithGrid::Bits(17), &allowed).is_err()
        );
        assert!(
            ArithFunction::build(&e, Envelope::TwoSided, ArithGrid::Bits(8), &allowed[1..])
                .is_err()
        );
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY, 1e-50] {
            assert!(
                ArithFunction::build(&e, Envelope::TwoSided, ArithGrid::Step(bad), &allowed)
                    .is_err(),
                "step {bad}"
            );
        }
        // A step needing more than 16 bits over the range: no grid.
        assert!(
            ArithFunction::build(&e, Envelope::TwoSided, ArithGrid::Step(1e-7), &allowed)
                .unwrap()
                .is_none()
        );
        // A step just below the slack fits every band.
        let f = ArithFunction::build(&e, Envelope::TwoSided, ArithGrid::Step(0.99e-4), &allowed)
            .unwrap()
            .unwrap();
        assert!(f.bits() >= 11, "{} bits", f.bits());
    }
}
