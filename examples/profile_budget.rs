//! The root's profile form ([`mrvis::formfactor::bound_profile`]) against
//! its parameters: a reproducible measurement behind README.md's "Speed at
//! tight ε".
//!
//! `cargo run --release --example profile_budget [-- BINS:FACTOR ...]`
//! (default `512:16 1024:16 512:32 1024:32`, the README table). Scene and pair as
//! `examples/root_budget.rs`: the 10⁴-leaf canopy of the README's repro,
//! ground `(-1,0)–(1,0)`, sky `(-1,3)–(1,3)`. For each setting it prints the
//! build time, the file's size, the root's proven bound and the
//! evaluator at ε = 10, 1 and 0.5 % of F0 beside the exact reference.
#![allow(missing_docs)]

use std::time::Instant;

#[path = "support/repro.rs"]
mod support;

use mrvis::formfactor::exact_form_factor;
use mrvis::formfactor::{BoundForm, EvalParams, cluster_bound, evaluate};
use mrvis::scene::rng::Rng;
use mrvis::stored::{StoreParams, build_stored};
use mrvis::visibility::profile::ProfileParams;
use mrvis::{DVec2, Segment};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut settings: Vec<(usize, usize)> = Vec::new();
    for a in std::env::args().skip(1) {
        let (b, f) = a.split_once(':').ok_or("expected BINS:FACTOR")?;
        settings.push((b.parse()?, f.parse()?));
    }
    if settings.is_empty() {
        settings = vec![(512, 16), (1024, 16), (512, 32), (1024, 32)];
    }
    let (scene, s1, s2, exact, exact_time) = support::repro_with_exact()?;
    let f0 = exact.unoccluded;
    for (bins, factor) in settings {
        let mut params = StoreParams::new("dense".parse()?);
        params.profile = Some(ProfileParams {
            depth: 0,
            bins,
            factor,
        });
        let t = Instant::now();
        let stored = build_stored(&scene, &params, None)?;
        let built = t.elapsed();
        let root = cluster_bound(&stored, s1, s2, stored.root(), BoundForm::Tight)?
            .ok_or("the root is not between the supporting lines")?;
        let file = stored.to_bytes()?.len();
        println!(
            "K = {bins}, factor {factor}: built in {built:.1?}, file {:.1} MB; root estimate {:.6} \
             (error {:.3} % F0), proven bound {:.3} % F0",
            file as f64 / 1e6,
            root.estimate,
            100.0 * (root.estimate - exact.form_factor).abs() / f0,
            100.0 * root.error / f0
        );
        // The evaluator bench's query mix (narrower grounds and skies,
        // offsets): the root's proven bound over the eight pairs.
        let (mut worst, mut within) = (0.0f64, 0);
        let mut rng = Rng::new(99);
        for _ in 0..8 {
            let x = rng.uniform(-1.5, 1.5);
            let g = rng.uniform(0.2, 0.6);
            let s = rng.uniform(0.5, 1.5);
            let xs = x + rng.uniform(-0.5, 0.5);
            let a = Segment::new(DVec2::new(x - g, 0.0), DVec2::new(x + g, 0.0));
            let b = Segment::new(DVec2::new(xs + s, 3.0), DVec2::new(xs - s, 3.0));
            let f0 = exact_form_factor(a, b, &[])?.unoccluded;
            if let Some(r) = cluster_bound(&stored, a, b, stored.root(), BoundForm::Tight)? {
                worst = worst.max(r.error / f0);
                within += usize::from(r.error <= 0.01 * f0);
            }
        }
        println!(
            "  bench query mix: worst root bound {:.3} % F0, {within} of 8 within 1 %",
            100.0 * worst
        );
        for eps in [0.1, 0.01, 0.005] {
            let r = evaluate(
                &stored,
                s1,
                s2,
                &EvalParams::new(eps * f0, BoundForm::Tight),
            )?;
            let err = (r.form_factor - exact.form_factor).abs();
            assert!(err <= r.bound, "bound violated: {err} > {}", r.bound);
            println!(
                "  ε = {:>4.1} % F0: bound {:.2e}, error {:.2e}, {:.2?} ({:.0}× the exact reference), {} exact sweeps",
                100.0 * eps,
                r.bound,
                err,
                r.stats.elapsed,
                exact_time.as_secs_f64() / r.stats.elapsed.as_secs_f64(),
                r.stats.h_exact + r.stats.exact_leaves
            );
        }
    }
    Ok(())
}
