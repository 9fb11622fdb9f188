//! Choosing and building a backend: "plan, then build" (STYLE.md).
//!
//! [`plan`] decides, for one enclosure and a [`CodecSpec`], every parameter
//! of the encoding — kept coefficients, quantisation step, bits, block
//! offsets — and records the exact bytes and the slack it will have. The
//! [`Plan`] is a plain serialisable value that prints (`Display`). [`encode`]
//! then produces the stored function ([`AnyFunction`]) from the plan.
//!
//! "No more than the scene needs": with a slack target ([`Target::Slack`])
//! the planner returns the *smallest* encoding (in serialised bytes) whose
//! one-sided slack meets the target on every cell; with a byte or
//! coefficient budget it returns the smallest slack that fits.
//! [`plan_budget`] spreads a byte budget over many functions by greedy
//! marginal gain.
//!
//! # Slack
//! The one-sided slack of a stored function at a cell is `upper − hi`
//! (and, two-sided, `lo − lower`). For cell-constant backends it is exact
//! (evaluated at the cell centre); for the harmonic backend, whose answer
//! varies inside a cell, it is the proved bound
//! `f̂(t_c) + dev_c + up − hi_c` (see [`crate::backend::harmonic`]), which is
//! ≥ the slack at every angle of the cell.

use crate::backend::dense_arith::{ArithFunction, ArithGrid};
use crate::backend::daubechies::{self, DaubechiesFunction};
use crate::backend::dense::DenseFunction;
use crate::backend::haar::{self, HaarFunction, WaveletParams};
use crate::backend::harmonic::{self, HarmonicFunction, HarmonicParams};
use crate::backend::scan_eval;
pub use crate::slack::{Envelope, Precision, RELATIVE_FLOOR};
use crate::slack::{allowed_slack, offset_bits_for, offset_bits_in, offset_bits_within};
use crate::quantize::min_max;
use crate::{ArcWindow, Circle, DirectionalFunction, Enclosure, StorageError};
use serde::{Deserialize, Serialize};
use std::fmt;

/// What a compressed backend is asked to meet.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Target {
    /// The smallest encoding with at most this slack.
    Slack(Precision),
    /// Keep this many coefficients (harmonic: this many harmonics) and
    /// minimise the slack.
    Coefficients(u32),
    /// The smallest slack within this many serialised bytes.
    Bytes(u32),
}

/// A codec and its parameters (serde; the CLI parses names with
/// [`CodecSpec::from_str`](std::str::FromStr)).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum CodecSpec {
    /// The enclosure itself, uncompressed (the baseline for inflation).
    Exact,
    /// Dense per-cell values: `bits = 0` stores `f32`, `1..=16` bit-packed
    /// codes; `downsample` (a power of two) cells merged into one.
    Dense {
        /// Bits per value (0 = f32).
        bits: u8,
        /// Cells merged per stored value.
        downsample: u32,
    },
    /// Dense with the fewest bytes (bits, merging up to `max_downsample`)
    /// meeting `precision`.
    DenseFor {
        /// The slack target.
        precision: Precision,
        /// Largest merge factor tried (power of two; 1 = no merging).
        max_downsample: u32,
    },
    /// Dense with Rice-coded prediction residuals (entropy coding of the
    /// packed codes, chosen lazily inside each cell's slack band): the
    /// fewest serialised bytes meeting `precision`. Resident form and
    /// access cost are those of bit-packed dense.
    DenseRice {
        /// The slack target.
        precision: Precision,
        /// Largest merge factor tried (power of two; 1 = no merging).
        max_downsample: u32,
    },
    /// Periodic Haar wavelets.
    Haar {
        /// What to meet.
        target: Target,
        /// Offset block length log₂ (`None`: searched).
        block_shift: Option<u8>,
        /// Coefficient quantisation step (`None`: searched).
        coeff_step: Option<f64>,
    },
    /// Periodised Daubechies wavelets.
    Daubechies {
        /// Filter length: 4 (D4) or 6 (D6).
        taps: u8,
        /// What to meet.
        target: Target,
        /// Offset block length log₂ (`None`: searched).
        block_shift: Option<u8>,
        /// Coefficient quantisation step (`None`: searched).
        coeff_step: Option<f64>,
    },
    /// Truncated Fourier series.
    Harmonic {
        /// What to meet (`Coefficients(K)` = K harmonics).
        target: Target,
        /// Evaluate at the query angle (`true`) rather than at the cell
        /// centre (`false`, the default); see [`crate::backend::harmonic`].
        continuous: bool,
        /// Offset block length log₂ (`None`: searched).
        block_shift: Option<u8>,
        /// Coefficient quantisation step (`None`: searched).
        coeff_step: Option<f64>,
    },
    /// Dense codes chosen inside each cell's slack band, range coded with
    /// an adaptive context model, the lower envelope predicted from the
    /// upper one ([`crate::backend::dense_arith`]): the fewest serialised bytes meeting
    /// `precision`. Resident form and access cost are those of bit-packed
    /// dense.
    DenseArith {
        /// The slack target.
        precision: Precision,
        /// Largest merge factor tried (power of two; 1 = no merging;
        /// at most [`crate::backend::dense_arith::MAX_DOWNSAMPLE`] is used).
        max_downsample: u32,
    },
}

