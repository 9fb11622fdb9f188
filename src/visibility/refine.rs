//! Tighter angular enclosures for the top of the hierarchy (README "Known
//! limits").
//!
//! # Why
//! Over one cell of `Circle::half_turn(N)` the leaf shadows of a large
//! cluster slide past each other many times (leaves at different depths move
//! at different speeds in the centred frame), and the affine passes of
//! [`super::precompute`] must cover every such crossing: at N = 256 the root
//! of a 10⁴-leaf canopy gets a `τ̄` enclosure 0.23–0.51 around a true 0.39
//! and a `D` bound ≈ 2.0 against a true 0.06–0.16. Small clusters do not
//! suffer (their shadows barely move relative to each other within a cell).
//!
//! # What
//! [`refine_top`] recomputes the base enclosures (`τ̄`, `R2`, `D`, `|P|`) of
//! the clusters at depth ≤ `depth` on `factor × N` fine cells, with the same
//! rigorous affine passes, and replaces each coarse cell's enclosure by its
//! intersection with the hull of the enclosures of the `factor` fine cells
//! inside it. The stored domain, the R1 ladder and every other cluster are
//! unchanged, so nothing downstream (codecs, file format, evaluator) changes.
//!
//! # Why it is sound
//! Fine cell `k` is `[kπ/(fN), (k+1)π/(fN)]`, so fine cells `fc .. fc + f − 1`
//! cover coarse cell `c` exactly — also in floating point: the widths `π/N`
//! and `π/(fN)` differ by a power of two, so the edges `c·(π/N)` and
//! `fc·(π/(fN))` round to the same number — and every fine cell is widened by the same
//! 1e-12 rad ([`super::precompute::CELL_WIDENING`]) as the coarse one: the
//! union of the widened fine cells contains the widened coarse cell. Each
//! fine enclosure contains the function's values on its widened fine cell
//! (the precompute's proof), so their hull contains every value on the
//! widened coarse cell; so does the coarse enclosure; hence so does their
//! intersection. An empty intersection would contradict both proofs: it is
//! reported as an error, never stored.
//!
//! # Cost
//! A fine pass still builds every node's lists (parents merge children's),
//! but computes enclosures only for the refined clusters: on the 10⁴-leaf
//! canopy of README's known limits, depth 3 and factor 16 took 22 s of CPU
//! against 4 s for the whole unrefined precompute. Memory is
//! `7 × factor × N` f64 per refined cluster plus one batch of rows.

use mrvis_storage::{Circle, Enclosure};

use super::pass::base::{BaseCell, D_HI, P_HI, P_LO, R2_HI, R2_LO, TAU_HI, TAU_LO};
use super::pass::engine::{NodeLists, Pass, PassHook, Subrange};
use super::pass::geometry::SUBRANGES;
use super::precomputed::Precomputed;
use crate::MrvisError;
use crate::hierarchy::Hierarchy;

/// Parameters of [`refine_top`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct RefineParams {
    /// Refine the clusters at depth ≤ `depth` (the root has depth 0).
    pub depth: usize,
    /// Fine cells per coarse cell (a power of two ≥ 2; `factor × N ≤ 2^20`).
    pub factor: usize,
}

/// The most f64 values the fine rows of one refinement may hold (4 GiB).
pub const MAX_FINE_VALUES: usize = 1 << 29;

impl RefineParams {
    /// Checks the parameters against a coarse cell count `cells` (`factor`
    /// a power of two ≥ 2, `factor × cells ≤ 2^20`) and returns the fine
    /// cell count `factor × cells`.
    ///
    /// # Errors
    /// [`MrvisError::BadParameter`] naming the parameter.
    pub fn validate(&self, cells: usize) -> Result<usize, MrvisError> {
        let f = self.factor;
        if f < 2 || !f.is_power_of_two() {
            return Err(MrvisError::BadParameter {
                name: "refine factor",
                reason: format!("must be a power of two ≥ 2, found {f}"),
            });
        }
        cells
            .checked_mul(f)
            .filter(|&n| n <= 1 << 20)
            .ok_or_else(|| MrvisError::BadParameter {
                name: "refine factor",
                reason: format!("{cells} cells × {f} exceeds 2^20 fine cells"),
            })
    }
}

