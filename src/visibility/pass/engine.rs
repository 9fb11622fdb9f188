//! The pass engine: for every cell of a domain, in parallel over cells, and
//! for each of the cell's [`SUBRANGES`] sub-ranges, one bottom-up walk over
//! the hierarchy that builds every node's outer and inner affine lists and
//! hands the lists of each wanted node to a [`PassHook`].
//!
//! Cells are independent: each runs on a worker thread with its own
//! [`Workspace`] and its own per-cell state ([`PassHook::Cell`]). Cells are
//! processed in batches of a bounded size, each batch handed to
//! [`PassHook::collect`] in order, so memory holds one batch of per-cell
//! states at a time.

use std::sync::atomic::{AtomicUsize, Ordering};

use mrvis_storage::Circle;
use rayon::prelude::*;

use super::geometry::{CELL_WIDENING, NodeGeom, SUBRANGES, node_geometry};
use super::lists::Workspace;
use crate::DVec2;
use crate::hierarchy::Hierarchy;
use crate::visibility::affine::{AffineInterval, CellFrame};
use crate::visibility::enclosure::{AngleRange, ROUNDING};

/// One sub-range of a cell, as the engine walks it.
pub(crate) struct Subrange<'a> {
    /// The sub-range's index in the cell, `0..SUBRANGES`.
    pub(crate) index: usize,
    /// The affine frame: mid-angle and half-width (with the widening).
    pub(crate) frame: &'a CellFrame,
    /// The widened angle range.
    pub(crate) range: &'a AngleRange,
}

impl Subrange<'_> {
    /// Whether this is the cell's first sub-range (a hook writes its values
    /// on the first and combines them with the earlier ones on the others).
    pub(crate) fn first(&self) -> bool {
        self.index == 0
    }
}

/// One node's lists over one sub-range.
pub(crate) struct NodeLists<'a> {
    /// The node id.
    pub(crate) id: usize,
    /// The node's geometry.
    pub(crate) geom: &'a NodeGeom,
    /// The ordered outer list (its union contains the blocked set).
    pub(crate) outer: &'a [AffineInterval],
    /// The ordered inner list (its union lies in the blocked set).
    pub(crate) inner: &'a [AffineInterval],
}

impl NodeLists<'_> {
    /// The rounding allowance on the blocked lengths measured from the
    /// lists: [`ROUNDING`] times the node's half diagonal per interval, per
    /// occluder and twice more (module docs of [`crate::visibility::enclosure`]).
    pub(crate) fn slack(&self) -> f64 {
        let g = self.geom;
        ROUNDING * g.radius * (self.outer.len() as f64 + self.inner.len() as f64 + g.count + 2.0)
    }
}

/// A driver of the pass engine: what it computes from each node's lists on
/// each sub-range of a cell, and what it keeps of each cell.
pub(crate) trait PassHook: Sync {
    /// The state of one cell, created and filled on a worker thread.
    type Cell: Send;

    /// Whether node `id` is visited (every node's lists are still built:
    /// parents merge their children's).
    fn wants(&self, _id: usize) -> bool {
        true
    }

    /// A fresh state for cell `c`.
    fn begin_cell(&self, c: usize) -> Self::Cell;

    /// Called before the nodes of each sub-range of a cell.
    fn begin_subrange(&self, _cell: &mut Self::Cell, _sub: &Subrange<'_>) {}

    /// Node `node.id`'s lists over the sub-range `sub`; nodes come children
    /// before parents (decreasing ids), each exactly once per sub-range.
    fn visit(&self, cell: &mut Self::Cell, sub: &Subrange<'_>, node: &NodeLists<'_>);

    /// The finished cells `first..first + cells.len()`, in order; called
    /// once per batch, on the calling thread.
    fn collect(&mut self, first: usize, cells: Vec<Self::Cell>);
}

/// A hierarchy prepared for passes: per-node geometry and centred occluders.
pub(crate) struct Pass {
    geom: Vec<NodeGeom>,
    points: Vec<(DVec2, DVec2)>,
}

impl Pass {
    /// Prepares the passes over `h`.
    pub(crate) fn new(h: &Hierarchy) -> Self {
        let (geom, points) = node_geometry(h);
        Self { geom, points }
    }

    /// The number of nodes.
    pub(crate) fn nodes(&self) -> usize {
        self.geom.len()
    }

    /// Runs `hook` over every cell of `domain` in parallel batches,
    /// reporting `progress(done, total)` after each cell (from worker
    /// threads, in no particular order).
    pub(crate) fn run<H: PassHook>(
        &self,
        domain: &Circle,
        progress: Option<&(dyn Fn(usize, usize) + Sync)>,
        hook: &mut H,
    ) {
        let n = domain.cells();
        let done = AtomicUsize::new(0);
        let batch = (4 * rayon::current_num_threads()).clamp(8, 64);
        let mut first = 0usize;
        while first < n {
            let last = (first + batch).min(n);
            let shared: &H = hook;
            let cells: Vec<H::Cell> = (first..last)
                .into_par_iter()
                .map_init(Workspace::default, |ws, c| {
                    let mut cell = shared.begin_cell(c);
                    self.walk_cell(domain, c, ws, shared, &mut cell);
                    let k = done.fetch_add(1, Ordering::Relaxed) + 1;
                    if let Some(p) = progress {
                        p(k, n);
                    }
                    cell
                })
                .collect();
            hook.collect(first, cells);
            first = last;
        }
    }

    /// Walks cell `c` of `domain`: its [`SUBRANGES`] equal sub-ranges, each
    /// widened by [`CELL_WIDENING`] on both sides.
    pub(crate) fn walk_cell<H: PassHook>(
        &self,
        domain: &Circle,
        c: usize,
        ws: &mut Workspace,
        hook: &H,
        cell: &mut H::Cell,
    ) {
        let (a, b) = domain.cell_range(c);
        let step = (b - a) / SUBRANGES as f64;
        for sub in 0..SUBRANGES {
            let lo = if sub == 0 { a } else { a + step * sub as f64 };
            let hi = if sub + 1 == SUBRANGES {
                b
            } else {
                a + step * (sub + 1) as f64
            };
            let frame = CellFrame::new(0.5 * (lo + hi), 0.5 * (hi - lo) + CELL_WIDENING);
            let range = AngleRange::new(lo - CELL_WIDENING, hi + CELL_WIDENING);
            let s = Subrange {
                index: sub,
                frame: &frame,
                range: &range,
            };
            hook.begin_subrange(cell, &s);
            self.walk_subrange(&s, ws, hook, cell);
        }
    }

    /// One bottom-up pass over the sub-range `sub`.
    fn walk_subrange<H: PassHook>(
        &self,
        sub: &Subrange<'_>,
        ws: &mut Workspace,
        hook: &H,
        cell: &mut H::Cell,
    ) {
        ws.clear();
        for id in (0..self.geom.len()).rev() {
            let g = &self.geom[id];
            ws.push_node(g, &self.points, sub.frame);
            if !hook.wants(id) {
                continue;
            }
            let (outer, inner) = ws.top();
            hook.visit(
                cell,
                sub,
                &NodeLists {
                    id,
                    geom: g,
                    outer,
                    inner,
                },
            );
        }
    }
}
