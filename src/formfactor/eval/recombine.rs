//! The correlation interval `[ε̲12, ε̂12]` of two siblings (docs/design.md §2.8),
//! which decides and corrects a recombination.

use mrvis_storage::{Circle, DirectionalFunction};
use serde::de::DeserializeOwned;

use super::context::{NodeData, QueryContext};
use crate::MrvisError;
use crate::formfactor::bounds::correlation::correlation_piece;
use crate::formfactor::exact::beam::BoxPlacement;

impl<F> QueryContext<'_, F>
where
    F: DirectionalFunction<Domain = Circle> + DeserializeOwned,
{
    /// `[ε̲12, ε̂12]` of two siblings (docs/design.md §2.8; [`crate::formfactor::bounds::correlation`]),
    /// divided by `2 L1`.
    pub(crate) fn correlation_interval(
        &mut self,
        a: &NodeData,
        b: &NodeData,
    ) -> Result<(f64, f64), MrvisError> {
        if a.placement == BoxPlacement::Outside || b.placement == BoxPlacement::Outside {
            return Ok((0.0, 0.0));
        }
        let any = a
            .vals
            .iter()
            .zip(&b.vals)
            .any(|(x, y)| x.is_some() && y.is_some());
        if !any {
            return Ok((0.0, 0.0));
        }
        let stored = self.stored;
        let (na, nb) = (stored.node(a.id)?, stored.node(b.id)?);
        let (ba, bb) = (self.frame.aabb(&na.bbox), self.frame.aabb(&nb.bbox));
        let both = self.pieces.overlap(&self.beam, &ba, &bb)?;
        self.charge(2.0, both.len() as f64);
        let (mut lo, mut hi) = (0.0, 0.0);
        for (i, &o) in both.iter().enumerate() {
            if let (Some(va), Some(vb)) = (&a.vals[i], &b.vals[i]) {
                let c = correlation_piece(
                    o,
                    (&a.geom[i], va, a.placement == BoxPlacement::Inside),
                    (&b.geom[i], vb, b.placement == BoxPlacement::Inside),
                );
                lo += c.lower;
                hi += c.upper;
            }
        }
        Ok((
            lo * self.form_factor_per_measure,
            hi * self.form_factor_per_measure,
        ))
    }
}
