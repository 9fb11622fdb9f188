//! What the caller asks the planner for: a codec and its target
//! ([`CodecSpec`], [`Target`]), the documented defaults of the codec names
//! and their parsing (`name` or `name:value`).

use crate::error::StorageError;
use crate::slack::Precision;
use serde::{Deserialize, Serialize};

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
        /// centre (`false`, the default); see `crate::backend::harmonic`.
        continuous: bool,
        /// Offset block length log₂ (`None`: searched).
        block_shift: Option<u8>,
        /// Coefficient quantisation step (`None`: searched).
        coeff_step: Option<f64>,
    },
    /// Dense codes chosen inside each cell's slack band, range coded with
    /// an adaptive context model, the lower envelope predicted from the
    /// upper one (`crate::backend::dense_arith`): the fewest serialised bytes meeting
    /// `precision`. Resident form and access cost are those of bit-packed
    /// dense.
    DenseArith {
        /// The slack target.
        precision: Precision,
        /// Largest merge factor tried (power of two; 1 = no merging;
        /// at most `crate::backend::dense_arith::MAX_DOWNSAMPLE` is used).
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
