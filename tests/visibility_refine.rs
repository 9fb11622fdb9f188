//! Refined enclosures of the top of the hierarchy
//! (`mrvis::visibility::refine`): still contain the exact values at every
//! probed angle (cell edges, ±1e-13 around them, random interior angles),
//! never looser than the coarse ones, really tighter on a cluster of many
//! small leaves, bad parameters are errors, and the evaluator's contract
//! holds on a store built with them.

use std::f64::consts::PI;

use mrvis::formfactor::exact_form_factor;
use mrvis::formfactor::{BoundForm, EvalParams, evaluate};
use mrvis::hierarchy::{BuildParams, Hierarchy};
use mrvis::scene::rng::Rng;
use mrvis::stored::{StoreParams, build_stored};
use mrvis::visibility::functions::exact_values;
use mrvis::visibility::precompute::{PrecomputeParams, precompute};
use mrvis::visibility::refine::{RefineParams, refine_top};
use mrvis::{DVec2, MrvisError, Scene, Segment};
use proptest::prelude::*;

/// `n` leaves of length `len·[0.5, 1]` in `[-w/2, w/2] × [1, 1 + h]`.
fn canopy(n: usize, w: f64, h: f64, len: f64, seed: u64) -> Scene {
    let mut r = Rng::new(seed);
    let occluders = (0..n)
        .map(|_| {
            let c = DVec2::new(r.uniform(-0.5 * w, 0.5 * w), r.uniform(1.0, 1.0 + h));
            let a = r.uniform(0.0, PI);
            let d = DVec2::new(a.cos(), a.sin()) * (0.5 * len * r.uniform(0.5, 1.0));
            Segment::new(c - d, c + d)
        })
        .collect();
    Scene { occluders }
}

fn refined(
    scene: &Scene,
    cells: usize,
    params: RefineParams,
) -> (
    Hierarchy,
    mrvis::visibility::precompute::Precomputed,
    mrvis::visibility::precompute::Precomputed,
    Vec<u32>,
) {
    let h = Hierarchy::build(scene, BuildParams::default()).unwrap();
    let coarse = precompute(
        &h,
        PrecomputeParams {
            cells,
            r1_levels: 2,
        },
        None,
    )
    .unwrap();
    let mut fine = coarse.clone();
    let ids = refine_top(&h, &mut fine, params, None).unwrap();
    (h, coarse, fine, ids)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    #[test]
    fn refined_enclosures_contain_the_exact_values(
        seed in 0u64..1000,
        n in 20usize..300,
        depth in 0usize..4,
        factor_log in 1u32..4,
    ) {
        let scene = canopy(n, 3.0, 0.5, 0.03, seed);
        let params = RefineParams { depth, factor: 1 << factor_log };
        let (h, coarse, fine, ids) = refined(&scene, 32, params);
        let d = fine.domain;
        let mut rng = Rng::new(seed ^ 77);
        for &id in &ids {
            let (c0, f0) = (&coarse.clusters[id as usize], &fine.clusters[id as usize]);
            for c in 0..d.cells() {
                // Never looser than the coarse enclosure.
                prop_assert!(f0.transmittance.lo()[c] >= c0.transmittance.lo()[c]);
                prop_assert!(f0.transmittance.hi()[c] <= c0.transmittance.hi()[c]);
                prop_assert!(f0.discrepancy.hi()[c] <= c0.discrepancy.hi()[c]);
                let (a, b) = d.cell_range(c);
                // The cell's edges, their float neighbours on both sides and
                // points inside the 1e-12 widening (docs/design.md §6) belong to it.
                let mut angles = vec![
                    a,
                    b,
                    a.next_up(),
                    a.next_down(),
                    b.next_up(),
                    b.next_down(),
                    a + 1e-13,
                    a - 1e-13,
                    b - 1e-13,
                    b + 1e-13,
                    0.5 * (a + b),
                ];
                angles.extend((0..3).map(|_| rng.uniform(a, b)));
                for theta in angles {
                    let v = exact_values(&h, id, theta);
                    let e = f0;
                    prop_assert!(
                        e.transmittance.lo()[c] <= v.transmittance
                            && v.transmittance <= e.transmittance.hi()[c],
                        "node {} cell {} θ {}: τ̄ {} ∉ [{}, {}]", id, c, theta,
                        v.transmittance, e.transmittance.lo()[c], e.transmittance.hi()[c]
                    );
                    prop_assert!(e.r2.lo()[c] <= v.r2 && v.r2 <= e.r2.hi()[c]);
                    prop_assert!(
                        v.discrepancy <= e.discrepancy.hi()[c],
                        "node {} cell {} θ {}: D {} > {}", id, c, theta,
                        v.discrepancy, e.discrepancy.hi()[c]
                    );
                    prop_assert!(
                        e.projection_len.lo()[c] <= v.projection_len
                            && v.projection_len <= e.projection_len.hi()[c]
                    );
                }
            }
        }
    }
}

