//! The single-cluster entry points of validation and reports: one cluster's
//! bound, its profile form, or its children's correlation interval for one
//! unsplit pair, as the evaluator computes them.

use mrvis_storage::{Circle, DirectionalFunction};
use serde::de::DeserializeOwned;

use super::context::QueryContext;
use super::params::{BoundForm, EvalParams};
use crate::formfactor::bounds::pieces::between_supporting_lines;
use crate::formfactor::bounds::tight::ClusterBound;
use crate::formfactor::exact::beam::{Beam, BoxPlacement};
use crate::formfactor::exact::frame::LocalFrame;
use crate::stored::StoredHierarchy;
use crate::{MrvisError, Segment};

/// The context of one unsplit pair for the validation entry points, `None`
/// for a collinear pair (no lines).
pub(super) fn single_pair_context<F>(
    stored: &StoredHierarchy<F>,
    s1: Segment,
    s2: Segment,
    form: BoundForm,
) -> Result<Option<QueryContext<'_, F>>, MrvisError>
where
    F: DirectionalFunction<Domain = Circle> + DeserializeOwned,
{
    let (frame, s1, s2) = LocalFrame::pair(&s1, &s2)?;
    let beam = Beam::new(s1, s2)?;
    let Some(theta) = beam.theta_range() else {
        return Ok(None);
    };
    let f0 = beam.unoccluded();
    Ok(Some(QueryContext::new(
        stored,
        frame,
        beam,
        theta,
        f0,
        EvalParams::new(1.0, form),
    )))
}

/// The bound test of one cluster for one pair, as the evaluator computes it:
/// `Some(estimate, bound, coverage)` of the chosen form when the cluster's box
/// lies between the supporting lines of S1 and S2 (where the BVE applies), `None` otherwise. For
/// validation and tightness reports; the pair must be supported by
/// [`Beam::new`] (no splitting here).
///
/// # Errors
/// As [`evaluate`](fn@crate::formfactor::evaluate), and [`MrvisError::BadParameter`] for a bad node id.
pub fn cluster_bound<F>(
    stored: &StoredHierarchy<F>,
    s1: Segment,
    s2: Segment,
    node: u32,
    form: BoundForm,
) -> Result<Option<ClusterBound>, MrvisError>
where
    F: DirectionalFunction<Domain = Circle> + DeserializeOwned,
{
    let Some(mut ctx) = single_pair_context(stored, s1, s2, form)? else {
        return Ok(None);
    };
    let mut d = ctx.node_data(node)?;
    ctx.try_profile(&mut d)?;
    let allowance = ctx.allowance();
    Ok(
        (d.placement == BoxPlacement::Inside).then_some(ClusterBound {
            error: d.bound.error + allowance,
            ..d.bound
        }),
    )
}

/// The profile form alone ([`crate::formfactor::bounds::profile`]) of a profiled node for
/// one pair, as the evaluator computes it (with its rounding allowance):
/// `None` if the node has no profile or its box is not between the
/// supporting lines. For validation and tightness reports; the pair must be
/// supported by [`Beam::new`].
///
/// # Errors
/// As [`cluster_bound`].
pub fn profile_bound<F>(
    stored: &StoredHierarchy<F>,
    s1: Segment,
    s2: Segment,
    node: u32,
) -> Result<Option<ClusterBound>, MrvisError>
where
    F: DirectionalFunction<Domain = Circle> + DeserializeOwned,
{
    let Some(mut ctx) = single_pair_context(stored, s1, s2, BoundForm::Tight)? else {
        return Ok(None);
    };
    let Some(slot) = stored.profile_slot(node) else {
        return Ok(None);
    };
    let bbox = stored.node(node)?.bbox;
    let local = ctx.frame.aabb(&bbox);
    if !between_supporting_lines(&ctx.beam, &local) {
        return Ok(None);
    }
    let coverage: f64 = ctx
        .pieces
        .cluster_geometry(&ctx.beam, &local)?
        .iter()
        .map(|g| g.beam_in_box)
        .sum::<f64>()
        * ctx.form_factor_per_measure;
    let b = ctx.profile_bound(slot, &bbox, coverage)?;
    let allowance = ctx.allowance();
    Ok(Some(ClusterBound {
        error: b.error + allowance,
        ..b
    }))
}

/// The correlation interval `[ε̲12, ε̂12]` of the children of internal node
/// `node` for one pair (docs/design.md §2.8), as the evaluator computes it; `None`
/// for a leaf. For validation and reports.
///
/// # Errors
/// As [`cluster_bound`].
pub fn recombination_bound<F>(
    stored: &StoredHierarchy<F>,
    s1: Segment,
    s2: Segment,
    node: u32,
) -> Result<Option<(f64, f64)>, MrvisError>
where
    F: DirectionalFunction<Domain = Circle> + DeserializeOwned,
{
    let Some(mut ctx) = single_pair_context(stored, s1, s2, BoundForm::Tight)? else {
        return Ok(None);
    };
    let Some([a, b]) = stored.node(node)?.children else {
        return Ok(None);
    };
    let (da, db) = (ctx.node_data(a)?, ctx.node_data(b)?);
    Ok(Some(ctx.correlation_interval(&da, &db)?))
}
