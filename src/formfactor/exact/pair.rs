//! Which pairs (S1, S2) the beam supports ([`super::beam`] module docs,
//! "Which pairs are supported"): the side tests of one segment against the
//! supporting line of the other, with their rounding tolerance, the refusal
//! of pairs f64 cannot resolve, and the exact split of the pairs whose
//! segments are cut by the other's supporting line.

use crate::{DVec2, Interval, MrvisError, Segment};

/// Relative tolerance of the geometric predicates (side tests, "lies on the
/// boundary"): distances below `REL_TOLERANCE · max(scale, |largest
/// coordinate|)` count as zero. It is a rounding allowance, not a modelling
/// choice: a signed distance computed from coordinates of magnitude M carries
/// an error of a few ulps of M (two subtractions, a cross product and a
/// division), so 16 ulps cover it, while an occluder lying 10⁻¹² inside the
/// hull of unit-sized segments is geometry and blocks the lines it meets.
pub const REL_TOLERANCE: f64 = 16.0 * f64::EPSILON;

/// Signed distance of `p` from the supporting line of `a → b` (positive on
/// the left).
pub(super) fn side(a: DVec2, b: DVec2, p: DVec2) -> f64 {
    let e = b - a;
    e.perp_dot(p - a) / e.length()
}

pub(super) fn check_segment(s: &Segment, name: &str) -> Result<(), MrvisError> {
    Segment::try_new(s.a, s.b)
        .map(|_| ())
        .map_err(|e| MrvisError::BadGeometry(format!("{name}: {e}")))
}

/// The margin of [`check_resolvable`] over the predicate tolerance: 4, so a
/// segment is refused only where it is within a few tolerances of a point.
/// 64 refused a unit plate under a plate of 10¹³, which the side tests
/// still resolve with a margin of 30 (exact_long_occluders.rs,
/// `unit_plate_under_a_very_long_plate`).
pub const RESOLVABLE_FACTOR: f64 = 4.0;

/// Refuses a pair that f64 cannot resolve: a segment no longer than
/// [`RESOLVABLE_FACTOR`]× the pair's predicate tolerance ([`REL_TOLERANCE`]
/// of its extent and coordinates) is a point to every side test, so the
/// pair would read as collinear or degenerate and `F` come out as 0 or NaN
/// (an S1 of length 1 under an S2 of length 2·10¹⁵, and an S1 of length
/// 10⁻²⁰ or 10⁻²⁰⁰, would all be "certified": cli_hostile_arguments.rs,
/// `exact_and_eval_answer_a_tiny_s1_accurately_or_refuse_it`). Called by the exact reference and the evaluator on the
/// pair as given, in its [`LocalFrame`](crate::formfactor::LocalFrame).
///
/// # Errors
/// [`MrvisError::BadGeometry`] naming the segment, its length and the
/// tolerance.
pub fn check_resolvable(s1: &Segment, s2: &Segment) -> Result<(), MrvisError> {
    check_segment(s1, "S1")?;
    check_segment(s2, "S2")?;
    let tol = tolerance_of(s1, s2);
    for (name, s) in [("S1", s1), ("S2", s2)] {
        let len = crate::rounding::norm(s.b - s.a);
        if len.is_nan() || len <= RESOLVABLE_FACTOR * tol {
            return Err(MrvisError::BadGeometry(format!(
                "{name} has length {len:.3e}, not above {RESOLVABLE_FACTOR} × the pair's rounding tolerance \
                 ({:.3e}, 16 ulps of its extent): f64 cannot resolve this pair",
                RESOLVABLE_FACTOR * tol
            )));
        }
    }
    Ok(())
}

pub(super) fn scale_of(s1: &Segment, s2: &Segment) -> f64 {
    let b = s1.bounding_box().union(&s2.bounding_box());
    let e = b.extent();
    e.x.max(e.y)
}

/// The absolute tolerance of the predicates for a pair ([`REL_TOLERANCE`]).
pub(super) fn tolerance_of(s1: &Segment, s2: &Segment) -> f64 {
    let magnitude = [s1.a, s1.b, s2.a, s2.b]
        .iter()
        .fold(0.0_f64, |m, p| m.max(p.x.abs()).max(p.y.abs()));
    REL_TOLERANCE * scale_of(s1, s2).max(magnitude)
}

