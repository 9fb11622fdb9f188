//! Tightness of the bounds: for clusters of a prepared
//! hierarchy and query pairs, the ratio of the reported bound to the true
//! error of replacing the cluster by its stored `τ̄`, per backend and bound
//! form, and the bound inflation (bound from stored values ÷ bound from the
//! exact enclosures, docs/design.md §5 "What matters is inflation").
//!
//! The true error of cluster `C` is `|F̂_C − F_C|` with `F_C` from the exact
//! reference on `C`'s occluders ([`exact_form_factor`]).
//!
//! # Measured (2026-12-12, `paper` scene: 300 leaves, 256 cells, leaf size 8)
//!
//! Every cluster between the supporting lines of S1 and S2, for the paper
//! pair and three other pairs (two tilted, one across), clusters of at most
//! 400 occluders (428 samples with a true error above 1e-10):
//!
//! | backend | bytes | tight: median / worst bound÷error | paper: median / worst | inflation tight: median / worst | paper: median / worst |
//! |---|---|---|---|---|---|
//! | exact (enclosures) | 4 702 302 | 6.33 / 7 826 | 41.9 / 39 473 | 1 / 1 | 1 / 1 |
//! | dense (8-bit) | 380 746 | 6.45 / 49 930 | 41.9 / 14 008 | 1.011 / 1.050 | 1.001 / 1.005 |
//! | dense-f32 | 1 330 579 | 6.33 / 7 825 | 41.9 / 39 474 | 1.000 / 1.000 | 1.000 / 1.000 |
//! | haar | 240 555 | 6.50 / 1 078 | 42.0 / 13 303 | 1.023 / 1.099 | 1.006 / 1.038 |
//! | daubechies | 195 207 | 6.48 / 5 734 | 42.3 / 112 173 | 1.022 / 1.084 | 1.006 / 1.037 |
//! | harmonic | 205 588 | 6.50 / 24 080 | 42.0 / 44 129 | 1.022 / 1.107 | 1.004 / 1.034 |
//!
//! No violation in any row; the smallest bound÷error is 1.02 (tight) and 7.65
//! (paper), the smallest inflation 1.000. The worst ratios come from clusters
//! whose true error is tiny (the bound is dominated by the `τ̄` enclosure
//! width). The paper form is about 6.6× looser than the tight form at the
//! median. Storage costs at most 11 % of bound (median 1–2 %): on this scene
//! the bytes are cheap in tightness, and the bound is limited by the
//! precomputed enclosures, not by compression.
//!
//! Reproduce with a program calling [`tightness`] on
//! `mrvis::stored::prepare(&generate::paper(&Default::default())?.scene, …)`
//! with the backends `exact, dense, dense-f32, haar, daubechies, harmonic`.
//!
//! # Where the method fails (measured, documented)
//!
//! - **Correlated siblings** (the paper's Fig. 2 grille; stacked halves of a
//!   canopy): the correlation interval `[ε̲12, ε̂12]` is wide, recombination is
//!   refused and HFormFactor runs; its product bound has no cancellation, so it
//!   only certifies cuts made of leaves — on a grille the whole cut is exact
//!   leaves and the product is integrated exactly (error ~1e-17). Below about
//!   10 % of F0 on canopies the evaluator therefore ends in exact sweeps of whole
//!   subtrees: correct, certified, but no faster than the exact reference.
//! - **Large clusters of small occluders**: the per-cell enclosure of `τ̄` from
//!   outer/inner unions is about `radius × cell width × occluders / |P|` wide,
//!   which exceeds 1 for clusters much larger than their leaves; their BVE then
//!   never passes. On the 10⁴-leaf bench canopy this confines acceptance to
//!   near-leaf clusters, and the evaluator runs at the speed of the exact
//!   reference (`benches/evaluator.rs`).
//! - **Near-contact occluders** (leaves touching or crossing S1): clusters
//!   there straddle the supporting line of S1, are descended and clipped at the
//!   leaves; results stay within bound (tested in `tests/eval_contract.rs`).
//! - **Step-rich functions under the harmonic backend**: the harmonic codec
//!   meets its slack targets with more coefficients (or falls back, see
//!   [`crate::stored::encode_robust`]); measured inflation stays ≤ 1.11 here.

use mrvis_storage::AnyFunction;
use mrvis_storage::{Circle, Enclosure};
use serde::{Deserialize, Serialize};

