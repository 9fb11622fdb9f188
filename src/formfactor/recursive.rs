//! RFormFactor: the error-driven evaluation of Soler & Sillion §6
//! (DESIGN.md §2.9) over a [`StoredHierarchy`], generic over the storage
//! backend.
//!
//! # Algorithm
//!
//! `rff(C, ε)` returns `(F̂_C, e_C)` with `|F̂_C − F_C| ≤ e_C ≤ ε`, where `F_C`
//! is the form factor with only `C`'s occluders (clipped to the hull):
//!
//! 1. `box(C)` outside the hull: `F_C = F0` exactly, error 0.
//! 2. `box(C)` strictly between the supporting lines of S1 and S2 (every beam
//!    line meets it on its chord; [`between_supporting_lines`], which accepts
//!    every box inside the hull and more) and `BVE(C) ≤ ε`: the estimate of the chosen
//!    bound form ([`BoundForm::Tight`]: [`super::bound`], [`BoundForm::Paper`]:
//!    [`super::bound_paper`]). With the tight form, a cluster that has a
//!    cumulative blocked profile and whose §2.6 bound exceeds ε also gets
//!    the profile form ([`super::bound_profile`]), and the smaller is used.
//! 3. A leaf (BVE too large, or straddling a supporting line): exact, with the
//!    exact reference's sweep on the leaf's occluders clipped to the hull.
//! 4. Otherwise (inside, or straddling: BVE is not applicable there) if the
//!    correlation interval `ε12 ∈ [ε̲12, ε̂12]` is narrow enough,
//!    `(ε̂12 − ε̲12)/2 ≤ share·ε` ([`super::bound_correlation`]): recombine
//!    `F̂ = F̂1 + F̂2 − F0 + (ε̲12 + ε̂12)/2`. The budget left,
//!    `ε − (ε̂12 − ε̲12)/2`, is shared greedily (paper §6): the child with the smaller
//!    bound goes first with a share proportional to its bound, and the error
//!    it actually used is taken back, the rest going to the second child.
//! 5. Otherwise HFormFactor ([`super::hform`]), whose bound is proven and
//!    always fits (it refines down to exact leaves if it must).
//!
//! The errors add up: `e_C = e_1 + e_2 + (ε̂12 − ε̲12)/2 ≤ ε`. Every bound is proven
//! (derivations in the bound modules); what is not interval arithmetic is
//! floating-point rounding, which is covered by a documented allowance
//! ([`ROUNDING_PER_TERM`]) added to the reported bound. That allowance is
//! scaled by the pair (`U = R |Θ| / (2 L1)`), so the rounding it covers must
//! be too: the pair, the node boxes and the occluders are taken in the
//! pair's [`LocalFrame`] (relative to `s1.a`, as the exact reference does),
//! and F0 is integrated rather than taken from crossed strings
//! ([`Beam::unoccluded`]). An independent review found both: at offsets of
//! 10⁷ a clipped end rounded at the offset's scale, and for a pair 10⁵
//! apart crossed strings lost 1.6·10⁻³ of F0 (`tests/eval_tight_adversarial.rs`).
//!
//! # Pairs the beam does not support directly
//!
//! Pairs that [`Beam::new`] rejects because one segment is cut by the
//! supporting line of the other are split exactly ([`split_pair`]); the
//! sub-pairs are combined with the weights `w = L1'/L1` (`2 L1 F = Σ 2 L1' F'`),
//! so the combined bound is `Σ w·e'`. Splitting S1 gives weights summing to
//! 1, splitting S2 gives weight 1 to every piece: each sub-pair therefore
//! gets the budget `ε / Σ w`, which keeps `Σ w·e' ≤ ε` in both cases.

use std::time::{Duration, Instant};

use mrvis_storage::{ArcWindow, Circle, DirectionalFunction};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use super::beam::{Beam, BoxPlacement, LocalFrame, split_pair};
use super::bound::{ClusterBound, PieceGeometry, PieceValues, tight_form};
use super::bound_correlation::correlation_piece;
use super::bound_paper::{
    PaperInputs, excess_on_piece, half_width, paper_form, r1_fallback, r1_level,
};
use super::bound_profile::profile_form;
use super::exact::visible_measure;
use super::hform;
use super::query::{Pieces, between_supporting_lines};
use crate::stored::{StoredHierarchy, StoredNode};
use crate::{MrvisError, Segment};

