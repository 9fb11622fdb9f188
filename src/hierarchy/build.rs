//! Building the hierarchy: median split of segment midpoints on the longer axis.

use std::cmp::Ordering;

use super::{BuildParams, Hierarchy, Node, NodeId};
use crate::{Aabb, MrvisError, Scene, Segment};

impl Hierarchy {
    /// Builds the hierarchy of `scene`'s occluders.
    ///
    /// # Split rule
    /// A node with at most `leaf_size` occluders is a leaf. Otherwise its
    /// `m` occluders are ordered by the coordinate of their **midpoints** along
    /// the longer axis of the node's (tight) box — `x` when the two sides are
    /// equal — with ties broken by the other midpoint coordinate and then by
    /// the occluder's index in the scene (a total, deterministic order). The
    /// first `⌊m/2⌋` occluders of that order go to the left child, the others
    /// to the right child. So
    ///
    /// - the split is at the median of the midpoints, and an occluder that
    ///   straddles the split line goes to the side of its midpoint (its box
    ///   then sticks out of the child's half of the parent box, which is fine:
    ///   every box is recomputed tightly from its own occluders);
    /// - occluders whose midpoints coincide (even all of them) are divided by
    ///   the tie-break order — this is the fallback "split by index" — so both
    ///   children are never empty and the depth is at most
    ///   `⌈log₂(n / leaf_size)⌉ + 1` levels: building never recurses forever.
    ///
    /// Each occluder ends in exactly one leaf. Nodes are stored in preorder
    /// (see the module documentation).
    ///
    /// # Errors
    /// - [`MrvisError::BadParameter`] if the scene is empty, `leaf_size` is 0,
    ///   or the scene has more than `u32::MAX / 2` occluders;
    /// - [`MrvisError::BadGeometry`] if an occluder has a non-finite coordinate
    ///   or zero length (scene index in the message).
    pub fn build(scene: &Scene, params: BuildParams) -> Result<Hierarchy, MrvisError> {
        let n = scene.occluders.len();
        if n == 0 {
            return Err(MrvisError::BadParameter {
                name: "scene",
                reason: "a hierarchy needs at least one occluder, found an empty scene".into(),
            });
        }
        if n > (u32::MAX / 2) as usize {
            return Err(MrvisError::BadParameter {
                name: "scene",
                reason: format!(
                    "at most {} occluders are supported, found {n}",
                    u32::MAX / 2
                ),
            });
        }
        if params.leaf_size == 0 {
            return Err(MrvisError::BadParameter {
                name: "leaf_size",
                reason: "must be at least 1, found 0".into(),
            });
        }
        for (i, s) in scene.occluders.iter().enumerate() {
            if !(s.a.is_finite() && s.b.is_finite()) {
                return Err(MrvisError::BadGeometry(format!(
                    "occluder {i} ({}, {}) - ({}, {}) has a non-finite coordinate",
                    s.a.x, s.a.y, s.b.x, s.b.y
                )));
            }
            if s.a == s.b {
                return Err(MrvisError::BadGeometry(format!(
                    "occluder {i} ({}, {}) - ({}, {}) has zero length",
                    s.a.x, s.a.y, s.b.x, s.b.y
                )));
            }
        }

        // Working array: (segment, scene index), permuted in place.
        let mut items: Vec<(Segment, u32)> = scene
            .occluders
            .iter()
            .enumerate()
            .map(|(i, s)| (*s, i as u32))
            .collect();
        let mut nodes: Vec<Node> = Vec::with_capacity(2 * n / params.leaf_size.max(1) + 1);
        let mut depth = 0usize;
        // Explicit stack (range start, range end, parent id or u32::MAX, slot, level):
        // pushing the right child before the left one yields preorder ids.
        let mut stack: Vec<(usize, usize, NodeId, usize, usize)> = vec![(0, n, NodeId::MAX, 0, 1)];
        while let Some((start, end, parent, slot, level)) = stack.pop() {
            let id = nodes.len() as NodeId;
            if parent != NodeId::MAX {
                if let Some(ch) = nodes[parent as usize].children.as_mut() {
                    ch[slot] = id;
                }
            }
            depth = depth.max(level);
            let bbox = tight_box(&items[start..end]);
            let m = end - start;
            if m <= params.leaf_size {
                nodes.push(Node {
                    bbox,
                    children: None,
                    range: start as u32..end as u32,
                });
                continue;
            }
            let ext = bbox.extent();
            let axis = usize::from(ext.y > ext.x);
            let k = m / 2;
            items[start..end].select_nth_unstable_by(k, |p, q| split_order(p, q, axis));
            nodes.push(Node {
                bbox,
                children: Some([NodeId::MAX, NodeId::MAX]),
                range: start as u32..end as u32,
            });
            stack.push((start + k, end, id, 1, level + 1));
            stack.push((start, start + k, id, 0, level + 1));
        }
        let (occluders, original_index) = items.into_iter().unzip();
        Ok(Hierarchy {
            nodes,
            occluders,
            original_index,
            leaf_size: params.leaf_size,
            depth,
        })
    }
}

