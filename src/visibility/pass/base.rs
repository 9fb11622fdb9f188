//! The base enclosures of one node over one sub-range — `τ̄`, `R2`, `D`,
//! `|P|`, the blocked-length extremes and the chain sums of the R1 ladder —
//! from its outer and inner affine lists (docs/design.md §2.3 "Angular
//! enclosures", module docs of [`crate::visibility::precompute`]), written
//! into or combined with the node's row of the cell. Shared by the
//! precompute and the refine drivers.

use super::engine::{NodeLists, Subrange};
use super::geometry::{CELL_WIDENING, SUBRANGES, half_width_affine};
use crate::rounding::{down, fmax, fmin, up};
use crate::visibility::affine::{max_window_at, measure_affine, part_spread};
use crate::visibility::enclosure::{r2_bounds, transmittance_bounds};

// Slots of the per-node, per-cell row.
pub(crate) const TAU_LO: usize = 0;
pub(crate) const TAU_HI: usize = 1;
pub(crate) const R2_LO: usize = 2;
pub(crate) const R2_HI: usize = 3;
pub(crate) const D_HI: usize = 4;
pub(crate) const P_LO: usize = 5;
pub(crate) const P_HI: usize = 6;
pub(crate) const BO_MAX: usize = 7;
pub(crate) const BI_MIN: usize = 8;
/// First of the `parts` chain sums `H_q` of the cell.
pub(crate) const H_BASE: usize = 9;

/// The length of a node's row with `parts` chain parts per cell.
pub(crate) const fn row_len(parts: usize) -> usize {
    H_BASE + parts
}

/// The chain part boundaries of one sub-range of half-width `h` cut into
/// `per` parts, as offsets `Δ` from its mid-angle; interior ones widened by
/// 1e-12 on both sides.
pub(crate) fn part_bounds(h: f64, per: usize) -> Vec<(f64, f64)> {
    (0..per)
        .map(|k| {
            let a = if k == 0 {
                -h
            } else {
                -h + 2.0 * h * k as f64 / per as f64 - CELL_WIDENING
            };
            let b = if k + 1 == per {
                h
            } else {
                -h + 2.0 * h * (k + 1) as f64 / per as f64 + CELL_WIDENING
            };
            (a, b)
        })
        .collect()
}