/// Floating-point allowance per term, in ulps. The reported bound adds
/// `ROUNDING_PER_TERM · (U · w + F0 · n)`: `w` counts the weights of every
/// exact integration (each piece integral `Σ w_k (p_k − c)·∫n` rounds by at
/// most a few ulps of `R |π|` per weight, with points centred on the beam's
/// centre `c` and `R` the hull's radius, so `U = R |Θ| / (2 L1)` bounds one
/// weight's share over `Θ`), and `n` counts the per-piece terms of every sum
/// of estimates and bounds (each at most `F0` in size). This is an
/// allowance, not interval arithmetic; it exceeds the observed rounding by
/// orders of magnitude.
pub const ROUNDING_PER_TERM: f64 = 16.0 * f64::EPSILON;

/// Share of ε kept back from the recursion for the rounding allowance
/// ([`ROUNDING_PER_TERM`]), which is only known at the end. If the allowance
/// ever exceeds it — in practice for ε below about 10⁻¹¹ on unit-sized
/// scenes, where the allowance (a few 10⁻¹³ to 10⁻¹¹, growing with the number
/// of pieces and weights integrated) is more than 1 % of ε — the reported
/// bound stays honest and exceeds ε.
pub const BUDGET_RESERVE: f64 = 0.01;

/// Which bound decides whether a cluster may be replaced by its `τ̄`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum BoundForm {
    /// Ours (DESIGN.md §2.6): discrepancy `D`, `√m·R2`, per-cell `τ̄`, any coverage.
    #[default]
    Tight,
    /// The paper's (§8.1, DESIGN.md §2.5): `R1 + R2` at `θ*`, with our constants.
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

/// Parameters of [`evaluate`].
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
    /// Profile forms computed ([`super::bound_profile`]; tight form only).
    #[serde(default)]
    pub profile_bounds: u64,
    /// With the paper form: accepted clusters that do not cover the beam
    /// (`W ⊄ P` somewhere on Θ), where the generalised paper form of
    /// [`super::bound_paper`] was used (it stays valid; see its docs).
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

/// The result of [`evaluate`].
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

/// What the evaluator knows about one node in one query.
pub(crate) struct NodeData {
    pub id: u32,
    pub placement: BoxPlacement,
    pub leaf: bool,
    /// Per-piece geometry (all pieces of Θ).
    pub geom: Vec<PieceGeometry>,
    /// Per-piece stored values, `None` where the box misses the beam.
    pub vals: Vec<Option<PieceValues>>,
    /// The estimate and bound of the chosen form (meaningful when inside).
    pub bound: ClusterBound,
    /// Whether the box covers the beam (`W ⊆ P` on Θ).
    pub covers: bool,
}

/// The evaluation context of one supported pair.
pub(crate) struct Ctx<'a, F> {
    pub stored: &'a StoredHierarchy<F>,
    /// The frame the beam and every translated node live in
    /// ([`LocalFrame`]: coordinates relative to the query's `s1.a`).
    pub frame: LocalFrame,
    /// The (sub-)pair, in `frame`.
    pub beam: Beam,
    pub pieces: Pieces,
    pub params: EvalParams,
    pub stats: EvalStats,
    pub f0: f64,
    pub scale: f64,
    /// The rounding allowance accumulated so far (in form-factor units).
    pub rounding: f64,
    /// `U = R |Θ| / (2 L1)` of [`ROUNDING_PER_TERM`].
    pub round_unit: f64,
}

/// The centre of the end points of S1 and S2.
fn beam_centre(beam: &Beam) -> crate::DVec2 {
    let (s1, s2) = (beam.s1(), beam.s2());
    (s1.a + s1.b + s2.a + s2.b) * 0.25
}

