//! Truncated Fourier series on the circle (the 2D counterpart of spherical
//! harmonics), least-squares fit, with conservative per-block offsets that
//! are valid at every angle, not only at the sample points.
//!
//! # The fit
//! For period `P` (π for line directions) and `ω = 2π/P`,
//! `f(θ) = a₀ + Σ_{k=1}^{K} (a_k cos kωθ + b_k sin kωθ)`, fitted by least
//! squares to the signal (`hi`, or the midpoint when two-sided) at the cell
//! centres `t_c = (c + ½) P/N`. For `K < N/2` equispaced samples make the
//! normal equations diagonal, so the fit is the discrete Fourier projection
//! `a_k = (2/N) Σ s_c cos kωt_c`, `b_k = (2/N) Σ s_c sin kωt_c`, `a₀ = mean`.
//! The coefficients are quantised to multiples of `coeff_step`.
//!
//! # Two evaluation modes
//! By default (`continuous = false`) a query at θ evaluates the series at
//! the centre `t_c` of θ's cell: the answer is constant on the cell, the
//! offsets are computed from exactly the values queries return, and the
//! laws are checked at every cell when the function is built. With
//! `continuous = true` the series is evaluated at θ itself, which needs the
//! between-sample argument below and costs slack `≈ |f′| · w`; it exists
//! to measure that cost honestly (the contract is per cell, so it buys
//! nothing).
//!
//! # Why the continuous offsets hold between samples
//! A query at θ in cell `c` evaluates `f` at θ itself. With `h = w/2`
//! (`w` the cell width, widened by 10⁻⁹ relative for the rounding of the
//! cell mapping), Taylor's theorem with remainder gives, for `|θ − t_c| ≤ h`,
//!
//! `f(θ) ≥ f(t_c) − |f′(t_c)| h − M₂ h²/2`,  `M₂ = ω² Σ k² (|a_k| + |b_k|) ≥ sup |f″|`
//!
//! (each term `a cos + b sin` has amplitude `√(a² + b²) ≤ |a| + |b|`). This
//! is the exact form, for our parametrisation, of the Bernstein argument:
//! Bernstein's inequality `‖f″‖ ≤ (Kω)² ‖f − a₀‖∞` would give a bound of
//! the same order; the direct coefficient sum is never larger than
//! `(Kω)² Σ(|a_k|+|b_k|)`. The per-cell deviation
//! `dev_c = |f′(t_c)| h + M₂h²/2 + 2m`, where `m = 64 (K+2)² ε Σ|coef|`
//! covers the floating-point error of the Clenshaw evaluation (its error
//! grows as O(K² ε Σ|coef|), Oliver 1977) on both sides. The upward offset
//! of a block is `max_c (hi_c − f̂(t_c) + dev_c)`, so
//! `f̂(θ) + up ≥ f(θ) − m + up ≥ hi_c`.
//!
//! - **Stores:** `K`, `2K + 1` quantised coefficients (zig-zag varints),
//!   [`BlockOffsets`], floor.
//! - **Bytes:** ≈ 13 + 1–5 + 9 + (2K+1)·(1..3) + offsets.
//!
//!   **Resident:** the struct + `2K + 1` `f64` + the window table.
//! - **Access:** one `sin_cos`, `2K` multiply-adds (Clenshaw), one offset.
//! - **Fails (loses):** Gibbs: at a jump the truncated series overshoots
//!   and rings by about half the jump whatever `K`, and `|f′|` is large there,
//!   so the offsets (hence the slack) of the blocks holding steps stay large.
//!   Per-block offsets confine the damage to the blocks around each jump.

use super::{BlockOffsets, WindowIndex, check_circle, corrupt, requirements};
use crate::codec::Envelope;
use crate::quantize::QuantCoeffs;
use crate::{ArcWindow, Circle, DirectionalFunction, Enclosure, StorageError};
use serde::{Deserialize, Serialize};

/// Parameters of a harmonic encoding, as chosen by a [`Plan`](crate::codec::Plan).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HarmonicParams {
    /// Number of harmonics `K` (`2K < N`).
    pub terms: u32,
    /// Quantisation step of the coefficients.
    pub coeff_step: f64,
    /// log₂ of the offset block length.
    pub block_shift: u8,
    /// Bits per stored offset.
    pub offset_bits: u8,
    /// Evaluate the series at the query angle itself (`true`, offsets by
    /// the Taylor/Bernstein bound of the module docs) or at the centre of
    /// the query's cell (`false`: the answer is constant per cell, the
    /// offsets are exact and checked at every cell, no derivative term).
    pub continuous: bool,
}

