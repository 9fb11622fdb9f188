//! Property tests of the exact per-direction functions in random scenes:
//! bottom-up equals direct, the opaque R2 identity, D bounds every window.

use std::f64::consts::PI;

use mrvis::hierarchy::{BuildParams, Hierarchy, NodeId};
use mrvis::visibility::functions::{exact_values, exact_values_all, r1_pair};
use mrvis::visibility::slice::{bottom_up_blocked_sets, measure, node_blocked_set};
use mrvis::{DVec2, Interval, Scene, Segment};
use proptest::prelude::*;

mod support;
use support::arb_leaf_scene;

/// `∫_w (τ − τ̄)` for the window `w = [x, y]` of the centred slice.
fn window_integral(blocked: &[Interval], tbar: f64, x: f64, y: f64) -> f64 {
    let w = Interval::new(x, y);
    let inside: f64 = blocked.iter().map(|b| b.intersect(&w).len()).sum();
    (1.0 - tbar) * w.len() - inside
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn bottom_up_equals_direct(scene in arb_leaf_scene(120), leaf_size in 1usize..9, thetas in prop::collection::vec(-4.0..4.0f64, 4)) {
        let h = Hierarchy::build(&scene, BuildParams { leaf_size }).unwrap();
        h.assert_well_formed();
        for &theta in &thetas {
            let sets = bottom_up_blocked_sets(&h, theta);
            let all = exact_values_all(&h, theta);
            for id in 0..h.len() as NodeId {
                let scale = 1e-12 * (1.0 + h.node(id).bbox.extent().length());
                let direct = node_blocked_set(&h, id, theta);
                let bu = &sets[id as usize];
                prop_assert!((measure(&direct) - measure(bu)).abs() <= scale);
                // Same set: the symmetric difference is (numerically) empty.
                let sd = mrvis::visibility::slice::symmetric_difference_measure(&direct, bu);
                prop_assert!(sd <= 2.0 * scale, "node {}: |Δ| = {}", id, sd);
                let v = exact_values(&h, id, theta);
                let w = all[id as usize];
                // |Δτ̄| = |Δ|B|| / |P|.
                let tol = 4.0 * scale / v.projection_len.max(scale);
                prop_assert!((v.transmittance - w.transmittance).abs() <= tol, "node {}: τ̄ {} vs {}", id, v.transmittance, w.transmittance);
                prop_assert!((v.r2 - w.r2).abs() <= 1e-6 * (1.0 + v.r2));
                prop_assert!((v.discrepancy - w.discrepancy).abs() <= 1e-9 * (1.0 + v.discrepancy));
            }
        }
    }

    #[test]
    fn r2_identity_and_discrepancy_windows(scene in arb_leaf_scene(80), leaf_size in 1usize..9, theta in 0.0..PI,
                                           windows in prop::collection::vec((0.0..1.0f64, 0.0..1.0f64), 20)) {
        let h = Hierarchy::build(&scene, BuildParams { leaf_size }).unwrap();
        h.assert_well_formed();
        for id in 0..h.len() as NodeId {
            let v = exact_values(&h, id, theta);
            prop_assert!(v.transmittance.is_finite() && v.r2.is_finite() && v.discrepancy.is_finite());
            prop_assert!((0.0..=1.0).contains(&v.transmittance));
            // Opaque identity R2² = |P| τ̄ (1 − τ̄) (docs/design.md §2.3), R2 computed from its definition.
            let p = v.projection_len;
            let ident = p * v.transmittance * (1.0 - v.transmittance);
            prop_assert!((v.r2 * v.r2 - ident).abs() <= 1e-12 * (1.0 + p), "{} vs {}", v.r2 * v.r2, ident);
            // D ≤ R2² (the cap used by the enclosure).
            prop_assert!(v.discrepancy <= ident + 1e-12 * (1.0 + p));
            let blocked = node_blocked_set(&h, id, theta);
            let r = 0.5 * p;
            let mut best = 0.0f64;
            for &(a, b) in &windows {
                let (x, y) = (-r + 2.0 * r * a.min(b), -r + 2.0 * r * a.max(b));
                let g = window_integral(&blocked, v.transmittance, x, y);
                prop_assert!(g.abs() <= v.discrepancy + 1e-12 * (1.0 + p), "window [{}, {}]: {} > D = {}", x, y, g, v.discrepancy);
                best = best.max(g.abs());
            }
            // D is attained by a window between interval ends.
            let mut ends: Vec<f64> = vec![-r, r];
            for b in &blocked {
                ends.push(b.lo.clamp(-r, r));
                ends.push(b.hi.clamp(-r, r));
            }
            let mut attained = 0.0f64;
            for (i, &x) in ends.iter().enumerate() {
                for &y in &ends[i..] {
                    attained = attained.max(window_integral(&blocked, v.transmittance, x.min(y), x.max(y)).abs());
                }
            }
            prop_assert!((attained - v.discrepancy).abs() <= 1e-12 * (1.0 + p), "D = {} but best window {}", v.discrepancy, attained);
            prop_assert!(best <= attained + 1e-12 * (1.0 + p));
        }
    }

    #[test]
    fn r1_pair_is_a_symmetric_metric(scene in arb_leaf_scene(60), t in 0.0..PI, d1 in -0.3..0.3f64, d2 in -0.3..0.3f64) {
        let h = Hierarchy::build(&scene, BuildParams::default()).unwrap();
        h.assert_well_formed();
        let root = h.root();
        let ab = r1_pair(&h, root, t, t + d1);
        let ba = r1_pair(&h, root, t + d1, t);
        let bc = r1_pair(&h, root, t + d1, t + d2);
        let ac = r1_pair(&h, root, t, t + d2);
        prop_assert!((ab - ba).abs() <= 1e-9);
        prop_assert!(ac <= ab + bc + 1e-7);
        prop_assert!(r1_pair(&h, root, t, t) <= 1e-7);
        // π-periodicity: both slices reflect together.
        prop_assert!((r1_pair(&h, root, t + PI, t + d1 + PI) - ab).abs() <= 1e-6);
    }
}

