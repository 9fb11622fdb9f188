//! The cumulative blocked profiles of a stored hierarchy
//! ([`crate::visibility::profile`]), held in chunks of fine cells.
//!
//! # File layout
//! [`StoredMeta::profile`](super::StoredMeta::profile) lists the profiled
//! nodes and the chunking. After the node frames, for each profiled node in
//! that order and each chunk of `chunk_cells` fine cells, one frame holds
//! one [`ProfileChunk`] record. Chunks are decoded lazily, the first time a
//! query reads one of their cells. Files without profiles have no such
//! frames (`profile` absent from the meta JSON): format v1 files load as
//! before.

use std::sync::OnceLock;

use mrvis_storage::Circle;
use serde::{Deserialize, Serialize};

use super::corrupt::corrupt;
use super::profile_row::{ProfileRow, Seq};
use crate::MrvisError;
use crate::visibility::profile::{NodeProfile, ProfileParams};

/// Largest raw chunk, in bytes (well below the container's frame limit).
const CHUNK_BYTES: usize = 4 << 20;

/// Where a stored hierarchy's profiles are (its meta).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ProfileMeta {
    /// The parameters they were computed with.
    pub params: ProfileParams,
    /// The profiled node ids, increasing.
    pub nodes: Vec<u32>,
    /// Fine cells (`Circle::half_turn(cells)`).
    pub cells: usize,
    /// Fine cells per chunk (a power of two dividing `cells`).
    pub chunk_cells: usize,
}

impl ProfileMeta {
    /// Chunks per profiled node.
    #[must_use]
    pub fn chunks(&self) -> usize {
        // checked: a damaged file may claim 0 (refused by `check`).
        self.cells.checked_div(self.chunk_cells).unwrap_or(0)
    }

    /// Checks what the reader relies on.
    ///
    /// # Errors
    /// A description of the first defect.
    pub fn check(&self, node_count: usize) -> Result<(), String> {
        let p = &self.params;
        let ok = self.cells.is_power_of_two()
            && self.cells >= 2
            && self.chunk_cells.is_power_of_two()
            && self.chunk_cells <= self.cells
            && (2..=4096).contains(&p.bins)
            && self.cells <= 1 << 16
            && !self.nodes.is_empty()
            && self.nodes.windows(2).all(|w| w[0] < w[1])
            && self.nodes.iter().all(|&n| (n as usize) < node_count);
        if ok {
            Ok(())
        } else {
            Err(format!(
                "bad profile description: {} fine cells in chunks of {}, {} bins, nodes {:?} of {node_count}",
                self.cells, self.chunk_cells, p.bins, self.nodes
            ))
        }
    }

    /// Frames the profiles take.
    #[must_use]
    pub fn frames(&self) -> usize {
        self.nodes.len().saturating_mul(self.chunks())
    }
}

/// Largest code of [`ProfileChunk`] (16-bit codes).
const MAX_CODE: u32 = u16::MAX as u32;

/// One chunk of one node's profile on file: rows `first_cell .. first_cell
/// + chunk_cells`, each row quantised on its own grid.
///
/// Row `j` has step `q_j = steps[j]`; edge `k` has codes
/// `a_k = Σ_{i ≤ k} lo_steps[i]` and `b_k = a_k + widths[k]`, and stands
/// for `[a_k q_j, b_k q_j]` rounded outward to f32. The encoder picks
/// `q_j ≥ hi_K / 65535`, `a_k = ⌊lo_k / q_j⌋` and `b_k = ⌈hi_k / q_j⌉`,
/// each corrected until the decoded value is outward of the input, so the
/// decoded enclosure contains the computed one. Codes are non-decreasing in
/// `k` (the profile is), so the deltas are small and bincode's
/// variable-length integers store most of them in one byte.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProfileChunk {
    /// The node id.
    pub node: u32,
    /// The first fine cell of the chunk.
    pub first_cell: u32,
    /// Per row, the quantisation step.
    pub steps: Vec<f64>,
    /// Per row and edge, the increase of the lower code over the previous edge.
    pub lo_steps: Vec<u16>,
    /// Per row and edge, upper code minus lower code.
    pub widths: Vec<u16>,
}

