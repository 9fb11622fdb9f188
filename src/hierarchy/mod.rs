//! The binary cluster hierarchy over occluders (docs/design.md §1, stage 1).
//!
//! A [`Hierarchy`] is a binary tree of axis-aligned clusters stored in flat
//! arrays:
//!
//! - [`Hierarchy::occluders`] is a permuted copy of the scene's occluders, so
//!   that the occluders of every node form one contiguous range of it
//!   ([`Node::range`], [`Hierarchy::occluders_of`]);
//! - [`Hierarchy::nodes`] holds the nodes in **preorder**: the root is node 0,
//!   the left child of node `i` is `i + 1`, and its right child follows the
//!   whole left subtree. Children therefore always have larger ids than their
//!   parent, which lets bottom-up passes simply walk the ids backwards (the
//!   precomputation in [`crate::visibility::precompute`] relies on it).
//!
//! Every box is *tight*: it is exactly the union of the bounding boxes of the
//! node's occluders. The split rule is documented on [`Hierarchy::build`];
//! the invariants are checked by [`Hierarchy::validate`] /
//! [`Hierarchy::assert_well_formed`].

mod build;
mod validate;

use std::ops::Range;

use serde::{Deserialize, Serialize};

use crate::{Aabb, Segment};

/// Index of a node in [`Hierarchy::nodes`].
pub type NodeId = u32;

/// Parameters of [`Hierarchy::build`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct BuildParams {
    /// A node with at most this many occluders is a leaf (must be ≥ 1).
    pub leaf_size: usize,
}

impl Default for BuildParams {
    /// `leaf_size = 8`: about `n/3` nodes for `n` occluders, which keeps the
    /// precomputed enclosures of 10⁵ occluders near one gigabyte.
    fn default() -> Self {
        Self { leaf_size: 8 }
    }
}

/// One cluster of the hierarchy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Node {
    /// The tight axis-aligned box of the node's occluders.
    pub bbox: Aabb,
    /// `Some([left, right])` for an internal node, `None` for a leaf.
    pub children: Option<[NodeId; 2]>,
    /// The node's occluders: a non-empty range of [`Hierarchy::occluders`].
    pub range: Range<u32>,
}

impl Node {
    /// Whether the node is a leaf.
    #[must_use]
    pub fn is_leaf(&self) -> bool {
        self.children.is_none()
    }

    /// Number of occluders in the node.
    #[must_use]
    pub fn len(&self) -> usize {
        (self.range.end - self.range.start) as usize
    }

    /// Whether the node holds no occluder (never true in a well-formed hierarchy).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.range.is_empty()
    }
}

/// A binary hierarchy of axis-aligned clusters over a scene's occluders.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Hierarchy {
    nodes: Vec<Node>,
    occluders: Vec<Segment>,
    original_index: Vec<u32>,
    leaf_size: usize,
    depth: usize,
}

impl Hierarchy {
    /// All nodes, in preorder (see the module documentation).
    #[must_use]
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// The node `id`.
    ///
    /// # Panics
    /// If `id` is not a node of this hierarchy (`id as usize >= nodes().len()`).
    #[must_use]
    pub fn node(&self, id: NodeId) -> &Node {
        &self.nodes[id as usize]
    }

    /// The root's id (always 0).
    #[must_use]
    pub fn root(&self) -> NodeId {
        0
    }

    /// The permuted copy of the scene's occluders that node ranges index.
    #[must_use]
    pub fn occluders(&self) -> &[Segment] {
        &self.occluders
    }

    /// The occluders of node `id`, a contiguous slice of [`Hierarchy::occluders`].
    ///
    /// # Panics
    /// If `id` is not a node of this hierarchy.
    #[must_use]
    pub fn occluders_of(&self, id: NodeId) -> &[Segment] {
        let r = &self.nodes[id as usize].range;
        &self.occluders[r.start as usize..r.end as usize]
    }

    /// For each entry of [`Hierarchy::occluders`], its index in the scene the
    /// hierarchy was built from.
    #[must_use]
    pub fn original_indices(&self) -> &[u32] {
        &self.original_index
    }

    /// The leaf size the hierarchy was built with.
    #[must_use]
    pub fn leaf_size(&self) -> usize {
        self.leaf_size
    }

    /// Number of levels: the number of nodes on the longest root-to-leaf path
    /// (1 for a hierarchy that is a single leaf).
    #[must_use]
    pub fn depth(&self) -> usize {
        self.depth
    }

    /// The ids of the nodes at depth ≤ `depth` (the root has depth 0),
    /// sorted: the clusters that refinement and profiles treat.
    #[must_use]
    pub fn top_nodes(&self, depth: usize) -> Vec<NodeId> {
        let mut out = Vec::new();
        let mut stack = vec![(self.root(), 0usize)];
        while let Some((id, d)) = stack.pop() {
            out.push(id);
            if d < depth {
                if let Some([a, b]) = self.node(id).children {
                    stack.push((b, d + 1));
                    stack.push((a, d + 1));
                }
            }
        }
        out.sort_unstable();
        out
    }

    /// Number of nodes.
    #[must_use]
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether there are no nodes (never true for a built hierarchy).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use crate::{DVec2, Scene, Segment};

    use super::{BuildParams, Hierarchy};

    fn grid(n: usize) -> Hierarchy {
        let occluders = (0..n)
            .map(|i| {
                let x = i as f64;
                Segment::new(DVec2::new(x, 0.0), DVec2::new(x + 0.5, 0.3 * x))
            })
            .collect();
        Hierarchy::build(&Scene { occluders }, BuildParams { leaf_size: 1 }).unwrap()
    }

    /// The depth of node `id` below the root.
    fn depth_of(h: &Hierarchy, id: u32) -> usize {
        let mut path = vec![(h.root(), 0usize)];
        while let Some((n, d)) = path.pop() {
            if n == id {
                return d;
            }
            if let Some([a, b]) = h.node(n).children {
                path.push((a, d + 1));
                path.push((b, d + 1));
            }
        }
        panic!("node {id} not reachable");
    }

    #[test]
    fn top_nodes_are_the_sorted_nodes_within_the_depth() {
        let h = grid(37);
        assert_eq!(h.top_nodes(0), vec![h.root()]);
        for depth in 0..h.depth() + 2 {
            let top = h.top_nodes(depth);
            assert!(top.windows(2).all(|w| w[0] < w[1]), "sorted, no duplicates");
            let want: Vec<u32> = (0..h.len() as u32)
                .filter(|&id| depth_of(&h, id) <= depth)
                .collect();
            assert_eq!(top, want, "depth {depth}");
        }
        assert_eq!(h.top_nodes(h.depth()).len(), h.len());
    }
}
