//! Checking the hierarchy's invariants (parry's `bvh_validation` style).

use super::{Hierarchy, NodeId};
use crate::{Aabb, MrvisError, Scene};

impl Hierarchy {
    /// Checks every structural invariant and returns the first violation.
    ///
    /// The invariants:
    /// 1. there is at least one node and one occluder; the root (node 0)
    ///    covers all of [`Hierarchy::occluders`];
    /// 2. [`Hierarchy::original_indices`] is a permutation of `0..n`;
    /// 3. every node's range is non-empty and in bounds, and its box is
    ///    exactly the union of its occluders' boxes (boxes are tight);
    /// 4. nodes are in preorder: the left child of `i` is `i + 1`, the right
    ///    child is `i + 1 + size(left subtree)`; each non-root node has
    ///    exactly one parent (so every node is reachable from the root);
    /// 5. the children's ranges partition the parent's range (left then
    ///    right, contiguous), and the parent's box contains both children's;
    /// 6. leaves hold at most `leaf_size` occluders, and every occluder lies
    ///    in exactly one leaf;
    /// 7. the recorded depth is the longest root-to-leaf path.
    ///
    /// # Errors
    /// [`MrvisError::BadGeometry`] naming the node and the broken invariant.
    pub fn validate(&self) -> Result<(), MrvisError> {
        let bad = |msg: String| {
            Err(MrvisError::BadGeometry(format!(
                "malformed hierarchy: {msg}"
            )))
        };
        let n = self.occluders.len();
        let nn = self.nodes.len();
        if nn == 0 || n == 0 {
            return bad(format!(
                "{nn} nodes and {n} occluders; both must be non-zero"
            ));
        }
        if nn > u32::MAX as usize || n > u32::MAX as usize {
            return bad(format!("{nn} nodes / {n} occluders exceed u32 ids"));
        }
        if self.original_index.len() != n {
            return bad(format!(
                "{} original indices for {n} occluders",
                self.original_index.len()
            ));
        }
        let mut seen = vec![false; n];
        for (i, &o) in self.original_index.iter().enumerate() {
            match seen.get_mut(o as usize) {
                Some(s) if !*s => *s = true,
                _ => {
                    return bad(format!(
                        "original index {o} at position {i} is out of range or repeated"
                    ));
                }
            }
        }
        if self.nodes[0].range != (0..n as u32) {
            return bad(format!(
                "root range {:?}, expected 0..{n}",
                self.nodes[0].range
            ));
        }
        // Subtree sizes, bottom-up (children have larger ids by invariant 4,
        // which is checked below before the sizes are trusted).
        let mut parents = vec![0u32; nn];
        let mut subtree = vec![1usize; nn];
        let mut height = vec![1usize; nn];
        let mut leaf_cover = vec![0u32; n];
        for id in (0..nn).rev() {
            let node = &self.nodes[id];
            let (s, e) = (node.range.start as usize, node.range.end as usize);
            if s >= e || e > n {
                return bad(format!(
                    "node {id}: range {:?} empty or beyond {n}",
                    node.range
                ));
            }
            let tight = self.occluders[s..e]
                .iter()
                .fold(Aabb::empty(), |b, o| b.union(&o.bounding_box()));
            if tight != node.bbox {
                return bad(format!(
                    "node {id}: box {:?} is not the tight box {:?} of its occluders",
                    node.bbox, tight
                ));
            }
            match node.children {
                None => {
                    if e - s > self.leaf_size {
                        return bad(format!(
                            "leaf {id} holds {} occluders, more than leaf_size {}",
                            e - s,
                            self.leaf_size
                        ));
                    }
                    for c in &mut leaf_cover[s..e] {
                        *c += 1;
                    }
                }
                Some([l, r]) => {
                    let (l, r) = (l as usize, r as usize);
                    if l != id + 1 || r >= nn || r <= l {
                        return bad(format!("node {id}: children [{l}, {r}] break preorder"));
                    }
                    if r != id + 1 + subtree[l] {
                        return bad(format!(
                            "node {id}: right child {r} does not follow the left subtree ({} nodes)",
                            subtree[l]
                        ));
                    }
                    parents[l] += 1;
                    parents[r] += 1;
                    let (lr, rr) = (&self.nodes[l].range, &self.nodes[r].range);
                    if lr.start != node.range.start
                        || lr.end != rr.start
                        || rr.end != node.range.end
                    {
                        return bad(format!(
                            "node {id}: children ranges {lr:?}, {rr:?} do not partition {:?}",
                            node.range
                        ));
                    }
                    for c in [l, r] {
                        if !node.bbox.contains_box(&self.nodes[c].bbox) {
                            return bad(format!("node {id}: box does not contain child {c}'s box"));
                        }
                    }
                    subtree[id] = 1 + subtree[l] + subtree[r];
                    height[id] = 1 + height[l].max(height[r]);
                }
            }
        }
        if subtree[0] != nn {
            return bad(format!("the root reaches {} of {nn} nodes", subtree[0]));
        }
        if let Some(id) = (1..nn).find(|&i| parents[i] != 1) {
            return bad(format!("node {id} has {} parents", parents[id]));
        }
        if let Some(i) = leaf_cover.iter().position(|&c| c != 1) {
            return bad(format!("occluder {i} lies in {} leaves", leaf_cover[i]));
        }
        if height[0] != self.depth {
            return bad(format!(
                "depth recorded {} but the tree has {} levels",
                self.depth, height[0]
            ));
        }
        Ok(())
    }