use super::params::BoundForm;
use super::probes::cluster_bound;
use crate::formfactor::exact::reference::exact_form_factor;
use crate::stored::{Prepared, StoreParams, StoredHierarchy, encode_prepared, exact_prepared};
use crate::{MrvisError, Segment};

/// One row of the tightness report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TightnessRow {
    /// Backend label (the caller's name for the parameter set).
    pub backend: String,
    /// Bound form.
    pub bound_form: BoundForm,
    /// Serialised bytes of all stored functions.
    pub bytes: usize,
    /// (cluster, pair) samples with a true error above the noise floor.
    pub samples: usize,
    /// Median of bound ÷ true error.
    pub median_ratio: f64,
    /// Largest bound ÷ true error (the loosest case).
    pub worst_ratio: f64,
    /// Smallest bound ÷ true error (must be ≥ 1: a value below is a violation).
    pub min_ratio: f64,
    /// Samples whose true error exceeded the bound (expected 0).
    pub violations: usize,
    /// Median of stored bound ÷ exact-values bound.
    pub median_inflation: f64,
    /// Largest stored bound ÷ exact-values bound.
    pub worst_inflation: f64,
    /// Smallest stored bound ÷ exact-values bound (≥ 1 by docs/design.md §2.7).
    pub min_inflation: f64,
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// True errors below this (absolute) are treated as noise and skipped in
/// the ratios (the exact reference is accurate to about 1e-12).
pub const TRUE_ERROR_FLOOR: f64 = 1e-10;

/// The tightness report for `backends` (label, store parameters) on the
/// clusters of `prepared` with at most `max_occluders` occluders, over the
/// `pairs` (each must be a pair [`crate::formfactor::exact::beam::Beam::new`] accepts).
///
/// # Errors
/// Codec, geometry and storage errors.
pub fn tightness(
    prepared: &Prepared,
    backends: &[(String, StoreParams)],
    pairs: &[(Segment, Segment)],
    max_occluders: usize,
) -> Result<Vec<TightnessRow>, MrvisError> {
    let h = &prepared.hierarchy;
    let base_params = backends
        .first()
        .map(|b| b.1.clone())
        .unwrap_or_else(|| StoreParams::new(mrvis_storage::CodecSpec::Exact));
    let exact: StoredHierarchy<Enclosure<Circle>> = exact_prepared(prepared, &base_params)?;
    // True F_C per (pair, node), computed once.
    let nodes: Vec<u32> = (0..h.len() as u32)
        .filter(|&id| h.node(id).len() <= max_occluders)
        .collect();
    let mut truth = Vec::with_capacity(pairs.len());
    for &(s1, s2) in pairs {
        let mut row = Vec::with_capacity(nodes.len());
        for &id in &nodes {
            row.push(exact_form_factor(s1, s2, h.occluders_of(id))?.form_factor);
        }
        truth.push(row);
    }
    let mut rows = Vec::new();
    for (label, params) in backends {
        let stored: StoredHierarchy<AnyFunction> = encode_prepared(prepared, params, None)?;
        for form in [BoundForm::Tight, BoundForm::Paper] {
            let (mut ratios, mut infl, mut violations) = (Vec::new(), Vec::new(), 0usize);
            for (p, &(s1, s2)) in pairs.iter().enumerate() {
                for (k, &id) in nodes.iter().enumerate() {
                    let Some(b) = cluster_bound(&stored, s1, s2, id, form)? else {
                        continue;
                    };
                    let Some(be) = cluster_bound(&exact, s1, s2, id, form)? else {
                        continue;
                    };
                    let err = (b.estimate - truth[p][k]).abs();
                    if err > b.error + 1e-12 {
                        violations += 1;
                    }
                    if err > TRUE_ERROR_FLOOR {
                        ratios.push(b.error / err);
                    }
                    if be.error > TRUE_ERROR_FLOOR {
                        infl.push(b.error / be.error);
                    }
                }
            }
            let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
            let max = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            rows.push(TightnessRow {
                backend: label.clone(),
                bound_form: form,
                bytes: stored.function_bytes(),
                samples: ratios.len(),
                worst_ratio: max(&ratios),
                min_ratio: min(&ratios),
                median_ratio: median(&mut ratios),
                violations,
                worst_inflation: max(&infl),
                min_inflation: min(&infl),
                median_inflation: median(&mut infl),
            });
        }
    }
    Ok(rows)
}
