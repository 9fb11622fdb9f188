//! The product integral of HFormFactor ([`super::hform`]): a cut of the
//! hierarchy, clusters replaced by their stored `τ̂` and leaves by their
//! exact occluders, integrated exactly over line space.

use mrvis_storage::{Circle, DirectionalFunction};
use serde::de::DeserializeOwned;

use super::context::{NodeData, QueryContext};
use crate::formfactor::bounds::pieces::{range_ends, window_ends};
use crate::formfactor::exact::integrate;
use crate::{DVec2, MrvisError, Segment};

/// A member of HFormFactor's cut: a cluster replaced by its stored `τ̂`
/// (with the bound of that replacement), or the exact occluders of a leaf
/// clipped to the hull.
pub(super) enum CutMember {
    Approx { data: NodeData, error: f64 },
    Exact { segments: Vec<Segment> },
}

impl CutMember {
    /// Its projected points in the product integration.
    pub(super) fn points(&self) -> usize {
        match self {
            CutMember::Approx { .. } => 4,
            CutMember::Exact { segments } => 2 * segments.len(),
        }
    }
}

impl<F> QueryContext<'_, F>
where
    F: DirectionalFunction<Domain = Circle> + DeserializeOwned,
{
    /// `(1/2L1) ∫_Θ ∫_W Π_k τ̂_k dρ dθ`, exactly (module docs).
    pub(super) fn integrate_product(&mut self, cut: &[CutMember]) -> Result<f64, MrvisError> {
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
                CutMember::Approx { data, .. } => {
                    let base = points.len();
                    let bbox = self.frame.aabb(&stored.node(data.id)?.bbox);
                    points.extend(bbox.corners().iter().map(|&p| p - c));
                    intervals.push((base, 4, Some(approx.len())));
                    approx.push(data);
                }
                CutMember::Exact { segments } => {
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
        Ok(total * self.form_factor_per_measure)
    }
}