/// The default slack target of the named codecs (absolute, for τ̄ ∈ [0, 1]).
pub const DEFAULT_SLACK: f64 = 0.004;

impl CodecSpec {
    /// The documented default for a codec name:
    /// - `exact`: [`CodecSpec::Exact`];
    /// - `dense`: 8-bit packed, no merging; `dense-f32`: f32;
    /// - `dense-auto`: fewest bits for slack [`DEFAULT_SLACK`], merging up to 4;
    /// - `dense-rice`: Rice-coded residuals for slack [`DEFAULT_SLACK`], merging up to 4;
    /// - `dense-arith`: range-coded residuals for slack [`DEFAULT_SLACK`];
    /// - `haar`, `daubechies` (= `d4`), `d6`, `harmonic`: slack
    ///   [`DEFAULT_SLACK`], block length and step searched.
    ///
    /// # Errors
    /// [`StorageError::BadParameter`] for an unknown name.
    pub fn default_for(name: &str) -> Result<Self, StorageError> {
        let slack = Target::Slack(Precision::Absolute(DEFAULT_SLACK));
        Ok(match name {
            "exact" => Self::Exact,
            "dense" => Self::Dense {
                bits: 8,
                downsample: 1,
            },
            "dense-f32" => Self::Dense {
                bits: 0,
                downsample: 1,
            },
            "dense-auto" => Self::DenseFor {
                precision: Precision::Absolute(DEFAULT_SLACK),
                max_downsample: 4,
            },
            "dense-rice" => Self::DenseRice {
                precision: Precision::Absolute(DEFAULT_SLACK),
                max_downsample: 4,
            },
            "dense-arith" => Self::DenseArith {
                precision: Precision::Absolute(DEFAULT_SLACK),
                max_downsample: 4,
            },
            "haar" => Self::Haar {
                target: slack,
                block_shift: None,
                coeff_step: None,
            },
            "daubechies" | "d4" | "d6" => Self::Daubechies {
                taps: if name == "d6" { 6 } else { 4 },
                target: slack,
                block_shift: None,
                coeff_step: None,
            },
            "harmonic" | "harmonic-continuous" => Self::Harmonic {
                target: slack,
                continuous: name == "harmonic-continuous",
                block_shift: None,
                coeff_step: None,
            },
            _ => {
                return Err(StorageError::BadParameter {
                    name: "codec",
                    reason: format!(
                        "unknown codec `{name}`; expected one of exact, dense, dense-f32, \
                         dense-auto, dense-rice, dense-arith, haar, daubechies, d4, d6, harmonic, harmonic-continuous"
                    ),
                });
            }
        })
    }

    /// The same codec with a different slack target (dense with fixed bits
    /// becomes [`CodecSpec::DenseFor`]; exact is unchanged).
    #[must_use]
    pub fn with_target(&self, target: Target) -> Self {
        match self.clone() {
            Self::Exact => Self::Exact,
            Self::DenseRice { max_downsample, .. } => match target {
                Target::Slack(p) => Self::DenseRice {
                    precision: p,
                    max_downsample,
                },
                _ => self.clone(),
            },
            Self::DenseArith { max_downsample, .. } => match target {
                Target::Slack(p) => Self::DenseArith {
                    precision: p,
                    max_downsample,
                },
                _ => self.clone(),
            },
            Self::Dense { .. } | Self::DenseFor { .. } => match target {
                Target::Slack(p) => Self::DenseFor {
                    precision: p,
                    max_downsample: 4,
                },
                _ => self.clone(),
            },
            Self::Haar {
                block_shift,
                coeff_step,
                ..
            } => Self::Haar {
                target,
                block_shift,
                coeff_step,
            },
            Self::Daubechies {
                taps,
                block_shift,
                coeff_step,
                ..
            } => Self::Daubechies {
                taps,
                target,
                block_shift,
                coeff_step,
            },
            Self::Harmonic {
                block_shift,
                coeff_step,
                continuous,
                ..
            } => Self::Harmonic {
                target,
                continuous,
                block_shift,
                coeff_step,
            },
        }
    }
}

impl std::str::FromStr for CodecSpec {
    type Err = StorageError;

    /// `name` or `name:value`: for `dense` the value is the bit width
    /// (0 = f32); for the others (and `dense-auto`) an absolute slack target.
    fn from_str(s: &str) -> Result<Self, StorageError> {
        let (name, value) = match s.split_once(':') {
            Some((n, v)) => (n.trim(), Some(v.trim())),
            None => (s.trim(), None),
        };
        let spec = Self::default_for(&name.to_ascii_lowercase())?;
        let Some(v) = value else { return Ok(spec) };
        let bad = |reason: String| StorageError::BadParameter {
            name: "codec",
            reason,
        };
        match spec {
            Self::Dense { downsample, .. } => {
                let bits: u8 = v
                    .parse()
                    .map_err(|_| bad(format!("`{v}` is not a bit width in 0..=16")))?;
                if bits > 16 {
                    return Err(bad(format!("bit width {bits} > 16")));
                }
                Ok(Self::Dense { bits, downsample })
            }
            Self::Exact => Err(bad("`exact` takes no value".into())),
            other => {
                let slack: f64 = v
                    .parse()
                    .map_err(|_| bad(format!("`{v}` is not a slack value")))?;
                if !(slack.is_finite() && slack > 0.0) {
                    return Err(bad(format!(
                        "slack must be finite and positive, found {slack}"
                    )));
                }
                Ok(other.with_target(Target::Slack(Precision::Absolute(slack))))
            }
        }
    }
}