impl Default for RefineParams {
    /// The top four levels (15 clusters) on 16 fine cells per cell.
    fn default() -> Self {
        Self {
            depth: 3,
            factor: 16,
        }
    }
}

/// The refine driver of the pass engine: the base rows of the kept nodes
/// only, one chain part per sub-range (the chain sums are not used here, and
/// R2, hence D's cap, is boxed over [`SUBRANGES`] parts per cell instead of
/// the precompute's `CHAIN_PARTS`: valid, marginally looser, by about
/// 0.03 % on R2).
struct RefineHook<'a> {
    /// Node id → slot in `keep`, `usize::MAX` if not kept.
    slot: Vec<usize>,
    keep: &'a [u32],
    /// Per kept node, per-cell rows `[τ̄ lo, τ̄ hi, R2 lo, R2 hi, D hi, |P| lo, |P| hi]`.
    out: Vec<[Vec<f64>; 7]>,
}

impl PassHook for RefineHook<'_> {
    type Cell = BaseCell;

    fn wants(&self, id: usize) -> bool {
        self.slot[id] != usize::MAX
    }

    fn begin_cell(&self, _c: usize) -> BaseCell {
        BaseCell::new(self.keep.len(), SUBRANGES)
    }

    fn begin_subrange(&self, cell: &mut BaseCell, sub: &Subrange<'_>) {
        cell.begin_subrange(sub);
    }

    fn visit(&self, cell: &mut BaseCell, sub: &Subrange<'_>, node: &NodeLists<'_>) {
        cell.record(self.slot[node.id], sub, node);
    }

    fn collect(&mut self, first: usize, cells: Vec<BaseCell>) {
        for (ci, cell) in cells.iter().enumerate() {
            for (k, dst) in self.out.iter_mut().enumerate() {
                let o = cell.row(k);
                let r = [
                    o[TAU_LO], o[TAU_HI], o[R2_LO], o[R2_HI], o[D_HI], o[P_LO], o[P_HI],
                ];
                for (slot, v) in dst.iter_mut().enumerate() {
                    v[first + ci] = r[slot];
                }
            }
        }
    }
}

/// The base enclosures `(τ̄, R2, D, |P|)` of the nodes `keep` over the cells
/// of `domain`, from the same affine passes as the precompute (no R1
/// ladder): `out[k]` holds, for `keep[k]`, the per-cell rows
/// `[τ̄ lo, τ̄ hi, R2 lo, R2 hi, D hi, |P| lo, |P| hi]`. Every node's lists
/// are still built (parents merge their children's), so the cost is that of
/// a full pass per cell; only the kept rows are stored. `progress(done,
/// total)` is called after each cell.
pub(crate) fn base_rows(
    h: &Hierarchy,
    domain: &Circle,
    keep: &[u32],
    progress: Option<&(dyn Fn(usize, usize) + Sync)>,
) -> Vec<[Vec<f64>; 7]> {
    let n = domain.cells();
    let pass = Pass::new(h);
    let mut slot = vec![usize::MAX; pass.nodes()];
    for (s, &id) in keep.iter().enumerate() {
        slot[id as usize] = s;
    }
    let mut hook = RefineHook {
        slot,
        keep,
        out: keep
            .iter()
            .map(|_| std::array::from_fn(|_| vec![0.0; n]))
            .collect(),
    };
    pass.run(domain, progress, &mut hook);
    hook.out
}

/// `(min, max)` of `lo`/`hi` over each run of `factor` fine cells, or
/// `None` if a value is not finite (`f64::min` would skip a NaN and leave a
/// hull that is too tight).
fn hull_per_coarse(lo: &[f64], hi: &[f64], factor: usize) -> Option<(Vec<f64>, Vec<f64>)> {
    if !lo.iter().chain(hi).all(|v| v.is_finite()) {
        return None;
    }
    Some(
        lo.chunks(factor)
            .zip(hi.chunks(factor))
            .map(|(l, u)| {
                (
                    l.iter().copied().fold(f64::INFINITY, f64::min),
                    u.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                )
            })
            .unzip(),
    )
}

