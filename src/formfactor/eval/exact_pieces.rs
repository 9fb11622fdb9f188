//! The profile form with its worst angular pieces swept exactly
//! (docs/design.md §8.4): when a profiled cluster's profile bound exceeds
//! its budget, the pieces of Θ with the widest intervals are replaced by
//! the exact blocked measure over them, until what is left fits.
//!
//! # Why it is valid
//! For a cluster `C` between the supporting lines (docs/design.md §8.3),
//! `F_C = F0 − (1/(2 L1)) Σ_π ∫_π |B ∩ W| dθ` over any partition of Θ into
//! pieces π. On a piece kept from the profile, `∫_π |B ∩ W| ∈ [lower_π,
//! upper_π]` ([`crate::formfactor::bounds::profile`]); on a piece swept
//! exactly it is `U_π − V_π`, the unoccluded and the visible measure over
//! the piece through `C`'s occluders clipped to the hull
//! ([`VisibleOverArcs`]), exact up to rounding. So the estimate
//! `F0 − (1/(2 L1)) (Σ_kept (lower + upper)/2 + Σ_swept (U − V))` is within
//! `(1/(2 L1)) Σ_kept (upper − lower)/2` of `F_C`, plus the rounding
//! allowance charged for the sweeps.
//!
//! # Cost
//! Adjacent swept pieces are merged into one arc, and each arc costs one
//! slab-culled sweep over the cluster's occluders restricted to it, so the
//! time grows with the share of Θ that ε demands instead of jumping to a
//! full sweep. When the arcs' estimated cost ([`ARC_SETUP_SHARE`] per arc
//! plus their share of Θ) exceeds [`MAX_SWEPT_SHARE`] of a full sweep, the
//! evaluator goes on as before (recombination, then HFormFactor).

use mrvis_storage::{Circle, DirectionalFunction};
use serde::de::DeserializeOwned;

use super::context::{Estimate, NodeData, QueryContext};
use super::params::BoundForm;
use crate::MrvisError;
use crate::formfactor::bounds::profile::ProfilePiece;
use crate::formfactor::exact::beam::BoxPlacement;
use crate::formfactor::exact::reference::VisibleOverArcs;

/// The largest estimated cost of the swept arcs, as a share of one sweep
/// over all of Θ, beyond which the cluster is refined as without the
/// profile (which then ends in that full sweep): below it the arcs cost
/// less. Measured on the 10⁴-leaf canopy of docs/measurements.md, ground
/// (-1,0)–(1,0) to sky (-1,3)–(1,3), profile floor 0.97 % of F0, warm:
/// ε = 0.95 / 0.9 / 0.8 / 0.71 / 0.6 / 0.5 % of F0 took 24 / 50 / 75 / 104
/// / 136 / 177 ms with 24–65 arcs, against 226 ms for the full sweep.
pub const MAX_SWEPT_SHARE: f64 = 0.95;

/// The fixed cost of one restricted sweep (culling the cluster's occluders
/// and sorting them into depth order at the arc's start) as a share of the
/// angular cost of a sweep over all of Θ: measured ≈ 0.004 on the 10⁴-leaf
/// canopy of docs/measurements.md (24 arcs of one fine cell each took
/// 23 ms warm, the full sweep 226 ms). Two chosen arcs closer than this
/// share of Θ are merged: sweeping the gap costs less than starting again.
pub const ARC_SETUP_SHARE: f64 = 0.005;

/// The pieces to sweep so that the half-widths of the others sum to at most
/// `budget` (in measure units): the widest first, then every piece between
/// two chosen ones closer than [`ARC_SETUP_SHARE`] of the pieces' total
/// angle. Returns the swept arcs as index ranges `[first, last]` of
/// `pieces`, in order, or `None` if their estimated cost (module docs)
/// exceeds `max_cost` of a full sweep.
#[must_use]
pub(crate) fn arcs_to_sweep(
    pieces: &[ProfilePiece],
    budget: f64,
    max_cost: f64,
) -> Option<Vec<(usize, usize)>> {
    let half = |p: &ProfilePiece| 0.5 * (p.upper - p.lower);
    let mut order: Vec<usize> = (0..pieces.len()).collect();
    order.sort_by(|&a, &b| {
        half(&pieces[b])
            .total_cmp(&half(&pieces[a]))
            .then(a.cmp(&b))
    });
    let total_angle: f64 = pieces.iter().map(|p| p.end - p.start).sum();
    let mut left: f64 = pieces.iter().map(half).sum();
    let mut chosen = Vec::new();
    for i in order {
        if left <= budget {
            break;
        }
        left -= half(&pieces[i]);
        chosen.push(i);
    }
    chosen.sort_unstable();
    let gap = ARC_SETUP_SHARE * total_angle;
    let mut arcs: Vec<(usize, usize)> = Vec::new();
    for i in chosen {
        match arcs.last_mut() {
            Some(last) if pieces[i].start - pieces[last.1].end < gap => last.1 = i,
            _ => arcs.push((i, i)),
        }
    }
    // The check on what is left, summed afresh (no drift from subtracting).
    let mut kept = vec![true; pieces.len()];
    for &(a, b) in &arcs {
        kept[a..=b].iter_mut().for_each(|k| *k = false);
    }
    let left: f64 = pieces
        .iter()
        .zip(&kept)
        .filter(|(_, k)| **k)
        .map(|(p, _)| half(p))
        .sum();
    let angle: f64 = arcs
        .iter()
        .map(|&(a, b)| pieces[b].end - pieces[a].start)
        .sum();
    let cost =
        (arcs.len() as f64 * ARC_SETUP_SHARE + angle / total_angle) / (1.0 + ARC_SETUP_SHARE);
    (left <= budget && cost <= max_cost).then_some(arcs)
}

