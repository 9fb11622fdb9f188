//! Property tests of the affine interval lists (src/visibility/affine.rs):
//! pushing random intervals keeps the lists ordered, outer lists cover every
//! input at every Δ of the cell, inner lists stay inside the union of the
//! inputs, and affine projections enclose the exact sinusoid.

use mrvis::DVec2;
use mrvis::visibility::affine::{
    AffineInterval, CellFrame, max_window_at, part_spread, push_inner, push_outer,
};
use proptest::prelude::*;

fn interval() -> impl Strategy<Value = AffineInterval> {
    (-5.0..5.0f64, 0.0..1.5f64, -20.0..20.0f64, -20.0..20.0f64).prop_map(|(lo0, len, lo1, hi1)| {
        AffineInterval {
            lo0,
            lo1,
            hi0: lo0 + len,
            hi1,
        }
    })
}

fn covered(list: &[AffineInterval], x: f64, d: f64) -> bool {
    list.iter().any(|iv| iv.lo(d) <= x && x <= iv.hi(d))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn unions_are_ordered_and_valid(mut ivs in prop::collection::vec(interval(), 1..30), h in 0.001..0.1f64,
                                    probes in prop::collection::vec((-1.0..1.0f64, 0.0..1.0f64), 30)) {
        ivs.sort_by(|a, b| a.lo0.total_cmp(&b.lo0));
        let mut outer = Vec::new();
        let mut inner = Vec::new();
        for iv in &ivs {
            push_outer(&mut outer, *iv, h);
            if iv.positive(h) {
                push_inner(&mut inner, *iv, h, 0.0);
            }
        }
        for list in [&outer, &inner] {
            for w in list.windows(2) {
                prop_assert!(w[0].strictly_below(&w[1], h));
            }
        }
        for &(u, v) in &probes {
            let d = u * h;
            // Every input lies in the outer union.
            for iv in &ivs {
                let x = iv.lo(d) + v * (iv.hi(d) - iv.lo(d));
                if iv.hi(d) >= iv.lo(d) {
                    prop_assert!(covered(&outer, x, d), "outer misses {} at Δ = {}", x, d);
                }
            }
            // Every inner point lies in some input.
            for iv in &inner {
                prop_assert!(iv.hi(d) >= iv.lo(d) - 1e-12);
                let x = iv.lo(d) + v * (iv.hi(d) - iv.lo(d));
                let inside = ivs.iter().filter(|j| j.positive(h)).any(|j| j.lo(d) - 1e-12 <= x && x <= j.hi(d) + 1e-12);
                prop_assert!(inside, "inner point {} at Δ = {} is in no input", x, d);
            }
        }
        // Spreads are non-negative and Kadane values are finite.
        prop_assert!(part_spread(&outer, &inner, -h, h) >= 0.0);
        prop_assert!(max_window_at(&outer, h, None, 0.3, -0.7).is_finite());
    }

    #[test]
    fn occluder_intervals_enclose_projections(mid in -4.0..4.0f64, h in 1e-4..0.4f64,
                                              u in (-3.0..3.0f64, -3.0..3.0f64), v in (-3.0..3.0f64, -3.0..3.0f64),
                                              ds in prop::collection::vec(-1.0..1.0f64, 20)) {
        let f = CellFrame::new(mid, h);
        let (u, v) = (DVec2::new(u.0, u.1), DVec2::new(v.0, v.1));
        let (outer, inner) = f.occluder(u, v, 0.0);
        for s in ds.iter().copied().chain([-1.0, 1.0, 0.0]) {
            let d = s * h;
            let n = DVec2::new((mid + d).cos(), (mid + d).sin());
            let (a, b) = (u.dot(n).min(v.dot(n)), u.dot(n).max(v.dot(n)));
            prop_assert!(outer.lo(d) <= a + 1e-12 && b <= outer.hi(d) + 1e-12, "outer at Δ = {}", d);
            if let Some(i) = inner {
                prop_assert!(a <= i.lo(d) + 1e-12 && i.hi(d) <= b + 1e-12, "inner at Δ = {}", d);
            }
        }
    }
}