/// The serialised form of a [`HarmonicFunction`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HarmonicWire {
    #[serde(with = "super::circle_wire")]
    domain: Circle,
    continuous: bool,
    terms: u32,
    coeffs: QuantCoeffs,
    offsets: BlockOffsets,
    #[serde(with = "crate::quantize::opt_f32_wire")]
    floor: Option<f64>,
}

/// A truncated-Fourier directional function; see the module documentation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "HarmonicWire", into = "HarmonicWire")]
pub struct HarmonicFunction {
    /// Cell width (cached for the query path).
    width: f64,
    wire: HarmonicWire,
    omega: f64,
    a0: f64,
    ab: Vec<(f64, f64)>,
    index: WindowIndex,
}

impl From<HarmonicFunction> for HarmonicWire {
    fn from(f: HarmonicFunction) -> Self {
        f.wire
    }
}

/// Least-squares (discrete Fourier) fit of `s` at the cell centres:
/// `[a0, a1, b1, …, aK, bK]`.
#[must_use]
pub fn fit(domain: &Circle, s: &[f64], terms: usize) -> Vec<f64> {
    let n = s.len();
    let omega = std::f64::consts::TAU / domain.period();
    let w = domain.cell_width();
    let mut out = Vec::with_capacity(2 * terms + 1);
    out.push(s.iter().sum::<f64>() / n as f64);
    for k in 1..=terms {
        let (mut a, mut b) = (0.0, 0.0);
        for (c, &v) in s.iter().enumerate() {
            let (sn, cs) = (k as f64 * omega * (c as f64 + 0.5) * w).sin_cos();
            a += v * cs;
            b += v * sn;
        }
        out.push(2.0 * a / n as f64);
        out.push(2.0 * b / n as f64);
    }
    out
}

