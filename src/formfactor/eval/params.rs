//! The public parameters, counters and result of an evaluation.

use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::MrvisError;

/// Which bound decides whether a cluster may be replaced by its `τ̄`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum BoundForm {
    /// Ours (docs/design.md §2.6): discrepancy `D`, `√m·R2`, per-cell `τ̄`, any coverage.
    #[default]
    Tight,
    /// The paper's (§8.1, docs/design.md §2.5): `R1 + R2` at `θ*`, with our constants.
    Paper,
}

impl std::str::FromStr for BoundForm {
    type Err = MrvisError;
    fn from_str(s: &str) -> Result<Self, MrvisError> {
        match s {
            "tight" => Ok(Self::Tight),
            "paper" => Ok(Self::Paper),
            _ => Err(MrvisError::BadParameter {
                name: "bound",
                reason: format!("expected `tight` or `paper`, found `{s}`"),
            }),
        }
    }
}

impl std::fmt::Display for BoundForm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Tight => "tight",
            Self::Paper => "paper",
        })
    }
}

/// Parameters of [`evaluate`](super::evaluate::evaluate).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalParams {
    /// The requested absolute error bound ε > 0 on the form factor.
    pub eps: f64,
    /// The bound form of the BVE test.
    pub bound: BoundForm,
    /// Recombine only when the half-width of the correlation interval,
    /// `(ε̂12 − ε̲12)/2`, is at most `recombine_share · ε` (in `(0, 1)`;
    /// default 0.9: the alternative, HFormFactor, usually ends in an exact
    /// sweep, which recombined children can still fall back to separately,
    /// and cheaper).
    pub recombine_share: f64,
}

impl EvalParams {
    /// Parameters with the given ε and bound form, other fields at their defaults.
    #[must_use]
    pub fn new(eps: f64, bound: BoundForm) -> Self {
        Self {
            eps,
            bound,
            recombine_share: 0.9,
        }
    }
}

/// Counters of one evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EvalStats {
    /// Clusters whose bounds were computed (BVE tests, recombination children, H cuts).
    pub clusters_visited: u64,
    /// Recombinations performed (paper §5).
    pub recombinations: u64,
    /// HFormFactor calls.
    pub h_calls: u64,
    /// HFormFactor calls that ended in an exact sweep of the cluster's occluders.
    pub h_exact: u64,
    /// Leaves evaluated exactly.
    pub exact_leaves: u64,
    /// Clusters accepted by the BVE test.
    pub accepted: u64,
    /// Profile forms computed ([`crate::formfactor::bounds::profile`]; tight form only).
    #[serde(default)]
    pub profile_bounds: u64,
    /// Arcs of Θ swept exactly on profiled clusters whose profile bound
    /// alone did not fit ([`crate::formfactor::eval`], "exact pieces").
    #[serde(default)]
    pub profile_exact_arcs: u64,
    /// With the paper form: accepted clusters that do not cover the beam
    /// (`W ⊄ P` somewhere on Θ), where the generalised paper form of
    /// [`crate::formfactor::bounds::paper`] was used (it stays valid; see its docs).
    pub paper_partial_coverage: u64,
    /// Wall-clock time of the evaluation.
    #[serde(with = "duration_micros")]
    pub elapsed: Duration,
}

mod duration_micros {
    use serde::{Deserialize, Deserializer, Serializer};
    use std::time::Duration;
    pub fn serialize<S: Serializer>(d: &Duration, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u64(d.as_micros() as u64)
    }
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Duration, D::Error> {
        Ok(Duration::from_micros(u64::deserialize(d)?))
    }
}

/// The result of [`evaluate`](super::evaluate::evaluate).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalResult {
    /// The estimate `F̂` of the two-sided form factor.
    pub form_factor: f64,
    /// A bound of `|F̂ − F|` (proven, plus the rounding allowance).
    pub bound: f64,
    /// `F0`, the unoccluded form factor.
    pub unoccluded: f64,
    /// Whether `bound` is a proof (always true in this evaluator: every mode
    /// it uses is certified; false would mark an estimate).
    pub certified: bool,
    /// Counters.
    pub stats: EvalStats,
}