/// The error-bounded form factor from `s1` to `s2` through the stored
/// hierarchy (module docs). Contract: `|form_factor − F| ≤ bound`, and
/// `bound ≤ ε` unless ε is below the rounding allowance.
///
/// # Errors
/// - [`MrvisError::BadParameter`] if `eps` is not finite and positive or
///   `recombine_share` is not in `(0, 1)`;
/// - [`MrvisError::BadGeometry`] / [`MrvisError::Unsupported`] for pairs the
///   beam rejects even after splitting (degenerate, crossing, overlapping);
/// - [`MrvisError::Storage`] if a lazily loaded frame is damaged.
pub fn evaluate<F>(
    stored: &StoredHierarchy<F>,
    s1: Segment,
    s2: Segment,
    params: &EvalParams,
) -> Result<EvalResult, MrvisError>
where
    F: DirectionalFunction<Domain = Circle> + DeserializeOwned,
{
    let start = Instant::now();
    if !(params.eps.is_finite() && params.eps > 0.0) {
        return Err(MrvisError::BadParameter {
            name: "eps",
            reason: format!("must be finite and positive, found {}", params.eps),
        });
    }
    if !(params.recombine_share > 0.0 && params.recombine_share < 1.0) {
        return Err(MrvisError::BadParameter {
            name: "recombine_share",
            reason: format!("must be in (0, 1), found {}", params.recombine_share),
        });
    }
    let l1 = s1.length();
    // Exact parts in the pair's frame, as the exact reference computes them.
    let (frame, s1, s2) = LocalFrame::pair(&s1, &s2)?;
    let mut out = EvalResult {
        form_factor: 0.0,
        bound: 0.0,
        unoccluded: 0.0,
        certified: true,
        stats: EvalStats::default(),
    };
    let pairs = split_pair(s1, s2)?;
    // Σ w over the sub-pairs (module docs): 1 when S1 is split, k when S2 is.
    let total_weight: f64 = pairs.iter().map(|(p1, _)| p1.length() / l1).sum();
    let budget = params.eps / total_weight.max(1.0);
    for (p1, p2) in pairs {
        let beam = Beam::new(p1, p2)?;
        let w = beam.length1() / l1;
        let f0 = beam.unoccluded();
        let Some(theta) = beam.theta_range() else {
            // Collinear: a null set of lines, F = F0 = 0.
            continue;
        };
        let mut ctx = Ctx::new(stored, frame, beam, theta, f0, *params);
        // Keep 1% of ε for the rounding allowance, added after the recursion.
        let (f, e) = ctx.rff(stored.root(), budget * (1.0 - BUDGET_RESERVE), None)?;
        let allowance = ctx.allowance();
        // Sub-pair results combine with weights L1'/L1 (beam.rs split_pair).
        out.form_factor += w * f;
        out.bound += w * (e + allowance);
        out.unoccluded += w * f0;
        let s = &mut out.stats;
        s.clusters_visited += ctx.stats.clusters_visited;
        s.recombinations += ctx.stats.recombinations;
        s.h_calls += ctx.stats.h_calls;
        s.h_exact += ctx.stats.h_exact;
        s.exact_leaves += ctx.stats.exact_leaves;
        s.accepted += ctx.stats.accepted;
        s.profile_bounds += ctx.stats.profile_bounds;
        s.paper_partial_coverage += ctx.stats.paper_partial_coverage;
    }
    out.stats.elapsed = start.elapsed();
    if !(out.form_factor.is_finite() && out.bound >= 0.0) {
        // Never report a non-finite estimate or a NaN bound as an answer.
        return Err(MrvisError::BadGeometry(format!(
            "the evaluation gave F̂ = {:e} with bound {:e}: the pair or scene is beyond \
             what f64 resolves",
            out.form_factor, out.bound
        )));
    }
    Ok(out)
}