/// `code · q` rounded down (`up = false`) or up to f32.
fn dequantise(code: u32, q: f64, up: bool) -> f32 {
    let x = f64::from(code) * q;
    let x = if up {
        crate::rounding::up(x)
    } else {
        crate::rounding::down(x).max(0.0)
    };
    crate::visibility::profile::to_f32(x, up)
}

impl ProfileChunk {
    /// Encodes rows of two segments (`O`, then `I`) of `edges` values each
    /// (`lo`, `hi`: `rows × 2·edges`, with `0 ≤ lo ≤ hi`, both
    /// non-decreasing along a segment; what [`NodeProfile::check`] and the
    /// profile's construction guarantee). The step is at least
    /// `hi_max / 65535` (codes fit 16 bits) and at least the largest step
    /// of a lower end over 250 (deltas fit one varint byte).
    fn encode(node: u32, first_cell: u32, edges: usize, lo: &[f32], hi: &[f32]) -> Self {
        let len = 2 * edges;
        let rows = lo.len() / len;
        let mut c = Self {
            node,
            first_cell,
            steps: Vec::with_capacity(rows),
            lo_steps: Vec::with_capacity(lo.len()),
            widths: Vec::with_capacity(lo.len()),
        };
        for r in 0..rows {
            let (l, h) = (&lo[r * len..(r + 1) * len], &hi[r * len..(r + 1) * len]);
            let top = h.iter().copied().fold(0.0f32, f32::max);
            let jump = (1..len)
                .filter(|&k| k != edges)
                .map(|k| l[k] - l[k - 1])
                .fold(l[0].max(l[edges]), f32::max);
            let mut q = crate::rounding::up(
                (f64::from(top) / f64::from(MAX_CODE)).max(f64::from(jump) / 250.0),
            );
            while f64::from(dequantise(MAX_CODE, q, true)) < f64::from(top) {
                q = crate::rounding::up(q);
            }
            for seg in [0, edges] {
                let mut prev = 0u32;
                for k in seg..seg + edges {
                    let (lv, hv) = (f64::from(l[k]), f64::from(h[k]));
                    let mut a = if q > 0.0 {
                        ((lv / q).floor() as u32).min(MAX_CODE)
                    } else {
                        0
                    };
                    while a > 0 && f64::from(dequantise(a, q, false)) > lv {
                        a -= 1;
                    }
                    // Codes must not decrease along a segment (prev decodes
                    // below the previous lower end, hence below this one).
                    let a = a.max(prev);
                    let mut b = if q > 0.0 {
                        ((hv / q).ceil() as u32).clamp(a, MAX_CODE)
                    } else {
                        a
                    };
                    while b < MAX_CODE && f64::from(dequantise(b, q, true)) < hv {
                        b += 1;
                    }
                    c.lo_steps.push((a - prev) as u16);
                    c.widths.push((b - a) as u16);
                    prev = a;
                }
            }
            c.steps.push(q);
        }
        c
    }