/// How the supporting line of one segment meets the other.
#[derive(Debug)]
pub(super) struct SideTests {
    /// Distances of S2's ends from line(S1).
    pub(super) d2: [f64; 2],
    /// Distances of S1's ends from line(S2).
    pub(super) d1: [f64; 2],
    pub(super) tol: f64,
}

impl SideTests {
    pub(super) fn new(s1: &Segment, s2: &Segment) -> Self {
        let tol = tolerance_of(s1, s2);
        Self {
            d2: [side(s1.a, s1.b, s2.a), side(s1.a, s1.b, s2.b)],
            d1: [side(s2.a, s2.b, s1.a), side(s2.a, s2.b, s1.b)],
            tol,
        }
    }
    pub(super) fn zero(&self, d: f64) -> bool {
        d.abs() <= self.tol
    }
    pub(super) fn separates(&self, d: [f64; 2]) -> bool {
        (d[0] > self.tol && d[1] < -self.tol) || (d[0] < -self.tol && d[1] > self.tol)
    }
    pub(super) fn collinear(&self) -> bool {
        self.zero(self.d2[0]) && self.zero(self.d2[1])
    }
    /// line(S2) strictly separates the ends of S1: S1 is not on the hull boundary.
    pub(super) fn s1_cut(&self) -> bool {
        self.separates(self.d1)
    }
    /// line(S1) strictly separates the ends of S2.
    pub(super) fn s2_cut(&self) -> bool {
        self.separates(self.d2)
    }
}

pub(super) fn collinear_overlap(s1: &Segment, s2: &Segment) -> f64 {
    let u = (s1.b - s1.a).normalize();
    let i1 = Interval::new(0.0, (s1.b - s1.a).dot(u));
    let (p, q) = ((s2.a - s1.a).dot(u), (s2.b - s1.a).dot(u));
    i1.intersect(&Interval::new(p.min(q), p.max(q))).len()
}

/// Splits a pair that [`Beam::new`](crate::formfactor::Beam::new) rejects because one segment is cut by the
/// supporting line of the other into pairs that it accepts; returns the pair
/// itself when it is already supported. Line measures add up over the pieces
/// (each line meets exactly one piece, up to a null set), so
/// `2 L1 F = Σ_pieces 2 L1' F'`.
///
/// # Errors
/// [`MrvisError::BadGeometry`] for degenerate segments,
/// [`MrvisError::Unsupported`] for segments crossing in their interiors or
/// overlapping collinear segments.
pub fn split_pair(s1: Segment, s2: Segment) -> Result<Vec<(Segment, Segment)>, MrvisError> {
    check_segment(&s1, "S1")?;
    check_segment(&s2, "S2")?;
    let t = SideTests::new(&s1, &s2);
    if t.collinear() {
        return Ok(vec![(s1, s2)]);
    }
    match (t.s1_cut(), t.s2_cut()) {
        (true, true) => Err(crossing_error(&s1, &s2)),
        (false, false) => Ok(vec![(s1, s2)]),
        (true, false) => {
            // line(S2) cuts S1 at x (docs/design.md §2.2 split; linear interpolation of distances).
            let f = t.d1[0] / (t.d1[0] - t.d1[1]);
            let x = s1.a + (s1.b - s1.a) * f;
            Ok(vec![
                (Segment::new(s1.a, x), s2),
                (Segment::new(x, s1.b), s2),
            ])
        }
        (false, true) => {
            let f = t.d2[0] / (t.d2[0] - t.d2[1]);
            let x = s2.a + (s2.b - s2.a) * f;
            Ok(vec![
                (s1, Segment::new(s2.a, x)),
                (s1, Segment::new(x, s2.b)),
            ])
        }
    }
}

pub(super) fn crossing_error(s1: &Segment, s2: &Segment) -> MrvisError {
    MrvisError::Unsupported(format!(
        "S1 ({}, {})-({}, {}) and S2 ({}, {})-({}, {}) cross in their interiors; \
         the form factor of crossing segments is not defined here",
        s1.a.x, s1.a.y, s1.b.x, s1.b.y, s2.a.x, s2.a.y, s2.b.x, s2.b.y
    ))
}
