//! Exact blocked sets at a fixed direction θ (docs/design.md §2.3, "Computing them").
//!
//! At a fixed θ the set of offsets whose line meets a cluster's occluders is
//! a finite union of closed intervals, the projections `proj_θ(seg_i)`. We
//! keep it as an *interval list*: sorted by lower end, pairwise disjoint,
//! every interval of positive length (intervals of length zero block a set of
//! lines of measure zero and are dropped). A parent's list is the union of its
//! children's lists, a linear merge ([`merge_union_into`]).
//!
//! All lists here are in the cluster's **centred frame** (docs/design.md §6
//! conventions): `ρ_local = ρ − c·n(θ)` with `c` the centre of the cluster's
//! box, and for an end point `p` the projected value is computed as
//! `(p − c)·n(θ)` — [`centred_projection`] is the single place that does it, so
//! the direct computation, the bottom-up one and the enclosures round alike.

use crate::geometry::normal;
use crate::hierarchy::{Hierarchy, NodeId};
use crate::{DVec2, Interval, Segment};

/// `(p − c)·n` for an end point `p`, centre `c` and normal `n`: the offset of
/// the line through `p` in the frame centred at `c` (docs/design.md §2.1).
#[must_use]
#[inline]
pub fn centred_projection(p: DVec2, c: DVec2, n: DVec2) -> f64 {
    (p - c).dot(n)
}

/// The projection interval of one segment in the frame centred at `c`.
#[must_use]
#[inline]
pub fn centred_segment_projection(s: &Segment, c: DVec2, n: DVec2) -> Interval {
    let (pa, pb) = (centred_projection(s.a, c, n), centred_projection(s.b, c, n));
    Interval::new(pa.min(pb), pa.max(pb))
}

/// Sorts `intervals` and replaces them by their union as an interval list
/// (empty and zero-length intervals are dropped; overlapping or touching
/// ones are joined).
pub fn union_in_place(intervals: &mut Vec<Interval>) {
    intervals.retain(|iv| iv.hi > iv.lo);
    intervals.sort_unstable_by(|p, q| p.lo.total_cmp(&q.lo));
    let mut w = 0usize;
    for r in 0..intervals.len() {
        let iv = intervals[r];
        if w > 0 && iv.lo <= intervals[w - 1].hi {
            if iv.hi > intervals[w - 1].hi {
                intervals[w - 1].hi = iv.hi;
            }
        } else {
            intervals[w] = iv;
            w += 1;
        }
    }
    intervals.truncate(w);
}

/// Appends to `out` the union of two interval lists, each first translated by
/// its own offset (`a` by `shift_a`, `b` by `shift_b`); linear in the lengths.
///
/// The inputs must be interval lists (sorted, disjoint); so is the output.
pub fn merge_union_into(
    a: &[Interval],
    shift_a: f64,
    b: &[Interval],
    shift_b: f64,
    out: &mut Vec<Interval>,
) {
    let start = out.len();
    let (mut i, mut j) = (0usize, 0usize);
    loop {
        let next = match (a.get(i), b.get(j)) {
            (Some(x), Some(y)) => {
                let (xl, yl) = (x.lo + shift_a, y.lo + shift_b);
                if xl <= yl {
                    i += 1;
                    Interval::new(xl, x.hi + shift_a)
                } else {
                    j += 1;
                    Interval::new(yl, y.hi + shift_b)
                }
            }
            (Some(x), None) => {
                i += 1;
                Interval::new(x.lo + shift_a, x.hi + shift_a)
            }
            (None, Some(y)) => {
                j += 1;
                Interval::new(y.lo + shift_b, y.hi + shift_b)
            }
            (None, None) => break,
        };
        if out.len() > start {
            let last = out.last_mut().expect("non-empty");
            if next.lo <= last.hi {
                if next.hi > last.hi {
                    last.hi = next.hi;
                }
                continue;
            }
        }
        if next.hi > next.lo {
            out.push(next);
        }
    }
}

/// Total length of an interval list.
#[must_use]
pub fn measure(list: &[Interval]) -> f64 {
    list.iter().map(Interval::len).sum()
}

