//! The paper's §8.2 experiment (docs/design.md §2.9) on the `paper` scene: for ε
//! from near 0 up to the value where nothing is refined, the result stays in
//! `[F − ε, F + ε]`, the bound never exceeds ε, and the estimate converges to
//! `F` as ε → 0.

use mrvis::formfactor::exact_form_factor;
use mrvis::formfactor::{BoundForm, EvalParams, evaluate};
use mrvis::scene::generate;
use mrvis::stored::{StoreParams, encode_prepared, prepare};

#[test]
fn paper_experiment_stays_within_eps_and_converges() {
    let setup = generate::paper(&generate::PaperParams::default()).unwrap();
    let (s1, s2) = (setup.s1, setup.s2);
    let truth = exact_form_factor(s1, s2, &setup.scene.occluders)
        .unwrap()
        .form_factor;
    let params = StoreParams::new("dense".parse().unwrap());
    let prepared = prepare(&setup.scene, &params, None).unwrap();
    let stored = encode_prepared(&prepared, &params, None).unwrap();
    for form in [BoundForm::Tight, BoundForm::Paper] {
        // The ε above which nothing is refined: the root's own bound.
        let f0 = exact_form_factor(s1, s2, &[]).unwrap().unoccluded;
        let mut eps = f0;
        let mut top = None;
        while eps > 0.0 {
            let r = evaluate(&stored, s1, s2, &EvalParams::new(eps, form)).unwrap();
            if r.stats.clusters_visited > 1 {
                break;
            }
            top = Some(eps);
            eps *= 0.8;
        }
        let top = top.unwrap_or(f0);
        let mut last_err = f64::INFINITY;
        let mut errors = Vec::new();
        let mut visited = Vec::new();
        let mut e = top;
        for _ in 0..30 {
            let r = evaluate(&stored, s1, s2, &EvalParams::new(e, form)).unwrap();
            let err = (r.form_factor - truth).abs();
            assert!(
                err <= r.bound + 1e-12,
                "{form} ε {e:e}: error {err:e} > bound {:e}",
                r.bound
            );
            assert!(r.bound <= e, "{form} ε {e:e}: bound {:e}", r.bound);
            assert!(r.form_factor >= truth - e - 1e-12 && r.form_factor <= truth + e + 1e-12);
            errors.push(err);
            visited.push(r.stats.clusters_visited);
            last_err = err;
            e *= 0.6;
        }
        // Converges: at ε ≈ top·0.6^29 ≈ 4e-7·top the error is tiny (the rounding allowance is ~1e-10).
        assert!(
            last_err <= top * 1e-6 + 1e-12,
            "{form}: final error {last_err:e}"
        );
        eprintln!("{form}: top ε {top:e}, errors {errors:?}, clusters {visited:?}");
    }
}
