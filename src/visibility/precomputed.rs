//! What the precomputation produces and the refinement tightens: per
//! cluster, one enclosure per cell of every directional function
//! (docs/design.md §2.3, paper §7.1), and the parameters that shape them.

use mrvis_storage::{Circle, Enclosure};
use serde::{Deserialize, Serialize};

/// Default number of cells N on `[0, π)`.
pub const DEFAULT_CELLS: usize = 256;
/// Default number of R1 windows (the ladder `δ_j = 2^j π/N`, `j < R1_LEVELS`).
pub const R1_LEVELS: usize = 6;

/// Parameters of [`crate::visibility::precompute::precompute`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct PrecomputeParams {
    /// Number of cells N, a power of two in `1..=2^20`.
    pub cells: usize,
    /// Number of R1 windows (`0..=24`).
    pub r1_levels: usize,
}

impl Default for PrecomputeParams {
    fn default() -> Self {
        Self {
            cells: DEFAULT_CELLS,
            r1_levels: R1_LEVELS,
        }
    }
}

/// The enclosures of one cluster's directional functions, one interval per cell.
///
/// `transmittance`, `r2` and `projection_len` have rigorous lower and upper
/// ends; `discrepancy` and `r1` have the trivially safe lower end 0 (they are
/// upper-only functions).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClusterEnclosures {
    /// τ̄, the directional transmittance.
    pub transmittance: Enclosure<Circle>,
    /// R2 = ‖τ − τ̄‖ on P.
    pub r2: Enclosure<Circle>,
    /// D, the discrepancy.
    pub discrepancy: Enclosure<Circle>,
    /// R1(θ; δ_j) for the ladder `j = 0..r1_levels`, centred frame.
    pub r1: Vec<Enclosure<Circle>>,
    /// |P_C(θ)|.
    pub projection_len: Enclosure<Circle>,
}

/// The precomputed enclosures of every cluster of a hierarchy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Precomputed {
    /// Number of cells N.
    pub cells: usize,
    /// The domain, `Circle::half_turn(N)`.
    pub domain: Circle,
    /// The R1 window half-widths `δ_j = 2^j π/N`.
    pub r1_deltas: Vec<f64>,
    /// Indexed by node id.
    pub clusters: Vec<ClusterEnclosures>,
}

impl Precomputed {
    /// The smallest ladder level `j` with `δ_j ≥ delta` (docs/design.md §6), or
    /// `None` if `delta` exceeds the largest window (or is NaN).
    #[must_use]
    pub fn r1_level_for(&self, delta: f64) -> Option<usize> {
        self.r1_deltas.iter().position(|&d| d >= delta)
    }
}
