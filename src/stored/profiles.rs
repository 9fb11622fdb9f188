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

use crate::MrvisError;
use crate::formfactor::bound_profile::ProfileRow;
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
        self.cells / self.chunk_cells
    }

    /// Checks what the reader relies on.
    ///
    /// # Errors
    /// A description of the first defect.
    pub(crate) fn check(&self, node_count: usize) -> Result<(), String> {
        let p = &self.params;
        let ok = self.cells.is_power_of_two()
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
        self.nodes.len() * self.chunks()
    }
}

/// One chunk of one node's profile: rows `first_cell .. first_cell + rows`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProfileChunk {
    /// The node id.
    pub node: u32,
    /// The first fine cell of the chunk.
    pub first_cell: u32,
    /// Lower ends, `rows × (K + 1)`.
    pub lo: Vec<f32>,
    /// Upper ends.
    pub hi: Vec<f32>,
}

impl ProfileChunk {
    /// Checks a decoded chunk against the meta (node, position, size,
    /// `0 ≤ lo ≤ hi`, finite).
    fn check(&self, meta: &ProfileMeta, node: u32, first_cell: usize) -> Result<(), String> {
        let n = meta.chunk_cells * (meta.params.bins + 1);
        if self.node != node || self.first_cell as usize != first_cell {
            return Err(format!(
                "profile chunk of node {} at cell {}, expected node {node} at cell {first_cell}",
                self.node, self.first_cell
            ));
        }
        if self.lo.len() != n || self.hi.len() != n {
            return Err(format!(
                "profile chunk of node {node} at cell {first_cell} holds {} / {} values, expected {n}",
                self.lo.len(),
                self.hi.len()
            ));
        }
        if let Some(i) = (0..n).find(|&i| {
            let (l, h) = (self.lo[i], self.hi[i]);
            !(l.is_finite() && h.is_finite() && l >= 0.0 && l <= h)
        }) {
            return Err(format!(
                "profile chunk of node {node} at cell {first_cell}: bad enclosure [{}, {}] at value {i}",
                self.lo[i], self.hi[i]
            ));
        }
        Ok(())
    }
}

/// The decoded (or in-memory) chunks: `slots[s][k]` is chunk `k` of node `meta.nodes[s]`.
#[derive(Debug, Default)]
pub(crate) struct Profiles {
    pub meta: Option<ProfileMeta>,
    pub domain: Option<Circle>,
    pub slots: Vec<Vec<OnceLock<ProfileChunk>>>,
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
            .map(|_| (0..m.chunks()).map(|_| OnceLock::new()).collect())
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
        let fit = (CHUNK_BYTES / (8 * edges)).max(1);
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
            let per = chunk_cells * edges;
            let chunks =
                p.lo.chunks(per)
                    .zip(p.hi.chunks(per))
                    .enumerate()
                    .map(|(k, (lo, hi))| {
                        let slot = OnceLock::new();
                        let _ = slot.set(ProfileChunk {
                            node: p.node,
                            first_cell: (k * chunk_cells) as u32,
                            lo: lo.to_vec(),
                            hi: hi.to_vec(),
                        });
                        slot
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

    /// Fine cell `cell`'s row of slot `slot`, decoding its chunk with
    /// `decode(frame_within_profiles)` on first use.
    pub fn row(
        &self,
        slot: usize,
        cell: usize,
        decode: impl FnOnce(usize) -> Result<ProfileChunk, MrvisError>,
    ) -> Result<ProfileRow<'_>, MrvisError> {
        let corrupt = |reason: String| {
            MrvisError::Storage(mrvis_storage::StorageError::Corrupt { offset: 0, reason })
        };
        let meta = self
            .meta
            .as_ref()
            .ok_or_else(|| corrupt("no profiles".into()))?;
        let k = cell / meta.chunk_cells;
        let chunk_slot = self
            .slots
            .get(slot)
            .and_then(|s| s.get(k))
            .ok_or_else(|| corrupt(format!("profile slot {slot}, cell {cell} out of range")))?;
        if chunk_slot.get().is_none() {
            let chunk = decode(slot * meta.chunks() + k)?;
            chunk
                .check(meta, meta.nodes[slot], k * meta.chunk_cells)
                .map_err(corrupt)?;
            let _ = chunk_slot.set(chunk);
        }
        let chunk = chunk_slot
            .get()
            .ok_or_else(|| corrupt("profile chunk could not be kept".into()))?;
        let edges = meta.params.bins + 1;
        let r = (cell % meta.chunk_cells) * edges;
        Ok(ProfileRow {
            lo: &chunk.lo[r..r + edges],
            hi: &chunk.hi[r..r + edges],
        })
    }

    /// Serialised bytes of the profile values held (decoded chunks).
    pub fn value_bytes(&self) -> usize {
        self.slots
            .iter()
            .flatten()
            .filter_map(OnceLock::get)
            .map(|c| 4 * (c.lo.len() + c.hi.len()))
            .sum()
    }
}