impl<F> QueryContext<'_, F>
where
    F: DirectionalFunction<Domain = Circle> + DeserializeOwned,
{
    /// `F̂_C` with error `≤ eps` from the profile of node `data.id` with its
    /// worst pieces swept exactly (module docs), or `None` when the node has
    /// no profile, is not between the supporting lines, or its arcs would
    /// cost more than [`MAX_SWEPT_SHARE`] of a full sweep.
    pub(crate) fn profile_with_exact_pieces(
        &mut self,
        data: &mut NodeData,
        eps: f64,
    ) -> Result<Option<Estimate>, MrvisError> {
        let stored = self.stored;
        let Some(slot) = stored.profile_slot(data.id) else {
            return Ok(None);
        };
        if self.params.bound != BoundForm::Tight || data.placement != BoxPlacement::Inside {
            return Ok(None);
        }
        let pieces = match data.profile.take() {
            Some(p) => p,
            None => {
                let bbox = stored.node(data.id)?.bbox;
                self.profile_pieces_of(slot, &bbox)?
            }
        };
        let scale = self.form_factor_per_measure;
        let Some(index_arcs) = arcs_to_sweep(&pieces, eps / scale, MAX_SWEPT_SHARE) else {
            return Ok(None);
        };
        let occluders = self.clipped_subtree(data.id)?;
        let through = VisibleOverArcs::new(&self.beam, &occluders);
        let open = VisibleOverArcs::new(&self.beam, &[]);
        let mut swept = vec![false; pieces.len()];
        for &(a, b) in &index_arcs {
            swept[a..=b].iter_mut().for_each(|s| *s = true);
        }
        let (mut mid, mut half) = (0.0, 0.0);
        for (p, _) in pieces.iter().zip(&swept).filter(|(_, s)| !**s) {
            mid += 0.5 * (p.lower + p.upper);
            half += 0.5 * (p.upper - p.lower);
        }
        let arcs: Vec<(f64, f64)> = index_arcs
            .iter()
            .map(|&(a, b)| (pieces[a].start, pieces[b].end))
            .collect();
        let (u, _) = open.over_arcs(&arcs);
        let (v, events) = through.over_arcs(&arcs);
        let blocked = u - v;
        // As an exact sweep of the occluders (leaf.rs) once per arc, twice
        // (with and without them); the profile's own sums were charged with
        // its pieces.
        let per_arc = 4.0 * (2.0 * occluders.len() as f64 + 4.0);
        self.charge(
            8.0 * (events as f64) + 2.0 * per_arc * arcs.len() as f64,
            2.0 * arcs.len() as f64,
        );
        self.stats.profile_exact_arcs += arcs.len() as u64;
        Ok(Some(Estimate {
            value: self.unoccluded - (mid + blocked) * scale,
            error: half * scale,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn piece(start: f64, end: f64, lower: f64, upper: f64) -> ProfilePiece {
        ProfilePiece {
            start,
            end,
            lower,
            upper,
        }
    }

    #[test]
    fn the_widest_pieces_are_swept_until_the_rest_fits() {
        let p = [
            piece(0.0, 0.1, 0.0, 0.2),
            piece(0.1, 0.2, 0.0, 1.0),
            piece(0.5, 0.6, 0.0, 0.8),
            piece(0.6, 0.7, 0.0, 0.1),
        ];
        // Half-widths 0.1, 0.5, 0.4, 0.05: total 1.05.
        assert_eq!(arcs_to_sweep(&p, 2.0, 0.5), Some(vec![]));
        assert_eq!(arcs_to_sweep(&p, 0.6, 0.5), Some(vec![(1, 1)]));
        // Pieces 1 and 2 are 0.3 apart (of 0.4 in all): two arcs.
        assert_eq!(arcs_to_sweep(&p, 0.16, 0.6), Some(vec![(1, 1), (2, 2)]));
        // Three pieces cost more than half of a full sweep.
        assert_eq!(arcs_to_sweep(&p, 0.06, 0.5), None);
        assert_eq!(arcs_to_sweep(&p, 0.06, 0.9), Some(vec![(0, 1), (2, 2)]));
        assert_eq!(arcs_to_sweep(&p, 0.0, 1.5), Some(vec![(0, 1), (2, 3)]));
    }

    #[test]
    fn close_pieces_merge_into_one_arc() {
        // 100 pieces of 0.01; 10, 11 and 40 wide (half-width 0.5), the
        // others 0.0005; arcs closer than 1 % of the angle merge.
        let mut p: Vec<ProfilePiece> = (0..100)
            .map(|k| piece(f64::from(k) * 0.01, f64::from(k + 1) * 0.01, 0.0, 0.001))
            .collect();
        for k in [10, 11, 40] {
            p[k].upper = 1.0;
        }
        assert_eq!(
            arcs_to_sweep(&p, 0.2, 0.5).unwrap(),
            vec![(10, 11), (40, 40)]
        );
        assert_eq!(arcs_to_sweep(&p, 0.6, 0.5).unwrap(), vec![(10, 11)]);
        // Nothing fits without sweeping everything wide, at a cost cap of 1 %.
        assert_eq!(arcs_to_sweep(&p, 0.2, 0.01), None);
        // Arcs two pieces apart (0.02 of the angle) stay apart.
        p[13].upper = 1.0;
        let arcs = arcs_to_sweep(&p, 0.2, 0.5).unwrap();
        assert_eq!(arcs, vec![(10, 11), (13, 13), (40, 40)]);
    }
}
