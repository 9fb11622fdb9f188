//! Cumulative blocked profiles (`mrvis::visibility::profile`): every stored
//! `[lo, hi]` contains the exact `C_k(θ) = |B(θ) ∩ (−∞, α_k r(θ)]|` at the
//! probed angles (cell edges, their float neighbours, inside the 1e-12
//! widening, random interior angles), the rows are monotone in `k`, and the
//! enclosures are tight on a many-leaf cluster.

#[path = "support/eval.rs"]
mod eval_support;

use mrvis::hierarchy::{BuildParams, Hierarchy};
use mrvis::scene::rng::Rng;
use mrvis::visibility::functions::projection_half_width;
use mrvis::visibility::profile::{NodeProfile, ProfileParams, profile_top};
use mrvis::{DVec2, Scene, Segment};
use mrvis_storage::Circle;
use proptest::prelude::*;

/// `n` leaves of length `len·[0.3, 1]` in `[-w/2, w/2] × [1, 1 + h]`.
fn canopy(n: usize, w: f64, h: f64, len: f64, seed: u64) -> Scene {
    let occluders = eval_support::canopy(
        seed,
        n,
        DVec2::new(-0.5 * w, 1.0),
        DVec2::new(0.5 * w, 1.0 + h),
        len,
    );
    Scene { occluders }
}

fn check_profile(h: &Hierarchy, p: &NodeProfile, rng: &mut Rng, cells: &[usize]) {
    p.check().unwrap();
    let d = Circle::half_turn(p.cells).unwrap();
    for &c in cells {
        let (a, b) = d.cell_range(c);
        let mut angles = vec![
            a,
            b,
            // The f64 neighbours inside the cell (a ≥ 0, b > 0).
            f64::from_bits(a.to_bits() + 1),
            f64::from_bits(b.to_bits() - 1),
            a - 1e-13,
            b + 1e-13,
            0.5 * (a + b),
        ];
        angles.extend((0..3).map(|_| rng.uniform(a, b)));
        for theta in angles {
            let pairs: Vec<(usize, usize)> = (0..4)
                .map(|_| {
                    let k0 = rng.below(p.bins as u64) as usize;
                    (k0, k0 + 1 + rng.below((p.bins - k0) as u64) as usize)
                })
                .collect();
            let bad = p.violations_at(h, c, theta, &pairs);
            assert!(bad.is_empty(), "{}", bad.join("\n"));
        }
        for k in 1..=p.bins {
            let (x, y) = (p.at(c, k - 1), p.at(c, k));
            assert!(
                (0..4).all(|i| x[i] <= y[i]),
                "not monotone at cell {c} edge {k}"
            );
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    #[test]
    fn profiles_contain_the_exact_cumulative_blocked_measure(
        seed in 0u64..1000,
        n in 1usize..300,
        depth in 0usize..3,
        bins_log in 1u32..7,
        factor_log in 0u32..3,
        len in 0.005f64..0.3,
    ) {
        let scene = canopy(n, 3.0, 0.5, len, seed);
        let h = Hierarchy::build(&scene, BuildParams::default()).unwrap();
        let params = ProfileParams { depth, bins: 1 << bins_log, factor: 1 << factor_log };
        let profiles = profile_top(&h, 16, params, None).unwrap();
        let mut rng = Rng::new(seed ^ 99);
        let cells: Vec<usize> = (0..16 << factor_log).collect();
        for p in &profiles {
            check_profile(&h, p, &mut rng, &cells);
        }
    }
}

#[test]
fn opaque_wall_and_axis_aligned_boxes_are_contained() {
    // One horizontal segment (a flat box: r = 0 at θ = 0) and a vertical one.
    for s in [
        Segment::new(DVec2::new(-1.0, 1.0), DVec2::new(1.0, 1.0)),
        Segment::new(DVec2::new(0.3, 0.5), DVec2::new(0.3, 2.0)),
    ] {
        let scene = Scene { occluders: vec![s] };
        let h = Hierarchy::build(&scene, BuildParams::default()).unwrap();
        let params = ProfileParams {
            depth: 0,
            bins: 8,
            factor: 2,
        };
        let profiles = profile_top(&h, 8, params, None).unwrap();
        let cells: Vec<usize> = (0..16).collect();
        check_profile(&h, &profiles[0], &mut Rng::new(3), &cells);
    }
}

#[test]
fn profiles_of_a_dense_canopy_are_tight() {
    // 3000 leaves of length 0.004 in 4 × 0.6, 64 bins on 512 fine cells.
    let scene = canopy(3000, 4.0, 0.6, 0.004, 5);
    let h = Hierarchy::build(&scene, BuildParams::default()).unwrap();
    let params = ProfileParams {
        depth: 0,
        bins: 64,
        factor: 8,
    };
    let p = &profile_top(&h, 64, params, None).unwrap()[0];
    let mut rng = Rng::new(8);
    let cells: Vec<usize> = (0..p.cells).step_by(7).collect();
    check_profile(&h, p, &mut rng, &cells);
    // The outer/inner gap inside one bin, and the motion of O within a
    // cell, relative to the bin length 2r/K: what a window pays per bin it
    // covers, and per end.
    let d = Circle::half_turn(p.cells).unwrap();
    let (mut gap, mut motion) = (Vec::new(), Vec::new());
    for c in 0..p.cells {
        let (a, b) = d.cell_range(c);
        let bin = 2.0 * projection_half_width(h.node(p.node).bbox.extent(), 0.5 * (a + b)) / 64.0;
        for k in 1..64 {
            let (x, y) = (p.at(c, k), p.at(c, k + 1));
            gap.push(((y[1] - x[0]) - (y[2] - x[3])) / bin);
            motion.push((y[1] - y[0]) / bin);
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (g, m) = (mean(&gap), mean(&motion));
    eprintln!("mean window-law width of one bin: {g:.4} bins; mean O motion: {m:.4} bins");
    // 0.77 and 0.34 when written (the old per-edge C enclosure: 1.37 bins
    // each end); a regression guard.
    assert!(g < 0.9 && m < 0.4, "gap {g}, motion {m}");
}