    /// Decodes and checks against the meta (node, position, sizes, codes in
    /// range, finite steps); returns `(lo, hi)`, `2 (K + 1) × rows`
    /// (edge-major: `O_0` of every row, then `O_1`, …, then `I_0`, …).
    fn decode(
        &self,
        meta: &ProfileMeta,
        node: u32,
        first_cell: usize,
    ) -> Result<(Vec<f32>, Vec<f32>), String> {
        let edges = meta.params.bins + 1;
        let rows = meta.chunk_cells;
        let n = rows * 2 * edges;
        if self.node != node || self.first_cell as usize != first_cell {
            return Err(format!(
                "profile chunk of node {} at cell {}, expected node {node} at cell {first_cell}",
                self.node, self.first_cell
            ));
        }
        if self.steps.len() != rows || self.lo_steps.len() != n || self.widths.len() != n {
            return Err(format!(
                "profile chunk of node {node} at cell {first_cell} holds {} steps and {} / {} codes, \
                 expected {rows} and {n}",
                self.steps.len(),
                self.lo_steps.len(),
                self.widths.len()
            ));
        }
        // Edge-major output: value (seg, k) of row r at (seg·E + k)·rows + r
        // (see [`Seq`]).
        let (mut lo, mut hi) = (vec![0.0f32; n], vec![0.0f32; n]);
        for (r, &q) in self.steps.iter().enumerate() {
            if !(q.is_finite() && q >= 0.0) {
                return Err(format!(
                    "profile chunk of node {node} at cell {first_cell}: bad step {q} in row {r}"
                ));
            }
            for seg in 0..2 {
                let start = (2 * r + seg) * edges;
                let mut a = 0u32;
                for k in 0..edges {
                    a += u32::from(self.lo_steps[start + k]);
                    let b = a + u32::from(self.widths[start + k]);
                    if b > MAX_CODE {
                        return Err(format!(
                            "profile chunk of node {node} at cell {first_cell}: code {b} out of range"
                        ));
                    }
                    let at = (seg * edges + k) * rows + r;
                    lo[at] = dequantise(a, q, false);
                    hi[at] = dequantise(b, q, true);
                }
            }
        }
        Ok((lo, hi))
    }
}

/// A decoded chunk.
#[derive(Debug)]
pub(crate) struct Decoded {
    lo: Vec<f32>,
    hi: Vec<f32>,
}

/// One chunk slot: the record (kept for writing an in-memory hierarchy) and
/// its decoded values.
#[derive(Debug, Default)]
pub(crate) struct ChunkSlot {
    record: Option<ProfileChunk>,
    decoded: OnceLock<Decoded>,
}

/// The chunks: `slots[s][k]` is chunk `k` of node `meta.nodes[s]`.
#[derive(Debug, Default)]
pub(crate) struct Profiles {
    pub meta: Option<ProfileMeta>,
    pub domain: Option<Circle>,
    slots: Vec<Vec<ChunkSlot>>,
}

impl Profiles {
    /// Empty slots for `meta` (a loaded file).
    pub fn lazy(meta: Option<ProfileMeta>, node_count: usize) -> Result<Self, String> {
        let Some(m) = meta else {
            return Ok(Self::default());
        };
        m.check(node_count)?;
        let domain = Circle::half_turn(m.cells).map_err(|e| e.to_string())?;
        let slots = m
            .nodes
            .iter()
            .map(|_| (0..m.chunks()).map(|_| ChunkSlot::default()).collect())
            .collect();
        Ok(Self {
            meta: Some(m),
            domain: Some(domain),
            slots,
        })
    }

    /// In-memory chunks of `profiles` (one per profiled node, increasing ids).
    pub fn resident(
        params: ProfileParams,
        profiles: Vec<NodeProfile>,
        node_count: usize,
    ) -> Result<Self, MrvisError> {
        let bad = |reason: String| MrvisError::BadParameter {
            name: "profiles",
            reason,
        };
        let first = profiles
            .first()
            .ok_or_else(|| bad("no profile given".into()))?;
        let (cells, bins) = (first.cells, first.bins);
        let edges = bins + 1;
        // The largest power of two of cells whose raw chunk fits CHUNK_BYTES.
        let fit = (CHUNK_BYTES / (16 * edges)).max(1);
        let chunk_cells = (1usize << (usize::BITS - 1 - fit.leading_zeros())).min(cells);
        let meta = ProfileMeta {
            params: ProfileParams { bins, ..params },
            nodes: profiles.iter().map(|p| p.node).collect(),
            cells,
            chunk_cells,
        };
        meta.check(node_count).map_err(bad)?;
        let mut slots = Vec::with_capacity(profiles.len());
        for p in profiles {
            p.check().map_err(bad)?;
            if p.cells != cells || p.bins != bins {
                return Err(bad(format!(
                    "node {} has {} cells and {} bins, node {} has {cells} and {bins}",
                    p.node, p.cells, p.bins, meta.nodes[0]
                )));
            }
            let per = chunk_cells * 2 * edges;
            let chunks =
                p.lo.chunks(per)
                    .zip(p.hi.chunks(per))
                    .enumerate()
                    .map(|(k, (lo, hi))| ChunkSlot {
                        record: Some(ProfileChunk::encode(
                            p.node,
                            (k * chunk_cells) as u32,
                            edges,
                            lo,
                            hi,
                        )),
                        decoded: OnceLock::new(),
                    })
                    .collect();
            slots.push(chunks);
        }
        Ok(Self {
            domain: Some(Circle::half_turn(cells)?),
            meta: Some(meta),
            slots,
        })
    }