/// Length of the intersection of two interval lists (two-pointer sweep).
#[must_use]
pub fn intersection_measure(a: &[Interval], b: &[Interval]) -> f64 {
    let (mut i, mut j) = (0usize, 0usize);
    let mut total = 0.0;
    while i < a.len() && j < b.len() {
        total += a[i].intersect(&b[j]).len();
        if a[i].hi <= b[j].hi {
            i += 1;
        } else {
            j += 1;
        }
    }
    total
}

/// Length of the symmetric difference `|A Δ B| = |A| + |B| − 2|A ∩ B|` of two
/// interval lists (clamped at 0 against rounding).
#[must_use]
pub fn symmetric_difference_measure(a: &[Interval], b: &[Interval]) -> f64 {
    (measure(a) + measure(b) - 2.0 * intersection_measure(a, b)).max(0.0)
}

/// The blocked set at `theta` of `segments`, in the frame centred at `centre`,
/// computed directly (sort and join): an interval list.
#[must_use]
pub fn blocked_set(segments: &[Segment], centre: DVec2, theta: f64) -> Vec<Interval> {
    let n = normal(theta);
    let mut v: Vec<Interval> = segments
        .iter()
        .map(|s| centred_segment_projection(s, centre, n))
        .collect();
    union_in_place(&mut v);
    v
}

/// The blocked set of node `node` at `theta` in its centred frame, computed
/// directly from the node's own occluders (no bottom-up).
///
/// # Panics
/// If `node` is not a node of `h`.
#[must_use]
pub fn node_blocked_set(h: &Hierarchy, node: NodeId, theta: f64) -> Vec<Interval> {
    blocked_set(h.occluders_of(node), h.node(node).bbox.center(), theta)
}

/// The blocked sets at `theta` of **all** nodes, each in its own centred
/// frame, computed bottom-up (docs/design.md §2.3, paper §7.1): leaves directly,
/// a parent as the union of its children's lists, each translated by
/// `(c_child − c_parent)·n(θ)` into the parent's frame. Indexed by node id.
#[must_use]
pub fn bottom_up_blocked_sets(h: &Hierarchy, theta: f64) -> Vec<Vec<Interval>> {
    let n = normal(theta);
    let nodes = h.nodes();
    let mut out: Vec<Vec<Interval>> = vec![Vec::new(); nodes.len()];
    // Preorder ids: children have larger ids, so walking backwards is bottom-up.
    for id in (0..nodes.len()).rev() {
        let node = &nodes[id];
        let c = node.bbox.center();
        match node.children {
            None => out[id] = blocked_set(h.occluders_of(id as NodeId), c, theta),
            Some([l, r]) => {
                let (l, r) = (l as usize, r as usize);
                let sl = centred_projection(nodes[l].bbox.center(), c, n);
                let sr = centred_projection(nodes[r].bbox.center(), c, n);
                let mut merged = Vec::with_capacity(out[l].len() + out[r].len());
                merge_union_into(&out[l], sl, &out[r], sr, &mut merged);
                out[id] = merged;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn iv(lo: f64, hi: f64) -> Interval {
        Interval::new(lo, hi)
    }

    #[test]
    fn union_joins_and_drops() {
        let mut v = vec![
            iv(3.0, 4.0),
            iv(0.0, 1.0),
            iv(0.5, 2.0),
            iv(2.0, 2.5),
            iv(5.0, 5.0),
            iv(7.0, 6.0),
        ];
        union_in_place(&mut v);
        assert_eq!(v, vec![iv(0.0, 2.5), iv(3.0, 4.0)]);
    }

    #[test]
    fn merge_with_shifts() {
        let a = [iv(0.0, 1.0), iv(4.0, 5.0)];
        let b = [iv(0.0, 1.0), iv(10.0, 11.0)];
        let mut out = Vec::new();
        merge_union_into(&a, 0.0, &b, 0.5, &mut out);
        assert_eq!(out, vec![iv(0.0, 1.5), iv(4.0, 5.0), iv(10.5, 11.5)]);
        assert!((symmetric_difference_measure(&a, &b) - 2.0).abs() < 1e-15);
        assert!((intersection_measure(&a, &b) - 1.0).abs() < 1e-15);
    }
}
