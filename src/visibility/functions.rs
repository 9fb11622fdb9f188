//! Exact per-cluster directional functions at one direction θ (docs/design.md §2.3).
//!
//! For a cluster `C` with box centre `c`, at direction θ (centred frame):
//!
//! - `P(θ) = [−r, r]`, `r = (|n_x| e_x + |n_y| e_y)/2` with `e` the box extent
//!   (docs/design.md §2.2, [`crate::Aabb::projection`]); `|P| = 2r`;
//! - `B(θ)` = the blocked set, the union of the occluders' projections
//!   ([`super::slice`]); for opaque occluders `τ = 1 − 1_B` on `P`;
//! - `τ̄ = (1/|P|) ∫_P τ = 1 − |B|/|P|` (docs/design.md §2.3);
//! - `R2 = ‖τ − τ̄‖_{L2(P)}`, evaluated from its definition, piece by piece;
//!   for opaque occluders `R2² = |P| τ̄ (1 − τ̄)` (tested, not assumed);
//! - `D = max G − min G` with `G(ρ) = ∫_{−r}^{ρ} (τ − τ̄)`, which is piecewise
//!   linear, so its extremes are among its values at the ends of the blocked
//!   intervals (docs/design.md §2.3, ours);
//! - `R1` pair distance `‖τ(θ′, c·n(θ′) + ·) − τ(θ, c·n(θ) + ·)‖_{L2(ℝ)} =
//!   √|B(θ) Δ B(θ′)|` in the centred frame ([`r1_pair`]).
//!
//! # Directions where `|P(θ)| = 0`
//! `|P(θ)| = 0` happens only when the box has zero width across the lines, i.e.
//! all the cluster's occluders lie on one axis-parallel line and θ is normal
//! to it. There `|B| = |P| = 0`, `R2 = D = 0`, and `τ̄` is defined as its
//! continuous limit: near θ every projection is the projection along the
//! perpendicular direction θ + π/2 scaled by `|sin(θ′ − θ)|`, so
//! `τ̄(θ) := 1 − |B(θ + π/2)| / |P(θ + π/2)|`, the uncovered fraction of the
//! box's length. No value is ever NaN.

use crate::Interval;
use crate::geometry::normal;
use crate::hierarchy::{Hierarchy, NodeId};

use super::slice::{
    blocked_set, bottom_up_blocked_sets, node_blocked_set, symmetric_difference_measure,
};

/// The exact directional functions of one cluster at one direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectionalValues {
    /// τ̄, the directional transmittance, in `[0, 1]`.
    pub transmittance: f64,
    /// R2 = ‖τ − τ̄‖ on `P`.
    pub r2: f64,
    /// D = max G − min G, the discrepancy of the slice.
    pub discrepancy: f64,
    /// |P(θ)|, the length of the box's projection.
    pub projection_len: f64,
    /// |B(θ)|, the blocked length (clipped to `P`).
    pub blocked_len: f64,
}

/// Half-width `r(θ) = (|n_x| e_x + |n_y| e_y)/2` of the projection of a box of
/// extent `e` (docs/design.md §2.2, `P_C(θ)` in the centred frame).
#[must_use]
#[inline]
pub fn projection_half_width(extent: crate::DVec2, theta: f64) -> f64 {
    let n = normal(theta);
    0.5 * (n.x.abs() * extent.x + n.y.abs() * extent.y)
}

/// The projection `P(θ)` of `bbox` in its centred frame: the extremes of
/// `(corner − c)·n(θ)` over the corners, `c = bbox.center()` as rounded.
/// Not `[−r, r]`: at large offsets the rounded centre is off the true one by
/// up to an ulp of the coordinates, and clipping the blocked set to
/// `[−r, r]` then cut real occluders or kept nothing (τ̄ = 1/6 for a box
/// whose truth is 0, at x = 10⁷: regression test
/// `exact_values_oracle_clips_to_a_rounded_centre` in
/// tests/visibility_enclosures_vs_truth.rs).
#[must_use]
pub fn centred_projection(bbox: &crate::Aabb, theta: f64) -> Interval {
    let (c, n) = (bbox.center(), normal(theta));
    let (lo, hi) = bbox
        .corners()
        .iter()
        .map(|&k| (k - c).dot(n))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    Interval::new(lo, hi)
}

/// The functions of a slice from its centred blocked set `blocked` (an
/// interval list) and the box's centred projection `p` ([`centred_projection`],
/// of positive length).
///
/// Blocked intervals are clipped to `P` first (they lie in it exactly; the
/// clip only removes rounding).
#[must_use]
pub fn values_from_blocked(blocked: &[Interval], p: Interval) -> DirectionalValues {
    let plen = p.len();
    let mut blen = 0.0;
    for iv in blocked {
        blen += iv.intersect(&p).len();
    }
    let blen = blen.min(plen);
    // τ̄ = 1 − |B|/|P| (docs/design.md §2.3).
    let tbar = (1.0 - blen / plen).clamp(0.0, 1.0);
    // R2² = ∫_P (τ − τ̄)² by pieces: τ = 0 on B, 1 elsewhere (docs/design.md §2.3).
    let r2sq = blen * tbar * tbar + (plen - blen).max(0.0) * (1.0 - tbar) * (1.0 - tbar);
    // D = max G − min G, G(ρ) = ∫_{−r}^{ρ} (τ − τ̄), at the piece ends (docs/design.md §2.3).
    let (mut g, mut gmax, mut gmin) = (0.0f64, 0.0f64, 0.0f64);
    let mut pos = p.lo;
    for iv in blocked {
        let c = iv.intersect(&p);
        if c.hi <= c.lo {
            continue;
        }
        if c.lo > pos {
            g += (1.0 - tbar) * (c.lo - pos);
            gmax = gmax.max(g);
            gmin = gmin.min(g);
        }
        let start = c.lo.max(pos);
        if c.hi > start {
            g -= tbar * (c.hi - start);
            gmax = gmax.max(g);
            gmin = gmin.min(g);
        }
        pos = pos.max(c.hi);
    }
    if p.hi > pos {
        g += (1.0 - tbar) * (p.hi - pos);
        gmax = gmax.max(g);
        gmin = gmin.min(g);
    }
    DirectionalValues {
        transmittance: tbar,
        r2: r2sq.max(0.0).sqrt(),
        discrepancy: (gmax - gmin).max(0.0),
        projection_len: plen,
        blocked_len: blen,
    }
}