/// `coarse ∩ hull(fine lo, fine hi)` per coarse cell (module docs: both
/// contain the truth).
fn intersect(
    coarse: &Enclosure<Circle>,
    fine_lo: &[f64],
    fine_hi: &[f64],
    factor: usize,
    what: &str,
    node: u32,
) -> Result<Enclosure<Circle>, MrvisError> {
    let (lo, hi) = hull_per_coarse(fine_lo, fine_hi, factor).ok_or_else(|| {
        MrvisError::BadGeometry(format!(
            "refined {what} of node {node} has a non-finite fine enclosure"
        ))
    })?;
    let (cl, ch) = (coarse.lo(), coarse.hi());
    let mut nl = Vec::with_capacity(cl.len());
    let mut nh = Vec::with_capacity(ch.len());
    for c in 0..cl.len() {
        let (l, u) = (cl[c].max(lo[c]), ch[c].min(hi[c]));
        // Both sides are finite (Enclosure and hull_per_coarse check it).
        if l > u {
            return Err(MrvisError::BadGeometry(format!(
                "refined {what} of node {node} is empty on cell {c} ([{}, {}] ∩ [{}, {}]): \
                 an enclosure is wrong",
                cl[c], ch[c], lo[c], hi[c]
            )));
        }
        nl.push(l);
        nh.push(u);
    }
    Ok(Enclosure::try_new(*coarse.domain(), nl, nh)?)
}

/// Tightens the base enclosures of the top clusters of `pre` (module docs).
/// Returns the ids of the refined clusters. `progress(done, total)` counts
/// fine cells.
///
/// # Errors
/// [`MrvisError::BadParameter`] if `factor` is not a power of two ≥ 2, the
/// fine cell count exceeds 2^20, the fine rows would exceed
/// [`MAX_FINE_VALUES`], or `pre` does not fit `h` (node count, domain: a
/// same-sized hierarchy of another scene is not detected);
/// [`MrvisError::BadGeometry`] if a refined enclosure came out empty (a bug).
pub fn refine_top(
    h: &Hierarchy,
    pre: &mut Precomputed,
    params: RefineParams,
    progress: Option<&(dyn Fn(usize, usize) + Sync)>,
) -> Result<Vec<u32>, MrvisError> {
    let f = params.factor;
    let fine_cells = params.validate(pre.cells)?;
    if pre.clusters.len() != h.len() || pre.domain != Circle::half_turn(pre.cells)? {
        return Err(MrvisError::BadParameter {
            name: "precomputed",
            reason: format!(
                "{} clusters for a hierarchy of {} nodes",
                pre.clusters.len(),
                h.len()
            ),
        });
    }
    let fine = Circle::half_turn(fine_cells)?;
    let keep = h.top_nodes(params.depth);
    if keep.len().saturating_mul(7 * fine_cells) > MAX_FINE_VALUES {
        return Err(MrvisError::BadParameter {
            name: "refine depth",
            reason: format!(
                "{} clusters × {fine_cells} fine cells need more than {} GiB of rows; \
                 lower --refine-top or --refine-factor",
                keep.len(),
                (MAX_FINE_VALUES * 8) >> 30
            ),
        });
    }
    let rows = base_rows(h, &fine, &keep, progress);
    // Everything is computed before anything is replaced: an error leaves
    // `pre` as it was.
    let mut refined = Vec::with_capacity(keep.len());
    for (&id, r) in keep.iter().zip(&rows) {
        let [tl, th, rl, rh, dh, pl, ph] = r;
        let c = &pre.clusters[id as usize];
        let zeros = vec![0.0; dh.len()];
        refined.push((
            id,
            intersect(&c.transmittance, tl, th, f, "τ̄", id)?,
            intersect(&c.r2, rl, rh, f, "R2", id)?,
            intersect(&c.discrepancy, &zeros, dh, f, "D", id)?,
            intersect(&c.projection_len, pl, ph, f, "|P|", id)?,
        ));
    }
    for (id, tau, r2, d, p) in refined {
        let c = &mut pre.clusters[id as usize];
        c.transmittance = tau;
        c.r2 = r2;
        c.discrepancy = d;
        c.projection_len = p;
    }
    Ok(keep)
}
