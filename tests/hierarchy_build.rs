//! Property tests of the cluster hierarchy on random scenes: every build is
//! well formed, holds the scene's occluders, splits degenerate inputs.

use std::f64::consts::PI;

use mrvis::hierarchy::{BuildParams, Hierarchy};
use mrvis::{DVec2, MrvisError, Scene, Segment};
use proptest::prelude::*;

/// A random canopy: leaves `(x, y, length, angle)` in a `10 × 5` box.
fn canopy() -> impl Strategy<Value = Scene> {
    prop::collection::vec((0.0..10.0f64, 0.0..5.0f64, 0.01..1.0f64, 0.0..PI), 1..300).prop_map(
        |leaves| Scene {
            occluders: leaves
                .into_iter()
                .map(|(x, y, l, a)| {
                    let d = DVec2::new(a.cos(), a.sin()) * (0.5 * l);
                    Segment::new(DVec2::new(x, y) - d, DVec2::new(x, y) + d)
                })
                .collect(),
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn random_builds_are_well_formed(scene in canopy(), leaf_size in 1usize..12) {
        let h = Hierarchy::build(&scene, BuildParams { leaf_size }).unwrap();
        h.assert_well_formed();
        h.validate_against(&scene).unwrap();
        let n = scene.occluders.len();
        // Median split: depth ≤ ⌈log2(n / leaf_size)⌉ + 1.
        let bound = ((n as f64 / leaf_size as f64).log2().ceil().max(0.0) as usize) + 1;
        prop_assert!(h.depth() <= bound, "depth {} > {}", h.depth(), bound);
        // Leaves partition the permuted occluders in order.
        let mut next = 0u32;
        for id in h.leaves() {
            let r = h.node(id).range.clone();
            prop_assert_eq!(r.start, next);
            prop_assert!(h.node(id).len() <= leaf_size);
            next = r.end;
        }
        prop_assert_eq!(next as usize, n);
        // Children of a split: the longer axis's midpoint order is respected.
        for nd in h.nodes() {
            if let Some([l, r]) = nd.children {
                let ext = nd.bbox.extent();
                let axis = |p: DVec2| if ext.y > ext.x { p.y } else { p.x };
                let lmax = h.occluders_of(l).iter().map(|s| axis(s.midpoint())).fold(f64::NEG_INFINITY, f64::max);
                let rmin = h.occluders_of(r).iter().map(|s| axis(s.midpoint())).fold(f64::INFINITY, f64::min);
                prop_assert!(lmax <= rmin);
                let (nl, nr) = (h.node(l).len(), h.node(r).len());
                prop_assert_eq!(nl, nd.len() / 2);
                prop_assert_eq!(nl + nr, nd.len());
            }
        }
    }

    #[test]
    fn axis_aligned_and_collinear_builds(k in 1usize..200, leaf_size in 1usize..5, vertical in any::<bool>()) {
        // All occluders on one line: zero-width boxes everywhere.
        let occluders = (0..k)
            .map(|i| {
                let t = i as f64 * 0.5;
                if vertical {
                    Segment::new(DVec2::new(3.0, t), DVec2::new(3.0, t + 0.25))
                } else {
                    Segment::new(DVec2::new(t, -2.0), DVec2::new(t + 0.25, -2.0))
                }
            })
            .collect();
        let scene = Scene { occluders };
        let h = Hierarchy::build(&scene, BuildParams { leaf_size }).unwrap();
        h.assert_well_formed();
        h.validate_against(&scene).unwrap();
        let e = h.node(h.root()).bbox.extent();
        let zero_width = if vertical { e.x == 0.0 } else { e.y == 0.0 };
        prop_assert!(zero_width);
    }
}

#[test]
fn identical_midpoints_do_not_recurse_forever() {
    // 10⁴ segments through one common midpoint.
    let occluders = (0..10_000)
        .map(|i| {
            let a = i as f64 * 0.001;
            let d = DVec2::new(a.cos(), a.sin());
            Segment::new(DVec2::new(1.0, 1.0) - d, DVec2::new(1.0, 1.0) + d)
        })
        .collect();
    let scene = Scene { occluders };
    let h = Hierarchy::build(&scene, BuildParams { leaf_size: 1 }).unwrap();
    h.assert_well_formed();
    assert_eq!(h.len(), 2 * 10_000 - 1);
    assert_eq!(h.depth(), 15); // ⌈log2 10⁴⌉ + 1
}

#[test]
fn bad_inputs_are_errors() {
    let ok = Segment::new(DVec2::ZERO, DVec2::ONE);
    assert!(matches!(
        Hierarchy::build(&Scene::default(), BuildParams::default()),
        Err(MrvisError::BadParameter { .. })
    ));
    let one = Scene {
        occluders: vec![ok],
    };
    assert!(matches!(
        Hierarchy::build(&one, BuildParams { leaf_size: 0 }),
        Err(MrvisError::BadParameter { .. })
    ));
    let inf = Scene {
        occluders: vec![
            ok,
            Segment::new(DVec2::ZERO, DVec2::new(f64::INFINITY, 0.0)),
        ],
    };
    assert!(matches!(
        Hierarchy::build(&inf, BuildParams::default()),
        Err(MrvisError::BadGeometry(_))
    ));
}

#[test]
fn build_is_deterministic() {
    let occluders: Vec<Segment> = (0..500)
        .map(|i| {
            let x = (i as f64 * 0.618_033_988_7).fract() * 7.0;
            let y = (i as f64 * 0.414_213_562_3).fract() * 3.0;
            Segment::new(DVec2::new(x, y), DVec2::new(x + 0.1, y - 0.2))
        })
        .collect();
    let scene = Scene { occluders };
    let a = Hierarchy::build(&scene, BuildParams::default()).unwrap();
    let b = Hierarchy::build(&scene, BuildParams::default()).unwrap();
    a.assert_well_formed();
    assert_eq!(a, b);
}