impl<'a, F> Ctx<'a, F>
where
    F: DirectionalFunction<Domain = Circle> + DeserializeOwned,
{
    /// The context of one supported pair with direction set `theta` and
    /// unoccluded form factor `f0`.
    fn new(
        stored: &'a StoredHierarchy<F>,
        frame: LocalFrame,
        beam: Beam,
        theta: ArcWindow,
        f0: f64,
        params: EvalParams,
    ) -> Self {
        let mut ctx = Ctx {
            stored,
            frame,
            pieces: Pieces::new(theta, stored.domain(), beam_centre(&beam)),
            scale: 1.0 / (2.0 * beam.length1()),
            beam,
            params,
            stats: EvalStats::default(),
            f0,
            rounding: 0.0,
            round_unit: 0.0,
        };
        ctx.round_unit = ctx.rounding_unit();
        // F0 by integration (Beam::unoccluded): two window weights over Θ
        // and at most 8 pieces (the breaks of 4 points), each rounding at
        // `R' ≤ 2R` (points taken from s1.a): charged as 4 weights of `U`.
        ctx.charge(4.0, 8.0);
        ctx
    }

    /// `U = R |Θ| / (2 L1)` of [`ROUNDING_PER_TERM`] for this beam.
    fn rounding_unit(&self) -> f64 {
        let c = self.pieces.centre;
        let r = self
            .beam
            .hull()
            .iter()
            .map(|p| (*p - c).length())
            .fold(0.0, f64::max);
        r * (self.pieces.theta.end - self.pieces.theta.start) * self.scale
    }

    /// Adds the rounding allowance of an integration with `weights` weights
    /// and a sum of `terms` per-piece terms ([`ROUNDING_PER_TERM`]).
    pub(crate) fn charge(&mut self, weights: f64, terms: f64) {
        self.rounding += ROUNDING_PER_TERM * (self.round_unit * weights + self.f0 * (terms + 1.0));
    }

    /// Computes the per-query data of node `id` (geometry, stored values, bound).
    pub(crate) fn node_data(&mut self, id: u32) -> Result<NodeData, MrvisError> {
        self.stats.clusters_visited += 1;
        let stored = self.stored;
        let node = stored.node(id)?;
        // Outside the hull: blocks nothing. Between the supporting lines of S1
        // and S2: every beam line meets the box on its chord, the bounds apply
        // ("Inside" below). Otherwise straddling: descend, clip at the leaves.
        let bbox = self.frame.aabb(&node.bbox);
        let placement = match self.beam.classify(&bbox) {
            BoxPlacement::Outside => BoxPlacement::Outside,
            _ if between_supporting_lines(&self.beam, &bbox) => BoxPlacement::Inside,
            _ => BoxPlacement::Straddling,
        };
        let leaf = node.is_leaf();
        if placement == BoxPlacement::Outside {
            return Ok(NodeData {
                id,
                placement,
                leaf,
                geom: Vec::new(),
                vals: Vec::new(),
                bound: ClusterBound {
                    estimate: self.f0,
                    error: 0.0,
                    coverage: 0.0,
                },
                covers: false,
            });
        }
        let geom = self.pieces.cluster_geometry(&self.beam, &bbox)?;
        let fs = &node.functions;
        let vals: Vec<Option<PieceValues>> = geom
            .iter()
            .map(|g| {
                (g.beam_in_box > 0.0).then(|| {
                    PieceValues::at(&fs.transmittance, &fs.r2, &fs.discrepancy, g.middle())
                })
            })
            .collect();
        self.charge(2.0, geom.len() as f64);
        let total_in: f64 = geom.iter().map(|g| g.beam_in_box).sum();
        let window_total = 2.0 * self.beam.length1() * self.f0;
        // W ⊆ P on Θ iff ∫|W∩P| = ∫|W| (up to rounding).
        let covers = total_in >= window_total * (1.0 - 1e-9);
        let bound = match self.params.bound {
            BoundForm::Tight => {
                let pairs: Vec<(PieceGeometry, PieceValues)> = geom
                    .iter()
                    .zip(&vals)
                    .filter_map(|(g, v)| v.map(|v| (*g, v)))
                    .collect();
                tight_form(self.f0, self.beam.length1(), &pairs)
            }
            BoundForm::Paper => self.paper_bound(node, &geom, total_in),
        };
        Ok(NodeData {
            id,
            placement,
            leaf,
            geom,
            vals,
            bound,
            covers,
        })
    }

    /// Replaces `data`'s bound by the profile form ([`super::bound_profile`])
    /// when the node is profiled, the tight form is in use, the box lies
    /// between the supporting lines and the profile form is smaller. Only
    /// called where the bound matters (its cost is per fine cell of Θ).
    pub(crate) fn try_profile(&mut self, data: &mut NodeData) -> Result<(), MrvisError> {
        let stored = self.stored;
        let Some(slot) = stored.profile_slot(data.id) else {
            return Ok(());
        };
        if self.params.bound != BoundForm::Tight || data.placement != BoxPlacement::Inside {
            return Ok(());
        }
        self.stats.profile_bounds += 1;
        let bbox = stored.node(data.id)?.bbox;
        let p = self.profile_bound(slot, &bbox, data.bound.coverage)?;
        if p.error < data.bound.error {
            data.bound.estimate = p.estimate;
            data.bound.error = p.error;
        }
        Ok(())
    }

    /// The profile form of a profiled node ([`super::bound_profile`]).
    fn profile_bound(
        &mut self,
        slot: usize,
        bbox: &crate::Aabb,
        coverage: f64,
    ) -> Result<ClusterBound, MrvisError> {
        let stored = self.stored;
        let fine = *stored
            .profile_domain()
            .ok_or_else(|| MrvisError::Unsupported("profile slot without profiles".into()))?;
        let (b, pieces) = profile_form(
            &self.beam,
            &self.frame,
            self.pieces.theta,
            bbox,
            &fine,
            self.f0,
            coverage,
            |j| stored.profile_row(slot, j),
        )?;
        // Sums of 2 terms per piece (the ranges are widened in profile_form).
        self.charge(0.0, 2.0 * pieces as f64);
        Ok(b)
    }

    /// The paper form for one node (DESIGN.md §2.5; [`super::bound_paper`]).
    fn paper_bound(
        &self,
        node: &StoredNode<F>,
        geom: &[PieceGeometry],
        total_in: f64,
    ) -> ClusterBound {
        let theta = self.pieces.theta;
        let star = 0.5 * (theta.start + theta.end);
        let delta = 0.5 * (theta.end - theta.start);
        let fs = &node.functions;
        let e = node.bbox.extent();
        let r_star = half_width(e.x, e.y, star);
        let tau_lo = fs.transmittance.lower(star).clamp(0.0, 1.0);
        let tau_hi = fs.transmittance.upper(star).clamp(tau_lo, 1.0);
        let r2 = fs.r2.upper(star).max(0.0);
        let r1 = match r1_level(&self.stored.meta().r1_deltas, delta) {
            Some(j) => fs.r1[j].upper(star).max(0.0),
            None => r1_fallback(
                fs.transmittance
                    .min_over(ArcWindow::new(theta.start, theta.end)),
                e.x.hypot(e.y),
                tau_lo,
                2.0 * r_star,
            ),
        };
        let r1 = if r1.is_nan() { f64::INFINITY } else { r1 };
        let excess: f64 = geom
            .iter()
            .map(|g| excess_on_piece(e.x, e.y, g.theta0, g.theta1, g.beam_in_box, r_star))
            .sum();
        paper_form(
            self.f0,
            self.beam.length1(),
            &PaperInputs {
                theta_width: theta.end - theta.start,
                beam_in_box: total_in,
                excess,
                tau_lo,
                tau_hi,
                r2: if r2.is_nan() { f64::INFINITY } else { r2 },
                r1,
            },
        )
    }

    /// The exact `F_C` of a leaf: the exact sweep on its occluders clipped
    /// to the hull (DESIGN.md §2.2 reference evaluator).
    pub(crate) fn exact_occluders(&mut self, occluders: &[Segment]) -> f64 {
        let clipped: Vec<Segment> = occluders
            .iter()
            .filter_map(|o| self.beam.clip_in(&self.frame, o))
            .collect();
        let (measure, events) = visible_measure(&self.beam, &clipped);
        // One weight pair per event and gap; the reference sweep takes its
        // points from s1.a, at most 2R from any point of the hull: ×2.
        self.charge(
            4.0 * (events as f64 + 2.0 * clipped.len() as f64 + 4.0),
            0.0,
        );
        measure * self.scale
    }

    /// RFormFactor (module docs): `(F̂_C, e_C)` with `e_C ≤ eps`.
    pub(crate) fn rff(
        &mut self,
        id: u32,
        eps: f64,
        data: Option<NodeData>,
    ) -> Result<(f64, f64), MrvisError> {
        let mut data = match data {
            Some(d) => d,
            None => self.node_data(id)?,
        };
        if data.bound.error > eps {
            self.try_profile(&mut data)?;
        }
        match data.placement {
            BoxPlacement::Outside => return Ok((self.f0, 0.0)),
            BoxPlacement::Inside if data.bound.error <= eps => {
                self.stats.accepted += 1;
                if self.params.bound == BoundForm::Paper && !data.covers {
                    self.stats.paper_partial_coverage += 1;
                }
                return Ok((data.bound.estimate, data.bound.error));
            }
            _ => {}
        }
        let stored = self.stored;
        let node = stored.node(id)?;
        let Some([a, b]) = node.children else {
            self.stats.exact_leaves += 1;
            let f = self.exact_occluders(&node.occluders);
            return Ok((f, 0.0));
        };
        let da = self.node_data(a)?;
        let db = self.node_data(b)?;
        let (c_lo, c_hi) = self.correlation(&da, &db)?;
        let c_err = 0.5 * (c_hi - c_lo);
        if c_err <= self.params.recombine_share * eps {
            self.stats.recombinations += 1;
            let rest = eps - c_err;
            let weight = |d: &NodeData| match d.placement {
                BoxPlacement::Outside => 0.0,
                BoxPlacement::Inside => d.bound.error.min(d.bound.coverage),
                BoxPlacement::Straddling => d.bound.coverage,
            };
            let (first, second) = if weight(&da) <= weight(&db) {
                (da, db)
            } else {
                (db, da)
            };
            let w1 = weight(&first);
            // Paper §6 greedy: the smaller first, with up to half of the rest
            // (enough to accept it outright when its bound fits), then take
            // back what it used and give the remainder to the second.
            let share = if w1 > 0.0 {
                w1.min(0.5 * rest)
            } else {
                0.5 * rest
            };
            let (id1, id2) = (first.id, second.id);
            let (f1, e1) = self.rff(id1, share.max(f64::MIN_POSITIVE), Some(first))?;
            let (f2, e2) = self.rff(id2, (rest - e1).max(f64::MIN_POSITIVE), Some(second))?;
            // DESIGN.md §2.8: F = F1 + F2 − F0 + ε12, ε12 ∈ [ε̲12, ε̂12].
            return Ok((f1 + f2 - self.f0 + 0.5 * (c_lo + c_hi), e1 + e2 + c_err));
        }
        self.stats.h_calls += 1;
        hform::h_form_factor(self, id, eps, [da, db])
    }

    /// `[ε̲12, ε̂12]` of two siblings (DESIGN.md §2.8; [`super::bound_correlation`]),
    /// divided by `2 L1`.
    pub(crate) fn correlation(
        &mut self,
        a: &NodeData,
        b: &NodeData,
    ) -> Result<(f64, f64), MrvisError> {
        if a.placement == BoxPlacement::Outside || b.placement == BoxPlacement::Outside {
            return Ok((0.0, 0.0));
        }
        let any = a
            .vals
            .iter()
            .zip(&b.vals)
            .any(|(x, y)| x.is_some() && y.is_some());
        if !any {
            return Ok((0.0, 0.0));
        }
        let stored = self.stored;
        let (na, nb) = (stored.node(a.id)?, stored.node(b.id)?);
        let (ba, bb) = (self.frame.aabb(&na.bbox), self.frame.aabb(&nb.bbox));
        let both = self.pieces.overlap(&self.beam, &ba, &bb)?;
        self.charge(2.0, both.len() as f64);
        let (mut lo, mut hi) = (0.0, 0.0);
        for (i, &o) in both.iter().enumerate() {
            if let (Some(va), Some(vb)) = (&a.vals[i], &b.vals[i]) {
                let c = correlation_piece(
                    o,
                    (&a.geom[i], va, a.placement == BoxPlacement::Inside),
                    (&b.geom[i], vb, b.placement == BoxPlacement::Inside),
                );
                lo += c.lower;
                hi += c.upper;
            }
        }
        Ok((lo * self.scale, hi * self.scale))
    }
}

