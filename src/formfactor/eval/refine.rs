//! RFormFactor ([`super`] module docs, "Algorithm"): accept a cluster by its
//! bound, evaluate a leaf exactly, recombine two weakly correlated children,
//! or hand the cluster to HFormFactor.

use mrvis_storage::{Circle, DirectionalFunction};
use serde::de::DeserializeOwned;

use super::context::{Estimate, NodeData, QueryContext};
use super::params::BoundForm;
use crate::MrvisError;
use crate::formfactor::exact::beam::BoxPlacement;

impl<F> QueryContext<'_, F>
where
    F: DirectionalFunction<Domain = Circle> + DeserializeOwned,
{
    /// RFormFactor of node `id` ([`super`] module docs): `F̂_C` with error
    /// `e_C ≤ eps`. `data` is the node's data when the caller has it already.
    pub(crate) fn refine(
        &mut self,
        id: u32,
        eps: f64,
        data: Option<NodeData>,
    ) -> Result<Estimate, MrvisError> {
        let mut data = match data {
            Some(d) => d,
            None => self.node_data(id)?,
        };
        if data.bound.error > eps {
            self.try_profile(&mut data)?;
        }
        match data.placement {
            BoxPlacement::Outside => return Ok(Estimate::exact(self.unoccluded)),
            BoxPlacement::Inside if data.bound.error <= eps => {
                self.stats.accepted += 1;
                if self.params.bound == BoundForm::Paper && !data.covers {
                    self.stats.paper_partial_coverage += 1;
                }
                return Ok(Estimate {
                    value: data.bound.estimate,
                    error: data.bound.error,
                });
            }
            _ => {}
        }
        if data.placement == BoxPlacement::Inside {
            // A profile too loose by itself: sweep its worst pieces exactly.
            if let Some(e) = self.profile_with_exact_pieces(&mut data, eps)? {
                return Ok(e);
            }
        }
        let stored = self.stored;
        let node = stored.node(id)?;
        let Some([a, b]) = node.children else {
            self.stats.exact_leaves += 1;
            let f = self.exact_occluders(&node.occluders);
            return Ok(Estimate::exact(f));
        };
        let da = self.node_data(a)?;
        let db = self.node_data(b)?;
        let (c_lo, c_hi) = self.correlation_interval(&da, &db)?;
        let c_err = 0.5 * (c_hi - c_lo);
        if c_err <= self.params.recombine_share * eps {
            self.stats.recombinations += 1;
            let rest = eps - c_err;
            let weight = |d: &NodeData| match d.placement {
                BoxPlacement::Outside => 0.0,
                BoxPlacement::Inside => d.bound.error.min(d.bound.coverage),
                BoxPlacement::Straddling => d.bound.coverage,
            };
            let (first, second) = if weight(&da) <= weight(&db) {
                (da, db)
            } else {
                (db, da)
            };
            let w1 = weight(&first);
            // Paper §6 greedy: the smaller first, with up to half of the rest
            // (enough to accept it outright when its bound fits), then take
            // back what it used and give the remainder to the second.
            let share = if w1 > 0.0 {
                w1.min(0.5 * rest)
            } else {
                0.5 * rest
            };
            let (id1, id2) = (first.id, second.id);
            let Estimate {
                value: f1,
                error: e1,
            } = self.refine(id1, share.max(f64::MIN_POSITIVE), Some(first))?;
            let Estimate {
                value: f2,
                error: e2,
            } = self.refine(id2, (rest - e1).max(f64::MIN_POSITIVE), Some(second))?;
            // docs/design.md §2.8: F = F1 + F2 − F0 + ε12, ε12 ∈ [ε̲12, ε̂12].
            return Ok(Estimate {
                value: f1 + f2 - self.unoccluded + 0.5 * (c_lo + c_hi),
                error: e1 + e2 + c_err,
            });
        }
        self.stats.h_calls += 1;
        self.h_form_factor(id, eps, [da, db])
    }
}
