//! Precomputation as a whole: deterministic whatever the thread count,
//! enclosures not vacuous (tightness guards on a fixed canopy), extreme
//! coordinates, and a dense wall.

use std::f64::consts::PI;

use mrvis::hierarchy::{BuildParams, Hierarchy, NodeId};
use mrvis::visibility::functions::{exact_values, r1_pair};
use mrvis::visibility::precompute::{PrecomputeParams, Precomputed, precompute};
use mrvis::{DVec2, Scene, Segment};

/// A seeded canopy of `n` leaves in `[0, w] × [0, h]` shifted by `offset`.
fn canopy(n: usize, w: f64, h: f64, len: f64, offset: DVec2, seed: u64) -> Scene {
    let mut state = seed;
    let mut rnd = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let occluders = (0..n)
        .map(|_| {
            let c = offset + DVec2::new(w * rnd(), h * rnd());
            let a = PI * rnd();
            let d = DVec2::new(a.cos(), a.sin()) * (0.5 * len * (0.5 + rnd()));
            Segment::new(c - d, c + d)
        })
        .collect();
    Scene { occluders }
}

/// Checks containment of every function at `samples` angles per tested cell.
fn contains_all(h: &Hierarchy, pre: &Precomputed, cells: &[usize], samples: usize) {
    for &c in cells {
        let (a, b) = pre.domain.cell_range(c);
        for k in 0..=samples {
            let theta = a + (b - a) * k as f64 / samples as f64;
            for id in 0..h.len() as NodeId {
                let e = &pre.clusters[id as usize];
                let v = exact_values(h, id, theta);
                assert!(
                    e.transmittance.lo()[c] <= v.transmittance
                        && v.transmittance <= e.transmittance.hi()[c]
                );
                assert!(e.r2.lo()[c] <= v.r2 && v.r2 <= e.r2.hi()[c]);
                assert!(v.discrepancy <= e.discrepancy.hi()[c]);
                assert!(
                    e.projection_len.lo()[c] <= v.projection_len
                        && v.projection_len <= e.projection_len.hi()[c]
                );
            }
        }
    }
}

#[test]
fn same_result_on_one_thread() {
    let h = Hierarchy::build(
        &canopy(400, 6.0, 3.0, 0.2, DVec2::ZERO, 11),
        BuildParams::default(),
    )
    .unwrap();
    h.assert_well_formed();
    let params = PrecomputeParams {
        cells: 64,
        r1_levels: 6,
    };
    let many = precompute(&h, params, None).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let one = pool.install(|| precompute(&h, params, None)).unwrap();
    assert_eq!(many, one);
}

#[test]
fn enclosures_are_not_vacuous() {
    // 300 leaves in 10 × 5 at N = 256: regression guards on the tightness of
    // the root's enclosures (the loosest cluster), against sampled values.
    let h = Hierarchy::build(
        &canopy(300, 10.0, 5.0, 0.1, DVec2::ZERO, 7),
        BuildParams::default(),
    )
    .unwrap();
    h.assert_well_formed();
    let pre = precompute(&h, PrecomputeParams::default(), None).unwrap();
    let root = h.root();
    let e = &pre.clusters[root as usize];
    let mut excess: f64 = 0.0;
    let mut d_ratio: f64 = 0.0;
    let mut r2_ratio: f64 = 0.0;
    let mut r1_ratio: f64 = 0.0;
    let cells = [3usize, 50, 100, 129, 200];
    for &c in &cells {
        let (a, b) = pre.domain.cell_range(c);
        let (mut dmax, mut r2max, mut r1max) = (0.0f64, 0.0f64, 0.0f64);
        let (mut tmin, mut tmax) = (1.0f64, 0.0f64);
        for k in 0..=10 {
            let t = a + (b - a) * f64::from(k) / 10.0;
            let v = exact_values(&h, root, t);
            tmin = tmin.min(v.transmittance);
            tmax = tmax.max(v.transmittance);
            dmax = dmax.max(v.discrepancy);
            r2max = r2max.max(v.r2);
            r1max = r1max.max(r1_pair(&h, root, t, t + pre.r1_deltas[0]));
            r1max = r1max.max(r1_pair(&h, root, t, t - pre.r1_deltas[0]));
        }
        excess = excess.max((e.transmittance.hi()[c] - e.transmittance.lo()[c]) - (tmax - tmin));
        d_ratio = d_ratio.max(e.discrepancy.hi()[c] / dmax);
        r2_ratio = r2_ratio.max(e.r2.hi()[c] / r2max);
        r1_ratio = r1_ratio.max(e.r1[0].hi()[c] / r1max);
    }
    // Guards at about 1.3× the values measured when written (0.0079, 1.25, 1.08, 1.61).
    assert!(
        excess < 0.1,
        "τ̄ enclosure width beyond the sampled variation at the root: {excess}"
    );
    assert!(d_ratio < 1.6, "D upper / sampled max {d_ratio}");
    assert!(r2_ratio < 1.15, "R2 upper / sampled max {r2_ratio}");
    assert!(r1_ratio < 2.1, "R1_0 upper / sampled sup {r1_ratio}");
    contains_all(&h, &pre, &cells, 6);
}

#[test]
fn far_from_the_origin_and_tiny() {
    // Leaves of size 1e-4 at 1e6 from the origin: centring keeps the bounds sane.
    let h = Hierarchy::build(
        &canopy(60, 1e-2, 5e-3, 1e-4, DVec2::new(1e6, -3e5), 3),
        BuildParams { leaf_size: 4 },
    )
    .unwrap();
    h.assert_well_formed();
    let pre = precompute(
        &h,
        PrecomputeParams {
            cells: 32,
            r1_levels: 3,
        },
        None,
    )
    .unwrap();
    contains_all(&h, &pre, &[0, 7, 16, 31], 8);
    let e = &pre.clusters[0];
    let width: f64 = (0..32)
        .map(|c| e.transmittance.hi()[c] - e.transmittance.lo()[c])
        .sum::<f64>()
        / 32.0;
    assert!(width < 0.5, "mean τ̄ width {width}");
}

#[test]
fn dense_wall_is_opaque() {
    // 2000 leaves in a thin 1 × 0.05 wall: from most directions nothing passes.
    let h = Hierarchy::build(
        &canopy(2000, 1.0, 0.05, 0.05, DVec2::ZERO, 5),
        BuildParams::default(),
    )
    .unwrap();
    h.assert_well_formed();
    let pre = precompute(
        &h,
        PrecomputeParams {
            cells: 64,
            r1_levels: 6,
        },
        None,
    )
    .unwrap();
    let e = &pre.clusters[0];
    // Lines along the wall (θ = π/2) are all blocked.
    let v = exact_values(&h, 0, PI / 2.0);
    assert!(v.transmittance < 1e-12);
    for c in [31usize, 32, 0, 16] {
        let (a, b) = pre.domain.cell_range(c);
        let tmax = (0..=50)
            .map(|k| exact_values(&h, 0, a + (b - a) * f64::from(k) / 50.0).transmittance)
            .fold(0.0f64, f64::max);
        // Tight: within 0.002 of the sampled maximum (≤ 4e-4 when written).
        assert!(
            e.transmittance.hi()[c] - tmax < 0.002,
            "cell {c}: hi {} vs max {tmax}",
            e.transmittance.hi()[c]
        );
    }
    contains_all(&h, &pre, &[0, 16, 31, 32, 63], 4);
}
