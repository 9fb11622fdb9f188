//! The query context: what one query of one supported (sub-)pair carries
//! through the recursion (the stored hierarchy, the pair in its local frame,
//! the pieces of Θ, the parameters, the counters and the rounding allowance
//! accumulated so far), what it knows about one node, and an estimate with
//! its error bound. The operations on it live in the sibling files.

use mrvis_storage::{ArcWindow, Circle, DirectionalFunction};
use serde::de::DeserializeOwned;

use super::params::{EvalParams, EvalStats};
use crate::formfactor::bounds::pieces::Pieces;
use crate::formfactor::bounds::profile::ProfilePiece;
use crate::formfactor::bounds::tight::{ClusterBound, PieceGeometry, PieceValues};
use crate::formfactor::exact::beam::{Beam, BoxPlacement};
use crate::formfactor::exact::frame::LocalFrame;
use crate::stored::StoredHierarchy;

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

/// An estimate `F̂` of a form factor and a bound `e ≥ |F̂ − F|` of its error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Estimate {
    /// The estimate `F̂`.
    pub value: f64,
    /// The bound `e` of `|F̂ − F|`.
    pub error: f64,
}

impl Estimate {
    /// An exact value (error 0).
    #[must_use]
    pub(crate) fn exact(value: f64) -> Self {
        Self { value, error: 0.0 }
    }
}

/// What the evaluator knows about one node in one query.
pub(crate) struct NodeData {
    /// The node's id.
    pub id: u32,
    /// Where its box lies relative to the hull (outside, between the
    /// supporting lines, or straddling).
    pub placement: BoxPlacement,
    /// Whether it is a leaf.
    pub leaf: bool,
    /// Per-piece geometry (all pieces of Θ).
    pub geom: Vec<PieceGeometry>,
    /// Per-piece stored values, `None` where the box misses the beam.
    pub vals: Vec<Option<PieceValues>>,
    /// The estimate and bound of the chosen form (meaningful when inside).
    pub bound: ClusterBound,
    /// Whether the box covers the beam (`W ⊆ P` on Θ).
    pub covers: bool,
    /// The profile form's pieces, once computed (kept for the exact
    /// pieces, docs/design.md §8.4).
    pub profile: Option<Vec<ProfilePiece>>,
}

/// The query context of one supported (sub-)pair (module docs).
pub(crate) struct QueryContext<'a, F> {
    /// The hierarchy the query runs through.
    pub stored: &'a StoredHierarchy<F>,
    /// The frame the beam and every translated node live in
    /// ([`LocalFrame`]: coordinates relative to the query's `s1.a`).
    pub frame: LocalFrame,
    /// The (sub-)pair, in `frame`.
    pub beam: Beam,
    /// The pieces of Θ at the hierarchy's cell edges.
    pub pieces: Pieces,
    /// The evaluation's parameters.
    pub params: EvalParams,
    /// The counters of this (sub-)pair.
    pub stats: EvalStats,
    /// `F0`, the unoccluded form factor of the (sub-)pair.
    pub unoccluded: f64,
    /// `1/(2 L1)`: a line measure as a form factor.
    pub form_factor_per_measure: f64,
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