/// The backend and parameters a [`Plan`] chose.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum PlanChoice {
    /// The enclosure, uncompressed.
    Exact,
    /// Dense values.
    Dense {
        /// Bits per value (0 = f32).
        bits: u8,
        /// Cells merged per value.
        downsample: u32,
    },
    /// Dense on a log-scale grid (relative precision `relative`, upper-only).
    DenseLog {
        /// Bits per code.
        bits: u8,
        /// Cells merged per value.
        downsample: u32,
        /// The relative slack `r`.
        relative: f64,
    },
    /// Dense with Rice-coded residuals inside the slack band of `precision`.
    DenseRice {
        /// Grid bits.
        bits: u8,
        /// Cells merged per value.
        downsample: u32,
        /// The band each code was chosen in.
        precision: Precision,
    },
    /// Haar wavelets.
    Haar(WaveletParams),
    /// Daubechies wavelets.
    Daubechies {
        /// Filter length.
        taps: u8,
        /// Coefficients, step, blocks.
        params: WaveletParams,
    },
    /// Truncated Fourier series.
    Harmonic(HarmonicParams),
    /// Dense codes inside the slack band of `precision`, range coded.
    DenseArith {
        /// The quantisation grid.
        grid: ArithGrid,
        /// Cells merged per code.
        downsample: u32,
        /// The band each code was chosen in.
        precision: Precision,
    },
}

/// Every decision of an encoding, made before any byte is produced.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// Number of cells of the enclosure the plan was made for.
    pub cells: usize,
    /// Which envelopes are tight.
    pub envelope: Envelope,
    /// Backend and parameters.
    pub choice: PlanChoice,
    /// Per-block upward offsets (compressed backends; empty otherwise).
    pub offsets_up: Vec<f64>,
    /// Per-block downward offsets (two-sided compressed backends).
    pub offsets_down: Vec<f64>,
    /// Exact serialised bytes of the encoded [`AnyFunction`].
    pub predicted_bytes: usize,
    /// Largest one-sided slack over the cells (see the module docs).
    pub predicted_slack: f64,
}

impl fmt::Display for Plan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let env = match self.envelope {
            Envelope::TwoSided => "two-sided",
            Envelope::UpperOnly => "upper-only",
        };
        match &self.choice {
            PlanChoice::Exact => write!(f, "exact ({} cells, {env})", self.cells)?,
            PlanChoice::Dense { bits, downsample } => write!(
                f,
                "dense {} ×{downsample} ({} cells, {env})",
                if *bits == 0 {
                    "f32".to_string()
                } else {
                    format!("{bits}-bit")
                },
                self.cells
            )?,
            PlanChoice::DenseLog {
                bits,
                downsample,
                relative,
            } => write!(
                f,
                "dense log-scale {bits}-bit ×{downsample}, relative {relative} ({} cells, {env})",
                self.cells
            )?,
            PlanChoice::DenseRice {
                bits,
                downsample,
                precision,
            } => write!(
                f,
                "dense rice-coded {bits}-bit grid ×{downsample}, band {precision:?} ({} cells, {env})",
                self.cells
            )?,
            PlanChoice::DenseArith {
                grid,
                downsample,
                precision,
            } => write!(
                f,
                "dense range-coded ×{downsample}, grid {}, band {precision:?} ({} cells, {env})",
                match grid {
                    ArithGrid::Bits(b) => format!("{b}-bit over the range"),
                    ArithGrid::Step(s) => format!("step {s:.4e}"),
                },
                self.cells
            )?,
            PlanChoice::Haar(p) | PlanChoice::Daubechies { params: p, .. } => {
                let name = match &self.choice {
                    PlanChoice::Daubechies { taps, .. } => format!("D{taps}"),
                    _ => "haar".into(),
                };
                write!(
                    f,
                    "{name} ({} cells, {env}): {} coefficients, step {:.3e}, blocks of {}, \
                     {}-bit offsets{}",
                    self.cells,
                    p.kept.len(),
                    p.coeff_step,
                    1usize << p.block_shift,
                    p.offset_bits,
                    if p.rice.is_some() {
                        " (rice-coded)"
                    } else {
                        ""
                    }
                )?;
                let mut k = p.kept.clone();
                k.sort_unstable();
                write!(f, "\n  kept: {k:?}")?;
            }
            PlanChoice::Harmonic(p) => write!(
                f,
                "harmonic ({} cells, {env}): K = {}, step {:.3e}, blocks of {}, {}-bit offsets{}",
                self.cells,
                p.terms,
                p.coeff_step,
                1usize << p.block_shift,
                p.offset_bits,
                if p.rice.is_some() {
                    " (rice-coded)"
                } else {
                    ""
                }
            )?,
        }
        if !self.offsets_up.is_empty() {
            let (a, b) = min_max(&self.offsets_up);
            write!(
                f,
                "\n  up offsets: {} in [{a:.3e}, {b:.3e}]",
                self.offsets_up.len()
            )?;
        }
        if !self.offsets_down.is_empty() {
            let (a, b) = min_max(&self.offsets_down);
            write!(
                f,
                "\n  down offsets: {} in [{a:.3e}, {b:.3e}]",
                self.offsets_down.len()
            )?;
        }
        write!(
            f,
            "\n  bytes: {}, one-sided slack: {:.4e}",
            self.predicted_bytes, self.predicted_slack
        )
    }
}

