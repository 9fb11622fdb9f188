//! Size-versus-slack measurement (bytes per function against one-sided
//! slack), callable from the CLI and printed by
//! `cargo bench --bench storage_size`.

use crate::codec::dispatch::{AnyFunction, encode};
use crate::codec::planner::plan;
use crate::codec::spec::{CodecSpec, Target};
use crate::domain::Circle;
use crate::enclosure::Enclosure;
use crate::slack::{Envelope, Precision};
use std::fmt;

pub mod oracle;

/// One cell of the table: a codec at a slack target on one input.
#[derive(Clone, Debug, PartialEq)]
pub struct SizeRow {
    /// Input name (e.g. `canopy-300`).
    pub input: String,
    /// Codec name.
    pub codec: String,
    /// The one-sided slack target.
    pub target: Precision,
    /// Serialised bytes of the smallest encoding meeting the target, or
    /// `None` if the codec cannot meet it.
    pub bytes: Option<usize>,
    /// The slack actually reached.
    pub slack: Option<f64>,
    /// The plan, printed.
    pub plan: Option<String>,
}

/// A named codec and how it is asked for a given slack target.
pub type TableCodec = (&'static str, fn(Precision) -> CodecSpec);

/// The codecs of the table and how each is asked for a slack target.
#[must_use]
pub fn table_codecs() -> Vec<TableCodec> {
    fn slack(s: Precision) -> Target {
        Target::Slack(s)
    }
    vec![
        ("dense-auto", |s| CodecSpec::DenseFor {
            precision: s,
            max_downsample: 8,
        }),
        ("dense-rice", |s| CodecSpec::DenseRice {
            precision: s,
            max_downsample: 8,
        }),
        ("dense-arith", |s| CodecSpec::DenseArith {
            precision: s,
            max_downsample: 8,
        }),
        ("haar", |s| CodecSpec::Haar {
            target: slack(s),
            block_shift: None,
            coeff_step: None,
        }),
        ("d4", |s| CodecSpec::Daubechies {
            taps: 4,
            target: slack(s),
            block_shift: None,
            coeff_step: None,
        }),
        ("d6", |s| CodecSpec::Daubechies {
            taps: 6,
            target: slack(s),
            block_shift: None,
            coeff_step: None,
        }),
        ("harmonic", |s| CodecSpec::Harmonic {
            continuous: false,
            target: slack(s),
            block_shift: None,
            coeff_step: None,
        }),
        ("harmonic-cont", |s| CodecSpec::Harmonic {
            continuous: true,
            target: slack(s),
            block_shift: None,
            coeff_step: None,
        }),
    ]
}

/// The baseline: the fewest-bits *linear* bit-packed dense encoding (no
/// merging, no log grid, no entropy coding) meeting `target` on every cell.
#[must_use]
pub fn packed_dense_baseline(
    enc: &Enclosure<Circle>,
    target: Precision,
    envelope: Envelope,
) -> Option<crate::codec::choice::Plan> {
    let allowed = crate::slack::allowed_slack(target, enc);
    for bits in (1..=16u8).chain([0]) {
        let spec = CodecSpec::Dense {
            bits,
            downsample: 1,
        };
        let p = plan(&spec, enc, envelope).ok()?;
        let f: AnyFunction = encode(&p, enc).ok()?;
        let slack = f.slack_per_cell(enc, envelope).ok()?;
        if slack.iter().zip(&allowed).all(|(s, a)| s <= a) {
            return Some(p);
        }
    }
    None
}

/// Bytes of the smallest encoding of each input, for the bit-packed dense
/// baseline ([`packed_dense_baseline`], column `dense-packed`) and each
/// codec of [`table_codecs`], at each slack target.
#[must_use]
pub fn size_table(
    inputs: &[(String, Enclosure<Circle>)],
    targets: &[Precision],
    envelope: Envelope,
) -> Vec<SizeRow> {
    let mut rows = Vec::new();
    for (name, enc) in inputs {
        for &s in targets {
            let b = packed_dense_baseline(enc, s, envelope);
            rows.push(SizeRow {
                input: name.clone(),
                codec: "dense-packed".to_string(),
                target: s,
                bytes: b.as_ref().map(|p| p.predicted_bytes),
                slack: b.as_ref().map(|p| p.predicted_slack),
                plan: b.as_ref().map(ToString::to_string),
            });
            for (codec, spec) in table_codecs() {
                let p = plan(&spec(s), enc, envelope).ok();
                rows.push(SizeRow {
                    input: name.clone(),
                    codec: codec.to_string(),
                    target: s,
                    bytes: p.as_ref().map(|p| p.predicted_bytes),
                    slack: p.as_ref().map(|p| p.predicted_slack),
                    plan: p.as_ref().map(ToString::to_string),
                });
            }
        }
    }
    rows
}

/// A printable Markdown table of [`SizeRow`]s: one line per input and
/// target, one column per codec, bytes and (in parentheses) the ratio
/// bit-packed dense / codec.
pub struct SizeTable<'a>(pub &'a [SizeRow]);