/// The context of one unsplit pair for the validation entry points, `None`
/// for a collinear pair (no lines).
fn single_pair_ctx<F>(
    stored: &StoredHierarchy<F>,
    s1: Segment,
    s2: Segment,
    form: BoundForm,
) -> Result<Option<Ctx<'_, F>>, MrvisError>
where
    F: DirectionalFunction<Domain = Circle> + DeserializeOwned,
{
    let (frame, s1, s2) = LocalFrame::pair(&s1, &s2)?;
    let beam = Beam::new(s1, s2)?;
    let Some(theta) = beam.theta_range() else {
        return Ok(None);
    };
    let f0 = beam.unoccluded();
    Ok(Some(Ctx::new(
        stored,
        frame,
        beam,
        theta,
        f0,
        EvalParams::new(1.0, form),
    )))
}

impl<F> Ctx<'_, F> {
    /// The rounding allowance accumulated so far plus the final terms'
    /// (as `evaluate` adds it).
    fn allowance(&self) -> f64 {
        self.rounding + ROUNDING_PER_TERM * self.round_unit * 16.0
    }
}

/// The bound test of one cluster for one pair, as the evaluator computes it:
/// `Some(estimate, bound, coverage)` of the chosen form when the cluster's box
/// lies between the supporting lines of S1 and S2 (where the BVE applies), `None` otherwise. For
/// validation and tightness reports; the pair must be supported by
/// [`Beam::new`] (no splitting here).
///
/// # Errors
/// As [`evaluate`], and [`MrvisError::BadParameter`] for a bad node id.
pub fn cluster_bound<F>(
    stored: &StoredHierarchy<F>,
    s1: Segment,
    s2: Segment,
    node: u32,
    form: BoundForm,
) -> Result<Option<ClusterBound>, MrvisError>
where
    F: DirectionalFunction<Domain = Circle> + DeserializeOwned,
{
    let Some(mut ctx) = single_pair_ctx(stored, s1, s2, form)? else {
        return Ok(None);
    };
    let mut d = ctx.node_data(node)?;
    ctx.try_profile(&mut d)?;
    let allowance = ctx.allowance();
    Ok(
        (d.placement == BoxPlacement::Inside).then_some(ClusterBound {
            error: d.bound.error + allowance,
            ..d.bound
        }),
    )
}