/// The values at a direction where `|P| = 0` (see the module documentation).
fn degenerate_values(h: &Hierarchy, node: NodeId, theta: f64) -> DirectionalValues {
    let b = &h.node(node).bbox;
    let perp = theta + std::f64::consts::FRAC_PI_2;
    let p = centred_projection(b, perp);
    let tbar = if p.len() > 0.0 {
        values_from_blocked(&blocked_set(h.occluders_of(node), b.center(), perp), p).transmittance
    } else {
        // A box that is a single point cannot hold a segment of positive length.
        1.0
    };
    DirectionalValues {
        transmittance: tbar,
        r2: 0.0,
        discrepancy: 0.0,
        projection_len: 0.0,
        blocked_len: 0.0,
    }
}

/// The exact functions of node `node` at direction `theta` (any finite real),
/// computed directly from the node's own occluders (no bottom-up).
///
/// # Panics
/// If `node` is not a node of `h`.
#[must_use]
pub fn exact_values(h: &Hierarchy, node: NodeId, theta: f64) -> DirectionalValues {
    let p = centred_projection(&h.node(node).bbox, theta);
    if p.len() > 0.0 {
        values_from_blocked(&node_blocked_set(h, node, theta), p)
    } else {
        degenerate_values(h, node, theta)
    }
}

/// The exact functions of **every** node at `theta`, computed bottom-up
/// (merged children's blocked sets, docs/design.md §2.3). Indexed by node id.
#[must_use]
pub fn exact_values_all(h: &Hierarchy, theta: f64) -> Vec<DirectionalValues> {
    let sets = bottom_up_blocked_sets(h, theta);
    sets.iter()
        .enumerate()
        .map(|(id, set)| {
            let p = centred_projection(&h.nodes()[id].bbox, theta);
            if p.len() > 0.0 {
                values_from_blocked(set, p)
            } else {
                degenerate_values(h, id as NodeId, theta)
            }
        })
        .collect()
}

/// The centred R1 pair distance of node `node` between directions `theta`
/// and `theta2` (docs/design.md §2.3):
/// `‖τ(θ₂, c·n(θ₂) + ·) − τ(θ, c·n(θ) + ·)‖_{L2(ℝ)} = √|B(θ) Δ B(θ₂)|`, both
/// blocked sets in the frame centred at the node's box centre `c`.
///
/// The angles are used as given, with `n(θ) = (cos θ, sin θ)` and no
/// reduction modulo π: this is the continuous parametrisation of lines, so a
/// window that crosses θ = 0 or θ = π must be passed unwrapped
/// (e.g. `θ = −0.01`), not reduced to `π − 0.01` (which is the same line
/// with the reversed offset).
///
/// # Panics
/// If `node` is not a node of `h`.
#[must_use]
pub fn r1_pair(h: &Hierarchy, node: NodeId, theta: f64, theta2: f64) -> f64 {
    let a = node_blocked_set(h, node, theta);
    let b = node_blocked_set(h, node, theta2);
    symmetric_difference_measure(&a, &b).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hierarchy::BuildParams;
    use crate::{DVec2, Scene, Segment};

    #[test]
    fn half_blocked_box() {
        // One horizontal segment on the bottom edge of a box made by a second,
        // vertical one: at θ = 0 (vertical lines) the first blocks x ∈ [0, 1]
        // of P = [0, 2].
        let scene = Scene {
            occluders: vec![
                Segment::new(DVec2::new(0.0, 0.0), DVec2::new(1.0, 0.0)),
                Segment::new(DVec2::new(2.0, 0.0), DVec2::new(2.0, 1.0)),
            ],
        };
        let h = Hierarchy::build(&scene, BuildParams::default()).unwrap();
        let v = exact_values(&h, 0, 0.0);
        assert!((v.projection_len - 2.0).abs() < 1e-15);
        assert!((v.transmittance - 0.5).abs() < 1e-15);
        assert!((v.r2 * v.r2 - 2.0 * 0.25).abs() < 1e-15);
        // G rises by ... : blocked [−1, 0] first: G goes to −0.5, then back to 0.
        assert!((v.discrepancy - 0.5).abs() < 1e-15);
    }

    #[test]
    fn degenerate_box_has_limit_transmittance() {
        let scene = Scene {
            occluders: vec![
                Segment::new(DVec2::new(1.0, 0.0), DVec2::new(1.0, 1.0)),
                Segment::new(DVec2::new(1.0, 3.0), DVec2::new(1.0, 4.0)),
            ],
        };
        let h = Hierarchy::build(&scene, BuildParams::default()).unwrap();
        let v = exact_values(&h, 0, 0.0);
        assert_eq!(v.projection_len, 0.0);
        assert!((v.transmittance - 0.5).abs() < 1e-15);
        let near = exact_values(&h, 0, 1e-9);
        assert!((near.transmittance - 0.5).abs() < 1e-9);
    }
}
