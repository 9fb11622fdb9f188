//! docs/design.md §2.7: bounds from stored (conservative) values are never below
//! the bounds from the exact enclosures (`Enclosure<Circle>` as backend), for
//! every backend and both bound forms, on random configurations; and each
//! cluster's bound holds against the exact reference on its occluders.

#[path = "support/eval.rs"]
mod eval_support;

use eval_support::{BACKENDS, KINDS, case, exact_and_coded, store_params};
use mrvis::formfactor::exact_form_factor;
use mrvis::formfactor::{BoundForm, cluster_bound};
use proptest::prelude::*;

fn check(kind: usize, seed: u64, n: usize) -> Result<usize, TestCaseError> {
    let (scene, s1, s2) = case(KINDS[kind], seed, n);
    let params = store_params("exact", 64, 4);
    let (prepared, exact, stored) = exact_and_coded(&scene, &params, &BACKENDS);
    let h = &prepared.hierarchy;
    let mut checked = 0;
    for id in 0..h.len() as u32 {
        let occ = h.occluders_of(id);
        let truth = if occ.len() <= 40 {
            Some(exact_form_factor(s1, s2, occ).unwrap().form_factor)
        } else {
            None
        };
        for form in [BoundForm::Tight, BoundForm::Paper] {
            let Some(be) = cluster_bound(&exact, s1, s2, id, form).unwrap() else {
                continue;
            };
            if let Some(t) = truth {
                let err = (be.estimate - t).abs();
                prop_assert!(
                    err <= be.error + 1e-12,
                    "exact values, {form}, node {id}: {err:e} > {:e}",
                    be.error
                );
            }
            for (name, st) in &stored {
                let b = cluster_bound(st, s1, s2, id, form).unwrap().unwrap();
                prop_assert!(
                    b.error >= be.error,
                    "{name} {form} node {id}: stored bound {:e} < exact-values bound {:e}",
                    b.error,
                    be.error
                );
                if let Some(t) = truth {
                    let err = (b.estimate - t).abs();
                    prop_assert!(
                        err <= b.error + 1e-12,
                        "{name} {form} node {id}: {err:e} > {:e}",
                        b.error
                    );
                }
                checked += 1;
            }
        }
    }
    Ok(checked)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(6))]

    #[test]
    fn stored_bounds_dominate_exact_value_bounds(kind in 0usize..5, seed in any::<u64>(), n in 10usize..80) {
        check(kind, seed, n)?;
    }
}

#[test]
fn checks_many_clusters_at_fixed_seeds() {
    let mut total = 0;
    for k in 0..5 {
        total += check(k, 40 + k as u64, 60).unwrap();
    }
    assert!(
        total > 100,
        "only {total} (cluster, backend, form) checks ran"
    );
}