impl fmt::Display for SizeTable<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let codecs: Vec<&str> = std::iter::once("dense-packed")
            .chain(table_codecs().iter().map(|c| c.0))
            .collect();
        write!(f, "| input | slack |")?;
        for c in &codecs {
            write!(f, " {c} |")?;
        }
        writeln!(f)?;
        write!(f, "|---|---|")?;
        for _ in &codecs {
            write!(f, "---|")?;
        }
        writeln!(f)?;
        let key = |p: Precision| match p {
            Precision::Absolute(v) => (0u8, v.to_bits()),
            Precision::Relative(v) => (1u8, v.to_bits()),
        };
        let mut keys: Vec<(String, (u8, u64))> = Vec::new();
        for r in self.0 {
            let k = (r.input.clone(), key(r.target));
            if !keys.contains(&k) {
                keys.push(k);
            }
        }
        for (input, t) in keys {
            let row: Vec<&SizeRow> = self
                .0
                .iter()
                .filter(|r| r.input == input && key(r.target) == t)
                .collect();
            let base = row
                .iter()
                .find(|r| r.codec == "dense-packed")
                .and_then(|r| r.bytes);
            let v = f64::from_bits(t.1);
            if t.0 == 0 {
                write!(f, "| {input} | {v} |")?;
            } else {
                write!(f, "| {input} | rel {v} |")?;
            }
            for c in &codecs {
                match row.iter().find(|r| r.codec == *c).and_then(|r| r.bytes) {
                    Some(b) => match base {
                        Some(d) => write!(f, " {b} ({:.2}×) |", d as f64 / b as f64)?,
                        None => write!(f, " {b} |")?,
                    },
                    None => write!(f, " — |")?,
                }
            }
            writeln!(f)?;
        }
        Ok(())
    }
}

/// One line per input and target: the `dense-arith` plan's residual
/// streams in bits per coded value — range coder, Rice code of the same
/// residuals, and their order-0 entropy ([`crate::backend::dense_arith::StreamStats`]).
#[must_use]
pub fn arith_stream_table(
    inputs: &[(String, Enclosure<Circle>)],
    targets: &[Precision],
    envelope: Envelope,
) -> String {
    per_input_and_target(
        "| input | slack | range coder | Rice, same residuals | order-0 entropy |\n|---|---|---|---|---|\n",
        inputs,
        targets,
        |enc, t| {
            let spec = CodecSpec::DenseArith {
                precision: t,
                max_downsample: 8,
            };
            let stats = plan(&spec, enc, envelope)
                .and_then(|p| encode(&p, enc))
                .ok()
                .and_then(|f| match f {
                    AnyFunction::Arith(a) => Some(a.stream_stats()),
                    _ => None,
                });
            match stats {
                Some(s) => {
                    let per = |b: f64| b / s.values as f64;
                    format!(
                        "{:.2} | {:.2} | {:.2}",
                        per(s.payload_bits as f64),
                        per(s.rice_bits as f64),
                        per(s.entropy_bits)
                    )
                }
                None => "— | — | —".to_string(),
            }
        },
    )
}

/// A Markdown table: `header` (the column names and the rule line), then
/// one line `| input | slack | … |` per input and target, its remaining
/// columns `cells(enc, target)` (joined with ` | `).
fn per_input_and_target(
    header: &str,
    inputs: &[(String, Enclosure<Circle>)],
    targets: &[Precision],
    cells: impl Fn(&Enclosure<Circle>, Precision) -> String,
) -> String {
    use std::fmt::Write as _;
    let mut out = String::from(header);
    for (name, enc) in inputs {
        for &t in targets {
            let (Precision::Absolute(v) | Precision::Relative(v)) = t;
            let _ = writeln!(out, "| {name} | {v} | {} |", cells(enc, t));
        }
    }
    out
}

/// Bytes of the lean form of a bit-packed dense encoding: the packed codes
/// (`⌈N·bits/8⌉` bytes per envelope) plus a base and a step as `f32`
/// (8 bytes); no domain, no tags, no lengths, no floor. The serialised
/// `dense-packed` column has 26–39 bytes besides its codes at N = 256, so
/// ratios against the lean form are what a format without that header
/// would see.
#[must_use]
pub fn lean_packed_bytes(cells: usize, bits: u8, envelope: Envelope) -> usize {
    let envelopes = if envelope == Envelope::TwoSided { 2 } else { 1 };
    (cells * usize::from(bits)).div_ceil(8) * envelopes + 8
}

