//! [`plan`]: each codec spec sent to its planner.

use super::choice::{Plan, PlanChoice};
use super::dense::{plan_dense_arith, plan_dense_for, plan_dense_rice};
use super::dispatch::build;
use super::outcome::finish;
use super::search::{Candidate, search};
use super::spec::CodecSpec;
use crate::backend::daubechies::DaubechiesScan;
use crate::backend::haar::HaarScan;
use crate::backend::harmonic::scan::HarmonicScan;
use crate::domain::Circle;
use crate::enclosure::Enclosure;
use crate::error::StorageError;
use crate::slack::Envelope;

/// Decides every parameter of the encoding of `enc` with `spec`.
///
/// # Errors
/// [`StorageError::BadParameter`] for invalid parameters, a wavelet codec
/// on a cell count that is not a power of two, or a slack target the
/// codec cannot reach (the message gives the best slack it can reach);
/// [`StorageError::BadInput`] for an enclosure the quantisers refuse.
pub fn plan(
    spec: &CodecSpec,
    enc: &Enclosure<Circle>,
    envelope: Envelope,
) -> Result<Plan, StorageError> {
    match spec {
        CodecSpec::Exact => {
            let f = build(&PlanChoice::Exact, enc, envelope)?;
            Ok(finish(PlanChoice::Exact, &f, enc, envelope)?.0)
        }
        CodecSpec::Dense { bits, downsample } => {
            let choice = PlanChoice::Dense {
                bits: *bits,
                downsample: *downsample,
            };
            let f = build(&choice, enc, envelope)?;
            Ok(finish(choice, &f, enc, envelope)?.0)
        }
        CodecSpec::DenseFor {
            precision,
            max_downsample,
        } => plan_dense_for(enc, envelope, *precision, *max_downsample),
        CodecSpec::DenseRice {
            precision,
            max_downsample,
        } => plan_dense_rice(enc, envelope, *precision, *max_downsample),
        CodecSpec::DenseArith {
            precision,
            max_downsample,
        } => plan_dense_arith(enc, envelope, *precision, *max_downsample),
        CodecSpec::Haar {
            target,
            block_shift,
            coeff_step,
        } => search(
            enc,
            envelope,
            &HaarScan,
            *target,
            *block_shift,
            *coeff_step,
            |c: &Candidate| PlanChoice::Haar(c.wavelet_params()),
        ),
        CodecSpec::Daubechies {
            taps,
            target,
            block_shift,
            coeff_step,
        } => search(
            enc,
            envelope,
            &DaubechiesScan(*taps),
            *target,
            *block_shift,
            *coeff_step,
            |c: &Candidate| PlanChoice::Daubechies {
                taps: *taps,
                params: c.wavelet_params(),
            },
        ),
        CodecSpec::Harmonic {
            target,
            continuous,
            block_shift,
            coeff_step,
        } => search(
            enc,
            envelope,
            &HarmonicScan::new(enc.domain(), *continuous),
            *target,
            *block_shift,
            *coeff_step,
            |c: &Candidate| PlanChoice::Harmonic(c.harmonic_params(*continuous)),
        ),
    }
}
