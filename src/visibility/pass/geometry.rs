//! The per-node geometry of the affine passes: box extents, frame shifts to
//! the children, position allowances, and every occluder's end points in its
//! leaf's centred frame; the sub-range widening and the affine bounds of a
//! box's projection half-width over a sub-range.

use crate::DVec2;
use crate::hierarchy::Hierarchy;
use crate::rounding::norm;
use crate::visibility::affine::CellFrame;
use crate::visibility::enclosure::{AngleRange, ROUNDING};

/// Each cell (and each interior chain-part boundary) is widened by this many radians on
/// both sides (docs/design.md §6).
pub const CELL_WIDENING: f64 = 1e-12;

/// Affine passes per cell: each covers one of this many equal sub-ranges
/// (each widened by 1e-12 rad on both sides), which quarters the second-order
/// errors and halves the motion that forces merges.
pub const SUBRANGES: usize = 2;

/// One node as the passes see it.
#[derive(Clone, Copy)]
pub(crate) struct NodeGeom {
    pub(crate) extent: DVec2,
    pub(crate) radius: f64,
    pub(crate) count: f64,
    pub(crate) children: Option<[u32; 2]>,
    /// `c_left − c` and `c_right − c` for an internal node (zero for a leaf).
    pub(crate) to_left: DVec2,
    pub(crate) to_right: DVec2,
    pub(crate) start: usize,
    pub(crate) end: usize,
    /// The absolute position allowance of the node's lists ([`position_margin`]).
    pub(crate) margin: f64,
}

/// The absolute allowance on the positions of a node's lists: the relative
/// [`ROUNDING`] of its size, plus the rounding of coordinates: every centred
/// point `p − c` and every frame shift `c_child − c` is rounded to within an
/// ulp of the coordinates, the box centre itself may sit an ulp off the true
/// midpoint (so the exact functions' `[−r, r]` can miss an occluder by that
/// much), and a node's lists carry one shift per level below it. With
/// `a = |c.x| + |c.y| + radius` bounding the coordinates involved, this is
/// `2 (height + 2) ε a` — negligible for coordinates of order the scene size,
/// decisive at offsets ~10⁷ where an ulp (≈ 2e-9) exceeds `ROUNDING · radius`.
pub(crate) fn position_margin(centre: DVec2, radius: f64, height: usize) -> f64 {
    let a = centre.x.abs() + centre.y.abs() + radius;
    ROUNDING * radius + 2.0 * (height as f64 + 2.0) * f64::EPSILON * a
}

/// Affine bounds `(lo0, lo1, hi0, hi1)` of the projection half-width
/// `r(θ_m + Δ)` of a box of extent `e` over the cell, or `None` if a
/// quadrant boundary lies inside the cell (only for N = 1).
///
/// Inside a quadrant `r = (s_c e_x cos θ + s_s e_y sin θ)/2` is a sinusoid,
/// bounded by [`CellFrame::project`]; the cell's 1e-12 widening may cross a
/// quadrant boundary, where `r` differs from that sinusoid by at most
/// `(e_x + e_y)·1e-12`, which is added.
pub(crate) fn half_width_affine(
    frame: &CellFrame,
    range: &AngleRange,
    e: DVec2,
) -> Option<(f64, f64, f64, f64)> {
    let q = std::f64::consts::FRAC_PI_2;
    let inner_start = range.start() + 2.0 * CELL_WIDENING;
    let inner_end = range.end() - 2.0 * CELL_WIDENING;
    let k = (inner_start / q).floor();
    if (k + 1.0) * q < inner_end {
        return None;
    }
    let v = DVec2::new(
        0.5 * frame.cos_m.signum() * e.x,
        0.5 * frame.sin_m.signum() * e.y,
    );
    let (x, t, elo, ehi) = frame.project(v);
    let allowance = (e.x + e.y) * 2.0 * CELL_WIDENING;
    Some((x - elo - allowance, t, x + ehi + allowance, t))
}

/// The per-node geometry of the affine passes and the centred end points of
/// every occluder in its leaf's frame, computed as `p − c` exactly as the
/// exact functions do ([`crate::visibility::slice::centred_projection`]).
pub(crate) fn node_geometry(h: &Hierarchy) -> (Vec<NodeGeom>, Vec<(DVec2, DVec2)>) {
    let nodes = h.nodes();
    // Subtree heights (preorder: children have larger ids than their parent).
    let mut height = vec![0usize; nodes.len()];
    for id in (0..nodes.len()).rev() {
        if let Some([l, r]) = nodes[id].children {
            height[id] = 1 + height[l as usize].max(height[r as usize]);
        }
    }
    let geom: Vec<NodeGeom> = nodes
        .iter()
        .zip(&height)
        .map(|(nd, &ht)| {
            let c = nd.bbox.center();
            let (to_left, to_right) = match nd.children {
                Some([l, r]) => (
                    nodes[l as usize].bbox.center() - c,
                    nodes[r as usize].bbox.center() - c,
                ),
                None => (DVec2::ZERO, DVec2::ZERO),
            };
            NodeGeom {
                extent: nd.bbox.extent(),
                radius: 0.5 * norm(nd.bbox.extent()),
                count: nd.len() as f64,
                children: nd.children,
                to_left,
                to_right,
                start: nd.range.start as usize,
                end: nd.range.end as usize,
                margin: position_margin(c, 0.5 * norm(nd.bbox.extent()), ht),
            }
        })
        .collect();
    let mut points = vec![(DVec2::ZERO, DVec2::ZERO); h.occluders().len()];
    for nd in nodes.iter().filter(|nd| nd.is_leaf()) {
        let c = nd.bbox.center();
        let r = nd.range.start as usize..nd.range.end as usize;
        for (p, s) in points[r.clone()].iter_mut().zip(&h.occluders()[r]) {
            *p = (s.a - c, s.b - c);
        }
    }
    (geom, points)
}
