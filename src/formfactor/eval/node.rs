//! What one node costs a query: its per-query data (placement, per-piece
//! geometry and stored values) and the bound of the chosen form, with the
//! profile form tried where it may be smaller.

use mrvis_storage::{ArcWindow, Circle, DirectionalFunction};
use serde::de::DeserializeOwned;

use super::context::{NodeData, QueryContext};
use super::params::BoundForm;
use crate::MrvisError;
use crate::formfactor::bounds::paper::{
    PaperInputs, excess_on_piece, half_width, paper_form, r1_fallback, r1_level,
};
use crate::formfactor::bounds::pieces::between_supporting_lines;
use crate::formfactor::bounds::profile::{ProfilePiece, profile_pieces, sum_pieces};
use crate::formfactor::bounds::tight::{ClusterBound, PieceGeometry, PieceValues, tight_form};
use crate::formfactor::exact::beam::BoxPlacement;
use crate::stored::StoredNode;

impl<F> QueryContext<'_, F>
where
    F: DirectionalFunction<Domain = Circle> + DeserializeOwned,
{
    /// Computes the per-query data of node `id` (geometry, stored values, bound).
    pub(crate) fn node_data(&mut self, id: u32) -> Result<NodeData, MrvisError> {
        self.stats.clusters_visited += 1;
        let stored = self.stored;
        let node = stored.node(id)?;
        // Outside the hull: blocks nothing. Between the supporting lines of S1
        // and S2: every beam line meets the box on its chord, the bounds apply
        // ("Inside" below). Otherwise straddling: descend, clip at the leaves.
        let bbox = self.frame.aabb(&node.bbox);
        let placement = match self.beam.classify(&bbox) {
            BoxPlacement::Outside => BoxPlacement::Outside,
            _ if between_supporting_lines(&self.beam, &bbox) => BoxPlacement::Inside,
            _ => BoxPlacement::Straddling,
        };
        let leaf = node.is_leaf();
        if placement == BoxPlacement::Outside {
            return Ok(NodeData {
                id,
                placement,
                leaf,
                geom: Vec::new(),
                vals: Vec::new(),
                bound: ClusterBound {
                    estimate: self.unoccluded,
                    error: 0.0,
                    coverage: 0.0,
                },
                covers: false,
                profile: None,
            });
        }
        let geom = self.pieces.cluster_geometry(&self.beam, &bbox)?;
        let fs = &node.functions;
        let vals: Vec<Option<PieceValues>> = geom
            .iter()
            .map(|g| {
                (g.beam_in_box > 0.0).then(|| {
                    PieceValues::at(&fs.transmittance, &fs.r2, &fs.discrepancy, g.middle())
                })
            })
            .collect();
        self.charge(2.0, geom.len() as f64);
        let total_in: f64 = geom.iter().map(|g| g.beam_in_box).sum();
        let window_total = 2.0 * self.beam.length1() * self.unoccluded;
        // W ⊆ P on Θ iff ∫|W∩P| = ∫|W| (up to rounding).
        let covers = total_in >= window_total * (1.0 - 1e-9);
        let bound = match self.params.bound {
            BoundForm::Tight => {
                let pairs: Vec<(PieceGeometry, PieceValues)> = geom
                    .iter()
                    .zip(&vals)
                    .filter_map(|(g, v)| v.map(|v| (*g, v)))
                    .collect();
                tight_form(self.unoccluded, self.beam.length1(), &pairs)
            }
            BoundForm::Paper => self.paper_bound(node, &geom, total_in),
        };
        Ok(NodeData {
            id,
            placement,
            leaf,
            geom,
            vals,
            bound,
            covers,
            profile: None,
        })
    }

    /// Replaces `data`'s bound by the profile form ([`crate::formfactor::bounds::profile`])
    /// when the node is profiled, the tight form is in use, the box lies
    /// between the supporting lines and the profile form is smaller. Only
    /// called where the bound matters (its cost is per fine cell of Θ).
    pub(crate) fn try_profile(&mut self, data: &mut NodeData) -> Result<(), MrvisError> {
        let stored = self.stored;
        let Some(slot) = stored.profile_slot(data.id) else {
            return Ok(());
        };
        if self.params.bound != BoundForm::Tight || data.placement != BoxPlacement::Inside {
            return Ok(());
        }
        self.stats.profile_bounds += 1;
        let bbox = stored.node(data.id)?.bbox;
        let pieces = self.profile_pieces_of(slot, &bbox)?;
        let p = sum_pieces(&pieces, &self.beam, self.unoccluded, data.bound.coverage);
        if p.error < data.bound.error {
            data.bound.estimate = p.estimate;
            data.bound.error = p.error;
        }
        data.profile = Some(pieces);
        Ok(())
    }

    /// The profile form of a profiled node ([`crate::formfactor::bounds::profile`]).
    pub(super) fn profile_bound(
        &mut self,
        slot: usize,
        bbox: &crate::Aabb,
        coverage: f64,
    ) -> Result<ClusterBound, MrvisError> {
        let pieces = self.profile_pieces_of(slot, bbox)?;
        Ok(sum_pieces(&pieces, &self.beam, self.unoccluded, coverage))
    }

    /// The profile form's pieces for a profiled node, with the rounding
    /// allowance of their sums charged.
    pub(super) fn profile_pieces_of(
        &mut self,
        slot: usize,
        bbox: &crate::Aabb,
    ) -> Result<Vec<ProfilePiece>, MrvisError> {
        let stored = self.stored;
        let fine = *stored
            .profile_domain()
            .ok_or_else(|| MrvisError::Unsupported("profile slot without profiles".into()))?;
        let (pieces, cut) = profile_pieces(
            &self.beam,
            &self.frame,
            self.pieces.theta,
            bbox,
            &fine,
            |j| stored.profile_row(slot, j),
        )?;
        // Sums of 2 terms per piece (the ranges are widened in profile_pieces).
        self.charge(0.0, 2.0 * cut as f64);
        Ok(pieces)
    }

    /// The paper form for one node (docs/design.md §2.5; [`crate::formfactor::bounds::paper`]).
    fn paper_bound(
        &self,
        node: &StoredNode<F>,
        geom: &[PieceGeometry],
        total_in: f64,
    ) -> ClusterBound {
        let theta = self.pieces.theta;
        let star = 0.5 * (theta.start + theta.end);
        let delta = 0.5 * (theta.end - theta.start);
        let fs = &node.functions;
        let e = node.bbox.extent();
        let r_star = half_width(e.x, e.y, star);
        let tau_lo = fs.transmittance.lower(star).clamp(0.0, 1.0);
        let tau_hi = fs.transmittance.upper(star).clamp(tau_lo, 1.0);
        let r2 = fs.r2.upper(star).max(0.0);
        let r1 = match r1_level(&self.stored.meta().r1_deltas, delta) {
            Some(j) => fs.r1[j].upper(star).max(0.0),
            None => r1_fallback(
                fs.transmittance
                    .min_over(ArcWindow::new(theta.start, theta.end)),
                e.x.hypot(e.y),
                tau_lo,
                2.0 * r_star,
            ),
        };
        let r1 = if r1.is_nan() { f64::INFINITY } else { r1 };
        let excess: f64 = geom
            .iter()
            .map(|g| excess_on_piece(e.x, e.y, g.theta0, g.theta1, g.beam_in_box, r_star))
            .sum();
        paper_form(
            self.unoccluded,
            self.beam.length1(),
            &PaperInputs {
                theta_width: theta.end - theta.start,
                beam_in_box: total_in,
                excess,
                tau_lo,
                tau_hi,
                r2: if r2.is_nan() { f64::INFINITY } else { r2 },
                r1,
            },
        )
    }
}
