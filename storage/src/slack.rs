//! The slack rules every build shares, below the backends and the
//! planner: which envelopes are tight ([`Envelope`]), how precise a stored
//! function must be ([`Precision`]), the slack that allows on each cell
//! ([`allowed_slack`]), and how many offset bits a quantisation room buys
//! ([`offset_bits_for`], [`offset_bits_within`], [`offset_bits_in`]).

use crate::domain::Circle;
use crate::enclosure::Enclosure;
use crate::quantize::min_max;
use serde::{Deserialize, Serialize};

/// In relative mode the allowed slack at a cell is `r · max(|hi_c|, F · max|hi|)`
/// with this `F`: a function that is exactly 0 somewhere still gets a
/// small absolute allowance instead of an impossible target of 0.
pub const RELATIVE_FLOOR: f64 = 1e-3;

/// How precise a stored function must be.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Precision {
    /// One-sided slack at most this, on every cell (τ̄ needs this).
    Absolute(f64),
    /// One-sided slack at most this fraction of `|hi|` (with the floor
    /// [`RELATIVE_FLOOR`]); for upper envelopes R1, R2, D, which are
    /// multiplied into a bound (docs/design.md §5).
    Relative(f64),
}

/// Which envelopes a stored function must answer tightly.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Envelope {
    /// Both `upper` and `lower` are tight (τ̄).
    TwoSided,
    /// Only `upper` is tight; `lower` returns the global minimum of `lo`
    /// (trivially safe). For R1, R2, D.
    UpperOnly,
}

/// The slack a target allows on each cell.
///
/// Each slack is capped at `max(span + max |value|, 1)` (`span = max hi −
/// min lo`): a constant at the top (or bottom) of the values, rounded to
/// any grid the backends use, is within that of every cell, so a looser
/// target asks for nothing more, while an absurd one (`10³⁰⁰`) would
/// overflow the backends' grids (every compressed planner failed a slack
/// of `10³⁰⁰` on values in `[0, 1]`; regression test
/// `absurdly_loose_slack_is_met` in `tests/storage_laws_black_box.rs`).
/// Meeting the capped slack meets the asked one.
#[must_use]
pub fn allowed_slack(precision: Precision, enc: &Enclosure<Circle>) -> Vec<f64> {
    let hi = enc.hi();
    let (lo_min, _) = min_max(enc.lo());
    let (_, hi_max) = min_max(hi);
    let magnitude = lo_min.abs().max(hi_max.abs());
    let cap = ((hi_max - lo_min).max(0.0) + magnitude).max(1.0);
    let raw: Vec<f64> = match precision {
        Precision::Absolute(s) => vec![s; hi.len()],
        Precision::Relative(r) => {
            let (_, m) = min_max(&hi.iter().map(|v| v.abs()).collect::<Vec<_>>());
            let floor = RELATIVE_FLOOR * m.max(0.0);
            hi.iter().map(|v| r * v.abs().max(floor)).collect()
        }
    };
    raw.into_iter().map(|a| a.min(cap)).collect()
}

/// Fewest offset bits whose quantisation step `range / (2^bits − 1)` is at
/// most `room` (`None` if even 16 bits are too coarse or there is no room).
pub(crate) fn offset_bits_for(range: f64, room: f64) -> Option<u8> {
    if room.is_nan() || room < 0.0 {
        return None;
    }
    if range <= 0.0 {
        return Some(0);
    }
    if room == 0.0 {
        return None;
    }
    (1..=16u8).find(|&b| range / f64::from((1u32 << b) - 1) * (1.0 + 1e-9) <= room)
}

/// Offset bits that fit in `bytes` bytes for `blocks` blocks × `sides`.
pub(crate) fn offset_bits_in(bytes: usize, blocks: usize, sides: usize) -> u8 {
    let per = (bytes * 8) / (blocks * sides).max(1);
    per.min(16) as u8
}

/// The share of a quantisation room that an offset grid may use: the
/// planner's estimates leave out the last rounding of the stored offsets,
/// so a grid chosen for the whole room could miss it by that rounding.
pub(crate) const OFFSET_ROOM_SHARE: f64 = 0.999;

/// [`offset_bits_for`] with the room cut to [`OFFSET_ROOM_SHARE`]: the
/// bits the planner asks for when it has estimated `room`.
pub(crate) fn offset_bits_within(range: f64, room: f64) -> Option<u8> {
    offset_bits_for(range, room * OFFSET_ROOM_SHARE)
}
