//! What the two wavelet backends (Haar, Daubechies) share: the power-of-two
//! cell count, the kept indices (sorted, delta-coded, checked on load) and
//! their coefficients, and the planner's scan. In the scan one unit is one
//! coefficient, an amplitude on the cells, quantised to a multiple of the
//! step and kept in one of two orders of magnitude; the two families differ
//! only in their transform ([`WaveletBasis`]), and the rest of their
//! [`ScanFamily`] is the one implementation here.

use super::corrupt;
use super::scan::{ScanFamily, ScanState};
use crate::domain::Circle;
use crate::error::StorageError;
use crate::quantize::QuantCoeffs;
use crate::wire::{varint_len, zigzag_len};

/// Delta-decodes ascending indices, checking them against `n`.
pub(crate) fn undelta(deltas: &[u32], n: usize) -> Result<Vec<usize>, StorageError> {
    let mut out = Vec::with_capacity(deltas.len());
    let mut prev: Option<usize> = None;
    for &d in deltas {
        let t = match prev {
            None => d as usize,
            Some(p) => {
                if d == 0 {
                    return Err(corrupt("repeated coefficient index".into()));
                }
                p.checked_add(d as usize)
                    .ok_or_else(|| corrupt("coefficient index overflow".into()))?
            }
        };
        if t >= n {
            return Err(corrupt(format!("coefficient index {t} ≥ {n}")));
        }
        out.push(t);
        prev = Some(t);
    }
    Ok(out)
}

/// The coefficient checks of a deserialised wavelet function (Haar or
/// Daubechies): valid codes, one value per kept index.
pub(crate) fn check_kept_coeffs(coeffs: &QuantCoeffs, indices: usize) -> Result<(), StorageError> {
    coeffs.validate()?;
    if coeffs.len() != indices {
        return Err(corrupt(format!(
            "{} coefficient values for {indices} indices",
            coeffs.len()
        )));
    }
    Ok(())
}

/// Delta-codes sorted, distinct indices.
pub(crate) fn delta(sorted: &[u32]) -> Vec<u32> {
    let mut prev = None;
    sorted
        .iter()
        .map(|&t| {
            let d = prev.map_or(t, |p| t - p);
            prev = Some(t);
            d
        })
        .collect()
}

/// Sorted, deduplicated copy of `kept`, checked against `n`.
pub(crate) fn sorted_kept(kept: &[u32], n: usize) -> Result<Vec<u32>, StorageError> {
    let mut k = kept.to_vec();
    k.sort_unstable();
    k.dedup();
    if let Some(&t) = k.last() {
        if t as usize >= n {
            return Err(StorageError::BadParameter {
                name: "kept",
                reason: format!("coefficient index {t} ≥ {n} cells"),
            });
        }
    }
    Ok(k)
}

/// log₂ N, or an error if `N` is not a power of two.
pub(crate) fn log2_cells(n: usize) -> Result<u32, StorageError> {
    if n.is_power_of_two() {
        Ok(n.trailing_zeros())
    } else {
        Err(StorageError::BadParameter {
            name: "cells",
            reason: format!("wavelet backends need a power-of-two cell count, found {n}"),
        })
    }
}

/// What distinguishes one wavelet family in the planner's scan.
pub(crate) trait WaveletBasis {
    /// How the planner's messages name the family.
    fn name(&self) -> String;
    /// The coefficients of the fit signal `s`, as amplitudes on the cells.
    ///
    /// # Errors
    /// The family's parameter errors.
    fn amplitudes(&self, s: &[f64]) -> Result<Vec<f64>, StorageError>;
    /// The weight of coefficient `t` of an `n`-cell transform in the L2
    /// order: the squared L2 norm of its basis function at unit amplitude.
    fn support(&self, n: usize, t: usize) -> f64;
    /// Adds `v` times basis function `t` (at unit amplitude) to `g`.
    ///
    /// # Errors
    /// The family's parameter errors.
    fn add_basis(&self, g: &mut [f64], t: usize, v: f64) -> Result<(), StorageError>;
}

impl<B: WaveletBasis> ScanFamily for B {
    type Extra = ();

    fn label(&self) -> String {
        self.name()
    }

    fn check_cells(&self, n: usize) -> Result<(), StorageError> {
        log2_cells(n).map(|_| ())
    }

    fn coefficients(&self, _d: &Circle, s: &[f64]) -> Result<Vec<f64>, StorageError> {
        self.amplitudes(s)
    }

    fn units(&self, n: usize, _coefs: &[f64]) -> usize {
        n
    }

    /// By orthonormal magnitude (L2: `|A_t|·√support(t)`) and by amplitude
    /// on the cells (L∞: `|A_t|`).
    fn orders(&self, n: usize, coefs: &[f64]) -> Vec<Vec<usize>> {
        let weight = |t: usize| coefs[t].abs() * self.support(n, t).sqrt();
        let mut l2: Vec<usize> = (0..coefs.len()).collect();
        l2.sort_by(|&a, &b| weight(b).total_cmp(&weight(a)));
        let mut linf: Vec<usize> = (0..coefs.len()).collect();
        linf.sort_by(|&a, &b| coefs[b].abs().total_cmp(&coefs[a].abs()));
        vec![l2, linf]
    }

    /// The empty state of a cell-constant scan: no deviation, ever.
    fn start(&self, n: usize) -> ScanState<()> {
        ScanState {
            g: vec![0.0; n],
            dev: vec![0.0; n],
            extra: (),
        }
    }

    /// Coefficient `u` quantised to a multiple `k` of `q`; a zero code is
    /// skipped, any other is added to the base as `k q` times its basis
    /// function and recorded.
    fn add_unit(
        &self,
        st: &mut ScanState<()>,
        coefs: &[f64],
        u: usize,
        q: f64,
        kept: &mut Vec<u32>,
        ks: &mut Vec<i64>,
    ) -> Result<(), StorageError> {
        let k = (coefs[u] / q).round();
        if k == 0.0 {
            return Ok(());
        }
        self.add_basis(&mut st.g, u, k * q)?;
        kept.push(u as u32);
        ks.push(k as i64);
        Ok(())
    }

    /// The delta-coded ascending indices and the zig-zag codes, each with
    /// a varint length, plus a fixed allowance of 8 bytes for the step (an
    /// estimate: the planner builds its best candidates and counts their
    /// bytes).
    fn coef_bytes(&self, kept: &[u32], ks: &[i64]) -> usize {
        let vals: usize = ks.iter().map(|&k| zigzag_len(k)).sum();
        let len = varint_len(ks.len() as u64);
        let mut s = kept.to_vec();
        s.sort_unstable();
        let d: usize = delta(&s).iter().map(|&x| varint_len(u64::from(x))).sum();
        2 * len + d + vals + 8
    }
}
