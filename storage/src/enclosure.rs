//! Angular enclosures: the input of every backend (docs/design.md §2.3, §4).

use crate::domain::Domain;
use crate::error::StorageError;
use serde::{Deserialize, Serialize};

/// A function known up to an interval on each cell of a domain: for every
/// point `p` of cell `c`, the true value lies in `[lo[c], hi[c]]`.
///
/// This is the ground truth every backend must respect. A deserialised
/// enclosure is checked as [`Enclosure::try_new`] checks (the `exact`
/// backend stores one; unchecked, corrupt bytes decoded to NaN bounds:
/// regression test `decoded_exact_enclosure_is_validated`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(
    try_from = "EnclosureWire<D>",
    bound(deserialize = "D: Domain + Deserialize<'de>")
)]
pub struct Enclosure<D: Domain> {
    domain: D,
    lo: Vec<f64>,
    hi: Vec<f64>,
}

/// The serialised form of an [`Enclosure`] (the same fields, unchecked).
#[derive(Deserialize)]
struct EnclosureWire<D> {
    domain: D,
    lo: Vec<f64>,
    hi: Vec<f64>,
}

impl<D: Domain> TryFrom<EnclosureWire<D>> for Enclosure<D> {
    type Error = StorageError;

    fn try_from(w: EnclosureWire<D>) -> Result<Self, StorageError> {
        Self::try_new(w.domain, w.lo, w.hi)
    }
}

impl<D: Domain> Enclosure<D> {
    /// Builds an enclosure, checking it.
    ///
    /// # Errors
    /// [`StorageError::BadInput`] if the lengths differ from the cell count, a
    /// value is NaN or infinite, or some `lo[c] > hi[c]`.
    pub fn try_new(domain: D, lo: Vec<f64>, hi: Vec<f64>) -> Result<Self, StorageError> {
        let n = domain.cell_count();
        if lo.len() != n || hi.len() != n {
            return Err(StorageError::BadInput(format!(
                "enclosure needs {n} cells, found lo: {}, hi: {}",
                lo.len(),
                hi.len()
            )));
        }
        for (c, (&l, &h)) in lo.iter().zip(&hi).enumerate() {
            if !l.is_finite() || !h.is_finite() {
                return Err(StorageError::BadInput(format!(
                    "cell {c}: non-finite bound [{l}, {h}]"
                )));
            }
            if l > h {
                return Err(StorageError::BadInput(format!("cell {c}: lo {l} > hi {h}")));
            }
        }
        Ok(Self { domain, lo, hi })
    }

    /// An enclosure of zero width: the function is known exactly per cell.
    ///
    /// # Errors
    /// As [`Enclosure::try_new`].
    pub fn exact(domain: D, values: Vec<f64>) -> Result<Self, StorageError> {
        Self::try_new(domain, values.clone(), values)
    }

    /// The domain.
    #[must_use]
    pub fn domain(&self) -> &D {
        &self.domain
    }

    /// Lower ends, one per cell.
    #[must_use]
    pub fn lo(&self) -> &[f64] {
        &self.lo
    }

    /// Upper ends, one per cell.
    #[must_use]
    pub fn hi(&self) -> &[f64] {
        &self.hi
    }

    /// Number of cells.
    #[must_use]
    pub fn len(&self) -> usize {
        self.lo.len()
    }

    /// Whether there are no cells (never true for a valid domain).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.lo.is_empty()
    }
}