/// A stored function of any backend, for run-time choice (the CLI). The
/// evaluator is generic over [`DirectionalFunction`] and can also be
/// monomorphised on a concrete backend.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum AnyFunction {
    /// The exact enclosure.
    Exact(Enclosure<Circle>),
    /// Dense.
    Dense(DenseFunction),
    /// Haar.
    Haar(HaarFunction),
    /// Daubechies.
    Daubechies(DaubechiesFunction),
    /// Harmonic.
    Harmonic(HarmonicFunction),
    /// Range-coded dense.
    Arith(ArithFunction),
}

macro_rules! dispatch {
    ($self:expr, $f:ident => $e:expr) => {
        match $self {
            AnyFunction::Exact($f) => $e,
            AnyFunction::Dense($f) => $e,
            AnyFunction::Haar($f) => $e,
            AnyFunction::Daubechies($f) => $e,
            AnyFunction::Harmonic($f) => $e,
            AnyFunction::Arith($f) => $e,
        }
    };
}

impl AnyFunction {
    /// The backend's name.
    #[must_use]
    pub fn backend_name(&self) -> &'static str {
        match self {
            Self::Exact(_) => "exact",
            Self::Dense(_) => "dense",
            Self::Haar(_) => "haar",
            Self::Daubechies(_) => "daubechies",
            Self::Harmonic(_) => "harmonic",
            Self::Arith(_) => "dense-arith",
        }
    }

    /// Per-cell one-sided slack against `enc` (module docs: exact for
    /// cell-constant backends, the proved bound for the harmonic one).
    ///
    /// # Errors
    /// [`StorageError::BadInput`] if `enc` has a different cell count.
    pub fn slack_per_cell(
        &self,
        enc: &Enclosure<Circle>,
        envelope: Envelope,
    ) -> Result<Vec<f64>, StorageError> {
        let d = *self.domain();
        if d.cells() != enc.len() {
            return Err(StorageError::BadInput(format!(
                "function has {} cells, enclosure {}",
                d.cells(),
                enc.len()
            )));
        }
        let two = envelope == Envelope::TwoSided;
        let w = d.cell_width();
        if let Self::Harmonic(h) = self {
            let (g, dev) = h.base_and_dev();
            return Ok((0..enc.len())
                .map(|c| {
                    let t = (c as f64 + 0.5) * w;
                    let up = h.upper(t) - g[c];
                    let mut s = g[c] + dev[c] + up - enc.hi()[c];
                    if two {
                        let down = g[c] - h.lower(t);
                        s = s.max(enc.lo()[c] - (g[c] - dev[c] - down));
                    }
                    s.max(0.0)
                })
                .collect());
        }
        Ok((0..enc.len())
            .map(|c| {
                let t = (c as f64 + 0.5) * w;
                let mut s = self.upper(t) - enc.hi()[c];
                if two {
                    s = s.max(enc.lo()[c] - self.lower(t));
                }
                s
            })
            .collect())
    }
}

impl AnyFunction {
    /// [`DirectionalFunction::upper`] of the backends not inlined there.
    #[inline(never)]
    fn upper_other(&self, theta: f64) -> f64 {
        dispatch!(self, f => f.upper(theta))
    }

    /// [`DirectionalFunction::lower`] of the backends not inlined there.
    #[inline(never)]
    fn lower_other(&self, theta: f64) -> f64 {
        dispatch!(self, f => f.lower(theta))
    }
}

impl DirectionalFunction for AnyFunction {
    type Domain = Circle;

    fn domain(&self) -> &Circle {
        dispatch!(self, f => f.domain())
    }
    // The backends whose point query is a few loads (dense, Daubechies,
    // range-coded dense) and harmonic inline; Haar's level walk and the
    // exact enclosure through one out-of-line dispatch, so that their query
    // paths do not crowd the registers of the short ones.
    #[inline]
    fn upper(&self, theta: f64) -> f64 {
        match self {
            Self::Dense(f) => f.upper(theta),
            Self::Daubechies(f) => f.upper(theta),
            Self::Arith(f) => f.upper(theta),
            Self::Harmonic(f) => f.upper(theta),
            Self::Exact(_) | Self::Haar(_) => self.upper_other(theta),
        }
    }
    #[inline]
    fn lower(&self, theta: f64) -> f64 {
        match self {
            Self::Dense(f) => f.lower(theta),
            Self::Daubechies(f) => f.lower(theta),
            Self::Arith(f) => f.lower(theta),
            Self::Harmonic(f) => f.lower(theta),
            Self::Exact(_) | Self::Haar(_) => self.lower_other(theta),
        }
    }
    fn max_over(&self, w: ArcWindow) -> f64 {
        dispatch!(self, f => f.max_over(w))
    }
    fn min_over(&self, w: ArcWindow) -> f64 {
        dispatch!(self, f => f.min_over(w))
    }
    fn serialized_bytes(&self) -> usize {
        crate::wire::to_bytes(self).map_or(0, |b| b.len())
    }
    fn resident_bytes(&self) -> usize {
        std::mem::size_of::<Self>() - dispatch!(self, f => std::mem::size_of_val(f))
            + dispatch!(self, f => f.resident_bytes())
    }
}

