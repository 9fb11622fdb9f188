//! The dense planners: the fewest bytes meeting a slack target with
//! bit-packed codes (linear or log-scale grid), Rice-coded residuals, or
//! range-coded residuals, over merge factors `1, 2, 4, …`.

use super::choice::{Plan, PlanChoice};
use super::dispatch::{AnyFunction, build};
use super::outcome::{check_precision, finish, keep_smaller, meets};
use crate::backend::dense::DenseFunction;
use crate::backend::dense_arith::{ArithFunction, ArithGrid, MAX_DOWNSAMPLE};
use crate::domain::Circle;
use crate::enclosure::Enclosure;
use crate::error::StorageError;
use crate::slack::{Envelope, Precision, allowed_slack};

/// The dense planners' search: `per_merge(ds, &mut best)` for every merge
/// factor `ds = 1, 2, 4, … ≤ max_downsample` (and ≤ the cell count); the
/// smallest plan kept, or an error saying that `what` cannot reach
/// `precision`.
fn over_merge_factors(
    enc: &Enclosure<Circle>,
    precision: Precision,
    max_downsample: u32,
    what: &str,
    mut per_merge: impl FnMut(u32, &mut Option<Plan>) -> Result<(), StorageError>,
) -> Result<Plan, StorageError> {
    let mut best: Option<Plan> = None;
    let mut ds = 1u32;
    while ds <= max_downsample && ds as usize <= enc.len().max(1) {
        per_merge(ds, &mut best)?;
        ds *= 2;
    }
    best.ok_or_else(|| StorageError::BadParameter {
        name: "precision",
        reason: format!("{what} cannot reach {precision:?} on this enclosure"),
    })
}

/// The shared parameter checks of the dense planners, then the per-cell
/// slack they may spend.
fn dense_allowed_slack(
    enc: &Enclosure<Circle>,
    precision: Precision,
    max_downsample: u32,
) -> Result<Vec<f64>, StorageError> {
    check_precision(precision)?;
    if !max_downsample.is_power_of_two() {
        return Err(StorageError::BadParameter {
            name: "max_downsample",
            reason: format!("must be a power of two, found {max_downsample}"),
        });
    }
    Ok(allowed_slack(precision, enc))
}

/// The fewest-bytes bit-packed dense encoding for [`CodecSpec::DenseFor`](super::spec::CodecSpec::DenseFor):
/// for every merge factor, the fewest bits (f32 last) that meet
/// `precision`, and for a relative target on an upper envelope the fewest
/// bits of a log-scale grid.
pub(super) fn plan_dense_for(
    enc: &Enclosure<Circle>,
    envelope: Envelope,
    precision: Precision,
    max_downsample: u32,
) -> Result<Plan, StorageError> {
    let allowed = dense_allowed_slack(enc, precision, max_downsample)?;
    over_merge_factors(
        enc,
        precision,
        max_downsample,
        "dense (even with f32)",
        |ds, best| {
            for bits in (1..=16u8).chain([0]) {
                let choice = PlanChoice::Dense {
                    bits,
                    downsample: ds,
                };
                let f = build(&choice, enc, envelope)?;
                let (p, slack) = finish(choice, &f, enc, envelope)?;
                if meets(&slack, &allowed) {
                    keep_smaller(best, p);
                    break;
                }
            }
            // Relative precision on an upper envelope: a log-scale grid.
            if let (Precision::Relative(r), Envelope::UpperOnly) = (precision, envelope) {
                if (1e-6..=1.0).contains(&r) {
                    for bits in 1..=16u8 {
                        let Some(f) = DenseFunction::build_log(enc, envelope, r, bits, ds)? else {
                            continue;
                        };
                        let choice = PlanChoice::DenseLog {
                            bits,
                            downsample: ds,
                            relative: r,
                        };
                        let (p, slack) = finish(choice, &AnyFunction::Dense(f), enc, envelope)?;
                        if meets(&slack, &allowed) {
                            keep_smaller(best, p);
                            break;
                        }
                    }
                }
            }
            Ok(())
        },
    )
}