/// One line per input and target: how far `dense-arith` is from the issue-3
/// goal (2× below bit-packed dense) and what an oracle linear predictor
/// would leave ([`oracle`], order 16 for the upper envelope). Columns:
/// bytes of `dense-packed`, of its lean form ([`lean_packed_bytes`]) and of
/// `dense-arith` with its header (bytes besides the range-coded payload);
/// then bits per coded value — what the payload may hold for 2× below
/// `dense-packed` and below the lean form (`(baseline/2 − header)·8/values`),
/// what `dense-arith` spends, and the oracle's estimate.
#[must_use]
pub fn goal_table(
    inputs: &[(String, Enclosure<Circle>)],
    targets: &[Precision],
    envelope: Envelope,
) -> String {
    per_input_and_target(
        "| input | slack | dense-packed | lean packed | dense-arith (header) | bits for 2× packed | bits for 2× lean | dense-arith bits | oracle bits |\n|---|---|---|---|---|---|---|---|---|\n",
        inputs,
        targets,
        |enc, t| {
            goal_line(enc, t, envelope).map_or_else(
                || "— | — | — | — | — | — | —".to_string(),
                |g| g.to_string(),
            )
        },
    )
}

/// The measured quantities of one [`goal_table`] line.
struct GoalLine {
    packed: usize,
    lean: usize,
    arith: usize,
    header: usize,
    values: usize,
    arith_bits: f64,
    oracle_bits: Option<f64>,
}

impl fmt::Display for GoalLine {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let room =
            |base: usize| (base as f64 / 2.0 - self.header as f64) * 8.0 / self.values as f64;
        write!(
            f,
            "{} | {} | {} ({}) | {:.2} | {:.2} | {:.2} | {}",
            self.packed,
            self.lean,
            self.arith,
            self.header,
            room(self.packed),
            room(self.lean),
            self.arith_bits,
            self.oracle_bits
                .map_or_else(|| "—".to_string(), |b| format!("{b:.2}"))
        )
    }
}

fn goal_line(enc: &Enclosure<Circle>, t: Precision, envelope: Envelope) -> Option<GoalLine> {
    let base = packed_dense_baseline(enc, t, envelope)?;
    let crate::codec::choice::PlanChoice::Dense { bits, .. } = base.choice else {
        return None;
    };
    let spec = CodecSpec::DenseArith {
        precision: t,
        max_downsample: 8,
    };
    let p = plan(&spec, enc, envelope).ok()?;
    let AnyFunction::Arith(a) = encode(&p, enc).ok()? else {
        return None;
    };
    let stats = a.stream_stats();
    // The oracle's step is the slack: one band width (absolute targets only).
    let Precision::Absolute(step) = t else {
        return None;
    };
    let up = oracle::upper_oracle_bits(enc.hi(), 16, step);
    let oracle_bits = match envelope {
        Envelope::UpperOnly => up,
        Envelope::TwoSided => up
            .zip(oracle::lower_oracle_bits(enc.hi(), enc.lo(), step))
            .map(|(u, l)| (u + l) / 2.0),
    };
    Some(GoalLine {
        packed: base.predicted_bytes,
        lean: lean_packed_bytes(enc.len(), bits, envelope),
        arith: p.predicted_bytes,
        header: p.predicted_bytes - a.payload_len(),
        values: stats.values,
        arith_bits: stats.payload_bits as f64 / stats.values as f64,
        oracle_bits,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::canopy;

    #[test]
    fn lean_form_counts_codes_and_eight_bytes() {
        assert_eq!(lean_packed_bytes(256, 8, Envelope::UpperOnly), 264);
        assert_eq!(lean_packed_bytes(256, 8, Envelope::TwoSided), 520);
        assert_eq!(lean_packed_bytes(3, 3, Envelope::UpperOnly), 2 + 8);
    }

    #[test]
    fn goal_line_is_consistent_with_the_plans() {
        let enc = canopy(300, 256, 11).expect("canopy");
        for env in [Envelope::UpperOnly, Envelope::TwoSided] {
            let g = goal_line(&enc, Precision::Absolute(0.004), env).expect("line");
            let base =
                packed_dense_baseline(&enc, Precision::Absolute(0.004), env).expect("baseline");
            assert_eq!(g.packed, base.predicted_bytes);
            // The lean form drops the serialised header, never codes.
            assert!(
                g.lean < g.packed && g.packed - g.lean < 40,
                "{} {}",
                g.lean,
                g.packed
            );
            assert!(g.header > 0 && g.header < g.arith);
            assert_eq!(
                g.values,
                256 * if env == Envelope::TwoSided { 2 } else { 1 }
            );
            // Payload bits are whole bytes of what is not header.
            assert_eq!(
                g.arith_bits * g.values as f64,
                ((g.arith - g.header) * 8) as f64
            );
            let o = g.oracle_bits.expect("oracle");
            assert!(o > 0.5 && o < 8.0, "oracle {o}");
        }
        // Relative targets are not covered by the oracle's step.
        let rel = goal_table(
            &[("c".to_string(), enc)],
            &[Precision::Relative(0.05)],
            Envelope::UpperOnly,
        );
        assert!(rel.contains("| c | 0.05 | — |"), "{rel}");
    }
}