    /// Checks, besides [`Hierarchy::validate`], that the hierarchy's occluders
    /// are exactly `scene`'s, permuted by [`Hierarchy::original_indices`].
    ///
    /// # Errors
    /// As [`Hierarchy::validate`], or [`MrvisError::BadGeometry`] if an occluder differs.
    pub fn validate_against(&self, scene: &Scene) -> Result<(), MrvisError> {
        self.validate()?;
        if scene.occluders.len() != self.occluders.len() {
            return Err(MrvisError::BadGeometry(format!(
                "malformed hierarchy: {} occluders for a scene of {}",
                self.occluders.len(),
                scene.occluders.len()
            )));
        }
        for (i, (o, &k)) in self.occluders.iter().zip(&self.original_index).enumerate() {
            if scene.occluders[k as usize] != *o {
                return Err(MrvisError::BadGeometry(format!(
                    "malformed hierarchy: occluder {i} is not scene occluder {k}"
                )));
            }
        }
        Ok(())
    }

    /// Panics unless [`Hierarchy::validate`] passes; for tests.
    ///
    /// # Panics
    /// With the violation's message, if the hierarchy is malformed.
    pub fn assert_well_formed(&self) {
        if let Err(e) = self.validate() {
            panic!("{e}");
        }
    }

    /// The ids of the leaves, in order of their ranges.
    #[must_use]
    pub fn leaves(&self) -> Vec<NodeId> {
        (0..self.nodes.len() as NodeId)
            .filter(|&i| self.nodes[i as usize].is_leaf())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hierarchy::BuildParams;
    use crate::{DVec2, Segment};

    fn scene(k: usize) -> Scene {
        Scene {
            occluders: (0..k)
                .map(|i| {
                    let x = (i as f64 * 0.618).fract() * 10.0;
                    let y = (i as f64 * 0.377).fract() * 5.0;
                    Segment::new(DVec2::new(x, y), DVec2::new(x + 0.3, y + 0.1))
                })
                .collect(),
        }
    }

    #[test]
    fn detects_corruption() {
        let s = scene(50);
        let h = Hierarchy::build(&s, BuildParams { leaf_size: 3 }).unwrap();
        h.validate_against(&s).unwrap();
        let mut bad = h.clone();
        bad.nodes[1].bbox.max.x += 1.0;
        assert!(bad.validate().is_err());
        let mut bad = h.clone();
        bad.original_index.swap(0, 1);
        assert!(bad.validate().is_ok());
        assert!(bad.validate_against(&s).is_err());
        let mut bad = h.clone();
        bad.depth += 1;
        assert!(bad.validate().is_err());
        let mut bad = h.clone();
        let last = bad.nodes.len() - 1;
        bad.nodes[last].range.end -= 1;
        assert!(bad.validate().is_err());
        let mut bad = h;
        bad.leaf_size = 1;
        assert!(bad.validate().is_err());
    }
}