#[test]
fn refinement_tightens_a_large_cluster_of_small_leaves() {
    // 3000 leaves of length 0.004 in 4 × 0.6 at N = 64: the root's shadows
    // slide past each other many times per cell. Measured when written:
    // mean τ̄ width 0.467 → 0.029, mean D bound 0.746 → 0.185.
    let scene = canopy(3000, 4.0, 0.6, 0.004, 5);
    let (h, coarse, fine, ids) = refined(
        &scene,
        64,
        RefineParams {
            depth: 1,
            factor: 16,
        },
    );
    let [a, b] = h.node(h.root()).children.expect("an internal root");
    assert_eq!(ids, vec![h.root(), a, b], "the root and its two children");
    let width = |e: &mrvis_storage::Enclosure<mrvis_storage::Circle>| -> f64 {
        e.lo().iter().zip(e.hi()).map(|(l, u)| u - l).sum::<f64>() / e.lo().len() as f64
    };
    let mean_hi = |e: &mrvis_storage::Enclosure<mrvis_storage::Circle>| -> f64 {
        e.hi().iter().sum::<f64>() / e.hi().len() as f64
    };
    let (c, f) = (&coarse.clusters[0], &fine.clusters[0]);
    let (wc, wf) = (width(&c.transmittance), width(&f.transmittance));
    assert!(wf < 0.3 * wc, "root τ̄ width {wc} → {wf}");
    let (dc, df) = (mean_hi(&c.discrepancy), mean_hi(&f.discrepancy));
    assert!(df < 0.3 * dc, "root D bound {dc} → {df}");
}

#[test]
fn bad_refine_parameters_are_errors() {
    let scene = canopy(50, 2.0, 0.5, 0.05, 1);
    let h = Hierarchy::build(&scene, BuildParams::default()).unwrap();
    let mut pre = precompute(
        &h,
        PrecomputeParams {
            cells: 16,
            r1_levels: 0,
        },
        None,
    )
    .unwrap();
    for factor in [0, 1, 3, 1 << 20] {
        let r = refine_top(&h, &mut pre, RefineParams { depth: 1, factor }, None);
        assert!(
            matches!(r, Err(MrvisError::BadParameter { .. })),
            "factor {factor}: {r:?}"
        );
    }
    let other = Hierarchy::build(&canopy(200, 2.0, 0.5, 0.05, 2), BuildParams::default()).unwrap();
    let r = refine_top(&other, &mut pre, RefineParams::default(), None);
    assert!(matches!(r, Err(MrvisError::BadParameter { .. })), "{r:?}");
    // Checked before any precompute work in `prepare`.
    let mut p = StoreParams::new("dense".parse().unwrap());
    p.refine = Some(RefineParams {
        depth: 1,
        factor: 3,
    });
    let r = mrvis::stored::prepare(&scene, &p, None);
    assert!(
        matches!(
            r,
            Err(MrvisError::BadParameter {
                name: "refine factor",
                ..
            })
        ),
        "{:?}",
        r.err()
    );
}

#[test]
fn the_evaluator_contract_holds_on_a_refined_store() {
    for seed in 0..2u64 {
        let scene = canopy(300, 3.0, 0.5, 0.01, seed);
        let s1 = Segment::new(DVec2::new(-0.8, 0.0), DVec2::new(0.8, 0.0));
        let s2 = Segment::new(DVec2::new(0.9, 2.5), DVec2::new(-0.7, 2.5));
        let truth = exact_form_factor(s1, s2, &scene.occluders).unwrap();
        for codec in ["dense", "haar"] {
            let mut p = StoreParams::new(codec.parse().unwrap());
            p.cells = 64;
            p.refine = Some(RefineParams {
                depth: 2,
                factor: 8,
            });
            let stored = build_stored(&scene, &p, None).unwrap();
            for form in [BoundForm::Tight, BoundForm::Paper] {
                for pct in [0.5, 0.1, 0.01] {
                    let eps = pct * truth.unoccluded;
                    let r = evaluate(&stored, s1, s2, &EvalParams::new(eps, form)).unwrap();
                    let err = (r.form_factor - truth.form_factor).abs();
                    assert!(r.bound <= eps, "{codec} {form} ε {eps}: bound {}", r.bound);
                    assert!(
                        err <= r.bound,
                        "{codec} {form} ε {eps}: error {err} > {}",
                        r.bound
                    );
                }
            }
        }
    }
}

