//! Property tests of the angular enclosures in random scenes: every
//! enclosure contains the exact value at many θ of its cell — edges, ± tiny
//! offsets and random interior points — for every cluster, and the R1 ladder
//! bounds every centred pair distance within its window.

use std::f64::consts::PI;

use mrvis::hierarchy::{BuildParams, Hierarchy, NodeId};
use mrvis::visibility::functions::{exact_values, r1_pair};
use mrvis::visibility::precompute::{PrecomputeParams, Precomputed, precompute};
use mrvis::visibility::slice::node_blocked_set;
use mrvis::{DVec2, Interval, MrvisError, Scene, Segment};
use proptest::prelude::*;

mod support;
use support::arb_leaf_scene;

/// A random grille: axis-aligned slats, the case of zero-width boxes.
fn grille(max: usize) -> impl Strategy<Value = Scene> {
    prop::collection::vec((0u8..8, 0u8..8, 1u8..4, any::<bool>()), 1..max).prop_map(|slats| Scene {
        occluders: slats
            .into_iter()
            .map(|(i, j, l, vertical)| {
                let p = DVec2::new(f64::from(i) * 0.5, f64::from(j) * 0.5);
                let d = f64::from(l) * 0.25;
                if vertical {
                    Segment::new(p, p + DVec2::new(0.0, d))
                } else {
                    Segment::new(p, p + DVec2::new(d, 0.0))
                }
            })
            .collect(),
    })
}

/// The angles tested in cell `c`: both edges exactly, edges ± 1e-13, and `extra` interior points.
fn cell_angles(pre: &Precomputed, c: usize, extra: &[f64]) -> Vec<f64> {
    let (a, b) = pre.domain.cell_range(c);
    let mut v = vec![
        a,
        b,
        a - 1e-13,
        a + 1e-13,
        b - 1e-13,
        b + 1e-13,
        0.5 * (a + b),
    ];
    v.extend(extra.iter().map(|u| a + (b - a) * u));
    v
}

fn within(lo: f64, x: f64, hi: f64) -> bool {
    lo <= x && x <= hi
}

/// Checks every function's enclosure at every angle of the selected cells, for every node.
fn check_containment(
    h: &Hierarchy,
    pre: &Precomputed,
    cells: &[usize],
    extra: &[f64],
) -> Result<(), TestCaseError> {
    for &c in cells {
        for theta in cell_angles(pre, c, extra) {
            for id in 0..h.len() as NodeId {
                let e = &pre.clusters[id as usize];
                let v = exact_values(h, id, theta);
                let ctx = || format!("node {id} cell {c} θ = {theta}: {v:?}");
                prop_assert!(
                    within(
                        e.transmittance.lo()[c],
                        v.transmittance,
                        e.transmittance.hi()[c]
                    ),
                    "τ̄ [{}, {}] {}",
                    e.transmittance.lo()[c],
                    e.transmittance.hi()[c],
                    ctx()
                );
                prop_assert!(
                    within(e.r2.lo()[c], v.r2, e.r2.hi()[c]),
                    "R2 [{}, {}] {}",
                    e.r2.lo()[c],
                    e.r2.hi()[c],
                    ctx()
                );
                prop_assert!(
                    within(e.discrepancy.lo()[c], v.discrepancy, e.discrepancy.hi()[c]),
                    "D [{}, {}] {}",
                    e.discrepancy.lo()[c],
                    e.discrepancy.hi()[c],
                    ctx()
                );
                prop_assert!(
                    within(
                        e.projection_len.lo()[c],
                        v.projection_len,
                        e.projection_len.hi()[c]
                    ),
                    "|P| [{}, {}] {}",
                    e.projection_len.lo()[c],
                    e.projection_len.hi()[c],
                    ctx()
                );
                // D's upper end bounds every window integral of τ − τ̄ directly too.
                let blocked = node_blocked_set(h, id, theta);
                let r = 0.5 * v.projection_len;
                for k in 0..8 {
                    let x = -r + 2.0 * r * f64::from(k) / 8.0;
                    let y = r - r * f64::from(k) / 16.0;
                    let w = Interval::new(x.min(y), x.max(y));
                    let inside: f64 = blocked.iter().map(|b| b.intersect(&w).len()).sum();
                    let g = (1.0 - v.transmittance) * w.len() - inside;
                    prop_assert!(
                        g.abs() <= e.discrepancy.hi()[c],
                        "window {:?}: {} > {}",
                        w,
                        g,
                        e.discrepancy.hi()[c]
                    );
                }
            }
        }
    }
    Ok(())
}