/// The tight box of a non-empty set of occluders: the union of their boxes.
pub(super) fn tight_box(items: &[(Segment, u32)]) -> Aabb {
    items
        .iter()
        .fold(Aabb::empty(), |b, (s, _)| b.union(&s.bounding_box()))
}

/// The split order of [`Hierarchy::build`]: midpoint coordinate on `axis`, then
/// the other midpoint coordinate, then the scene index.
fn split_order(p: &(Segment, u32), q: &(Segment, u32), axis: usize) -> Ordering {
    let (mp, mq) = (p.0.midpoint(), q.0.midpoint());
    let (kp, kq) = if axis == 0 {
        ((mp.x, mp.y), (mq.x, mq.y))
    } else {
        ((mp.y, mp.x), (mq.y, mq.x))
    };
    kp.0.total_cmp(&kq.0)
        .then(kp.1.total_cmp(&kq.1))
        .then(p.1.cmp(&q.1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::DVec2;

    fn seg(x0: f64, y0: f64, x1: f64, y1: f64) -> Segment {
        Segment::new(DVec2::new(x0, y0), DVec2::new(x1, y1))
    }

    #[test]
    fn rejects_empty_scene_and_zero_leaf_size() {
        let empty = Scene::default();
        assert!(matches!(
            Hierarchy::build(&empty, BuildParams::default()),
            Err(MrvisError::BadParameter { name: "scene", .. })
        ));
        let one = Scene {
            occluders: vec![seg(0.0, 0.0, 1.0, 1.0)],
        };
        assert!(matches!(
            Hierarchy::build(&one, BuildParams { leaf_size: 0 }),
            Err(MrvisError::BadParameter {
                name: "leaf_size",
                ..
            })
        ));
    }

    #[test]
    fn rejects_bad_geometry() {
        let nan = Scene {
            occluders: vec![seg(0.0, 0.0, 1.0, 1.0), seg(f64::NAN, 0.0, 1.0, 1.0)],
        };
        let e = Hierarchy::build(&nan, BuildParams::default()).unwrap_err();
        assert!(e.to_string().contains("occluder 1"), "{e}");
        let zero = Scene {
            occluders: vec![seg(2.0, 3.0, 2.0, 3.0)],
        };
        assert!(matches!(
            Hierarchy::build(&zero, BuildParams::default()),
            Err(MrvisError::BadGeometry(_))
        ));
    }

    #[test]
    fn identical_occluders_split_by_index() {
        let scene = Scene {
            occluders: vec![seg(0.0, 0.0, 1.0, 0.0); 1000],
        };
        let h = Hierarchy::build(&scene, BuildParams { leaf_size: 1 }).unwrap();
        h.assert_well_formed();
        assert_eq!(h.len(), 1999);
        assert_eq!(h.depth(), 11);
        assert!(
            h.nodes()
                .iter()
                .filter(|n| n.is_leaf())
                .all(|n| n.len() == 1)
        );
    }

    #[test]
    fn single_leaf() {
        let scene = Scene {
            occluders: vec![seg(0.0, 0.0, 1.0, 2.0), seg(3.0, -1.0, 2.0, 0.5)],
        };
        let h = Hierarchy::build(&scene, BuildParams::default()).unwrap();
        h.assert_well_formed();
        assert_eq!(h.len(), 1);
        assert_eq!(h.depth(), 1);
        assert_eq!(
            h.node(0).bbox,
            Aabb::new(DVec2::new(0.0, -1.0), DVec2::new(3.0, 2.0))
        );
    }
}
