//! A profiled cluster whose profile bound does not fit ε: its widest
//! angular pieces are swept exactly (docs/design.md §8.4). The answer stays
//! honest against the exact reference, fits ε, and comes from the root
//! without a full exact sweep when ε is just below the profile's floor.

#[path = "support/eval.rs"]
mod eval_support;

use eval_support::{KINDS, canopy, case, seg, store_params};
use mrvis::formfactor::{BoundForm, EvalParams, evaluate, exact_form_factor, profile_bound};
use mrvis::stored::{StoreParams, StoredHierarchy, build_stored};
use mrvis::visibility::profile::ProfileParams;
use mrvis::{AnyFunction, DVec2, Scene, Segment};

/// The exact reference's documented accuracy.
const REFERENCE_ACCURACY: f64 = 1e-12;

fn profiled(bins: usize, factor: usize) -> StoreParams {
    let mut p = store_params("dense", 64, 4);
    p.profile = Some(ProfileParams {
        depth: 0,
        bins,
        factor,
    });
    p
}

/// The root's profile bound for the pair, if the root is between the
/// supporting lines and profiled.
fn root_profile_bound(
    stored: &StoredHierarchy<AnyFunction>,
    s1: Segment,
    s2: Segment,
) -> Option<f64> {
    profile_bound(stored, s1, s2, stored.root())
        .unwrap()
        .map(|b| b.error)
}

#[test]
fn just_below_the_profile_floor_the_root_answers_with_a_few_exact_arcs() {
    let scene = Scene {
        occluders: canopy(3, 2000, DVec2::new(-3.0, 1.0), DVec2::new(3.0, 1.5), 0.01),
    };
    let stored = build_stored(&scene, &profiled(128, 16), None).unwrap();
    let (s1, s2) = (seg(-1.0, 0.0, 1.0, 0.0), seg(1.0, 3.0, -1.0, 3.0));
    let truth = exact_form_factor(s1, s2, &scene.occluders)
        .unwrap()
        .form_factor;
    let floor = root_profile_bound(&stored, s1, s2).expect("the root is profiled and inside");
    let eps = 0.9 * floor;
    let r = evaluate(&stored, s1, s2, &EvalParams::new(eps, BoundForm::Tight)).unwrap();
    assert!(
        (r.form_factor - truth).abs() <= r.bound + REFERENCE_ACCURACY,
        "{} ± {} vs {truth}",
        r.form_factor,
        r.bound
    );
    assert!(r.bound <= eps, "bound {} > ε {eps}", r.bound);
    assert!(r.stats.profile_exact_arcs > 0, "{:?}", r.stats);
    assert_eq!(
        (r.stats.clusters_visited, r.stats.h_exact),
        (1, 0),
        "{:?}",
        r.stats
    );
    // Far below the floor the swept share would exceed its cap: the
    // evaluator refines as without the profile, still honestly.
    let tight = EvalParams::new(1e-4 * floor, BoundForm::Tight);
    let r = evaluate(&stored, s1, s2, &tight).unwrap();
    assert_eq!(r.stats.profile_exact_arcs, 0, "{:?}", r.stats);
    assert!((r.form_factor - truth).abs() <= r.bound + REFERENCE_ACCURACY);
}

#[test]
fn exact_arcs_keep_the_contract_on_random_scenes() {
    let mut mixed = 0;
    for seed in 0..24u64 {
        let kind = KINDS[seed as usize % KINDS.len()];
        let (scene, s1, s2) = case(
            kind,
            seed.wrapping_mul(0x9E37_79B9),
            60 + 20 * seed as usize,
        );
        let reference = exact_form_factor(s1, s2, &scene.occluders).unwrap();
        if reference.unoccluded <= 1e-3 {
            continue;
        }
        let bins = [16, 64, 256][seed as usize % 3];
        let factor = [1, 4, 8][(seed as usize / 3) % 3];
        let stored = build_stored(&scene, &profiled(bins, factor), None).unwrap();
        let Some(floor) = root_profile_bound(&stored, s1, s2) else {
            continue;
        };
        for share in [0.95, 0.7, 0.4] {
            let eps = share * floor;
            let r = evaluate(&stored, s1, s2, &EvalParams::new(eps, BoundForm::Tight)).unwrap();
            let err = (r.form_factor - reference.form_factor).abs();
            assert!(
                err <= r.bound + REFERENCE_ACCURACY,
                "{kind:?} seed {seed} at {share} × floor: |F̂ − F| = {err:e} > {:e} ({:?})",
                r.bound,
                r.stats
            );
            assert!(
                r.bound <= eps,
                "{kind:?} seed {seed}: bound {:e} > ε {eps:e}",
                r.bound
            );
            if r.stats.profile_exact_arcs > 0 {
                mixed += 1;
            }
        }
    }
    // The path under test was taken, not only the fallbacks around it.
    assert!(mixed >= 5, "exact arcs used in only {mixed} answers");
}