/// Builds the function a plan describes.
///
/// The offsets are recomputed from `enc` (they must hold for the enclosure
/// actually encoded), so encoding a plan with a different enclosure of the
/// same size is still conservative; its bytes and slack then differ from
/// the plan's predictions.
///
/// # Errors
/// [`StorageError::BadInput`] if `enc` has a different cell count than the
/// plan; the backend's errors otherwise.
pub fn encode(plan: &Plan, enc: &Enclosure<Circle>) -> Result<AnyFunction, StorageError> {
    if plan.cells != enc.len() {
        return Err(StorageError::BadInput(format!(
            "plan is for {} cells, enclosure has {}",
            plan.cells,
            enc.len()
        )));
    }
    build(&plan.choice, enc, plan.envelope)
}

fn build(
    choice: &PlanChoice,
    enc: &Enclosure<Circle>,
    envelope: Envelope,
) -> Result<AnyFunction, StorageError> {
    Ok(match choice {
        PlanChoice::Exact => AnyFunction::Exact(enc.clone()),
        PlanChoice::Dense { bits, downsample } => {
            AnyFunction::Dense(DenseFunction::build(enc, envelope, *bits, *downsample)?)
        }
        PlanChoice::DenseLog {
            bits,
            downsample,
            relative,
        } => AnyFunction::Dense(
            DenseFunction::build_log(enc, envelope, *relative, *bits, *downsample)?.ok_or_else(
                || StorageError::BadParameter {
                    name: "bits",
                    reason: format!(
                        "a {bits}-bit log grid does not fit this enclosure (negative values, \
                         two-sided, or range too wide)"
                    ),
                },
            )?,
        ),
        PlanChoice::DenseRice {
            bits,
            downsample,
            precision,
        } => {
            let allowed = allowed_slack(*precision, enc);
            AnyFunction::Dense(
                DenseFunction::build_rice(enc, envelope, *bits, *downsample, &allowed)?
                    .ok_or_else(|| StorageError::BadParameter {
                        name: "bits",
                        reason: format!("a {bits}-bit grid is too coarse for {precision:?}"),
                    })?,
            )
        }
        PlanChoice::DenseArith {
            grid,
            downsample,
            precision,
        } => {
            let allowed = allowed_slack(*precision, enc);
            AnyFunction::Arith(
                ArithFunction::build(enc, envelope, *grid, *downsample, &allowed)?.ok_or_else(
                    || StorageError::BadParameter {
                        name: "grid",
                        reason: format!("grid {grid:?} is too coarse for {precision:?}"),
                    },
                )?,
            )
        }
        PlanChoice::Haar(p) => AnyFunction::Haar(HaarFunction::build(enc, envelope, p)?),
        PlanChoice::Daubechies { taps, params } => {
            AnyFunction::Daubechies(DaubechiesFunction::build(enc, envelope, *taps, params)?)
        }
        PlanChoice::Harmonic(p) => {
            AnyFunction::Harmonic(HarmonicFunction::build(enc, envelope, p)?)
        }
    })
}

/// A plan from a built function.
fn finish(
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
fn keep_smaller(best: &mut Option<Plan>, p: Plan) {
    if best
        .as_ref()
        .is_none_or(|b| p.predicted_bytes < b.predicted_bytes)
    {
        *best = Some(p);
    }
}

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

fn meets(slack: &[f64], allowed: &[f64]) -> bool {
    slack.iter().zip(allowed).all(|(s, a)| s <= a)
}

fn check_precision(p: Precision) -> Result<(), StorageError> {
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
            Model::Haar,
            *target,
            *block_shift,
            *coeff_step,
        ),
        CodecSpec::Daubechies {
            taps,
            target,
            block_shift,
            coeff_step,
        } => search(
            enc,
            envelope,
            Model::Daubechies(*taps),
            *target,
            *block_shift,
            *coeff_step,
        ),
        CodecSpec::Harmonic {
            target,
            continuous,
            block_shift,
            coeff_step,
        } => search(
            enc,
            envelope,
            Model::Harmonic(*continuous),
            *target,
            *block_shift,
            *coeff_step,
        ),
    }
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

