//! [`plan_budget`]: a byte budget spread over many functions by greedy
//! marginal gain along each function's ladder of plans.

use super::choice::Plan;
use super::planner::plan;
use super::spec::{CodecSpec, Target};
use crate::domain::Circle;
use crate::enclosure::Enclosure;
use crate::error::StorageError;
use crate::quantize::min_max;
use crate::slack::{Envelope, Precision};

/// One function of a byte-budget allocation.
#[derive(Clone, Debug)]
pub struct BudgetItem<'a> {
    /// The codec (its own target is replaced by the allocation's).
    pub spec: CodecSpec,
    /// The enclosure to encode.
    pub enclosure: &'a Enclosure<Circle>,
    /// Which envelopes are tight.
    pub envelope: Envelope,
}

/// The ladder of plans a codec offers for one function: increasing bytes,
/// decreasing slack (Pareto front over a range of slack targets).
fn ladder(item: &BudgetItem<'_>) -> Result<Vec<Plan>, StorageError> {
    let enc = item.enclosure;
    let mut plans = Vec::new();
    match &item.spec {
        CodecSpec::Exact => plans.push(plan(&CodecSpec::Exact, enc, item.envelope)?),
        CodecSpec::Dense { downsample, .. } => {
            for bits in (1..=16u8).chain([0]) {
                let spec = CodecSpec::Dense {
                    bits,
                    downsample: *downsample,
                };
                plans.push(plan(&spec, enc, item.envelope)?);
            }
        }
        spec => {
            let (lo, hi) = (min_max(enc.lo()).0, min_max(enc.hi()).1);
            // Grid bases are stored as f32, so targets below ~1e-6 of the
            // magnitude are not reachable: keep the ladder above that.
            let mag = lo.abs().max(hi.abs());
            let range = (hi - lo).abs().max(1e-6 * mag).max(1e-12);
            for k in 0..=14 {
                let t = Target::Slack(Precision::Absolute(range * 2f64.powi(-k)));
                if let Ok(p) = plan(&spec.with_target(t), enc, item.envelope) {
                    plans.push(p);
                }
            }
        }
    }
    plans.sort_by(|a, b| {
        a.predicted_bytes
            .cmp(&b.predicted_bytes)
            .then(a.predicted_slack.total_cmp(&b.predicted_slack))
    });
    let mut front: Vec<Plan> = Vec::new();
    for p in plans {
        if front
            .last()
            .is_none_or(|l| p.predicted_slack < l.predicted_slack)
        {
            front.push(p);
        }
    }
    if front.is_empty() {
        return Err(StorageError::BadParameter {
            name: "spec",
            reason: format!("no plan of {:?} fits this enclosure", item.spec),
        });
    }
    Ok(front)
}

/// Spreads `total_bytes` over many functions to minimise the sum of their
/// one-sided slacks, by greedy marginal gain: every function starts at its
/// cheapest plan, then the upgrade with the largest slack reduction per
/// extra byte that still fits is taken, until none fits.
///
/// # Errors
/// [`StorageError::LimitExceeded`] if even the cheapest plans do not fit;
/// the planner's errors otherwise.
pub fn plan_budget(
    items: &[BudgetItem<'_>],
    total_bytes: usize,
) -> Result<Vec<Plan>, StorageError> {
    let ladders: Vec<Vec<Plan>> = items.iter().map(ladder).collect::<Result<_, _>>()?;
    let mut at = vec![0usize; ladders.len()];
    let mut used: usize = ladders.iter().map(|l| l[0].predicted_bytes).sum();
    if used > total_bytes {
        return Err(StorageError::LimitExceeded {
            what: "byte budget (cheapest plans)",
            limit: total_bytes as u64,
            found: used as u64,
        });
    }
    loop {
        let mut best: Option<(usize, usize, f64)> = None;
        for (i, l) in ladders.iter().enumerate() {
            let cur = &l[at[i]];
            for (j, p) in l.iter().enumerate().skip(at[i] + 1) {
                let extra = p.predicted_bytes - cur.predicted_bytes;
                if used + extra > total_bytes {
                    break;
                }
                let gain = (cur.predicted_slack - p.predicted_slack) / extra.max(1) as f64;
                if best.is_none_or(|(_, _, g)| gain > g) {
                    best = Some((i, j, gain));
                }
            }
        }
        let Some((i, j, _)) = best else { break };
        used = used + ladders[i][j].predicted_bytes - ladders[i][at[i]].predicted_bytes;
        at[i] = j;
    }
    Ok(ladders
        .into_iter()
        .zip(at)
        .map(|(mut l, j)| l.swap_remove(j))
        .collect())
}
