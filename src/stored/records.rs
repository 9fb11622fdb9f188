//! The records of a stored hierarchy: one node with its stored functions,
//! and the meta data the container header carries ([`super`] module docs,
//! "File layout").

use serde::{Deserialize, Serialize};

use super::profiles::ProfileMeta;
use crate::{Aabb, Segment};

/// The container `kind` of a stored hierarchy.
pub const CONTAINER_KIND: &str = "mrvis.stored-hierarchy.v1";

/// Nodes per container frame ("a few dozen": small enough that a query
/// touching a part of the hierarchy decodes little more than that part).
pub const DEFAULT_FRAME_NODES: usize = 32;

/// The stored directional functions of one cluster (docs/design.md §2.3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClusterFunctions<F> {
    /// `τ̄`, two-sided (lower and upper envelopes both meaningful).
    pub transmittance: F,
    /// `R2`, an upper envelope.
    pub r2: F,
    /// `D`, the slice discrepancy, an upper envelope.
    pub discrepancy: F,
    /// `R1(·; δ_j)` for the ladder `δ_j` of [`StoredMeta::r1_deltas`], upper envelopes.
    pub r1: Vec<F>,
}

/// One node of a stored hierarchy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StoredNode<F> {
    /// The node's tight box.
    pub bbox: Aabb,
    /// Children ids (preorder: both larger than this node's id), `None` for a leaf.
    pub children: Option<[u32; 2]>,
    /// Number of occluders under the node.
    pub occluder_count: u32,
    /// The occluders of a leaf, exactly; empty for internal nodes.
    pub occluders: Vec<Segment>,
    /// The stored functions.
    pub functions: ClusterFunctions<F>,
}

impl<F> StoredNode<F> {
    /// Whether the node is a leaf.
    #[must_use]
    pub fn is_leaf(&self) -> bool {
        self.children.is_none()
    }
}

/// What describes a stored hierarchy besides its nodes (stored as the
/// container header's `params_json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StoredMeta {
    /// Cells of the angular domain `Circle::half_turn(cells)`.
    pub cells: usize,
    /// The R1 ladder `δ_j` (docs/design.md §6: `δ_j = 2^j π/N`).
    pub r1_deltas: Vec<f64>,
    /// Number of nodes (the root is node 0).
    pub node_count: usize,
    /// Number of occluders of the scene.
    pub occluder_count: usize,
    /// Nodes per frame.
    pub frame_nodes: usize,
    /// Leaf size of the hierarchy build.
    pub leaf_size: usize,
    /// The backend's name (`dense`, `haar`, `daubechies`, `harmonic`, `exact`).
    pub backend: String,
    /// The codec parameters as JSON (free-form, for display and provenance).
    pub codec_json: String,
    /// Functions the codec could not encode at its target, stored with a
    /// loosened target or densely instead ([`encode_robust`](super::build::encode_robust)).
    #[serde(default)]
    pub codec_fallbacks: usize,
    /// The refinement of the top clusters' enclosures the functions were
    /// encoded from ([`crate::visibility::refine`]), `None` if none.
    #[serde(default)]
    pub refine: Option<crate::visibility::refine::RefineParams>,
    /// The cumulative blocked profiles of the top clusters
    /// ([`crate::visibility::profile`]), `None` if none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub profile: Option<ProfileMeta>,
}