/// The profile form alone ([`super::bound_profile`]) of a profiled node for
/// one pair, as the evaluator computes it (with its rounding allowance):
/// `None` if the node has no profile or its box is not between the
/// supporting lines. For validation and tightness reports; the pair must be
/// supported by [`Beam::new`].
///
/// # Errors
/// As [`cluster_bound`].
pub fn profile_bound<F>(
    stored: &StoredHierarchy<F>,
    s1: Segment,
    s2: Segment,
    node: u32,
) -> Result<Option<ClusterBound>, MrvisError>
where
    F: DirectionalFunction<Domain = Circle> + DeserializeOwned,
{
    let Some(mut ctx) = single_pair_ctx(stored, s1, s2, BoundForm::Tight)? else {
        return Ok(None);
    };
    let Some(slot) = stored.profile_slot(node) else {
        return Ok(None);
    };
    let bbox = stored.node(node)?.bbox;
    let local = ctx.frame.aabb(&bbox);
    if !between_supporting_lines(&ctx.beam, &local) {
        return Ok(None);
    }
    let coverage: f64 = ctx
        .pieces
        .cluster_geometry(&ctx.beam, &local)?
        .iter()
        .map(|g| g.beam_in_box)
        .sum::<f64>()
        * ctx.scale;
    let b = ctx.profile_bound(slot, &bbox, coverage)?;
    let allowance = ctx.allowance();
    Ok(Some(ClusterBound {
        error: b.error + allowance,
        ..b
    }))
}

/// The correlation interval `[ε̲12, ε̂12]` of the children of internal node
/// `node` for one pair (DESIGN.md §2.8), as the evaluator computes it; `None`
/// for a leaf. For validation and reports.
///
/// # Errors
/// As [`cluster_bound`].
pub fn recombination_bound<F>(
    stored: &StoredHierarchy<F>,
    s1: Segment,
    s2: Segment,
    node: u32,
) -> Result<Option<(f64, f64)>, MrvisError>
where
    F: DirectionalFunction<Domain = Circle> + DeserializeOwned,
{
    let Some(mut ctx) = single_pair_ctx(stored, s1, s2, BoundForm::Tight)? else {
        return Ok(None);
    };
    let Some([a, b]) = stored.node(node)?.children else {
        return Ok(None);
    };
    let (da, db) = (ctx.node_data(a)?, ctx.node_data(b)?);
    Ok(Some(ctx.correlation(&da, &db)?))
}