#[test]
fn single_occluder_and_axis_aligned_values() {
    // One segment at 45°: its box is a square of side 1/√2.
    let s = Segment::new(DVec2::new(0.0, 0.0), DVec2::new(1.0, 1.0));
    let h = Hierarchy::build(&Scene { occluders: vec![s] }, BuildParams::default()).unwrap();
    h.assert_well_formed();
    for k in 0..=64 {
        let theta = PI * f64::from(k) / 64.0;
        let v = exact_values(&h, 0, theta);
        let n = DVec2::new(theta.cos(), theta.sin());
        let expect_b = (n.x + n.y).abs();
        let expect_p = n.x.abs() + n.y.abs();
        assert!((v.projection_len - expect_p).abs() < 1e-14);
        assert!((v.transmittance - (1.0 - expect_b / expect_p)).abs() < 1e-14);
        assert!(v.r2.is_finite() && v.discrepancy.is_finite());
    }
    // A vertical slat at θ = 0: |P| = 0 and τ̄ is the limit 0 (the slat covers its box).
    let slat = Segment::new(DVec2::new(2.0, 0.0), DVec2::new(2.0, 1.0));
    let h = Hierarchy::build(
        &Scene {
            occluders: vec![slat],
        },
        BuildParams::default(),
    )
    .unwrap();
    let v = exact_values(&h, 0, 0.0);
    assert_eq!(
        (v.projection_len, v.r2, v.discrepancy, v.transmittance),
        (0.0, 0.0, 0.0, 0.0)
    );
    let v = exact_values(&h, 0, 0.3);
    assert!(v.transmittance.abs() < 1e-15);
    // Two collinear horizontal slats with a gap, at θ = π/2 in floating point.
    let h = Hierarchy::build(
        &Scene {
            occluders: vec![
                Segment::new(DVec2::new(0.0, 1.0), DVec2::new(1.0, 1.0)),
                Segment::new(DVec2::new(3.0, 1.0), DVec2::new(4.0, 1.0)),
            ],
        },
        BuildParams::default(),
    )
    .unwrap();
    for theta in [PI / 2.0, PI / 2.0 + 1e-17, 1e-9 + PI / 2.0] {
        let v = exact_values(&h, 0, theta);
        assert!((v.transmittance - 0.5).abs() < 1e-6, "θ = {theta}: {v:?}");
    }
}
