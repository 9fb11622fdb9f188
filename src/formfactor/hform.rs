//! HFormFactor with a proven bound (Soler & Sillion §5–6; DESIGN.md §2.9).
//!
//! When the children of `C` are too correlated to recombine, integrate in
//! line space the product of approximate transmittances over a cut of the
//! hierarchy under `C`: clusters of the cut are replaced by their per-cell
//! stored `τ̂` on their box projection, leaves keep their exact occluders. The
//! product is integrated exactly (the pieces between projection swaps and cell
//! edges, [`crate::formfactor::integrate`]), and its error is bounded by the
//! sum over the cut of `∫∫ |τ_k − τ̂_k|` ([`super::bound_product`]), which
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

use super::beam::BoxPlacement;
use super::bound_product::product_piece;
use super::integrate;
use super::query::{range_ends, window_ends};
use super::recursive::{Ctx, NodeData};
use crate::{DVec2, MrvisError, Segment};

/// Largest number of projected points (4 for the beam, 4 per approximated
/// cluster, 2 per exact occluder) of a product integration; beyond it the
/// cluster is evaluated exactly instead.
pub const H_MAX_POINTS: usize = 64;

/// When the first cut's bound exceeds this multiple of the budget, the
/// product is not attempted and the cluster is evaluated exactly.
pub const H_HOPELESS: f64 = 8.0;

enum Member {
    Approx { data: NodeData, error: f64 },
    Exact { segments: Vec<Segment> },
}

impl Member {
    fn points(&self) -> usize {
        match self {
            Member::Approx { .. } => 4,
            Member::Exact { segments } => 2 * segments.len(),
        }
    }
}

