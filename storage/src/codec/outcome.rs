//! Judging a built candidate: its [`Plan`] with the exact bytes and
//! per-cell slack, whether it meets the allowed slack, and the checks of a
//! slack target shared by the planners.

use super::choice::{Plan, PlanChoice};
use super::dispatch::AnyFunction;
use crate::domain::Circle;
use crate::enclosure::Enclosure;
use crate::error::StorageError;
use crate::function::DirectionalFunction;
use crate::slack::{Envelope, Precision};

/// A plan from a built function.
pub(super) fn finish(
    choice: PlanChoice,
    f: &AnyFunction,
    enc: &Enclosure<Circle>,
    envelope: Envelope,
) -> Result<(Plan, Vec<f64>), StorageError> {
    let slack = f.slack_per_cell(enc, envelope)?;
    let (offsets_up, offsets_down) = match f {
        AnyFunction::Haar(h) => h.offsets().decoded(),
        AnyFunction::Daubechies(h) => h.offsets().decoded(),
        AnyFunction::Harmonic(h) => h.offsets().decoded(),
        _ => (Vec::new(), Vec::new()),
    };
    let plan = Plan {
        cells: enc.len(),
        envelope,
        choice,
        offsets_up,
        offsets_down,
        predicted_bytes: f.serialized_bytes(),
        predicted_slack: slack.iter().fold(0.0, |a: f64, &b| a.max(b)),
    };
    Ok((plan, slack))
}

/// Keeps `p` in `best` if it is the first plan or predicts fewer bytes.
pub(super) fn keep_smaller(best: &mut Option<Plan>, p: Plan) {
    if best
        .as_ref()
        .is_none_or(|b| p.predicted_bytes < b.predicted_bytes)
    {
        *best = Some(p);
    }
}

/// Whether every cell's slack is within its allowance.
pub(super) fn meets(slack: &[f64], allowed: &[f64]) -> bool {
    slack.iter().zip(allowed).all(|(s, a)| s <= a)
}

/// Refuses a slack target that is not finite and positive.
pub(super) fn check_precision(p: Precision) -> Result<(), StorageError> {
    let (Precision::Absolute(v) | Precision::Relative(v)) = p;
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(StorageError::BadParameter {
            name: "precision",
            reason: format!("slack must be finite and positive, found {v:e}"),
        })
    }
}
