//! What the planner decided: the backend and every parameter
//! ([`PlanChoice`]), with the predicted bytes and slack ([`Plan`]), which
//! prints.

use crate::backend::dense_arith::ArithGrid;
use crate::backend::haar::WaveletParams;
use crate::backend::harmonic::HarmonicParams;
use crate::quantize::min_max;
use crate::slack::{Envelope, Precision};
use serde::{Deserialize, Serialize};
use std::fmt;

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
    /// Exact serialised bytes of the encoded [`AnyFunction`](crate::AnyFunction).
    pub predicted_bytes: usize,
    /// Largest one-sided slack over the cells (see the module docs).
    pub predicted_slack: f64,
}

/// The settings a series plan (Haar, Daubechies, harmonic) prints after
/// its coefficients: the step, the offset block length, the offset width
/// and whether the offsets are Rice-coded.
struct SeriesSettings(f64, u8, u8, Option<Precision>);

impl fmt::Display for SeriesSettings {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let Self(step, block_shift, offset_bits, rice) = *self;
        write!(
            f,
            "step {step:.3e}, blocks of {}, {offset_bits}-bit offsets{}",
            1usize << block_shift,
            if rice.is_some() { " (rice-coded)" } else { "" }
        )
    }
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
                    "{name} ({} cells, {env}): {} coefficients, {}",
                    self.cells,
                    p.kept.len(),
                    SeriesSettings(p.coeff_step, p.block_shift, p.offset_bits, p.rice)
                )?;
                let mut k = p.kept.clone();
                k.sort_unstable();
                write!(f, "\n  kept: {k:?}")?;
            }
            PlanChoice::Harmonic(p) => write!(
                f,
                "harmonic ({} cells, {env}): K = {}, {}",
                self.cells,
                p.terms,
                SeriesSettings(p.coeff_step, p.block_shift, p.offset_bits, p.rice)
            )?,
        }
        for (side, offsets) in [("up", &self.offsets_up), ("down", &self.offsets_down)] {
            if !offsets.is_empty() {
                let (a, b) = min_max(offsets);
                write!(
                    f,
                    "\n  {side} offsets: {} in [{a:.3e}, {b:.3e}]",
                    offsets.len()
                )?;
            }
        }
        write!(
            f,
            "\n  bytes: {}, one-sided slack: {:.4e}",
            self.predicted_bytes, self.predicted_slack
        )
    }
}
