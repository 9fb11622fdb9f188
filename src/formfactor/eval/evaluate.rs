//! [`evaluate`]: the error-bounded form factor of a pair through a stored
//! hierarchy ([`super`] module docs), split into supported sub-pairs.

use std::time::Instant;

use mrvis_storage::{Circle, DirectionalFunction};
use serde::de::DeserializeOwned;

use super::context::{Estimate, QueryContext};
use super::params::{EvalParams, EvalResult, EvalStats};
use crate::formfactor::exact::beam::Beam;
use crate::formfactor::exact::frame::LocalFrame;
use crate::formfactor::exact::pair::split_pair;
use crate::stored::StoredHierarchy;
use crate::{MrvisError, Segment};

/// Share of ε kept back from the recursion for the rounding allowance
/// ([`ROUNDING_PER_TERM`](crate::formfactor::ROUNDING_PER_TERM)), which is only known at the end. If the allowance
/// ever exceeds it — in practice for ε below about 10⁻¹¹ on unit-sized
/// scenes, where the allowance (a few 10⁻¹³ to 10⁻¹¹, growing with the number
/// of pieces and weights integrated) is more than 1 % of ε — the reported
/// bound stays honest and exceeds ε.
pub const BUDGET_RESERVE: f64 = 0.01;

/// The error-bounded form factor from `s1` to `s2` through the stored
/// hierarchy (module docs). Contract: `|form_factor − F| ≤ bound`, and
/// `bound ≤ ε` unless ε is below the rounding allowance.
///
/// # Errors
/// - [`MrvisError::BadParameter`] if `eps` is not finite and positive or
///   `recombine_share` is not in `(0, 1)`;
/// - [`MrvisError::BadGeometry`] / [`MrvisError::Unsupported`] for pairs the
///   beam rejects even after splitting (degenerate, crossing, overlapping);
/// - [`MrvisError::Storage`] if a lazily loaded frame is damaged.
pub fn evaluate<F>(
    stored: &StoredHierarchy<F>,
    s1: Segment,
    s2: Segment,
    params: &EvalParams,
) -> Result<EvalResult, MrvisError>
where
    F: DirectionalFunction<Domain = Circle> + DeserializeOwned,
{
    let start = Instant::now();
    if !(params.eps.is_finite() && params.eps > 0.0) {
        return Err(MrvisError::BadParameter {
            name: "eps",
            reason: format!("must be finite and positive, found {}", params.eps),
        });
    }
    if !(params.recombine_share > 0.0 && params.recombine_share < 1.0) {
        return Err(MrvisError::BadParameter {
            name: "recombine_share",
            reason: format!("must be in (0, 1), found {}", params.recombine_share),
        });
    }
    let l1 = s1.length();
    // Exact parts in the pair's frame, as the exact reference computes them.
    let (frame, s1, s2) = LocalFrame::pair(&s1, &s2)?;
    let mut out = EvalResult {
        form_factor: 0.0,
        bound: 0.0,
        unoccluded: 0.0,
        certified: true,
        stats: EvalStats::default(),
    };
    let pairs = split_pair(s1, s2)?;
    // Σ w over the sub-pairs (module docs): 1 when S1 is split, k when S2 is.
    let total_weight: f64 = pairs.iter().map(|(p1, _)| p1.length() / l1).sum();
    let budget = params.eps / total_weight.max(1.0);
    for (p1, p2) in pairs {
        let beam = Beam::new(p1, p2)?;
        let w = beam.length1() / l1;
        let f0 = beam.unoccluded();
        let Some(theta) = beam.theta_range() else {
            // Collinear: a null set of lines, F = F0 = 0.
            continue;
        };
        let mut ctx = QueryContext::new(stored, frame, beam, theta, f0, *params);
        // Keep 1% of ε for the rounding allowance, added after the recursion.
        let Estimate { value: f, error: e } =
            ctx.refine(stored.root(), budget * (1.0 - BUDGET_RESERVE), None)?;
        let allowance = ctx.allowance();
        // Sub-pair results combine with weights L1'/L1 (beam.rs split_pair).
        out.form_factor += w * f;
        out.bound += w * (e + allowance);
        out.unoccluded += w * f0;
        let s = &mut out.stats;
        s.clusters_visited += ctx.stats.clusters_visited;
        s.recombinations += ctx.stats.recombinations;
        s.h_calls += ctx.stats.h_calls;
        s.h_exact += ctx.stats.h_exact;
        s.exact_leaves += ctx.stats.exact_leaves;
        s.profile_exact_arcs += ctx.stats.profile_exact_arcs;
        s.accepted += ctx.stats.accepted;
        s.profile_bounds += ctx.stats.profile_bounds;
        s.paper_partial_coverage += ctx.stats.paper_partial_coverage;
    }
    out.stats.elapsed = start.elapsed();
    if !(out.form_factor.is_finite() && out.bound >= 0.0) {
        // Never report a non-finite estimate or a NaN bound as an answer.
        return Err(MrvisError::BadGeometry(format!(
            "the evaluation gave F̂ = {:e} with bound {:e}: the pair or scene is beyond \
             what f64 resolves",
            out.form_factor, out.bound
        )));
    }
    Ok(out)
}
