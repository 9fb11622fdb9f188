//! What the backends' builds and loads share (docs/design.md §2.7, §4):
//! the signal a compressed backend fits, the floor of an upper-only
//! function, the conservative offsets that lift a base curve over the
//! enclosure, the checks of a deserialised series backend, and the check
//! of every cell after a build.

use super::{BlockOffsets, corrupt};
use crate::domain::Circle;
use crate::enclosure::Enclosure;
use crate::error::StorageError;
use crate::function::DirectionalFunction;
use crate::quantize::{f32_down, min_max};
use crate::slack::{Envelope, Precision, allowed_slack};

/// The offset settings of a series build (Haar, Daubechies, harmonic):
/// blocks of `2^shift` cells with `bits`-bit offsets, or (with `rice =
/// Some(precision)`) Rice-coded per-cell offsets on a `bits`-wide grid
/// inside the slack bands of `precision`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct OffsetParams {
    /// log₂ of the offset block length.
    pub shift: u8,
    /// Bits per stored offset.
    pub bits: u8,
    /// The precision whose bands hold Rice-coded offsets, if any.
    pub rice: Option<Precision>,
}

/// The floor an upper-only function stores and answers for `lower`: the
/// minimum of `enc.lo()`, rounded down to `f32` (the wire form); `None`
/// for a two-sided function, which stores downward offsets instead.
pub(crate) fn upper_only_floor(enc: &Enclosure<Circle>, two_sided: bool) -> Option<f64> {
    (!two_sided).then(|| f64::from(f32_down(min_max(enc.lo()).0)))
}

/// The checks a series backend (Haar, Daubechies, harmonic) makes on its
/// deserialised offsets and floor: offsets valid for `n` cells, a floor
/// present exactly when the offsets are upper-only, and not NaN; `backend`
/// names the backend in the error.
pub(crate) fn check_offsets_and_floor(
    backend: &str,
    offsets: &BlockOffsets,
    floor: Option<f64>,
    n: usize,
) -> Result<(), StorageError> {
    offsets.validate(n)?;
    if offsets.two_sided() == floor.is_some() {
        return Err(corrupt(format!("{backend}: floor present iff upper-only")));
    }
    if floor.is_some_and(f64::is_nan) {
        return Err(corrupt(format!("{backend} floor is NaN")));
    }
    Ok(())
}

/// The offsets that lift a compressed backend's base curve over `enc`:
/// the per-cell requirements of [`requirements`] for the base `g` with
/// deviation bound `dev` (`dev` is 0 where the base is exact at the cell),
/// then offsets as `p` says. Every series backend (Haar, Daubechies,
/// harmonic) finishes its build here and in [`load_verified`].
pub(crate) fn fit_offsets(
    enc: &Enclosure<Circle>,
    g: &[f64],
    dev: &[f64],
    p: OffsetParams,
    two_sided: bool,
) -> Result<BlockOffsets, StorageError> {
    let (up, down) = requirements(g, dev, enc.lo(), enc.hi(), two_sided);
    let (up, down) = (&up[..], down.as_deref());
    let bits = p.bits;
    match p.rice {
        None => BlockOffsets::fit(p.shift, up, down, bits),
        Some(p) => {
            // Slack of cell c is at most offset − req_c + 2 dev_c.
            let room: Vec<f64> = allowed_slack(p, enc)
                .iter()
                .zip(dev)
                .map(|(a, d)| a - 2.0 * d)
                .collect();
            BlockOffsets::fit_rice(up, down, &room, bits)?.ok_or_else(|| {
                StorageError::BadParameter {
                    name: "offset_bits",
                    reason: format!("a {bits}-bit residual grid cannot meet {p:?}"),
                }
            })
        }
    }
}

/// Per-cell requirements for [`BlockOffsets::fit`] from a base `g` and
/// deviation `dev`, each rounded up (so the offsets cover the exact reals).
pub(crate) fn requirements(
    g: &[f64],
    dev: &[f64],
    lo: &[f64],
    hi: &[f64],
    two_sided: bool,
) -> (Vec<f64>, Option<Vec<f64>>) {
    use crate::quantize::{next_up, sub_up};
    let up: Vec<f64> = (0..g.len())
        .map(|c| next_up(sub_up(hi[c], g[c]) + dev[c]))
        .collect();
    let down = two_sided.then(|| {
        (0..g.len())
            .map(|c| next_up(sub_up(g[c], lo[c]) + dev[c]))
            .collect()
    });
    (up, down)
}

/// The signal a compressed backend fits: `hi` for an upper-only function,
/// the midpoint `(lo + hi)/2` for a two-sided one.
pub(crate) fn fit_signal(enc: &Enclosure<Circle>, envelope: Envelope) -> Vec<f64> {
    match envelope {
        Envelope::UpperOnly => enc.hi().to_vec(),
        Envelope::TwoSided => enc
            .lo()
            .iter()
            .zip(enc.hi())
            .map(|(l, h)| 0.5 * l + 0.5 * h)
            .collect(),
    }
}

/// Defence in depth after every build: the laws at every cell centre, via
/// the public query path. A failure is a bug in this crate, reported as an
/// error rather than a silently wrong function.
pub(crate) fn verify_cells<F: DirectionalFunction<Domain = Circle>>(
    f: &F,
    enc: &Enclosure<Circle>,
    two_sided: bool,
) -> Result<(), StorageError> {
    let d = enc.domain();
    let w = d.cell_width();
    for c in 0..enc.len() {
        // The centre and both ends of the cell (the last float below the
        // next edge): continuous evaluators vary inside a cell, and a
        // harmonic bound can hold at the centres only (regression test
        // `harmonic_continuous_on_a_huge_period`). Each probe is judged against the cell it maps to.
        let end = (c + 1) as f64 * w;
        let below_end = if end > 0.0 {
            f64::from_bits(end.to_bits() - 1)
        } else {
            end
        };
        for t in [(c as f64 + 0.5) * w, c as f64 * w, below_end] {
            let cc = d.cell_of_angle(t);
            let (u, l) = (f.upper(t), f.lower(t));
            let ok = u >= enc.hi()[cc] && l <= enc.lo()[cc] && !(two_sided && l.is_nan());
            if !ok {
                return Err(StorageError::BadInput(format!(
                    "internal: encoded function breaks the envelope at cell {cc} (θ = {t:e}): \
                     lower {l:e} / upper {u:e} vs [{:e}, {:e}]",
                    enc.lo()[cc],
                    enc.hi()[cc]
                )));
            }
        }
    }
    Ok(())
}

/// The last step of a series build: `wire` (with its final offsets)
/// loaded through the same checks a file gets, then every cell verified
/// ([`verify_cells`]), so that a built function is one a reader would
/// accept and answer identically.
pub(crate) fn load_verified<W, F>(
    wire: W,
    enc: &Enclosure<Circle>,
    two_sided: bool,
) -> Result<F, StorageError>
where
    F: TryFrom<W, Error = StorageError> + DirectionalFunction<Domain = Circle>,
{
    let f = F::try_from(wire)?;
    verify_cells(&f, enc, two_sided)?;
    Ok(f)
}