fn plan_dense_for(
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

fn plan_dense_rice(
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
fn plan_dense_arith(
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
    let max_downsample = max_downsample.min(crate::backend::dense_arith::MAX_DOWNSAMPLE);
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

/// The compressed backends' planning models.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Model {
    Haar,
    Daubechies(u8),
    Harmonic(bool),
}

/// One evaluated point of a scan.
#[derive(Clone, Debug)]
struct Candidate {
    units: Vec<u32>,
    step: f64,
    shift: u8,
    bits: u8,
    rice: Option<Precision>,
    est_bytes: usize,
    est_slack: f64,
}

fn varint_len(v: u64) -> usize {
    match v {
        0..=250 => 1,
        251..=0xFFFF => 3,
        0x1_0000..=0xFFFF_FFFF => 5,
        _ => 9,
    }
}

fn zigzag_len(k: i64) -> usize {
    varint_len(((k << 1) ^ (k >> 63)) as u64)
}

fn offsets_bytes(blocks: usize, bits: u8, sides: usize) -> usize {
    let one = 8 + 8 + 1 + varint_len(blocks as u64) + {
        let b = (blocks * usize::from(bits)).div_ceil(8);
        varint_len(b as u64) + b
    };
    sides * one + 1
}

/// The state of a scan: base `g` and deviation `dev` per cell after the
/// first `k` units of an order.
struct ScanState {
    g: Vec<f64>,
    dev: Vec<f64>,
    // harmonic only
    fp: Vec<f64>,
    m2: f64,
    abs_sum: f64,
}

/// Coefficient bytes (indices + values) of the first units, estimated
/// exactly for the varint encoding.
fn coef_bytes(model: Model, kept: &[u32], ks: &[i64]) -> usize {
    let vals: usize = ks.iter().map(|&k| zigzag_len(k)).sum();
    let len = varint_len(ks.len() as u64);
    match model {
        Model::Harmonic(_) => len + vals + 8 + 5,
        _ => {
            let mut s = kept.to_vec();
            s.sort_unstable();
            let d: usize = haar::delta(&s)
                .iter()
                .map(|&x| varint_len(u64::from(x)))
                .sum();
            2 * len + d + vals + 8
        }
    }
}

#[allow(clippy::too_many_lines)]
fn search(
    enc: &Enclosure<Circle>,
    envelope: Envelope,
    model: Model,
    target: Target,
    fixed_shift: Option<u8>,
    fixed_step: Option<f64>,
) -> Result<Plan, StorageError> {
    let n = enc.len();
    let d = *enc.domain();
    if !matches!(model, Model::Harmonic(_)) {
        haar::log2_cells(n)?;
    }
    match target {
        Target::Slack(p) => check_precision(p)?,
        Target::Coefficients(_) => {}
        Target::Bytes(b) => {
            if b == 0 {
                return Err(StorageError::BadParameter {
                    name: "bytes",
                    reason: "byte budget must be positive".into(),
                });
            }
        }
    }
    if let Some(s) = fixed_step {
        if !(s.is_finite() && s > 0.0) {
            return Err(StorageError::BadParameter {
                name: "coeff_step",
                reason: format!("must be finite and positive, found {s}"),
            });
        }
    }
    let max_shift = n.next_power_of_two().trailing_zeros() as u8;
    if let Some(s) = fixed_shift {
        if s > 20 {
            return Err(StorageError::BadParameter {
                name: "block_shift",
                reason: format!("must be in 0..=20, found {s}"),
            });
        }
    }
    let two = envelope == Envelope::TwoSided;
    let sides = if two { 2 } else { 1 };
    let s = crate::backend::fit_signal(enc, envelope);
    let allowed = match target {
        Target::Slack(p) => allowed_slack(p, enc),
        _ => vec![f64::INFINITY; n],
    };
    // Coefficients (scaled to amplitudes) and the orders to try.
    let coefs: Vec<f64> = match model {
        Model::Haar => haar::forward(&s),
        Model::Daubechies(t) => daubechies::scaled_coefficients(&s, t)?,
        Model::Harmonic(_) => {
            let kmax = (n.saturating_sub(1) / 2).min(harmonic::MAX_PLANNED_TERMS);
            harmonic::fit(&d, &s, kmax)
        }
    };
    let units = match model {
        Model::Harmonic(_) => coefs.len().div_ceil(2),
        _ => n,
    };
    let orders: Vec<Vec<usize>> = match model {
        Model::Harmonic(_) => vec![(0..units).collect()],
        _ => {
            let sup = |t: usize| match model {
                Model::Haar => haar::support(n, t) as f64,
                _ => 1.0,
            };
            let mut l2: Vec<usize> = (0..n).collect();
            // L2 order: orthonormal magnitude (|A|·√support for Haar amplitudes).
            l2.sort_by(|&a, &b| {
                (coefs[b].abs() * sup(b).sqrt()).total_cmp(&(coefs[a].abs() * sup(a).sqrt()))
            });
            let mut linf: Vec<usize> = (0..n).collect();
            // L∞ order: amplitude on the cells.
            linf.sort_by(|&a, &b| coefs[b].abs().total_cmp(&coefs[a].abs()));
            vec![l2, linf]
        }
    };
    let scale_ref = {
        let m = coefs.iter().fold(0.0f64, |a, &c| a.max(c.abs()));
        if m > 0.0 { m } else { 1.0 }
    };
    let steps: Vec<f64> = match (fixed_step, target) {
        (Some(q), _) => vec![q],
        (None, Target::Slack(_)) => {
            let a = allowed.iter().fold(f64::INFINITY, |x, &y| x.min(y));
            [0.25, 0.5, 1.0, 2.0].iter().map(|f| f * a).collect()
        }
        (None, _) => [4, 6, 8, 10]
            .iter()
            .map(|&b| scale_ref * 2f64.powi(-b))
            .collect(),
    };
    let shifts: Vec<u8> = match fixed_shift {
        // A block longer than the function is one block.
        Some(s) => vec![s.min(max_shift)],
        None => (0..=max_shift).collect(),
    };
    let k_grid: Vec<usize> = {
        let mut v = Vec::new();
        let mut k = 0usize;
        while k <= units {
            v.push(k);
            k += (k / 8).max(1);
        }
        if v.last() != Some(&units) {
            v.push(units);
        }
        if let Target::Coefficients(c) = target {
            // Harmonic: K harmonics are K + 1 units (a₀ first).
            let c = c as usize + usize::from(matches!(model, Model::Harmonic(_)));
            v = vec![c.min(units)];
        }
        v
    };
    let fixed = 13 + if two { 1 } else { 9 } + 2;
    let h = harmonic::half_width(&d);
    let omega = std::f64::consts::TAU / d.period();
    let w = d.cell_width();
    let mut cands: Vec<Candidate> = Vec::new();
    for &q in &steps {
        for (oi, order) in orders.iter().enumerate() {
            let mut st = ScanState {
                g: vec![0.0; n],
                dev: vec![0.0; n],
                fp: vec![0.0; n],
                m2: 0.0,
                abs_sum: 0.0,
            };
            let mut kept: Vec<u32> = Vec::new();
            let mut ks: Vec<i64> = Vec::new();
            let mut next = 0usize;
            for &kk in &k_grid {
                while next < kk {
                    let u = order[next];
                    next += 1;
                    match model {
                        Model::Harmonic(_) => {
                            let take = |i: usize| coefs.get(i).map_or(0.0, |&c| (c / q).round());
                            if u == 0 {
                                let k0 = take(0);
                                let a0 = k0 * q;
                                st.g.iter_mut().for_each(|x| *x += a0);
                                st.abs_sum += a0.abs();
                                ks.push(k0 as i64);
                            } else {
                                let (ka, kb) = (take(2 * u - 1), take(2 * u));
                                let (a, b) = (ka * q, kb * q);
                                let kw = u as f64 * omega;
                                for c in 0..n {
                                    let (sn, cs) = (kw * (c as f64 + 0.5) * w).sin_cos();
                                    st.g[c] += a * cs + b * sn;
                                    st.fp[c] += kw * (b * cs - a * sn);
                                }
                                let r = a.abs() + b.abs();
                                st.m2 += (u * u) as f64 * r;
                                st.abs_sum += r;
                                ks.push(ka as i64);
                                ks.push(kb as i64);
                            }
                            kept.push(u as u32);
                        }
                        _ => {
                            let k = (coefs[u] / q).round();
                            if k == 0.0 {
                                continue;
                            }
                            let v = k * q;
                            match model {
                                Model::Haar => haar::add_basis(&mut st.g, u, v),
                                Model::Daubechies(t) => daubechies::add_basis(&mut st.g, t, u, v)?,
                                Model::Harmonic(_) => {}
                            }
                            kept.push(u as u32);
                            ks.push(k as i64);
                        }
                    }
                }
                if model == Model::Harmonic(true) {
                    let kk2 = (kept.len() + 1) as f64;
                    let m = 64.0 * kk2 * kk2 * f64::EPSILON * st.abs_sum;
                    let curvature = harmonic::curvature_term(st.m2, omega, h);
                    for c in 0..n {
                        st.dev[c] = st.fp[c].abs() * h + curvature + 2.0 * m;
                    }
                }
                let cb = coef_bytes(model, &kept, &ks);
                // Rice-coded per-cell offsets (prediction + entropy coding of
                // the residual hi − g), for slack targets.
                // (First order only, and two grid widths: it is the costly part of planning.)
                if let (Target::Slack(p), true) =
                    (target, fixed_shift.is_none_or(|s| s == 0) && oi == 0)
                {
                    let (up, down) =
                        crate::backend::requirements(&st.g, &st.dev, enc.lo(), enc.hi(), two);
                    let room: Vec<f64> = allowed
                        .iter()
                        .zip(&st.dev)
                        .map(|(a, d)| a - 2.0 * d)
                        .collect();
                    let min_room = room.iter().fold(f64::INFINITY, |a, &b| a.min(b));
                    if min_room > 0.0 {
                        let mut lo_v = min_max(&up).0;
                        let mut hi_v = up
                            .iter()
                            .zip(&room)
                            .fold(f64::NEG_INFINITY, |a, (u, r)| a.max(u + r));
                        if let Some(d) = &down {
                            lo_v = lo_v.min(min_max(d).0);
                            hi_v = hi_v.max(
                                d.iter()
                                    .zip(&room)
                                    .fold(f64::NEG_INFINITY, |a, (u, r)| a.max(u + r)),
                            );
                        }
                        if let Some(b0) = offset_bits_within(hi_v - lo_v, min_room) {
                            for b in b0.max(1)..=(b0.max(1) + 1).min(16) {
                                // A grid these offsets cannot take (an error)
                                // only rules this candidate out.
                                if let Ok(Some(o)) = crate::backend::BlockOffsets::fit_rice(
                                    &up,
                                    down.as_deref(),
                                    &room,
                                    b,
                                ) {
                                    let ob = crate::wire::to_bytes(&o)?.len();
                                    cands.push(Candidate {
                                        units: kept.clone(),
                                        step: q,
                                        shift: 0,
                                        bits: b,
                                        rice: Some(p),
                                        est_bytes: fixed + cb + ob,
                                        est_slack: 0.0,
                                    });
                                }
                            }
                        }
                    }
                }
                for &sh in &shifts {
                    let ev = scan_eval(&st.g, &st.dev, enc.lo(), enc.hi(), two, sh, &allowed);
                    let cand = |bits: u8, est_slack: f64| Candidate {
                        units: kept.clone(),
                        step: q,
                        shift: sh,
                        bits,
                        rice: None,
                        est_bytes: fixed + cb + offsets_bytes(ev.blocks, bits, sides),
                        est_slack,
                    };
                    let quant = |bits: u8| {
                        if bits == 0 {
                            ev.range
                        } else {
                            ev.range / f64::from((1u32 << bits) - 1)
                        }
                    };
                    match target {
                        Target::Slack(_) => {
                            if let Some(b) = offset_bits_within(ev.range, ev.headroom) {
                                cands.push(cand(b, ev.within + quant(b)));
                            }
                        }
                        Target::Bytes(budget) => {
                            let used = fixed + cb + offsets_bytes(ev.blocks, 0, sides);
                            if used <= budget as usize {
                                let b = offset_bits_in(budget as usize - used, ev.blocks, sides);
                                cands.push(cand(b, ev.within + quant(b)));
                            }
                        }
                        Target::Coefficients(_) => {
                            let b = offset_bits_for(ev.range, ev.within.max(1e-300) * 0.1)
                                .unwrap_or(16)
                                .min(12);
                            cands.push(cand(b, ev.within + quant(b)));
                        }
                    }
                }
            }
        }
    }
    // Rank by the objective, build the best few exactly.
    match target {
        Target::Slack(_) => cands.sort_by(|a, b| {
            a.est_bytes
                .cmp(&b.est_bytes)
                .then(a.est_slack.total_cmp(&b.est_slack))
        }),
        _ => cands.sort_by(|a, b| {
            a.est_slack
                .total_cmp(&b.est_slack)
                .then(a.est_bytes.cmp(&b.est_bytes))
        }),
    }
    let mut best: Option<Plan> = None;
    let mut best_slack = f64::INFINITY;
    let mut tried = 0;
    let mut seen: Vec<(usize, u64, u8, u8)> = Vec::new();
    for c in &cands {
        // The best 8 by the estimate, and past them (up to 64) until one
        // meets the target: the estimates leave out the offsets' f32
        // rounding, so a target met with no margin can fail its first 8
        // (found by an independent review: slack exactly 1 on a 0/1 signal).
        if tried >= 64 || (tried >= 8 && best.is_some()) {
            break;
        }
        let key = (
            c.units.len(),
            c.step.to_bits(),
            c.shift,
            c.bits + if c.rice.is_some() { 100 } else { 0 },
        );
        if seen.contains(&key) {
            continue;
        }
        seen.push(key);
        tried += 1;
        let choice = match model {
            Model::Harmonic(continuous) => PlanChoice::Harmonic(HarmonicParams {
                terms: c.units.len().saturating_sub(1) as u32,
                coeff_step: c.step,
                block_shift: c.shift,
                offset_bits: c.bits,
                rice: c.rice,
                continuous,
            }),
            _ => {
                let params = WaveletParams {
                    kept: c.units.clone(),
                    coeff_step: c.step,
                    block_shift: c.shift,
                    offset_bits: c.bits,
                    rice: c.rice,
                };
                match model {
                    Model::Haar => PlanChoice::Haar(params),
                    Model::Daubechies(taps) => PlanChoice::Daubechies { taps, params },
                    Model::Harmonic(_) => unreachable!("handled above"),
                }
            }
        };
        let Ok(f) = build(&choice, enc, envelope) else {
            continue;
        };
        let (p, slack) = finish(choice, &f, enc, envelope)?;
        best_slack = best_slack.min(p.predicted_slack);
        let ok = match target {
            Target::Slack(_) => meets(&slack, &allowed),
            Target::Bytes(b) => p.predicted_bytes <= b as usize,
            Target::Coefficients(_) => true,
        };
        if !ok {
            continue;
        }
        let better = best.as_ref().is_none_or(|b| match target {
            Target::Slack(_) => p.predicted_bytes < b.predicted_bytes,
            _ => p.predicted_slack < b.predicted_slack,
        });
        if better {
            best = Some(p);
        }
    }
    best.ok_or_else(|| StorageError::BadParameter {
        name: "target",
        reason: format!(
            "{model:?} cannot meet {target:?} on this enclosure (best slack found {best_slack:.3e})"
        ),
    })
}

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
