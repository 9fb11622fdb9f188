//! Build a stored hierarchy for a small canopy, save it, load it back and
//! answer one query with a proven error bound, checked against the exact
//! reference. Run with `cargo run --release --example quickstart`.

use mrvis::{
    AnyFunction, BoundForm, EvalParams, MrvisError, PaperParams, StoreParams, StoredHierarchy,
    build_stored, evaluate, exact_form_factor, paper,
};

fn main() -> Result<(), MrvisError> {
    // The paper's §8.2 set-up: two facing unit segments and a canopy of 200 leaves.
    let setup = paper(&PaperParams {
        leaves: 200,
        ..PaperParams::default()
    })?;

    // Hierarchy, exact enclosures and 8-bit dense storage on 64 angular cells.
    let mut params = StoreParams::new("dense:8".parse()?);
    params.cells = 64;
    let built = build_stored(&setup.scene, &params, None)?;

    let path = std::env::temp_dir().join(format!("mrvis-quickstart-{}.mrvis", std::process::id()));
    built.save(&path)?;
    let stored = StoredHierarchy::<AnyFunction>::load(&path)?;

    let eps = 0.005;
    let answer = evaluate(&stored, setup.s1, setup.s2, &EvalParams::new(eps, BoundForm::Tight))?;
    let exact = exact_form_factor(setup.s1, setup.s2, &setup.scene.occluders)?;
    println!(
        "F ≈ {:.6} ± {:.2e} (ε = {eps}), exact {:.6}, {} clusters visited, {} µs",
        answer.form_factor,
        answer.bound,
        exact.form_factor,
        answer.stats.clusters_visited,
        answer.stats.elapsed.as_micros()
    );
    assert!((answer.form_factor - exact.form_factor).abs() <= answer.bound);
    std::fs::remove_file(&path).ok();
    Ok(())
}