    /// The slot of node `id`, if it is profiled.
    pub fn slot_of(&self, id: u32) -> Option<usize> {
        self.meta.as_ref()?.nodes.binary_search(&id).ok()
    }

    /// Fine cell `cell`'s row of slot `slot`, decoding its chunk on first
    /// use (reading the record with `read(frame_within_profiles)` if it is
    /// not in memory).
    pub fn row(
        &self,
        slot: usize,
        cell: usize,
        read: impl FnOnce(usize) -> Result<ProfileChunk, MrvisError>,
    ) -> Result<ProfileRow<'_>, MrvisError> {
        let meta = self
            .meta
            .as_ref()
            .ok_or_else(|| corrupt("no profiles".into()))?;
        let k = cell / meta.chunk_cells;
        let cs = self
            .slots
            .get(slot)
            .and_then(|s| s.get(k))
            .ok_or_else(|| corrupt(format!("profile slot {slot}, cell {cell} out of range")))?;
        if cs.decoded.get().is_none() {
            let first = k * meta.chunk_cells;
            let (lo, hi) = match &cs.record {
                Some(r) => r.decode(meta, meta.nodes[slot], first),
                None => read(slot * meta.chunks() + k)?.decode(meta, meta.nodes[slot], first),
            }
            .map_err(corrupt)?;
            let _ = cs.decoded.set(Decoded { lo, hi });
        }
        let d = cs
            .decoded
            .get()
            .ok_or_else(|| corrupt("profile chunk could not be kept".into()))?;
        let (edges, rows) = (meta.params.bins + 1, meta.chunk_cells);
        let r = cell % rows;
        fn seq(data: &[f32], seg: usize, edges: usize, rows: usize, r: usize) -> Seq<'_> {
            Seq {
                data,
                base: seg * edges * rows + r,
                stride: rows,
                last: edges - 1,
            }
        }
        Ok(ProfileRow {
            o_lo: seq(&d.lo, 0, edges, rows, r),
            o_hi: seq(&d.hi, 0, edges, rows, r),
            i_lo: seq(&d.lo, 1, edges, rows, r),
            i_hi: seq(&d.hi, 1, edges, rows, r),
        })
    }

    /// The record of chunk `k` of slot `slot` for writing: the in-memory one,
    /// or `read(frame_within_profiles)`'s.
    pub fn record(
        &self,
        slot: usize,
        k: usize,
        read: impl FnOnce(usize) -> Result<ProfileChunk, MrvisError>,
    ) -> Result<ProfileChunk, MrvisError> {
        let meta = self
            .meta
            .as_ref()
            .ok_or_else(|| corrupt("no profiles".into()))?;
        match self.slots.get(slot).and_then(|s| s.get(k)) {
            Some(ChunkSlot {
                record: Some(r), ..
            }) => Ok(r.clone()),
            Some(_) => read(slot * meta.chunks() + k),
            None => Err(corrupt(format!(
                "profile slot {slot}, chunk {k} out of range"
            ))),
        }
    }

    /// Bytes of the decoded profile values held in memory (f32 lo and hi).
    pub fn value_bytes(&self) -> usize {
        self.slots
            .iter()
            .flatten()
            .filter_map(|c| c.decoded.get())
            .map(|d| 4 * (d.lo.len() + d.hi.len()))
            .sum()
    }
}
