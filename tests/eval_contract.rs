//! The evaluator's contract: for every backend, both bound forms,
//! random scenes (canopies, grilles, non-parallel pairs, occluders near S1,
//! occluders straddling the hull) and random ε:
//! `|F̂ − F_exact| ≤ bound ≤ ε`, judged with `exact_form_factor`.

#[path = "support/eval.rs"]
mod eval_support;

use eval_support::{BACKENDS, KINDS, case, store_params};
use mrvis::formfactor::exact_form_factor;
use mrvis::formfactor::{BoundForm, EvalParams, evaluate};
use mrvis::stored::{encode_prepared, exact_prepared, prepare};
use proptest::prelude::*;

/// The exact reference's documented accuracy (1e-12 absolute): the test may
/// not demand more of the evaluator than the judge can tell.
const REFERENCE_ACCURACY: f64 = 1e-12;

/// Runs every backend and form; returns the (accepted, recombinations) counts.
fn check(
    kind: usize,
    seed: u64,
    n: usize,
    eps_frac: [f64; 2],
) -> Result<(u64, u64), TestCaseError> {
    let mut counts = (0u64, 0u64);
    let (scene, s1, s2) = case(KINDS[kind], seed, n);
    let reference = exact_form_factor(s1, s2, &scene.occluders).unwrap();
    let f0 = reference.unoccluded;
    prop_assume!(f0 > 1e-3);
    let params = store_params("exact", 64, 4);
    let prepared = prepare(&scene, &params, None).unwrap();
    let exact = exact_prepared(&prepared, &params).unwrap();
    let run = |name: &str, r: mrvis::formfactor::EvalResult, eps: f64, form: BoundForm| {
        let err = (r.form_factor - reference.form_factor).abs();
        prop_assert!(r.certified);
        prop_assert!(
            err <= r.bound + REFERENCE_ACCURACY,
            "{name} {form}: |F̂ − F| = {err:e} > bound {:e} (F̂ {}, F {}, ε {eps:e}, {:?})",
            r.bound,
            r.form_factor,
            reference.form_factor,
            r.stats
        );
        prop_assert!(
            r.bound <= eps,
            "{name} {form}: bound {:e} > ε {eps:e}",
            r.bound
        );
        Ok((r.stats.accepted, r.stats.recombinations))
    };
    let mut add = |c: (u64, u64)| {
        counts.0 += c.0;
        counts.1 += c.1;
    };
    for frac in eps_frac {
        let eps = frac * f0;
        for form in [BoundForm::Tight, BoundForm::Paper] {
            let r = evaluate(&exact, s1, s2, &EvalParams::new(eps, form)).unwrap();
            add(run("exact", r, eps, form)?);
        }
    }
    for name in BACKENDS {
        let mut p = params.clone();
        p.codec = name.parse().unwrap();
        let stored = encode_prepared(&prepared, &p, None).unwrap();
        for frac in eps_frac {
            let eps = frac * f0;
            for form in [BoundForm::Tight, BoundForm::Paper] {
                let r = evaluate(&stored, s1, s2, &EvalParams::new(eps, form)).unwrap();
                add(run(name, r, eps, form)?);
            }
        }
    }
    Ok(counts)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(6))]

    #[test]
    fn estimate_within_bound_within_eps(
        kind in 0usize..5,
        seed in any::<u64>(),
        n in 10usize..80,
        a in -3.5f64..-0.3,
        b in -3.5f64..-0.3,
    ) {
        check(kind, seed, n, [10f64.powf(a), 10f64.powf(b)])?;
    }
}

#[test]
fn every_kind_at_fixed_seeds() {
    let (mut accepted, mut recombined) = (0, 0);
    for (k, seed) in [(0, 1), (1, 2), (2, 3), (3, 4), (4, 5)] {
        let c = check(k, seed, 60, [1e-3, 0.2]).unwrap();
        accepted += c.0;
        recombined += c.1;
    }
    // The approximations are exercised, not only the exact fallbacks.
    assert!(
        accepted > 0 && recombined > 0,
        "accepted {accepted}, recombined {recombined}"
    );
}

/// Pairs the beam must split (one segment cut by the other's supporting
/// line), pairs sharing an end point, and collinear pairs.
#[test]
fn split_shared_and_collinear_pairs() {
    use eval_support::{canopy, seg};
    use mrvis::{DVec2, Scene};
    let scene = Scene {
        occluders: canopy(3, 80, DVec2::new(-0.5, 0.2), DVec2::new(1.5, 1.2), 0.1),
    };
    let params = store_params("dense", 64, 4);
    let stored = encode_prepared(&prepare(&scene, &params, None).unwrap(), &params, None).unwrap();
    let pairs = [
        // T-junction: line(S2) (x = 0.5) cuts S1.
        (seg(-0.5, 0.0, 1.5, 0.0), seg(0.5, 0.3, 0.5, 1.4)),
        // Perpendicular plates sharing an end point.
        (seg(0.0, 0.0, 1.0, 0.0), seg(0.0, 0.0, 0.0, 1.0)),
        // Tilted facing pair.
        (seg(-0.4, 0.0, 1.2, 0.3), seg(1.4, 1.5, -0.6, 1.3)),
    ];
    for (s1, s2) in pairs {
        let truth = exact_form_factor(s1, s2, &scene.occluders).unwrap();
        for frac in [0.3, 1e-2, 1e-4] {
            let eps = frac * truth.unoccluded.max(1e-6);
            for form in [BoundForm::Tight, BoundForm::Paper] {
                let r = evaluate(&stored, s1, s2, &EvalParams::new(eps, form)).unwrap();
                let err = (r.form_factor - truth.form_factor).abs();
                assert!(
                    err <= r.bound + REFERENCE_ACCURACY,
                    "{s1:?} {s2:?} {form}: {err:e} > {:e}",
                    r.bound
                );
                assert!(r.bound <= eps, "{form}: bound {:e} > ε {eps:e}", r.bound);
                assert!((r.unoccluded - truth.unoccluded).abs() < 1e-12);
            }
        }
    }
    // Collinear: no line meets both, F = F0 = 0.
    let r = evaluate(
        &stored,
        seg(0.0, 0.0, 1.0, 0.0),
        seg(2.0, 0.0, 3.0, 0.0),
        &EvalParams::new(1e-3, BoundForm::Tight),
    )
    .unwrap();
    assert_eq!((r.form_factor, r.unoccluded), (0.0, 0.0));
    // Bad ε is an error, not a panic.
    assert!(
        evaluate(
            &stored,
            pairs[0].0,
            pairs[0].1,
            &EvalParams::new(0.0, BoundForm::Tight)
        )
        .is_err()
    );
    assert!(
        evaluate(
            &stored,
            pairs[0].0,
            pairs[0].1,
            &EvalParams::new(f64::NAN, BoundForm::Tight)
        )
        .is_err()
    );
}