impl<'a, F> QueryContext<'a, F>
where
    F: DirectionalFunction<Domain = Circle> + DeserializeOwned,
{
    /// The context of one supported pair with direction set `theta` and
    /// unoccluded form factor `f0`.
    pub(super) fn new(
        stored: &'a StoredHierarchy<F>,
        frame: LocalFrame,
        beam: Beam,
        theta: ArcWindow,
        f0: f64,
        params: EvalParams,
    ) -> Self {
        let mut ctx = QueryContext {
            stored,
            frame,
            pieces: Pieces::new(theta, stored.domain(), beam_centre(&beam)),
            form_factor_per_measure: 1.0 / (2.0 * beam.length1()),
            beam,
            params,
            stats: EvalStats::default(),
            unoccluded: f0,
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
        r * (self.pieces.theta.end - self.pieces.theta.start) * self.form_factor_per_measure
    }

    /// Adds the rounding allowance of an integration with `weights` weights
    /// and a sum of `terms` per-piece terms ([`ROUNDING_PER_TERM`]).
    pub(crate) fn charge(&mut self, weights: f64, terms: f64) {
        self.rounding +=
            ROUNDING_PER_TERM * (self.round_unit * weights + self.unoccluded * (terms + 1.0));
    }

    /// The rounding allowance accumulated so far plus the final terms'
    /// (as `evaluate` adds it).
    pub(super) fn allowance(&self) -> f64 {
        self.rounding + ROUNDING_PER_TERM * self.round_unit * 16.0
    }
}

#[cfg(test)]
mod tests {
    use mrvis_storage::Enclosure;

    use super::*;
    use crate::formfactor::eval::evaluate::{BUDGET_RESERVE, evaluate};
    use crate::formfactor::eval::params::BoundForm;
    use crate::stored::{StoreParams, exact_prepared, prepare};
    use crate::{DVec2, Scene, Segment};

    fn seg(x0: f64, y0: f64, x1: f64, y1: f64) -> Segment {
        Segment::new(DVec2::new(x0, y0), DVec2::new(x1, y1))
    }

    /// Facing unit plates at distance 1.
    fn plates() -> (Segment, Segment) {
        (seg(0.0, 0.0, 1.0, 0.0), seg(0.0, 1.0, 1.0, 1.0))
    }

    /// A stored hierarchy of `occluders` with exact enclosures, two
    /// occluders per leaf on 64 cells.
    fn stored(occluders: Vec<Segment>) -> StoredHierarchy<Enclosure<Circle>> {
        let mut p = StoreParams::new("exact".parse().unwrap());
        p.cells = 64;
        p.leaf_size = 2;
        let prepared = prepare(&Scene { occluders }, &p, None).unwrap();
        exact_prepared(&prepared, &p).unwrap()
    }

    /// A small canopy of slats between the plates.
    fn canopy() -> Vec<Segment> {
        (0..8)
            .map(|i| {
                let x = 0.05 + 0.12 * f64::from(i);
                let y = 0.3 + 0.05 * f64::from(i % 3);
                seg(x, y, x + 0.06, y + 0.01)
            })
            .collect()
    }

    /// The context `evaluate` builds for an unsplit pair.
    fn context<'a, F>(
        stored: &'a StoredHierarchy<F>,
        s1: Segment,
        s2: Segment,
        params: EvalParams,
    ) -> QueryContext<'a, F>
    where
        F: DirectionalFunction<Domain = Circle> + DeserializeOwned,
    {
        let (frame, s1, s2) = LocalFrame::pair(&s1, &s2).unwrap();
        let beam = Beam::new(s1, s2).unwrap();
        let theta = beam.theta_range().unwrap();
        let f0 = beam.unoccluded();
        QueryContext::new(stored, frame, beam, theta, f0, params)
    }

    #[test]
    fn an_exact_estimate_has_no_error() {
        let e = Estimate::exact(0.375);
        assert_eq!(e.value, 0.375);
        assert_eq!(e.error, 0.0);
        assert_eq!(
            e,
            Estimate {
                value: 0.375,
                error: 0.0
            }
        );
    }

    #[test]
    fn a_new_context_carries_the_pair_and_charges_its_unoccluded_integral() {
        let h = stored(canopy());
        let (s1, s2) = plates();
        let ctx = context(&h, s1, s2, EvalParams::new(1e-3, BoundForm::Tight));
        assert_eq!(ctx.unoccluded, ctx.beam.unoccluded());
        assert_eq!(ctx.form_factor_per_measure, 0.5);
        assert!(ctx.round_unit > 0.0);
        // The F0 integration is charged as 4 weights and 8 terms.
        let want = ROUNDING_PER_TERM * (ctx.round_unit * 4.0 + ctx.unoccluded * 9.0);
        assert_eq!(ctx.rounding, want);
        assert_eq!(ctx.stats, EvalStats::default());
    }

    #[test]
    fn charging_adds_to_the_rounding_allowance() {
        let h = stored(canopy());
        let (s1, s2) = plates();
        let mut ctx = context(&h, s1, s2, EvalParams::new(1e-3, BoundForm::Tight));
        let before = ctx.allowance();
        ctx.charge(2.0, 3.0);
        let added = ROUNDING_PER_TERM * (ctx.round_unit * 2.0 + ctx.unoccluded * 4.0);
        assert_eq!(ctx.allowance(), before + added);
        assert!(ctx.allowance() > before);
    }

    #[test]
    fn refining_the_root_of_an_unsplit_pair_gives_what_evaluate_reports() {
        let h = stored(canopy());
        let (s1, s2) = plates();
        for form in [BoundForm::Tight, BoundForm::Paper] {
            for eps in [1e-1, 1e-3, 1e-6] {
                let params = EvalParams::new(eps, form);
                let mut ctx = context(&h, s1, s2, params);
                let e = ctx
                    .refine(h.root(), eps * (1.0 - BUDGET_RESERVE), None)
                    .unwrap();
                let r = evaluate(&h, s1, s2, &params).unwrap();
                assert_eq!(r.form_factor, e.value, "{form} ε {eps:e}");
                assert_eq!(r.bound, e.error + ctx.allowance(), "{form} ε {eps:e}");
                assert_eq!(r.stats.clusters_visited, ctx.stats.clusters_visited);
                assert!(e.error <= eps, "{form} ε {eps:e}: error {:e}", e.error);
            }
        }
    }

    /// The bits of `F̂` and of the bound (with its allowance) on the canopy
    /// between facing plates, as the evaluator answered them when RFormFactor,
    /// HFormFactor and the node bounds still lived in one file: moving the
    /// operations apart must not change one bit.
    #[test]
    fn refining_the_canopy_answers_the_pinned_bits() {
        let h = stored(canopy());
        let (s1, s2) = plates();
        let pinned: [(BoundForm, f64, u64, u64, u64); 6] = [
            (
                BoundForm::Tight,
                1e-1,
                0x3fca1ff850c8e8c6,
                0x3fa16f3ccef12ec1,
                1,
            ),
            (
                BoundForm::Tight,
                1e-3,
                0x3fcabdbe9e4075af,
                0x3f4a66c4aaea3e5b,
                7,
            ),
            (
                BoundForm::Tight,
                1e-6,
                0x3fcaa357d995ea7f,
                0x3d691fb2d492893a,
                3,
            ),
            (
                BoundForm::Paper,
                1e-1,
                0x3fcabdbe9e4075af,
                0x3f566bfca3ea977f,
                7,
            ),
            (
                BoundForm::Paper,
                1e-3,
                0x3fcabdbe9e4075af,
                0x3f4a66c4aaea3e5b,
                7,
            ),
            (
                BoundForm::Paper,
                1e-6,
                0x3fcaa357d995ea7f,
                0x3d691fb2d492893a,
                3,
            ),
        ];
        for (form, eps, value, bound, visited) in pinned {
            let mut ctx = context(&h, s1, s2, EvalParams::new(eps, form));
            let e = ctx
                .refine(h.root(), eps * (1.0 - BUDGET_RESERVE), None)
                .unwrap();
            let what = format!("{form} ε {eps:e}: {e:?}");
            assert_eq!(e.value.to_bits(), value, "{what}");
            assert_eq!((e.error + ctx.allowance()).to_bits(), bound, "{what}");
            assert_eq!(ctx.stats.clusters_visited, visited, "{what}");
        }
    }

    #[test]
    fn refining_a_hierarchy_outside_the_hull_gives_f0_exactly() {
        let far: Vec<Segment> = (0..4)
            .map(|i| seg(5.0 + f64::from(i), 5.0, 5.5 + f64::from(i), 5.2))
            .collect();
        let h = stored(far);
        let (s1, s2) = plates();
        let mut ctx = context(&h, s1, s2, EvalParams::new(1e-3, BoundForm::Tight));
        let e = ctx.refine(h.root(), 1e-3, None).unwrap();
        assert_eq!(e, Estimate::exact(ctx.unoccluded));
        assert_eq!(ctx.stats.clusters_visited, 1);
        assert_eq!(ctx.stats.exact_leaves, 0);
    }

    #[test]
    fn a_leaf_root_is_evaluated_exactly_when_its_bound_does_not_fit() {
        let h = stored(vec![seg(0.3, 0.5, 0.7, 0.5)]);
        let (s1, s2) = plates();
        let mut ctx = context(&h, s1, s2, EvalParams::new(1e-12, BoundForm::Tight));
        let e = ctx.refine(h.root(), 1e-12, None).unwrap();
        let exact = crate::formfactor::exact::reference::exact_form_factor(
            s1,
            s2,
            &[seg(0.3, 0.5, 0.7, 0.5)],
        )
        .unwrap();
        assert_eq!(e.error, 0.0);
        assert_eq!(ctx.stats.exact_leaves, 1);
        assert!(
            (e.value - exact.form_factor).abs() <= 1e-14,
            "{e:?} vs {exact:?}"
        );
    }
}