/// The refinement far from the origin: two leaves at coordinates ≈ 10⁷,
/// where an ulp (≈ 2e-9) exceeds an allowance relative to the cluster's
/// size alone: the box centre sits an ulp off the true midpoint, and such an
/// allowance lets the enclosures (plain at N = 256, refined at N = 8 × 32)
/// miss the exact values by ≈ 1e-9.
#[test]
fn enclosures_hold_at_coordinates_of_ten_million() {
    let scene = Scene {
        occluders: vec![
            Segment::new(
                DVec2::new(10000000.308505196, 9999999.823546132),
                DVec2::new(10000000.247066472, 10000000.010212777),
            ),
            Segment::new(
                DVec2::new(10000000.261452418, 9999999.960500043),
                DVec2::new(10000000.345707145, 10000000.048805173),
            ),
        ],
    };
    let h = Hierarchy::build(&scene, BuildParams { leaf_size: 1 }).unwrap();
    let check = |pre: &mrvis::visibility::precompute::Precomputed| {
        let d = pre.domain;
        for c in 0..d.cells() {
            let (a, b) = d.cell_range(c);
            for theta in [a, a.next_up(), 0.5 * (a + b), b.next_down(), b] {
                for id in 0..h.len() as u32 {
                    let v = exact_values(&h, id, theta);
                    let e = &pre.clusters[id as usize];
                    assert!(
                        e.transmittance.lo()[c] <= v.transmittance
                            && v.transmittance <= e.transmittance.hi()[c],
                        "N {} node {id} cell {c} θ {theta}: τ̄ {} ∉ [{}, {}]",
                        d.cells(),
                        v.transmittance,
                        e.transmittance.lo()[c],
                        e.transmittance.hi()[c]
                    );
                    assert!(
                        e.r2.lo()[c] <= v.r2 && v.r2 <= e.r2.hi()[c],
                        "R2 node {id} cell {c}"
                    );
                    assert!(
                        v.discrepancy <= e.discrepancy.hi()[c],
                        "D node {id} cell {c}"
                    );
                }
            }
        }
    };
    check(
        &precompute(
            &h,
            PrecomputeParams {
                cells: 256,
                r1_levels: 0,
            },
            None,
        )
        .unwrap(),
    );
    let mut pre = precompute(
        &h,
        PrecomputeParams {
            cells: 8,
            r1_levels: 0,
        },
        None,
    )
    .unwrap();
    refine_top(
        &h,
        &mut pre,
        RefineParams {
            depth: 0,
            factor: 32,
        },
        None,
    )
    .unwrap();
    check(&pre);
}

/// The file's meta says what its enclosures were built with, whatever the
/// parameters given to the encoder (a refined `Prepared` encoded with
/// unrefined parameters must not claim `refine: None`).
#[test]
fn the_meta_records_the_refinement_of_the_prepared_enclosures() {
    let scene = canopy(100, 2.0, 0.5, 0.02, 3);
    let mut p = StoreParams::new("dense".parse().unwrap());
    p.cells = 16;
    let r = RefineParams {
        depth: 1,
        factor: 4,
    };
    let mut refined_params = p.clone();
    refined_params.refine = Some(r);
    let prepared = mrvis::stored::prepare(&scene, &refined_params, None).unwrap();
    let stored = mrvis::stored::encode_prepared(&prepared, &p, None).unwrap();
    assert_eq!(stored.meta().refine, Some(r));
    let plain = mrvis::stored::prepare(&scene, &p, None).unwrap();
    let stored = mrvis::stored::encode_prepared(&plain, &refined_params, None).unwrap();
    assert_eq!(stored.meta().refine, None);
}
