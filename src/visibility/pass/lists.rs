//! The ordered outer and inner affine lists of every node over one
//! sub-range, built bottom-up: a leaf's from its occluders, a parent's by
//! merging its children's moved into its frame by the (affine) shift of the
//! centres ([`crate::visibility::affine`]).

use super::geometry::NodeGeom;
use crate::DVec2;
use crate::visibility::affine::{AffineInterval, CellFrame, push_inner, push_outer};

/// A stack of ordered affine lists in one buffer (children before parents).
#[derive(Default)]
struct ListStack {
    data: Vec<AffineInterval>,
    starts: Vec<usize>,
}

impl ListStack {
    fn clear(&mut self) {
        self.data.clear();
        self.starts.clear();
    }

    fn push(&mut self, list: &[AffineInterval]) {
        self.starts.push(self.data.len());
        self.data.extend_from_slice(list);
    }

    fn top(&self) -> &[AffineInterval] {
        &self.data[*self.starts.last().expect("non-empty stack")..]
    }

    /// Replaces the two top lists (top = left child, below = right child) by
    /// their union: each interval is mapped by `map_l` / `map_r` (the frame
    /// shift; `None` drops it) and pushed in order of its mid-cell lower end
    /// with `push`.
    fn merge_top_two(
        &mut self,
        map_l: impl Fn(&AffineInterval) -> Option<AffineInterval>,
        map_r: impl Fn(&AffineInterval) -> Option<AffineInterval>,
        push: impl Fn(&mut Vec<AffineInterval>, AffineInterval),
        scratch: &mut Vec<AffineInterval>,
    ) {
        let sl = self.starts.pop().expect("left list");
        let sr = self.starts.pop().expect("right list");
        let (right, left) = self.data[sr..].split_at(sl - sr);
        scratch.clear();
        let mut li = left.iter().filter_map(&map_l).peekable();
        let mut ri = right.iter().filter_map(&map_r).peekable();
        loop {
            let next = match (li.peek(), ri.peek()) {
                (Some(x), Some(y)) => {
                    if x.lo0 <= y.lo0 {
                        li.next()
                    } else {
                        ri.next()
                    }
                }
                (Some(_), None) => li.next(),
                (None, Some(_)) => ri.next(),
                (None, None) => break,
            };
            push(scratch, next.expect("peeked"));
        }
        self.data.truncate(sr);
        self.starts.push(sr);
        self.data.extend_from_slice(scratch);
    }
}

/// The reusable buffers of one worker's passes.
#[derive(Default)]
pub(crate) struct Workspace {
    outer: ListStack,
    inner: ListStack,
    scratch: Vec<AffineInterval>,
    leaf: Vec<(AffineInterval, Option<AffineInterval>)>,
    leaf_outer: Vec<AffineInterval>,
    leaf_inner: Vec<AffineInterval>,
    leaf_sorted: Vec<AffineInterval>,
}

impl Workspace {
    /// Empties both list stacks before a sub-range's pass.
    pub(crate) fn clear(&mut self) {
        self.outer.clear();
        self.inner.clear();
    }

    /// Pushes node `g`'s outer and inner lists over the sub-range `frame`
    /// (children's lists must be the two top ones, left on top, for an
    /// internal node; `points` are the centred occluder end points).
    pub(crate) fn push_node(&mut self, g: &NodeGeom, points: &[(DVec2, DVec2)], frame: &CellFrame) {
        let ws = self;
        let h = frame.h;
        let m = g.margin;
        match g.children {
            None => {
                ws.leaf.clear();
                for &(u, v) in &points[g.start..g.end] {
                    ws.leaf.push(frame.occluder(u, v, m));
                }
                ws.leaf.sort_unstable_by(|p, q| p.0.lo0.total_cmp(&q.0.lo0));
                ws.leaf_outer.clear();
                for (o, _) in &ws.leaf {
                    push_outer(&mut ws.leaf_outer, *o, h);
                }
                ws.leaf_sorted.clear();
                ws.leaf_sorted.extend(ws.leaf.iter().filter_map(|p| p.1));
                ws.leaf_sorted
                    .sort_unstable_by(|p, q| p.lo0.total_cmp(&q.lo0));
                ws.leaf_inner.clear();
                for &i in &ws.leaf_sorted {
                    push_inner(&mut ws.leaf_inner, i, h, m);
                }
                ws.outer.push(&ws.leaf_outer);
                ws.inner.push(&ws.leaf_inner);
            }
            Some(_) => {
                // Shift of a child's frame: s(Δ) = (c_child − c)·n(θ_m + Δ).
                let (xl, tl, ll, lh) = frame.project(g.to_left);
                let (xr, tr, rl, rh) = frame.project(g.to_right);
                let widen = |x: f64, t: f64, elo: f64, ehi: f64| {
                    move |iv: &AffineInterval| {
                        Some(AffineInterval {
                            lo0: iv.lo0 + x - elo - m,
                            lo1: iv.lo1 + t,
                            hi0: iv.hi0 + x + ehi + m,
                            hi1: iv.hi1 + t,
                        })
                    }
                };
                let narrow = |x: f64, t: f64, elo: f64, ehi: f64| {
                    move |iv: &AffineInterval| {
                        let j = AffineInterval {
                            lo0: iv.lo0 + x + ehi + m,
                            lo1: iv.lo1 + t,
                            hi0: iv.hi0 + x - elo - m,
                            hi1: iv.hi1 + t,
                        };
                        j.positive(h).then_some(j)
                    }
                };
                ws.outer.merge_top_two(
                    widen(xl, tl, ll, lh),
                    widen(xr, tr, rl, rh),
                    |l, x| push_outer(l, x, h),
                    &mut ws.scratch,
                );
                ws.inner.merge_top_two(
                    narrow(xl, tl, ll, lh),
                    narrow(xr, tr, rl, rh),
                    |l, x| push_inner(l, x, h, m),
                    &mut ws.scratch,
                );
            }
        }
    }

    /// The outer and inner lists of the node pushed last.
    pub(crate) fn top(&self) -> (&[AffineInterval], &[AffineInterval]) {
        (self.outer.top(), self.inner.top())
    }
}
