//! The shared per-process tables of the centre-mode evaluation: the
//! trig table `[cos(πm/N), sin(πm/N)]` for `m < 2N` and the per-cell row
//! tables of the first [`ROW_TERMS`] harmonics, built on first use from
//! [`sin_cos_poly`] and never freed (see the parent module's docs).

use super::series::sin_cos_poly;

/// A reference to the shared per-`N` table of [`trig_entry`] values (its
/// `Debug` prints the length only).
#[derive(Clone, Copy, PartialEq)]
pub(super) struct TrigTable(pub(super) Option<&'static [Pair]>);

/// Two `f64`s aligned to 16 bytes (one SIMD register; the table and the
/// coefficient pairs use it so that loads can be folded into the multiply).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(16))]
pub(super) struct Pair(pub(super) [f64; 2]);

/// The entries `k = 1..=ROW_TERMS` of one cell's centre sum, in term
/// order: entry `k − 1` of row `c` is [`trig_entry`]`(k(2c+1) mod 2N, N)`
/// (cache-line aligned: a row is four lines).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub(super) struct Row(pub(super) [Pair; ROW_TERMS]);

/// Harmonics covered by the row tables.
pub const ROW_TERMS: usize = 16;

/// Largest `log₂ N` with a row table (2¹⁰ cells: `N · 16 · 16` bytes = 256 KiB).
const MAX_ROWS_LOG2: usize = 10;

/// The per-process row tables, one per power-of-two `N ≤ 2^MAX_ROWS_LOG2`,
/// built on first use from the shared trig table, never freed (≈ 512 KiB
/// for all of them).
static ROWS: [std::sync::OnceLock<Box<[Row]>>; MAX_ROWS_LOG2 + 1] =
    [const { std::sync::OnceLock::new() }; MAX_ROWS_LOG2 + 1];

/// The shared row table for `n` cells, or `None` if `n` is not a power of
/// two or exceeds `2^MAX_ROWS_LOG2`.
pub(super) fn shared_rows(n: usize) -> Option<&'static [Row]> {
    if !n.is_power_of_two() || n > 1 << MAX_ROWS_LOG2 {
        return None;
    }
    let t = shared_table(n)?;
    let slot = ROWS.get(n.trailing_zeros() as usize)?;
    Some(slot.get_or_init(|| {
        (0..n)
            .map(|c| {
                let s = 2 * c + 1;
                Row(std::array::from_fn(|j| t[((j + 1) * s) % (2 * n)]))
            })
            .collect()
    }))
}

/// A reference to a shared row table (its `Debug` prints the length only).
#[derive(Clone, Copy, PartialEq)]
pub(super) struct RowTable(pub(super) Option<&'static [Row]>);

impl std::fmt::Debug for RowTable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0 {
            Some(t) => write!(f, "RowTable({} shared rows)", t.len()),
            None => write!(f, "RowTable(none)"),
        }
    }
}

impl std::fmt::Debug for TrigTable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0 {
            Some(t) => write!(f, "TrigTable({} shared entries)", t.len()),
            None => write!(f, "TrigTable(on the fly)"),
        }
    }
}

/// Largest `log₂ N` whose trig table is cached (2¹⁶ cells: 2 MiB).
const MAX_TABLE_LOG2: usize = 16;

/// The per-process tables, one per power-of-two `N ≤ 2^MAX_TABLE_LOG2`,
/// built on first use and never freed (at most ≈ 4 MiB for all of them).
static TABLES: [std::sync::OnceLock<Box<[Pair]>>; MAX_TABLE_LOG2 + 1] =
    [const { std::sync::OnceLock::new() }; MAX_TABLE_LOG2 + 1];

/// `[cos(πm/N), sin(πm/N)]` by [`sin_cos_poly`] of the `f64` angle
/// `(m · π)/N` (module docs: the centre of cell `c` at harmonic `k` has
/// angle `π k(2c+1)/N`). Pure IEEE arithmetic: the same bits on every
/// platform, in the table and on the fly.
#[inline]
#[must_use]
pub fn trig_entry(m: usize, n: usize) -> [f64; 2] {
    let (s, c) = sin_cos_poly(m as f64 * std::f64::consts::PI / n as f64);
    [c, s]
}

/// The shared table of [`trig_entry`]`(m, n)` for `m < 2n`, or `None` if
/// `n` is not a power of two or exceeds 2¹⁶ (then entries are computed on
/// the fly).
pub(super) fn shared_table(n: usize) -> Option<&'static [Pair]> {
    if !n.is_power_of_two() || n > 1 << MAX_TABLE_LOG2 {
        return None;
    }
    let slot = TABLES.get(n.trailing_zeros() as usize)?;
    Some(slot.get_or_init(|| (0..2 * n).map(|m| Pair(trig_entry(m, n))).collect()))
}

/// Bytes held by the shared trig tables built so far in this process (not
/// counted in any function's `resident_bytes`; module docs).
#[must_use]
pub fn shared_table_bytes() -> usize {
    let trig: usize = TABLES
        .iter()
        .filter_map(|t| t.get())
        .map(|t| std::mem::size_of_val(&**t))
        .sum();
    let rows: usize = ROWS
        .iter()
        .filter_map(|t| t.get())
        .map(|t| std::mem::size_of_val(&**t))
        .sum();
    trig + rows
}
