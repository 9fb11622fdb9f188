//! The dense planners: the fewest bytes meeting a slack target with
//! bit-packed codes (linear or log-scale grid), Rice-coded residuals, or
//! range-coded residuals, over merge factors `1, 2, 4, …`: one search
//! ([`plan_dense`]) with the candidates of each coding.

use super::choice::{Plan, PlanChoice};
use super::dispatch::{AnyFunction, build};
use super::outcome::{check_precision, finish, keep_smaller, meets};
use crate::backend::dense::DenseFunction;
use crate::backend::dense_arith::{ArithFunction, ArithGrid, MAX_DOWNSAMPLE};
use crate::domain::Circle;
use crate::enclosure::Enclosure;
use crate::error::StorageError;
use crate::slack::{Envelope, Precision, allowed_slack};

/// The dense codings the planners search, one per codec spec.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum DenseCoding {
    /// Bit-packed codes ([`CodecSpec::DenseFor`](super::spec::CodecSpec::DenseFor)).
    BitPacked,
    /// Rice-coded residuals ([`CodecSpec::DenseRice`](super::spec::CodecSpec::DenseRice)).
    Rice,
    /// Range-coded residuals ([`CodecSpec::DenseArith`]).
    Arith,
}

/// The fewest-bytes dense encoding of `enc` with `coding` that meets
/// `precision` on every cell: the candidates of `coding` (see the methods
/// of [`DenseSearch`]) for every merge factor `ds = 1, 2, 4, … ≤
/// max_downsample` (and ≤ the cell count; range coding stops at
/// [`MAX_DOWNSAMPLE`]), the smallest kept.
///
/// # Errors
/// [`StorageError::BadParameter`] for a bad `precision` or a
/// `max_downsample` that is not a power of two, or if no candidate meets
/// `precision`; the errors of the builds.
pub(super) fn plan_dense(
    coding: DenseCoding,
    enc: &Enclosure<Circle>,
    envelope: Envelope,
    precision: Precision,
    max_downsample: u32,
) -> Result<Plan, StorageError> {
    check_precision(precision)?;
    if !max_downsample.is_power_of_two() {
        return Err(StorageError::BadParameter {
            name: "max_downsample",
            reason: format!("must be a power of two, found {max_downsample}"),
        });
    }
    let search = DenseSearch {
        enc,
        envelope,
        precision,
        allowed: allowed_slack(precision, enc),
    };
    let (what, max_downsample) = match coding {
        DenseCoding::BitPacked => ("dense (even with f32)", max_downsample),
        DenseCoding::Rice => ("rice-coded dense", max_downsample),
        DenseCoding::Arith => ("range-coded dense", max_downsample.min(MAX_DOWNSAMPLE)),
    };
    let mut best: Option<Plan> = None;
    let mut ds = 1u32;
    while ds <= max_downsample && ds as usize <= enc.len().max(1) {
        match coding {
            DenseCoding::BitPacked => search.bit_packed(ds, &mut best)?,
            DenseCoding::Rice => search.rice(ds, &mut best)?,
            DenseCoding::Arith => search.arith(ds, &mut best)?,
        }
        ds *= 2;
    }
    best.ok_or_else(|| StorageError::BadParameter {
        name: "precision",
        reason: format!("{what} cannot reach {precision:?} on this enclosure"),
    })
}

/// Steps tried by [`CodecSpec::DenseArith`], as fractions of the smallest
/// allowed slack: a step just below the slack leaves one or two codes per
/// band (the fewest residual bits), finer ones more freedom.
const ARITH_STEP_FRACTIONS: [f64; 9] = [0.999, 0.99, 0.97, 0.94, 0.9, 0.8, 0.7, 0.6, 0.5];

/// What every dense candidate is judged against: the enclosure, its
/// envelope, the target and the per-cell slack it allows.
struct DenseSearch<'a> {
    enc: &'a Enclosure<Circle>,
    envelope: Envelope,
    precision: Precision,
    allowed: Vec<f64>,
}

impl DenseSearch<'_> {
    /// Keeps the plan of `f`, built for `choice`, in `best` if it meets the
    /// allowed slack on every cell and is the smallest so far; whether it
    /// met it.
    fn keep_if_met(
        &self,
        choice: PlanChoice,
        f: &AnyFunction,
        best: &mut Option<Plan>,
    ) -> Result<bool, StorageError> {
        let (p, slack) = finish(choice, f, self.enc, self.envelope)?;
        let met = meets(&slack, &self.allowed);
        if met {
            keep_smaller(best, p);
        }
        Ok(met)
    }

    /// Bit-packed candidates at merge factor `ds`: the fewest bits (f32
    /// last) that meet the target, and for a relative target on an upper
    /// envelope the fewest bits of a log-scale grid.
    fn bit_packed(&self, ds: u32, best: &mut Option<Plan>) -> Result<(), StorageError> {
        let (enc, envelope) = (self.enc, self.envelope);
        for bits in (1..=16u8).chain([0]) {
            let choice = PlanChoice::Dense {
                bits,
                downsample: ds,
            };
            let f = build(&choice, enc, envelope)?;
            if self.keep_if_met(choice, &f, best)? {
                break;
            }
        }
        // Relative precision on an upper envelope: a log-scale grid.
        if let (Precision::Relative(r), Envelope::UpperOnly) = (self.precision, envelope) {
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
                    if self.keep_if_met(choice, &AnyFunction::Dense(f), best)? {
                        break;
                    }
                }
            }
        }
        Ok(())
    }

    /// Rice-coded candidates at merge factor `ds`: grid widths from the
    /// first that fits the bands to three bits finer.
    fn rice(&self, ds: u32, best: &mut Option<Plan>) -> Result<(), StorageError> {
        let mut first_ok: Option<u8> = None;
        for bits in 1..=16u8 {
            if first_ok.is_some_and(|b| bits > b + 3) {
                break;
            }
            let choice = PlanChoice::DenseRice {
                bits,
                downsample: ds,
                precision: self.precision,
            };
            let Some(f) =
                DenseFunction::build_rice(self.enc, self.envelope, bits, ds, &self.allowed)?
            else {
                continue;
            };
            first_ok.get_or_insert(bits);
            self.keep_if_met(choice, &AnyFunction::Dense(f), best)?;
        }
        Ok(())
    }

    /// Range-coded candidates at merge factor `ds`: every grid width from
    /// the first whose steps fit the bands to three bits finer, and steps of
    /// [`ARITH_STEP_FRACTIONS`] of the smallest allowed slack, each built
    /// (and re-checked) in full.
    fn arith(&self, ds: u32, best: &mut Option<Plan>) -> Result<(), StorageError> {
        let smallest = self.allowed.iter().fold(f64::INFINITY, |a, &b| a.min(b));
        // A relative target on a function that is 0 everywhere allows no slack
        // at all: only values exactly on a grid serve, and any step has 0 on it.
        let smallest = if smallest > 0.0 { smallest } else { 1.0 };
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
            let Some(f) = ArithFunction::build(self.enc, self.envelope, grid, ds, &self.allowed)?
            else {
                continue;
            };
            if let ArithGrid::Bits(bits) = grid {
                first_ok.get_or_insert(bits);
            }
            let choice = PlanChoice::DenseArith {
                grid,
                downsample: ds,
                precision: self.precision,
            };
            self.keep_if_met(choice, &AnyFunction::Arith(f), best)?;
        }
        Ok(())
    }
}