impl<F> Ctx<'_, F>
where
    F: DirectionalFunction<Domain = Circle> + DeserializeOwned,
{
    /// Adds the cut member(s) for a node (module docs, "Refinement").
    fn push_member(&mut self, data: NodeData, cut: &mut Vec<Member>) -> Result<(), MrvisError> {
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
                    cut.push(Member::Exact { segments });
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
                    * self.scale;
                cut.push(Member::Approx { data, error });
                Ok(())
            }
        }
    }

    fn push_children(&mut self, id: u32, cut: &mut Vec<Member>) -> Result<(), MrvisError> {
        let stored = self.stored;
        if let Some([a, b]) = stored.node(id)?.children {
            let da = self.node_data(a)?;
            self.push_member(da, cut)?;
            let db = self.node_data(b)?;
            self.push_member(db, cut)?;
        }
        Ok(())
    }

    /// The exact `F_C` over all of `C`'s occluders (clipped).
    fn exact_subtree(&mut self, id: u32) -> Result<f64, MrvisError> {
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
                None => occ.extend_from_slice(&node.occluders),
            }
        }
        Ok(self.exact_occluders(&occ))
    }

    /// HFormFactor for internal node `id` with budget `eps`, given its
    /// children's data (module docs). Returns `(F̂_C, e_C)`, `e_C ≤ eps`.
    pub(crate) fn h_form_factor_impl(
        &mut self,
        id: u32,
        eps: f64,
        children: [NodeData; 2],
    ) -> Result<(f64, f64), MrvisError> {
        let mut cut = Vec::new();
        let [a, b] = children;
        self.push_member(a, &mut cut)?;
        self.push_member(b, &mut cut)?;
        // Refining roughly halves a member's bound per level, and the point
        // budget allows only a few levels: far above ε, go exact at once.
        let first: f64 = cut
            .iter()
            .map(|m| match m {
                Member::Approx { error, .. } => *error,
                Member::Exact { .. } => 0.0,
            })
            .sum();
        if first > H_HOPELESS * eps {
            self.stats.h_exact += 1;
            return Ok((self.exact_subtree(id)?, 0.0));
        }
        loop {
            let points = 4 + cut.iter().map(Member::points).sum::<usize>();
            if points > H_MAX_POINTS {
                self.stats.h_exact += 1;
                return Ok((self.exact_subtree(id)?, 0.0));
            }
            let total: f64 = cut
                .iter()
                .map(|m| match m {
                    Member::Approx { error, .. } => *error,
                    Member::Exact { .. } => 0.0,
                })
                .sum();
            if total <= eps {
                let f = self.integrate_product(&cut)?;
                return Ok((f, total));
            }
            // Refine the member with the largest bound.
            let worst = cut
                .iter()
                .enumerate()
                .filter_map(|(i, m)| match m {
                    Member::Approx { error, .. } => Some((i, *error)),
                    Member::Exact { .. } => None,
                })
                .max_by(|x, y| x.1.total_cmp(&y.1))
                .map(|(i, _)| i);
            let Some(i) = worst else {
                // Only exact members: total is 0, handled above.
                let f = self.integrate_product(&cut)?;
                return Ok((f, 0.0));
            };
            let Member::Approx { data, .. } = cut.swap_remove(i) else {
                continue;
            };
            if data.leaf {
                self.push_member(data, &mut cut)?;
            } else {
                self.push_children(data.id, &mut cut)?;
            }
        }
    }

    /// `(1/2L1) ∫_Θ ∫_W Π_k τ̂_k dρ dθ`, exactly (module docs).
    fn integrate_product(&mut self, cut: &[Member]) -> Result<f64, MrvisError> {
        let (s1, s2) = (self.beam.s1(), self.beam.s2());
        // Points centred on the beam (translation invariance: the weights sum to 0).
        let c = self.pieces.centre;
        let mut points: Vec<DVec2> = vec![s1.a - c, s1.b - c, s2.a - c, s2.b - c];
        // (first point index, point count, approximated member index or None for opaque)
        let mut intervals: Vec<(usize, usize, Option<usize>)> = Vec::new();
        let mut approx: Vec<&NodeData> = Vec::new();
        let stored = self.stored;
        for m in cut {
            match m {
                Member::Approx { data, .. } => {
                    let base = points.len();
                    let bbox = self.frame.aabb(&stored.node(data.id)?.bbox);
                    points.extend(bbox.corners().iter().map(|&p| p - c));
                    intervals.push((base, 4, Some(approx.len())));
                    approx.push(data);
                }
                Member::Exact { segments } => {
                    for s in segments {
                        let base = points.len();
                        points.push(s.a - c);
                        points.push(s.b - c);
                        intervals.push((base, 2, None));
                    }
                }
            }
        }
        let m = points.len();
        self.charge(2.0 * m as f64, 0.0);
        let pieces = &self.pieces;
        let mut order: Vec<usize> = Vec::with_capacity(m);
        let mut rank = vec![0usize; m];
        // Per sorted position: factor changes entering / leaving there.
        let mut enter: Vec<Vec<f64>> = vec![Vec::new(); m];
        let mut leave: Vec<Vec<f64>> = vec![Vec::new(); m];
        let total = integrate::integrate_pieces(
            &points,
            pieces.theta,
            &pieces.interior,
            |piece, proj, w| {
                let (wl, wh) = window_ends(proj);
                if proj[wh] <= proj[wl] {
                    return;
                }
                let q = pieces.piece_of(piece.mid);
                order.clear();
                order.extend(0..m);
                order.sort_by(|&i, &j| proj[i].total_cmp(&proj[j]));
                for (r, &i) in order.iter().enumerate() {
                    rank[i] = r;
                }
                enter.iter_mut().for_each(Vec::clear);
                leave.iter_mut().for_each(Vec::clear);
                for &(base, count, member) in &intervals {
                    let (lo, hi) = range_ends(&proj[base..base + count], base);
                    let factor = match member {
                        // The member's stored τ̂ on this piece; 1 where its box misses W.
                        Some(k) => approx[k].vals[q].map_or(1.0, |v| v.tau_hat()),
                        None => 0.0,
                    };
                    if factor < 1.0 {
                        enter[rank[lo]].push(factor);
                        leave[rank[hi]].push(factor);
                    }
                }
                let (rl, rh) = (rank[wl], rank[wh]);
                let mut zeros = 0usize;
                let mut prod = 1.0f64;
                for r in 0..m.saturating_sub(1) {
                    // Enter before leave: an interval whose ends share a rank covers no gap.
                    for &f in &enter[r] {
                        if f == 0.0 {
                            zeros += 1;
                        } else {
                            prod *= f;
                        }
                    }
                    for &f in &leave[r] {
                        if f == 0.0 {
                            zeros = zeros.saturating_sub(1);
                        } else {
                            prod /= f;
                        }
                    }
                    if r >= rl && r < rh {
                        // Gap [x_r, x_{r+1}] inside W with value Π τ̂ (0 under an occluder).
                        let v = if zeros > 0 { 0.0 } else { prod };
                        if v != 0.0 {
                            w[order[r + 1]] += v;
                            w[order[r]] -= v;
                        }
                    }
                }
            },
        )?;
        Ok(total * self.scale)
    }
}

/// HFormFactor for internal node `id` (module docs): `(F̂_C, e_C)` with `e_C ≤ eps`.
pub(crate) fn h_form_factor<F>(
    ctx: &mut Ctx<'_, F>,
    id: u32,
    eps: f64,
    children: [NodeData; 2],
) -> Result<(f64, f64), MrvisError>
where
    F: DirectionalFunction<Domain = Circle> + DeserializeOwned,
{
    ctx.h_form_factor_impl(id, eps, children)
}
