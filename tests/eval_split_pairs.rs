//! Pairs that the beam splits (one segment cut by the supporting line of the
//! other) keep the contract `|F̂ − F| ≤ bound ≤ ε`: when S2 is split, every
//! piece carries weight 1, so the pieces must share ε (recursive.rs module
//! docs). Regression for a reported bound of 1.5 ε on such a pair.

use mrvis::formfactor::exact_form_factor;
use mrvis::formfactor::{BoundForm, EvalParams, evaluate};
use mrvis::scene::generate::{CanopyParams, canopy};
use mrvis::stored::{StoreParams, exact_prepared, prepare};
use mrvis::{Aabb, DVec2, Segment};

fn seg(x0: f64, y0: f64, x1: f64, y1: f64) -> Segment {
    Segment::new(DVec2::new(x0, y0), DVec2::new(x1, y1))
}

#[test]
fn split_s2_and_split_s1_pairs_stay_within_eps() {
    let scene = canopy(&CanopyParams {
        seed: 5,
        count: 40,
        region: Aabb::new(DVec2::new(1.2, -0.8), DVec2::new(1.8, 0.8)),
        leaf_length: 0.1,
        ..CanopyParams::default()
    })
    .unwrap();
    let mut params = StoreParams::new("exact".parse().unwrap());
    params.cells = 64;
    params.leaf_size = 4;
    let stored = exact_prepared(&prepare(&scene, &params, None).unwrap(), &params).unwrap();
    // S2 is cut by the supporting line of S1 (the x axis), and the reverse.
    let pairs = [
        (seg(0.0, 0.0, 1.0, 0.0), seg(2.0, -1.0, 2.0, 1.0)),
        (seg(2.0, -1.0, 2.0, 1.0), seg(0.0, 0.0, 1.0, 0.0)),
    ];
    let mut checked = 0;
    for (s1, s2) in pairs {
        let reference = exact_form_factor(s1, s2, &scene.occluders).unwrap();
        for eps in [0.01, 0.03, 0.05, 0.1] {
            for form in [BoundForm::Tight, BoundForm::Paper] {
                let r = evaluate(&stored, s1, s2, &EvalParams::new(eps, form)).unwrap();
                let err = (r.form_factor - reference.form_factor).abs();
                assert!(r.bound <= eps, "{form}: bound {} > ε {eps}", r.bound);
                assert!(
                    err <= r.bound + 1e-12,
                    "{form}: |F̂ − F| = {err} > bound {}",
                    r.bound
                );
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 16);
}