/// The fewest-bytes Rice-coded dense encoding for [`CodecSpec::DenseRice`](super::spec::CodecSpec::DenseRice):
/// for every merge factor, grid widths from the first that fits the bands
/// to three bits finer.
pub(super) fn plan_dense_rice(
    enc: &Enclosure<Circle>,
    envelope: Envelope,
    precision: Precision,
    max_downsample: u32,
) -> Result<Plan, StorageError> {
    let allowed = dense_allowed_slack(enc, precision, max_downsample)?;
    over_merge_factors(
        enc,
        precision,
        max_downsample,
        "rice-coded dense",
        |ds, best| {
            let mut first_ok: Option<u8> = None;
            for bits in 1..=16u8 {
                if first_ok.is_some_and(|b| bits > b + 3) {
                    break;
                }
                let choice = PlanChoice::DenseRice {
                    bits,
                    downsample: ds,
                    precision,
                };
                let Some(f) = DenseFunction::build_rice(enc, envelope, bits, ds, &allowed)? else {
                    continue;
                };
                first_ok.get_or_insert(bits);
                let f = AnyFunction::Dense(f);
                let (p, slack) = finish(choice, &f, enc, envelope)?;
                if meets(&slack, &allowed) {
                    keep_smaller(best, p);
                }
            }
            Ok(())
        },
    )
}

/// Steps tried by [`CodecSpec::DenseArith`], as fractions of the smallest
/// allowed slack: a step just below the slack leaves one or two codes per
/// band (the fewest residual bits), finer ones more freedom.
const ARITH_STEP_FRACTIONS: [f64; 9] = [0.999, 0.99, 0.97, 0.94, 0.9, 0.8, 0.7, 0.6, 0.5];

/// The fewest-bytes encoding for [`CodecSpec::DenseArith`]: for every
/// merge factor up to `max_downsample`, every grid width from the first
/// whose steps fit the bands to three bits finer, and steps of
/// [`ARITH_STEP_FRACTIONS`] of the smallest allowed slack, each built (and
/// re-checked) in full.
pub(super) fn plan_dense_arith(
    enc: &Enclosure<Circle>,
    envelope: Envelope,
    precision: Precision,
    max_downsample: u32,
) -> Result<Plan, StorageError> {
    let allowed = dense_allowed_slack(enc, precision, max_downsample)?;
    let smallest = allowed.iter().fold(f64::INFINITY, |a, &b| a.min(b));
    // A relative target on a function that is 0 everywhere allows no slack
    // at all: only values exactly on a grid serve, and any step has 0 on it.
    let smallest = if smallest > 0.0 { smallest } else { 1.0 };
    let max_downsample = max_downsample.min(MAX_DOWNSAMPLE);
    over_merge_factors(
        enc,
        precision,
        max_downsample,
        "range-coded dense",
        |ds, best| {
            let mut first_ok: Option<u8> = None;
            let grids = (1..=16u8).map(ArithGrid::Bits).chain(
                ARITH_STEP_FRACTIONS
                    .iter()
                    .map(|f| ArithGrid::Step(f * smallest)),
            );
            for grid in grids {
                if let (ArithGrid::Bits(bits), Some(b)) = (grid, first_ok) {
                    if bits > b + 3 {
                        continue;
                    }
                }
                let Some(f) = ArithFunction::build(enc, envelope, grid, ds, &allowed)? else {
                    continue;
                };
                if let ArithGrid::Bits(bits) = grid {
                    first_ok.get_or_insert(bits);
                }
                let choice = PlanChoice::DenseArith {
                    grid,
                    downsample: ds,
                    precision,
                };
                let (p, slack) = finish(choice, &AnyFunction::Arith(f), enc, envelope)?;
                if meets(&slack, &allowed) {
                    keep_smaller(best, p);
                }
            }
            Ok(())
        },
    )
}
