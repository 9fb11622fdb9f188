//! HFormFactor with a proven bound (Soler & Sillion §5–6; docs/design.md §2.9).
//!
//! When the children of `C` are too correlated to recombine, integrate in
//! line space the product of approximate transmittances over a cut of the
//! hierarchy under `C`: clusters of the cut are replaced by their per-cell
//! stored `τ̂` on their box projection, leaves keep their exact occluders. The
//! product is integrated exactly (the pieces between projection swaps and cell
//! edges, [`crate::formfactor::exact::integrate`]), and its error is bounded by the
//! sum over the cut of `∫∫ |τ_k − τ̂_k|` ([`crate::formfactor::bounds::product`]), which
//! needs no independence assumption.
//!
//! # Refinement
//!
//! Start from the children of `C`; while the bound exceeds the budget,
//! replace the cut member with the largest bound by its children (members
//! outside the hull are dropped, straddling internal members are always
//! replaced, leaves are exact and cost nothing). The integration cost grows
//! with the cut, so when the cut would hold more than [`H_MAX_POINTS`]
//! projected points (or when the first cut's bound is more than
//! [`H_HOPELESS`] times the budget) the evaluator stops refining and evaluates `F_C` exactly
//! with the reference sweep over all of `C`'s occluders (clipped). Either way
//! the result is certified, and its bound fits the budget.

use mrvis_storage::{Circle, DirectionalFunction};
use serde::de::DeserializeOwned;

use super::context::{Estimate, NodeData, QueryContext};
use super::product::CutMember;
use crate::formfactor::bounds::product::product_piece;
use crate::formfactor::exact::beam::BoxPlacement;
use crate::{MrvisError, Segment};

/// Largest number of projected points (4 for the beam, 4 per approximated
/// cluster, 2 per exact occluder) of a product integration; beyond it the
/// cluster is evaluated exactly instead.
pub const H_MAX_POINTS: usize = 64;

/// When the first cut's bound exceeds this multiple of the budget, the
/// product is not attempted and the cluster is evaluated exactly.
pub const H_HOPELESS: f64 = 8.0;

impl<F> QueryContext<'_, F>
where
    F: DirectionalFunction<Domain = Circle> + DeserializeOwned,
{
    /// Adds the cut member(s) for a node (module docs, "Refinement").
    fn push_member(&mut self, data: NodeData, cut: &mut Vec<CutMember>) -> Result<(), MrvisError> {
        match data.placement {
            BoxPlacement::Outside => Ok(()),
            _ if data.leaf => {
                let stored = self.stored;
                let node = stored.node(data.id)?;
                let segments: Vec<Segment> = node
                    .occluders
                    .iter()
                    .filter_map(|o| self.beam.clip_in(&self.frame, o))
                    .collect();
                if !segments.is_empty() {
                    cut.push(CutMember::Exact { segments });
                }
                Ok(())
            }
            BoxPlacement::Straddling => self.push_children(data.id, cut),
            BoxPlacement::Inside => {
                let error: f64 = data
                    .geom
                    .iter()
                    .zip(&data.vals)
                    .filter_map(|(g, v)| v.as_ref().map(|v| product_piece(g, v)))
                    .sum::<f64>()
                    * self.form_factor_per_measure;
                cut.push(CutMember::Approx { data, error });
                Ok(())
            }
        }
    }

    /// Adds the cut members for the children of node `id`.
    fn push_children(&mut self, id: u32, cut: &mut Vec<CutMember>) -> Result<(), MrvisError> {
        let stored = self.stored;
        if let Some([a, b]) = stored.node(id)?.children {
            let da = self.node_data(a)?;
            self.push_member(da, cut)?;
            let db = self.node_data(b)?;
            self.push_member(db, cut)?;
        }
        Ok(())
    }

    /// HFormFactor for internal node `id` with budget `eps`, given its
    /// children's data (module docs): `F̂_C` with error `e_C ≤ eps`.
    pub(crate) fn h_form_factor(
        &mut self,
        id: u32,
        eps: f64,
        children: [NodeData; 2],
    ) -> Result<Estimate, MrvisError> {
        let mut cut = Vec::new();
        let [a, b] = children;
        self.push_member(a, &mut cut)?;
        self.push_member(b, &mut cut)?;
        // Refining roughly halves a member's bound per level, and the point
        // budget allows only a few levels: far above ε, go exact at once.
        let first: f64 = cut
            .iter()
            .map(|m| match m {
                CutMember::Approx { error, .. } => *error,
                CutMember::Exact { .. } => 0.0,
            })
            .sum();
        if first > H_HOPELESS * eps {
            self.stats.h_exact += 1;
            return Ok(Estimate::exact(self.exact_subtree(id)?));
        }
        loop {
            let points = 4 + cut.iter().map(CutMember::points).sum::<usize>();
            if points > H_MAX_POINTS {
                self.stats.h_exact += 1;
                return Ok(Estimate::exact(self.exact_subtree(id)?));
            }
            let total: f64 = cut
                .iter()
                .map(|m| match m {
                    CutMember::Approx { error, .. } => *error,
                    CutMember::Exact { .. } => 0.0,
                })
                .sum();
            if total <= eps {
                let f = self.integrate_product(&cut)?;
                return Ok(Estimate {
                    value: f,
                    error: total,
                });
            }
            // Refine the member with the largest bound.
            let worst = cut
                .iter()
                .enumerate()
                .filter_map(|(i, m)| match m {
                    CutMember::Approx { error, .. } => Some((i, *error)),
                    CutMember::Exact { .. } => None,
                })
                .max_by(|x, y| x.1.total_cmp(&y.1))
                .map(|(i, _)| i);
            let Some(i) = worst else {
                // Only exact members: total is 0, handled above.
                let f = self.integrate_product(&cut)?;
                return Ok(Estimate::exact(f));
            };
            let CutMember::Approx { data, .. } = cut.swap_remove(i) else {
                continue;
            };
            if data.leaf {
                self.push_member(data, &mut cut)?;
            } else {
                self.push_children(data.id, &mut cut)?;
            }
        }
    }
}
