//! Property tests: the laws of `DirectionalFunction` for every backend,
//! instantiated by one macro over shared strategies (tests/support).

mod support;

use mrvis_storage::{ArcWindow, CodecSpec, DirectionalFunction, StorageError, wire};
use mrvis_storage::{Envelope, Precision, Target};
use proptest::prelude::*;
use support::strategies::{angle, enclosure, envelope, nonneg_enclosure, probe, window};

fn slack(s: f64) -> Target {
    Target::Slack(Precision::Absolute(s))
}

/// Plans and encodes; `None` when the codec legitimately refuses
/// (an unreachable slack target or budget).
fn build(
    spec: &CodecSpec,
    enc: &mrvis_storage::Enclosure<mrvis_storage::Circle>,
    env: Envelope,
) -> Option<mrvis_storage::AnyFunction> {
    match mrvis_storage::plan(spec, enc, env) {
        Ok(p) => {
            let f = mrvis_storage::encode(&p, enc).unwrap();
            assert_eq!(f.serialized_bytes(), p.predicted_bytes);
            Some(f)
        }
        Err(StorageError::BadParameter {
            name: "target" | "precision",
            ..
        }) => None,
        Err(e) => panic!("{spec:?}: {e}"),
    }
}

macro_rules! laws {
    ($($name:ident: $strat:expr, $spec:expr;)*) => {$(
        mod $name {
            use super::*;
            proptest! {
                #![proptest_config(ProptestConfig::with_cases(128))]
                #[test]
                fn laws_hold(
                    enc in $strat,
                    env in envelope(),
                    probes in proptest::collection::vec(probe(), 1..40),
                    windows in proptest::collection::vec(window(), 1..20),
                ) {
                    let spec: CodecSpec = $spec;
                    let Some(f) = build(&spec, &enc, env) else { return Ok(()) };
                    let d = *enc.domain();
                    let bytes = wire::to_bytes(&f).unwrap();
                    prop_assert_eq!(f.serialized_bytes(), bytes.len());
                    let (g, _): (mrvis_storage::AnyFunction, usize) = wire::from_bytes(&bytes).unwrap();
                    prop_assert_eq!(&g, &f);
                    for p in probes {
                        let t = angle(&d, p);
                        let c = d.cell_of_angle(t);
                        let (u, l) = (f.upper(t), f.lower(t));
                        prop_assert!(u >= enc.hi()[c], "upper({t:e}) = {u:e} < hi[{c}] = {:e}", enc.hi()[c]);
                        prop_assert!(l <= enc.lo()[c], "lower({t:e}) = {l:e} > lo[{c}] = {:e}", enc.lo()[c]);
                        prop_assert_eq!(u.to_bits(), g.upper(t).to_bits());
                        prop_assert_eq!(l.to_bits(), g.lower(t).to_bits());
                    }
                    for (s, len) in windows {
                        let a = s * d.period();
                        let w = ArcWindow::new(a, a + len * d.period());
                        let span = d.span(w);
                        let hmax = span.cells(d.cells()).map(|c| enc.hi()[c]).fold(f64::NEG_INFINITY, f64::max);
                        let lmin = span.cells(d.cells()).map(|c| enc.lo()[c]).fold(f64::INFINITY, f64::min);
                        prop_assert!(f.max_over(w) >= hmax, "max_over({w:?}) = {} < {hmax}", f.max_over(w));
                        prop_assert!(f.min_over(w) <= lmin, "min_over({w:?}) = {} > {lmin}", f.min_over(w));
                        prop_assert_eq!(f.max_over(w).to_bits(), g.max_over(w).to_bits());
                    }
                }
            }
        }
    )*};
}

laws! {
    exact: enclosure(false), CodecSpec::Exact;
    dense_f32: enclosure(false), CodecSpec::Dense { bits: 0, downsample: 1 };
    dense_packed: enclosure(false), CodecSpec::Dense { bits: 3, downsample: 1 };
    dense_merged: enclosure(false), CodecSpec::Dense { bits: 7, downsample: 4 };
    dense_for: enclosure(false), CodecSpec::DenseFor { precision: Precision::Relative(0.05), max_downsample: 2 };
    dense_rice: enclosure(false), CodecSpec::DenseRice { precision: Precision::Absolute(0.01), max_downsample: 2 };
    dense_rice_relative: enclosure(false), CodecSpec::DenseRice { precision: Precision::Relative(0.1), max_downsample: 1 };
    dense_arith: enclosure(false), CodecSpec::DenseArith { precision: Precision::Absolute(0.01), max_downsample: 2 };
    dense_arith_tight: enclosure(false), CodecSpec::DenseArith { precision: Precision::Absolute(1e-4), max_downsample: 1 };
    dense_arith_relative: enclosure(false), CodecSpec::DenseArith { precision: Precision::Relative(0.1), max_downsample: 4 };
    dense_log: nonneg_enclosure(), CodecSpec::DenseFor { precision: Precision::Relative(0.03), max_downsample: 2 };
    haar_slack: enclosure(true), CodecSpec::Haar { target: slack(0.01), block_shift: None, coeff_step: None };
    haar_coeffs: enclosure(true), CodecSpec::Haar { target: Target::Coefficients(4), block_shift: None, coeff_step: None };
    haar_bytes: enclosure(true), CodecSpec::Haar { target: Target::Bytes(70), block_shift: None, coeff_step: None };
    d4_slack: enclosure(true), CodecSpec::Daubechies { taps: 4, target: slack(0.02), block_shift: None, coeff_step: None };
    d6_coeffs: enclosure(true), CodecSpec::Daubechies { taps: 6, target: Target::Coefficients(6), block_shift: Some(2), coeff_step: None };
    harmonic_coeffs: enclosure(false), CodecSpec::Harmonic { continuous: false, target: Target::Coefficients(3), block_shift: None, coeff_step: None };
    harmonic_continuous: enclosure(false), CodecSpec::Harmonic { continuous: true, target: Target::Coefficients(5), block_shift: None, coeff_step: None };
    harmonic_continuous_slack: enclosure(false), CodecSpec::Harmonic { continuous: true, target: slack(0.1), block_shift: Some(1), coeff_step: None };
    harmonic_slack: enclosure(false), CodecSpec::Harmonic { continuous: false, target: slack(0.05), block_shift: None, coeff_step: None };
}
