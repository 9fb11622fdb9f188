//! Exact evaluation: a leaf's occluders, or a whole subtree's, clipped to
//! the hull and swept by the exact reference (docs/design.md §2.2).

use mrvis_storage::{Circle, DirectionalFunction};
use serde::de::DeserializeOwned;

use super::context::QueryContext;
use crate::formfactor::exact::beam::BoxPlacement;
use crate::formfactor::exact::reference::visible_measure;
use crate::{MrvisError, Segment};

impl<F> QueryContext<'_, F>
where
    F: DirectionalFunction<Domain = Circle> + DeserializeOwned,
{
    /// The exact `F_C` of a leaf: the exact sweep on its occluders clipped
    /// to the hull (docs/design.md §2.2 reference evaluator).
    pub(crate) fn exact_occluders(&mut self, occluders: &[Segment]) -> f64 {
        let clipped: Vec<Segment> = occluders
            .iter()
            .filter_map(|o| self.beam.clip_in(&self.frame, o))
            .collect();
        self.exact_clipped(&clipped)
    }

    /// The exact `F_C` through occluders already clipped to the hull.
    fn exact_clipped(&mut self, clipped: &[Segment]) -> f64 {
        let (measure, events) = visible_measure(&self.beam, clipped);
        // One weight pair per event and gap; the reference sweep takes its
        // points from s1.a, at most 2R from any point of the hull: ×2.
        self.charge(
            4.0 * (events as f64 + 2.0 * clipped.len() as f64 + 4.0),
            0.0,
        );
        measure * self.form_factor_per_measure
    }

    /// The exact `F_C` over all of `C`'s occluders (clipped).
    pub(super) fn exact_subtree(&mut self, id: u32) -> Result<f64, MrvisError> {
        let clipped = self.clipped_subtree(id)?;
        Ok(self.exact_clipped(&clipped))
    }

    /// All of node `id`'s occluders clipped to the hull, in a fixed order
    /// (subtrees whose box misses the hull left out).
    pub(super) fn clipped_subtree(&mut self, id: u32) -> Result<Vec<Segment>, MrvisError> {
        let stored = self.stored;
        let mut occ = Vec::new();
        let mut stack = vec![id];
        while let Some(n) = stack.pop() {
            let node = stored.node(n)?;
            match node.children {
                Some([a, b]) => {
                    if self.beam.classify(&self.frame.aabb(&node.bbox)) != BoxPlacement::Outside {
                        stack.push(a);
                        stack.push(b);
                    }
                }
                None => occ.extend(
                    node.occluders
                        .iter()
                        .filter_map(|o| self.beam.clip_in(&self.frame, o)),
                ),
            }
        }
        Ok(occ)
    }
}