/// Checks the R1 ladder: for θ in cell `c` and `|θ′ − θ| ≤ δ_j`, `r1_pair ≤ hi`.
fn check_r1(
    h: &Hierarchy,
    pre: &Precomputed,
    cells: &[usize],
    us: &[(f64, f64)],
) -> Result<(), TestCaseError> {
    for &c in cells {
        let (a, b) = pre.domain.cell_range(c);
        for (j, &delta) in pre.r1_deltas.iter().enumerate() {
            // Pairs (θ, θ′) with θ in the cell and |θ′ − θ| ≤ δ_j, extremes included.
            let mut pairs = vec![
                (a, a - delta),
                (b, b + delta),
                (a, a + delta),
                (b, b - delta),
            ];
            for &(u, s) in us {
                let theta = a + (b - a) * u;
                pairs.extend([
                    (theta, theta + delta * s),
                    (theta, theta + delta),
                    (theta, theta - delta),
                ]);
            }
            {
                for (theta, theta2) in pairs {
                    for id in 0..h.len() as NodeId {
                        let d = r1_pair(h, id, theta, theta2);
                        let hi = pre.clusters[id as usize].r1[j].hi()[c];
                        prop_assert!(
                            d <= hi,
                            "node {} cell {} level {}: r1_pair({}, {}) = {} > {}",
                            id,
                            c,
                            j,
                            theta,
                            theta2,
                            d,
                            hi
                        );
                    }
                }
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(160))]

    #[test]
    fn canopy_enclosures_contain_exact_values(
        scene in arb_leaf_scene(150),
        leaf_size in 1usize..9,
        log_cells in 3u32..9,
        cells in prop::collection::vec(0.0..1.0f64, 3),
        extra in prop::collection::vec(0.0..1.0f64, 3),
        us in prop::collection::vec((0.0..1.0f64, -1.0..1.0f64), 2),
    ) {
        let h = Hierarchy::build(&scene, BuildParams { leaf_size }).unwrap();
        h.assert_well_formed();
        let n = 1usize << log_cells;
        let pre = precompute(&h, PrecomputeParams { cells: n, r1_levels: 4 }, None).unwrap();
        prop_assert_eq!(pre.clusters.len(), h.len());
        let mut cs: Vec<usize> = cells.iter().map(|u| ((u * n as f64) as usize).min(n - 1)).collect();
        cs.extend([0, n - 1]);
        check_containment(&h, &pre, &cs, &extra)?;
        check_r1(&h, &pre, &cs, &us)?;
    }

    #[test]
    fn grille_enclosures_contain_exact_values(
        scene in grille(30),
        leaf_size in 1usize..5,
        extra in prop::collection::vec(0.0..1.0f64, 2),
        us in prop::collection::vec((0.0..1.0f64, -1.0..1.0f64), 2),
    ) {
        let h = Hierarchy::build(&scene, BuildParams { leaf_size }).unwrap();
        h.assert_well_formed();
        let n = 16;
        let pre = precompute(&h, PrecomputeParams { cells: n, r1_levels: 3 }, None).unwrap();
        // The cells around θ = 0 and θ = π/2, where zero-width boxes have |P| = 0.
        let cs = [0, n / 2 - 1, n / 2, n - 1, 3];
        check_containment(&h, &pre, &cs, &extra)?;
        check_r1(&h, &pre, &cs, &us)?;
        for e in &pre.clusters {
            for enc in [&e.transmittance, &e.r2, &e.discrepancy, &e.projection_len].into_iter().chain(&e.r1) {
                prop_assert!(enc.lo().iter().chain(enc.hi()).all(|x| x.is_finite()));
            }
        }
    }
}

#[test]
fn default_resolution_on_a_fixed_canopy() {
    // N = 256, the default ladder, every cell of a 40-leaf canopy (seeded LCG).
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut rnd = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let occluders = (0..40)
        .map(|_| {
            let c = DVec2::new(4.0 * rnd(), 2.0 * rnd());
            let a = PI * rnd();
            let d = DVec2::new(a.cos(), a.sin()) * (0.05 + 0.3 * rnd());
            Segment::new(c - d, c + d)
        })
        .collect();
    let h = Hierarchy::build(&Scene { occluders }, BuildParams { leaf_size: 4 }).unwrap();
    h.assert_well_formed();
    let calls = std::sync::atomic::AtomicUsize::new(0);
    let progress = |done: usize, total: usize| {
        assert!(done >= 1 && done <= total && total == 256);
        calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    };
    let pre = precompute(&h, PrecomputeParams::default(), Some(&progress)).unwrap();
    assert_eq!(calls.into_inner(), 256);
    assert_eq!(pre.r1_deltas.len(), 6);
    assert!((pre.r1_deltas[0] - PI / 256.0).abs() < 1e-18);
    assert_eq!(pre.r1_level_for(PI / 256.0), Some(0));
    assert_eq!(pre.r1_level_for(1.5 * PI / 256.0), Some(1));
    assert_eq!(pre.r1_level_for(1.0), None);
    let cells: Vec<usize> = (0..256).step_by(5).collect();
    check_containment(&h, &pre, &cells, &[0.3, 0.77]).unwrap();
    check_r1(&h, &pre, &cells[..10], &[(0.4, 0.9)]).unwrap();
}

#[test]
fn bad_parameters_are_errors() {
    let h = Hierarchy::build(
        &Scene {
            occluders: vec![Segment::new(DVec2::ZERO, DVec2::ONE)],
        },
        BuildParams::default(),
    )
    .unwrap();
    for cells in [0, 3, 100, 1 << 21] {
        assert!(matches!(
            precompute(
                &h,
                PrecomputeParams {
                    cells,
                    r1_levels: 2
                },
                None
            ),
            Err(MrvisError::BadParameter { name: "cells", .. })
        ));
    }
    assert!(matches!(
        precompute(
            &h,
            PrecomputeParams {
                cells: 8,
                r1_levels: 25
            },
            None
        ),
        Err(MrvisError::BadParameter {
            name: "r1_levels",
            ..
        })
    ));
    // Tiny N: R1 windows wider than a half-turn stay valid.
    let pre = precompute(
        &h,
        PrecomputeParams {
            cells: 1,
            r1_levels: 4,
        },
        None,
    )
    .unwrap();
    assert_eq!(pre.clusters[0].r1.len(), 4);
}