/// Computes node `node`'s base enclosures over the sub-range `sub` of a
/// cell cut into `parts` chain parts (`bounds` = [`part_bounds`] of the
/// sub-range) and writes them into its row `o` (the first sub-range) or
/// combines them with the row's (the others); fills the chain sums of the
/// sub-range's parts.
pub(crate) fn record(
    sub: &Subrange<'_>,
    node: &NodeLists<'_>,
    bounds: &[(f64, f64)],
    parts: usize,
    o: &mut [f64],
) {
    let (frame, range) = (sub.frame, sub.range);
    let h = frame.h;
    let g = node.geom;
    let m = g.margin;
    let first = sub.first();
    let part0 = sub.index * (parts / SUBRANGES);
    let (outer, inner) = (node.outer, node.inner);
    let slack = node.slack();
    // Static projection bounds (exact extremes) and affine ones.
    let (rmin, rmax) = range.half_width_range(g.extent);
    let pmin = down(2.0 * (rmin - m)).max(0.0);
    let pmax = up(2.0 * (rmax + m));
    // Blocked-length bounds: affine in Δ, extremes at ±h.
    let (bo0, bo1) = measure_affine(outer);
    let (bi0, bi1) = measure_affine(inner);
    let bo_ends = [up(bo0 - bo1 * h + slack), up(bo0 + bo1 * h + slack)];
    let bi_ends = [
        down(bi0 - bi1 * h - slack).max(0.0),
        down(bi0 + bi1 * h - slack).max(0.0),
    ];
    let bo_max = fmin(fmax(bo_ends[0], bo_ends[1]), pmax);
    let bi_min = fmin(bi_ends[0], bi_ends[1]);
    // Affine bounds of |P(θ_m + Δ)| (None only for N = 1).
    let half_aff = half_width_affine(frame, range, g.extent);
    let p_aff = half_aff.map(|(l0, l1, h0, h1)| {
        (
            move |d: f64| 2.0 * (l0 + l1 * d) - 2.0 * m,
            move |d: f64| 2.0 * (h0 + h1 * d) + 2.0 * m,
        )
    });
    // τ̄: static box bounds, tightened by the affine ratios (monotone in Δ).
    let (mut tau_lo, mut tau_hi) = transmittance_bounds(bo_max, bi_min, pmin, pmax);
    if let Some((plo, phi)) = &p_aff {
        let (plo, phi) = ([plo(-h), plo(h)], [phi(-h), phi(h)]);
        if plo[0] > 0.0 && plo[1] > 0.0 {
            let ratio = fmax(bo_ends[0] / plo[0], bo_ends[1] / plo[1]);
            tau_lo = fmax(tau_lo, down(1.0 - ratio).max(0.0));
        }
        if phi[0] > 0.0 && phi[1] > 0.0 {
            let ratio = fmin(bi_ends[0] / phi[0], bi_ends[1] / phi[1]);
            tau_hi = fmin(tau_hi, up(1.0 - ratio).min(1.0));
        }
        tau_lo = fmin(tau_lo, tau_hi);
    }
    // R2 over each chain part: the (B, P) box of the part (affine extremes at its ends).
    let mut r2 = (f64::INFINITY, 0.0f64);
    for &(a, b) in bounds {
        let bo_p = fmin(
            fmax(up(bo0 + bo1 * a + slack), up(bo0 + bo1 * b + slack)),
            pmax,
        );
        let bi_p = fmin(
            down(bi0 + bi1 * a - slack).max(0.0),
            down(bi0 + bi1 * b - slack).max(0.0),
        );
        let (plo_p, phi_p) = match &p_aff {
            Some((plo, phi)) => (
                fmax(fmin(plo(a), plo(b)), pmin),
                fmin(fmax(phi(a), phi(b)), pmax),
            ),
            None => (pmin, pmax),
        };
        let part = r2_bounds(bo_p, bi_p, plo_p, phi_p);
        r2 = (fmin(r2.0, part.0), fmax(r2.1, part.1));
    }
    // D: Kadane at both ends of the cell (convex in Δ, module docs of affine).
    let fbar_hi = 1.0 - tau_lo;
    let fbar_lo = 1.0 - tau_hi;
    let rm = rmax + m;
    let mut d = 0.0f64;
    for e in [-h, h] {
        d = fmax(
            d,
            max_window_at(inner, e, Some((-rm, rm)), fbar_hi - 1.0, fbar_hi),
        );
        d = fmax(d, max_window_at(outer, e, None, 1.0 - fbar_lo, -fbar_lo));
    }
    let d = up(fmin(d, r2.1 * r2.1) + slack);
    if first {
        o[TAU_LO] = tau_lo;
        o[TAU_HI] = tau_hi;
        o[R2_LO] = r2.0;
        o[R2_HI] = r2.1;
        o[D_HI] = d;
        o[P_LO] = pmin;
        o[P_HI] = pmax;
        o[BO_MAX] = bo_max;
        o[BI_MIN] = bi_min;
    } else {
        o[TAU_LO] = fmin(o[TAU_LO], tau_lo);
        o[TAU_HI] = fmax(o[TAU_HI], tau_hi);
        o[R2_LO] = fmin(o[R2_LO], r2.0);
        o[R2_HI] = fmax(o[R2_HI], r2.1);
        o[D_HI] = fmax(o[D_HI], d);
        o[P_LO] = fmin(o[P_LO], pmin);
        o[P_HI] = fmax(o[P_HI], pmax);
        o[BO_MAX] = fmax(o[BO_MAX], bo_max);
        o[BI_MIN] = fmin(o[BI_MIN], bi_min);
    }
    for (k, &(a, b)) in bounds.iter().enumerate() {
        o[H_BASE + part0 + k] = up(part_spread(outer, inner, a, b) + 2.0 * slack);
    }
}

/// The base rows of one cell for a set of nodes (one row per slot), and the
/// chain part boundaries of the sub-range being walked.
pub(crate) struct BaseCell {
    parts: usize,
    out: Vec<f64>,
    bounds: Vec<(f64, f64)>,
}

impl BaseCell {
    /// Zeroed rows for `slots` nodes with `parts` chain parts per cell (a
    /// multiple of [`SUBRANGES`]).
    pub(crate) fn new(slots: usize, parts: usize) -> Self {
        Self {
            parts,
            out: vec![0.0; slots * row_len(parts)],
            bounds: Vec::new(),
        }
    }

    /// Prepares the chain part boundaries of the sub-range `sub`.
    pub(crate) fn begin_subrange(&mut self, sub: &Subrange<'_>) {
        self.bounds = part_bounds(sub.frame.h, self.parts / SUBRANGES);
    }

    /// Records `node` over `sub` into the row of `slot` ([`record`]).
    pub(crate) fn record(&mut self, slot: usize, sub: &Subrange<'_>, node: &NodeLists<'_>) {
        let row = row_len(self.parts);
        record(
            sub,
            node,
            &self.bounds,
            self.parts,
            &mut self.out[slot * row..(slot + 1) * row],
        );
    }

    /// The row of `slot`.
    pub(crate) fn row(&self, slot: usize) -> &[f64] {
        let row = row_len(self.parts);
        &self.out[slot * row..(slot + 1) * row]
    }
}
