//! Size-versus-slack measurement (issue 3, performance: "bytes per function
//! against one-sided slack"), callable from the CLI and printed by
//! `cargo bench --bench storage_size`.

use crate::codec::{CodecSpec, Envelope, Precision, Target, plan};
use crate::{Circle, Enclosure};
use std::fmt;

/// One cell of the table: a codec at a slack target on one input.
#[derive(Clone, Debug, PartialEq)]
pub struct SizeRow {
    /// Input name (e.g. `canopy-300`).
    pub input: String,
    /// Codec name.
    pub codec: String,
    /// The one-sided slack target.
    pub target: f64,
    /// Serialised bytes of the smallest encoding meeting the target, or
    /// `None` if the codec cannot meet it.
    pub bytes: Option<usize>,
    /// The slack actually reached.
    pub slack: Option<f64>,
    /// The plan, printed.
    pub plan: Option<String>,
}

/// A named codec and how it is asked for a given slack target.
pub type TableCodec = (&'static str, fn(f64) -> CodecSpec);

/// The codecs of the table and how each is asked for a slack target.
#[must_use]
pub fn table_codecs() -> Vec<TableCodec> {
    fn slack(s: f64) -> Target {
        Target::Slack(Precision::Absolute(s))
    }
    vec![
        ("dense-packed", |s| CodecSpec::DenseFor {
            precision: Precision::Absolute(s),
            max_downsample: 1,
        }),
        ("dense-merged", |s| CodecSpec::DenseFor {
            precision: Precision::Absolute(s),
            max_downsample: 8,
        }),
        ("dense-rice", |s| CodecSpec::DenseRice {
            precision: Precision::Absolute(s),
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

/// Bytes of the smallest encoding of each input, for each codec of
/// [`table_codecs`] and each slack target.
#[must_use]
pub fn size_table(
    inputs: &[(String, Enclosure<Circle>)],
    slacks: &[f64],
    envelope: Envelope,
) -> Vec<SizeRow> {
    let mut rows = Vec::new();
    for (name, enc) in inputs {
        for &s in slacks {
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
        let codecs: Vec<&str> = table_codecs().iter().map(|c| c.0).collect();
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
        let mut keys: Vec<(String, u64)> = Vec::new();
        for r in self.0 {
            let k = (r.input.clone(), r.target.to_bits());
            if !keys.contains(&k) {
                keys.push(k);
            }
        }
        for (input, t) in keys {
            let row: Vec<&SizeRow> = self
                .0
                .iter()
                .filter(|r| r.input == input && r.target.to_bits() == t)
                .collect();
            let base = row
                .iter()
                .find(|r| r.codec == "dense-packed")
                .and_then(|r| r.bytes);
            write!(f, "| {input} | {} |", f64::from_bits(t))?;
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
