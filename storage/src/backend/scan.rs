//! What the planner's scan asks of a compressed backend.
//!
//! The scan (`crate::codec::search`) walks quantisation steps, coefficient
//! orders, numbers of kept coefficients and offset block lengths. For each
//! state it needs the base approximation `g` and deviation bound `dev` per
//! cell ([`ScanState`]) and the coefficient bytes; the backend supplies them
//! through [`ScanFamily`], so that its mathematics stays in its own file
//! (`haar.rs` and `daubechies.rs`, over the wavelet scan they share in
//! `wavelet.rs`; `harmonic/scan.rs`). [`scan_eval`] then judges a state
//! against the enclosure for one block length.

use crate::domain::Circle;
use crate::error::StorageError;
use crate::wire::varint_len;

/// The base approximation and deviation bound after the first units of an
/// order, and the running sums `extra` a backend needs to update them.
pub(crate) struct ScanState<X> {
    /// Base value per cell.
    pub g: Vec<f64>,
    /// Deviation bound per cell (0 for cell-constant backends).
    pub dev: Vec<f64>,
    /// The backend's own running sums.
    pub extra: X,
}

/// A compressed backend as the planner's scan sees it. A *unit* is what
/// one step of the scan keeps: one wavelet coefficient, or one harmonic
/// (the cosine and sine coefficient together; unit 0 is the mean).
pub(crate) trait ScanFamily {
    /// The running sums the backend keeps beside `g` and `dev`.
    type Extra;
    /// How the planner's messages name the family.
    fn label(&self) -> String;
    /// Refuses cell counts the backend cannot encode.
    ///
    /// # Errors
    /// [`StorageError::BadParameter`] for such a count.
    fn check_cells(&self, _n: usize) -> Result<(), StorageError> {
        Ok(())
    }
    /// The coefficients of the fit signal `s` on domain `d`, scaled to
    /// amplitudes on the cells.
    ///
    /// # Errors
    /// The backend's parameter errors.
    fn coefficients(&self, d: &Circle, s: &[f64]) -> Result<Vec<f64>, StorageError>;
    /// Number of units the coefficients of an `n`-cell signal make.
    fn units(&self, n: usize, coefs: &[f64]) -> usize;
    /// The orders in which the scan keeps units (each a permutation of
    /// `0..units`).
    fn orders(&self, n: usize, coefs: &[f64]) -> Vec<Vec<usize>>;
    /// Units for a target of `count` coefficients.
    fn units_for_count(&self, count: usize) -> usize {
        count
    }
    /// The empty state on `n` cells (no unit kept).
    fn start(&self, n: usize) -> ScanState<Self::Extra>;
    /// Keeps unit `u` quantised with step `q`: adds it to the state and
    /// records the unit in `kept` and its codes in `ks` (a unit whose codes
    /// are all 0 may be skipped).
    ///
    /// # Errors
    /// The backend's parameter errors.
    fn add_unit(
        &self,
        st: &mut ScanState<Self::Extra>,
        coefs: &[f64],
        u: usize,
        q: f64,
        kept: &mut Vec<u32>,
        ks: &mut Vec<i64>,
    ) -> Result<(), StorageError>;
    /// Brings `st.dev` up to date after units were added (`kept` of them).
    fn update_deviation(&self, _st: &mut ScanState<Self::Extra>, _kept: usize) {}
    /// Serialised bytes of the kept units' indices and codes.
    fn coef_bytes(&self, kept: &[u32], ks: &[i64]) -> usize;
}

/// Serialised bytes of fixed-width block offsets: `blocks` blocks of
/// `bits` bits on `sides` sides.
pub(crate) fn offsets_bytes(blocks: usize, bits: u8, sides: usize) -> usize {
    let one = 8 + 8 + 1 + varint_len(blocks as u64) + {
        let b = (blocks * usize::from(bits)).div_ceil(8);
        varint_len(b as u64) + b
    };
    sides * one + 1
}

/// The outcome of one state of a planning scan: how far the per-block
/// offsets leave each cell from its enclosure, before offset quantisation.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ScanEval {
    /// max over cells of the slack left by exact (unquantised) offsets.
    pub within: f64,
    /// min over cells of `allowed − within slack` (room for quantisation).
    pub headroom: f64,
    /// Range of the block offsets (up and down) to be quantised.
    pub range: f64,
    /// Number of blocks.
    pub blocks: usize,
}

/// Evaluates a base approximation `g` with a per-cell deviation bound `dev`
/// (0 for cell-constant backends; the between-sample variation for the
/// harmonic fit) against the enclosure for blocks of `2^shift` cells.
///
/// Requirement per cell `r_c = hi_c − g_c + dev_c` (up) and
/// `g_c + dev_c − lo_c` (down); block offset = max r over the block; the
/// slack at a cell is at most `offset − r_c + 2 dev_c`.
pub(crate) fn scan_eval(
    g: &[f64],
    dev: &[f64],
    lo: &[f64],
    hi: &[f64],
    two_sided: bool,
    shift: u8,
    allowed: &[f64],
) -> ScanEval {
    let n = g.len();
    let bs = 1usize << shift;
    let mut within = 0.0f64;
    let mut headroom = f64::INFINITY;
    let (mut umin, mut umax) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut dmin, mut dmax) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut blocks = 0;
    let mut start = 0;
    while start < n {
        let end = (start + bs).min(n);
        blocks += 1;
        let mut up = f64::NEG_INFINITY;
        let mut dn = f64::NEG_INFINITY;
        for c in start..end {
            up = up.max(hi[c] - g[c] + dev[c]);
            if two_sided {
                dn = dn.max(g[c] + dev[c] - lo[c]);
            }
        }
        umin = umin.min(up);
        umax = umax.max(up);
        if two_sided {
            dmin = dmin.min(dn);
            dmax = dmax.max(dn);
        }
        for c in start..end {
            let mut s = up - (hi[c] - g[c] + dev[c]) + 2.0 * dev[c];
            if two_sided {
                s = s.max(dn - (g[c] + dev[c] - lo[c]) + 2.0 * dev[c]);
            }
            within = within.max(s);
            headroom = headroom.min(allowed[c] - s);
        }
        start = end;
    }
    let mut range = umax - umin;
    let mut magnitude = umin.abs().max(umax.abs());
    if two_sided {
        range = range.max(dmax - dmin);
        magnitude = magnitude.max(dmin.abs()).max(dmax.abs());
    }
    // The offsets are stored as f32 rounded outward: up to an f32 ulp
    // (2⁻²³ relative) each, taken twice. Without it a target met with no
    // margin was estimated as met and then missed by that ulp (slack
    // exactly 1 on a 0/1 signal).
    if magnitude.is_finite() {
        let f32_rounding = magnitude * 2f64.powi(-22);
        within += f32_rounding;
        headroom -= f32_rounding;
    }
    ScanEval {
        within,
        headroom,
        range,
        blocks,
    }
}
