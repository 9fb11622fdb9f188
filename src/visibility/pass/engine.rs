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

#[cfg(test)]
mod tests {
    use std::sync::Mutex;

    use super::*;
    use crate::hierarchy::BuildParams;
    use crate::scene::generate::{PaperParams, paper};
    use crate::visibility::precompute::{PrecomputeParams, Precomputed, precompute};
    use crate::visibility::profile::{ProfileParams, profile_top};
    use crate::visibility::refine::{RefineParams, refine_top};

    fn paper_hierarchy(leaves: usize, leaf_size: usize) -> Hierarchy {
        let setup = paper(&PaperParams {
            leaves,
            ..PaperParams::default()
        })
        .unwrap();
        Hierarchy::build(&setup.scene, BuildParams { leaf_size }).unwrap()
    }

    /// Counts the visits of every node on every sub-range of every cell, and
    /// checks the order of visits inside a sub-range and of collected cells.
    struct Counting<'a> {
        nodes: usize,
        wanted: &'a [bool],
        /// `visits[c][sub][id]`.
        visits: Vec<Vec<Vec<u32>>>,
        next_first: usize,
    }

    struct CountCell {
        c: usize,
        subs_begun: Vec<usize>,
        visits: Vec<Vec<u32>>,
        last_id: Option<usize>,
    }

    impl PassHook for Counting<'_> {
        type Cell = CountCell;

        fn wants(&self, id: usize) -> bool {
            self.wanted[id]
        }

        fn begin_cell(&self, c: usize) -> CountCell {
            CountCell {
                c,
                subs_begun: Vec::new(),
                visits: vec![vec![0; self.nodes]; SUBRANGES],
                last_id: None,
            }
        }

        fn begin_subrange(&self, cell: &mut CountCell, sub: &Subrange<'_>) {
            assert_eq!(sub.first(), sub.index == 0);
            cell.subs_begun.push(sub.index);
            cell.last_id = None;
        }

        fn visit(&self, cell: &mut CountCell, sub: &Subrange<'_>, node: &NodeLists<'_>) {
            assert!(self.wanted[node.id], "node {} is not wanted", node.id);
            // Children before parents: ids decrease within a sub-range.
            assert!(cell.last_id.is_none_or(|l| node.id < l));
            cell.last_id = Some(node.id);
            assert!(node.slack() > 0.0 && node.slack().is_finite());
            cell.visits[sub.index][node.id] += 1;
        }

        fn collect(&mut self, first: usize, cells: Vec<CountCell>) {
            assert_eq!(first, self.next_first, "batches out of order");
            for (k, cell) in cells.into_iter().enumerate() {
                assert_eq!(cell.c, first + k, "cells out of order in a batch");
                assert_eq!(cell.subs_begun, (0..SUBRANGES).collect::<Vec<_>>());
                self.visits.push(cell.visits);
            }
            self.next_first = self.visits.len();
        }
    }

    fn count(h: &Hierarchy, cells: usize, wanted: &[bool]) -> Vec<Vec<Vec<u32>>> {
        let pass = Pass::new(h);
        let domain = Circle::half_turn(cells).unwrap();
        let mut hook = Counting {
            nodes: pass.nodes(),
            wanted,
            visits: Vec::new(),
            next_first: 0,
        };
        pass.run(&domain, None, &mut hook);
        hook.visits
    }

    #[test]
    fn counting_hook_visits_every_node_once_per_subrange_of_every_cell() {
        // 256 cells: more than one batch (batches hold at most 64 cells).
        for (leaves, leaf_size, cells) in [(120, 4, 256), (7, 1, 1), (40, 64, 2)] {
            let h = paper_hierarchy(leaves, leaf_size);
            let wanted = vec![true; h.len()];
            let visits = count(&h, cells, &wanted);
            assert_eq!(visits.len(), cells);
            for per_cell in &visits {
                for per_sub in per_cell {
                    assert!(per_sub.iter().all(|&v| v == 1), "{per_sub:?}");
                }
            }
        }
    }

    #[test]
    fn counting_hook_visits_only_the_wanted_nodes() {
        let h = paper_hierarchy(120, 4);
        let top = h.top_nodes(2);
        let mut wanted = vec![false; h.len()];
        for &id in &top {
            wanted[id as usize] = true;
        }
        let visits = count(&h, 16, &wanted);
        for per_cell in &visits {
            for per_sub in per_cell {
                for (id, &v) in per_sub.iter().enumerate() {
                    assert_eq!(v, u32::from(wanted[id]), "node {id}");
                }
            }
        }
    }

    #[test]
    fn progress_reports_every_cell_once() {
        let h = paper_hierarchy(60, 4);
        let pass = Pass::new(&h);
        let domain = Circle::half_turn(128).unwrap();
        let wanted = vec![true; h.len()];
        let mut hook = Counting {
            nodes: pass.nodes(),
            wanted: &wanted,
            visits: Vec::new(),
            next_first: 0,
        };
        let seen = Mutex::new(Vec::new());
        let progress = |done: usize, total: usize| {
            assert_eq!(total, 128);
            seen.lock().unwrap().push(done);
        };
        pass.run(&domain, Some(&progress), &mut hook);
        let mut seen = seen.into_inner().unwrap();
        seen.sort_unstable();
        assert_eq!(seen, (1..=128).collect::<Vec<_>>());
    }

    /// Checks at the mid-angle of each sub-range that the inner list's
    /// measure is at most the exact blocked length and the outer's at least.
    struct Sandwich<'a> {
        h: &'a Hierarchy,
        checked: usize,
    }

    impl PassHook for Sandwich<'_> {
        type Cell = usize;

        fn begin_cell(&self, _c: usize) -> usize {
            0
        }

        fn visit(&self, cell: &mut usize, sub: &Subrange<'_>, node: &NodeLists<'_>) {
            let mid = 0.5 * (sub.range.start() + sub.range.end());
            let exact = crate::visibility::slice::measure(
                &crate::visibility::slice::node_blocked_set(self.h, node.id as u32, mid),
            );
            let outer = crate::visibility::affine::measure_affine(node.outer).0;
            let inner = crate::visibility::affine::measure_affine(node.inner).0;
            let tol = node.slack();
            assert!(
                inner <= exact + tol && exact <= outer + tol,
                "node {} at θ = {mid}: inner {inner} exact {exact} outer {outer}",
                node.id
            );
            *cell += 1;
        }

        fn collect(&mut self, _first: usize, cells: Vec<usize>) {
            self.checked += cells.iter().sum::<usize>();
        }
    }

    #[test]
    fn lists_sandwich_the_exact_blocked_length_at_subrange_midpoints() {
        for (leaves, leaf_size, cells) in [(120, 4, 32), (30, 1, 4), (50, 8, 1)] {
            let h = paper_hierarchy(leaves, leaf_size);
            let pass = Pass::new(&h);
            let domain = Circle::half_turn(cells).unwrap();
            let mut hook = Sandwich { h: &h, checked: 0 };
            pass.run(&domain, None, &mut hook);
            assert_eq!(hook.checked, cells * SUBRANGES * h.len());
        }
    }

    /// FNV-1a over 64-bit words.
    fn fnv(h: &mut u64, x: u64) {
        for b in x.to_le_bytes() {
            *h ^= u64::from(b);
            *h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }

    fn fingerprint(pre: &Precomputed) -> u64 {
        let mut f = 0xcbf2_9ce4_8422_2325u64;
        for c in &pre.clusters {
            let base = [&c.transmittance, &c.r2, &c.discrepancy, &c.projection_len];
            for e in base.into_iter().chain(c.r1.iter()) {
                for v in e.lo().iter().chain(e.hi()) {
                    fnv(&mut f, v.to_bits());
                }
            }
        }
        f
    }

    /// The precompute, refine and profile drivers on the engine give, bit
    /// for bit, what the passes gave before they were one engine: the
    /// fingerprints below were computed with the code in which the three
    /// drivers each ran their own copy of the pass (the paper scene of 300
    /// leaves, leaf size 8).
    #[test]
    fn drivers_on_the_engine_match_the_fingerprints_of_the_passes_before_it() {
        let h = paper_hierarchy(300, 8);
        // (cells, R1 levels, precompute, Some((refine, profile)) fingerprints).
        let cases = [
            (
                64,
                4,
                0xe7af_41b8_e4c8_9a57,
                Some((0xf3a3_37e2_ae5d_fa92, 0xcac9_83ad_02e4_7457)),
            ),
            (1, 3, 0x6d3e_cfea_67f3_fd62, None),
            (2, 0, 0x215f_8903_71e7_07cd, None),
            (
                16,
                6,
                0xd314_5d38_94c8_020b,
                Some((0x79d0_f172_5521_08a4, 0x2f98_a4eb_c224_0637)),
            ),
        ];
        for (cells, r1_levels, want_pre, more) in cases {
            let params = PrecomputeParams { cells, r1_levels };
            let mut pre = precompute(&h, params, None).unwrap();
            assert_eq!(fingerprint(&pre), want_pre, "precompute {params:?}");
            let Some((want_refined, want_profile)) = more else {
                continue;
            };
            let rp = RefineParams {
                depth: 2,
                factor: 4,
            };
            refine_top(&h, &mut pre, rp, None).unwrap();
            assert_eq!(fingerprint(&pre), want_refined, "refine {params:?}");
            let pp = ProfileParams {
                depth: 1,
                bins: 16,
                factor: 4,
            };
            let mut f = 0xcbf2_9ce4_8422_2325u64;
            for p in profile_top(&h, cells, pp, None).unwrap() {
                fnv(&mut f, u64::from(p.node));
                for v in p.lo.iter().chain(&p.hi) {
                    fnv(&mut f, u64::from(v.to_bits()));
                }
            }
            assert_eq!(f, want_profile, "profile {params:?}");
        }
    }
}