/// `(sin x, cos x)` by quadrant reduction (Cody–Waite, π/2 in two parts)
/// and Taylor polynomials to degree 13/14 on `|r| ≤ π/4` (truncation error
/// < 3·10⁻¹⁴). Pure IEEE arithmetic, so bit-identical across platforms —
/// unlike libm. Accuracy only affects the quality of the fit, never the
/// laws: centre-mode offsets are computed from these very values.
#[inline]
#[must_use]
pub fn sin_cos_poly(x: f64) -> (f64, f64) {
    const PIO2_HI: f64 = 1.570_796_326_734_125_6;
    const PIO2_LO: f64 = 6.077_100_506_506_192e-11;
    let k = (x * std::f64::consts::FRAC_2_PI).round();
    let r = (x - k * PIO2_HI) - k * PIO2_LO;
    let r2 = r * r;
    let s = r + r
        * r2
        * (-1.0 / 6.0
            + r2 * (1.0 / 120.0
                + r2 * (-1.0 / 5040.0
                    + r2 * (1.0 / 362_880.0
                        + r2 * (-1.0 / 39_916_800.0 + r2 * (1.0 / 6_227_020_800.0))))));
    let c = 1.0
        + r2 * (-0.5
            + r2 * (1.0 / 24.0
                + r2 * (-1.0 / 720.0
                    + r2 * (1.0 / 40_320.0
                        + r2 * (-1.0 / 3_628_800.0
                            + r2 * (1.0 / 479_001_600.0 + r2 * (-1.0 / 87_178_291_200.0)))))));
    match (k as i64).rem_euclid(4) {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// Half the cell width, widened for the rounding of the cell mapping.
pub(crate) fn half_width(domain: &Circle) -> f64 {
    0.5 * domain.cell_width() * (1.0 + 1e-9)
}

/// `(M₂, m)`: the second-derivative bound and the evaluation-error margin
/// for coefficients `[a0, a1, b1, …]` (module docs).
pub(crate) fn bounds(coef: &[f64], omega: f64) -> (f64, f64) {
    let terms = coef.len().saturating_sub(1) / 2;
    let mut m2 = 0.0;
    let mut sum = coef.first().map_or(0.0, |a| a.abs());
    for k in 1..=terms {
        let r = coef[2 * k - 1].abs() + coef[2 * k].abs();
        m2 += (k * k) as f64 * r;
        sum += r;
    }
    let m2 = m2 * omega * omega * (1.0 + 1e-12);
    let kk = (terms + 2) as f64;
    (m2, 64.0 * kk * kk * f64::EPSILON * sum + f64::MIN_POSITIVE)
}

impl TryFrom<HarmonicWire> for HarmonicFunction {
    type Error = StorageError;

    fn try_from(mut wire: HarmonicWire) -> Result<Self, StorageError> {
        let domain = check_circle(&wire.domain)?;
        let n = domain.cells();
        let k = wire.terms as usize;
        if 2 * k >= n.max(1) && k > 0 {
            return Err(corrupt(format!(
                "{k} harmonics for {n} cells (need 2K < N)"
            )));
        }
        wire.coeffs.validate()?;
        if wire.coeffs.len() != 2 * k + 1 {
            return Err(corrupt(format!(
                "{} coefficients for {k} harmonics",
                wire.coeffs.len()
            )));
        }
        wire.offsets.validate(n)?;
        if wire.offsets.two_sided() == wire.floor.is_some() {
            return Err(corrupt("harmonic: floor present iff upper-only".into()));
        }
        if wire.floor.is_some_and(f64::is_nan) {
            return Err(corrupt("harmonic floor is NaN".into()));
        }
        wire.coeffs.shrink();
        wire.offsets.shrink();
        let v = wire.coeffs.values();
        let a0 = v[0];
        let ab: Vec<(f64, f64)> = (1..=k).map(|j| (v[2 * j - 1], v[2 * j])).collect();
        let omega = std::f64::consts::TAU / domain.period();
        let mut f = Self {
            width: domain.cell_width(),
            wire,
            omega,
            a0,
            ab,
            index: WindowIndex::default(),
        };
        let w = domain.cell_width();
        f.index = WindowIndex::build(
            n,
            |c| f.upper((c as f64 + 0.5) * w),
            |c| f.lower((c as f64 + 0.5) * w),
        );
        Ok(f)
    }
}

impl HarmonicFunction {
    /// Encodes `enc` with the given parameters.
    ///
    /// # Errors
    /// [`StorageError::BadParameter`] if `2K ≥ N` (for `K > 0`) or the step
    /// or bit widths are invalid.
    pub fn build(
        enc: &Enclosure<Circle>,
        envelope: Envelope,
        p: &HarmonicParams,
    ) -> Result<Self, StorageError> {
        let n = enc.len();
        let k = p.terms as usize;
        if k > 0 && 2 * k >= n {
            return Err(StorageError::BadParameter {
                name: "terms",
                reason: format!("need 2K < N = {n}, found K = {k}"),
            });
        }
        let d = *enc.domain();
        let s = super::fit_signal(enc, envelope);
        let coeffs = QuantCoeffs::quantize(&fit(&d, &s, k), p.coeff_step)?;
        let two = envelope == Envelope::TwoSided;
        let floor = (!two).then(|| super::floor_of(enc.lo()));
        let mut wire = HarmonicWire {
            domain: d,
            continuous: p.continuous,
            terms: p.terms,
            coeffs,
            offsets: BlockOffsets::fit(
                p.block_shift,
                &vec![0.0; n],
                two.then_some(&vec![0.0; n][..]),
                0,
            )?,
            floor,
        };
        let f = Self::try_from(wire.clone())?;
        let (g, dev) = f.base_and_dev();
        let (up, down) = requirements(&g, &dev, enc.lo(), enc.hi(), two);
        wire.offsets = BlockOffsets::fit(p.block_shift, &up, down.as_deref(), p.offset_bits)?;
        let f = Self::try_from(wire)?;
        super::verify_cells(&f, enc, two)?;
        Ok(f)
    }

    /// Per cell: the computed `f̂(t_c)` and the deviation bound `dev_c`.
    pub(crate) fn base_and_dev(&self) -> (Vec<f64>, Vec<f64>) {
        let d = &self.wire.domain;
        let n = d.cells();
        let w = d.cell_width();
        let h = half_width(d);
        let coef = self.wire.coeffs.values();
        let (m2, m) = bounds(&coef, self.omega);
        let mut g = Vec::with_capacity(n);
        let mut dev = Vec::with_capacity(n);
        for c in 0..n {
            let t = (c as f64 + 0.5) * w;
            g.push(self.eval(t));
            if self.wire.continuous {
                let fp = self.derivative(t);
                dev.push((fp.abs() * (1.0 + 1e-9)) * h + 0.5 * m2 * h * h + 2.0 * m);
            } else {
                dev.push(0.0);
            }
        }
        (g, dev)
    }

    fn derivative(&self, t: f64) -> f64 {
        let mut s = 0.0;
        for (j, &(a, b)) in self.ab.iter().enumerate() {
            let k = (j + 1) as f64 * self.omega;
            let (sn, cs) = (k * t).sin_cos();
            s += k * (b * cs - a * sn);
        }
        s
    }

    /// `f̂(t)` by Clenshaw's recurrence, `t` already wrapped into `[0, P)`.
    #[inline]
    fn eval(&self, t: f64) -> f64 {
        let x = self.omega * t;
        // Centre mode: pure IEEE arithmetic, identical on every platform, so
        // the values checked at build time are the values queries return.
        let (s1, c1) = if self.wire.continuous {
            x.sin_cos()
        } else {
            sin_cos_poly(x)
        };
        let two_c = 2.0 * c1;
        let (mut u1, mut u2, mut v1, mut v2) = (0.0, 0.0, 0.0, 0.0);
        for &(a, b) in self.ab.iter().rev() {
            // (a − u₂) first: the dependent path is one multiply-add.
            let u0 = (a - u2) + two_c * u1;
            u2 = u1;
            u1 = u0;
            let v0 = (b - v2) + two_c * v1;
            v2 = v1;
            v1 = v0;
        }
        self.a0 + (u1 * c1 - u2) + v1 * s1
    }

    /// Where the series is evaluated for a query at `theta` in cell `c`.
    #[inline]
    fn point(&self, theta: f64, c: usize) -> f64 {
        let d = &self.wire.domain;
        if self.wire.continuous {
            d.wrap(theta)
        } else {
            (c as f64 + 0.5) * d.cell_width()
        }
    }

    /// Whether the series is evaluated at the query angle (else at the
    /// cell centre).
    #[must_use]
    pub fn continuous(&self) -> bool {
        self.wire.continuous
    }

    /// Number of harmonics `K`.
    #[must_use]
    pub fn terms(&self) -> u32 {
        self.wire.terms
    }

    /// The stored offsets.
    #[must_use]
    pub fn offsets(&self) -> &BlockOffsets {
        &self.wire.offsets
    }
}

impl DirectionalFunction for HarmonicFunction {
    type Domain = Circle;

    fn domain(&self) -> &Circle {
        &self.wire.domain
    }

    #[inline]
    fn upper(&self, theta: f64) -> f64 {
        if !theta.is_finite() {
            return f64::INFINITY;
        }
        let d = &self.wire.domain;
        let c = super::cell_index(d, self.width, theta);
        self.eval(self.point(theta, c)) + self.wire.offsets.up(c)
    }

    #[inline]
    fn lower(&self, theta: f64) -> f64 {
        if let Some(f) = self.wire.floor {
            return f;
        }
        if !theta.is_finite() {
            return f64::NEG_INFINITY;
        }
        let d = &self.wire.domain;
        let c = super::cell_index(d, self.width, theta);
        self.eval(self.point(theta, c)) - self.wire.offsets.down(c)
    }

    fn max_over(&self, w: ArcWindow) -> f64 {
        let d = &self.wire.domain;
        let cw = d.cell_width();
        self.index
            .max_over(d.cells(), d.span(w), |c| self.upper((c as f64 + 0.5) * cw))
    }

    fn min_over(&self, w: ArcWindow) -> f64 {
        if let Some(f) = self.wire.floor {
            return f;
        }
        let d = &self.wire.domain;
        let cw = d.cell_width();
        self.index
            .min_over(d.cells(), d.span(w), |c| self.lower((c as f64 + 0.5) * cw))
    }

    fn serialized_bytes(&self) -> usize {
        crate::wire::to_bytes(self).map_or(0, |b| b.len())
    }

    fn resident_bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + self.wire.coeffs.heap_bytes()
            + self.wire.offsets.heap_bytes()
            + self.ab.capacity() * 16
            + self.index.heap_bytes()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poly_sin_cos_is_accurate() {
        for i in 0..10_000 {
            let x = -10.0 + 20.0 * f64::from(i) / 10_000.0;
            let (s, c) = sin_cos_poly(x);
            assert!(
                (s - x.sin()).abs() < 1e-13 && (c - x.cos()).abs() < 1e-13,
                "{x}"
            );
        }
    }

    #[test]
    fn exact_trig_polynomial_is_fitted() {
        let d = Circle::half_turn(64).unwrap();
        let w = d.cell_width();
        let s: Vec<f64> = (0..64)
            .map(|c| {
                let t = (c as f64 + 0.5) * w;
                0.3 + 0.2 * (2.0 * t).cos() - 0.1 * (6.0 * t).sin()
            })
            .collect();
        let c = fit(&d, &s, 4);
        let want = [0.3, 0.2, 0.0, 0.0, 0.0, 0.0, -0.1, 0.0, 0.0];
        for (a, b) in c.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{c:?}");
        }
    }
}
