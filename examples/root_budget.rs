//! Where the error budget goes at the top of the hierarchy: a reproducible
//! measurement behind the "Speed at tight ε" entry of README.md's known
//! limits.
//!
//! `cargo run --release --example root_budget [-- CELLS...]` (default cells:
//! 256 1024). The scene is the canopy of the README's repro (10⁴ isotropic
//! leaves of length 0.0012 in `[-4, 4] × [1, 1.6]`, seed 11); the pair is a
//! ground segment `(-1,0)–(1,0)` under it and a sky segment `(-1,3)–(1,3)`.
//!
//! It prints, for the root cluster:
//! 1. the tight bound (docs/design.md §2.6) from the stored dense functions at
//!    each cell count N, without and with the refined top
//!    ([`mrvis::visibility::refine`]), and the evaluator's time and bound at
//!    ε = 30, 15, 10 and 1 % of F0 beside the exact reference;
//! 2. *not a proof, a measurement*: the same bound with the exact per-angle
//!    discrepancy `D(θ)` (θ sampled at 2000 points), i.e. what perfectly
//!    tight angular enclosures would give, and the actual error of the
//!    root's estimate;
//! 3. *not a proof, a measurement*: the bound of a refined store that keeps
//!    `τ̄` and `D` per bin of `K` equal bins of the projection `P(θ)`
//!    (only the bins cut by the window's ends contribute `min(D_k, m·k)`;
//!    bins inside the window are exact), for K = 1 … 128.
#![allow(missing_docs)]

use std::time::Instant;

#[path = "support/repro.rs"]
mod support;

use mrvis::formfactor::{BoundForm, EvalParams, cluster_bound, evaluate};
use mrvis::geometry::Interval;
use mrvis::hierarchy::{BuildParams, Hierarchy};
use mrvis::stored::{StoreParams, build_stored};
use mrvis::visibility::functions::projection_half_width;
use mrvis::visibility::refine::RefineParams;
use mrvis::visibility::slice::{intersection_measure, node_blocked_set};

/// `(τ̄, D)` of the slice restricted to the bin `[a, b]`, from the sorted,
/// disjoint blocked intervals `blocked` (docs/design.md §2.3 definitions applied
/// to the bin instead of the whole projection).
fn bin_values(blocked: &[Interval], a: f64, b: f64) -> (f64, f64) {
    let tbar = 1.0 - intersection_measure(blocked, &[Interval::new(a, b)]) / (b - a);
    let (mut g, mut gmax, mut gmin, mut x) = (0.0f64, 0.0f64, 0.0f64, a);
    for iv in blocked {
        let (lo, hi) = (iv.lo.max(a), iv.hi.min(b));
        if hi <= lo {
            continue;
        }
        g += (lo - x) * (1.0 - tbar);
        gmax = gmax.max(g);
        g -= (hi - lo) * tbar;
        gmin = gmin.min(g);
        x = hi;
    }
    g += (b - x) * (1.0 - tbar);
    gmax = gmax.max(g);
    (tbar, gmax - gmin)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let cells: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse())
        .collect::<Result<_, _>>()?;
    let cells = if cells.is_empty() {
        vec![256, 1024]
    } else {
        cells
    };
    let (scene, s1, s2, exact, exact_time) = support::repro_with_exact()?;
    let f0 = exact.unoccluded;
    let pct = |x: f64| 100.0 * x / f0;

    // 1. Stored bounds and the evaluator at each N, without and with the
    //    refined top (visibility::refine, default parameters).
    for (n, refine) in cells
        .iter()
        .flat_map(|&n| [(n, None), (n, Some(RefineParams::default()))])
    {
        let mut params = StoreParams::new("dense".parse()?);
        params.cells = n;
        params.refine = refine;
        let t = Instant::now();
        let stored = build_stored(&scene, &params, None)?;
        let built = t.elapsed();
        let root = cluster_bound(&stored, s1, s2, stored.root(), BoundForm::Tight)?
            .ok_or("the root is not between the supporting lines")?;
        println!(
            "N = {n}{}: built in {built:.1?}; root estimate {:.6}, stored tight bound {:.4} ({:.1} % F0)",
            if refine.is_some() {
                ", refined top"
            } else {
                ""
            },
            root.estimate,
            root.error,
            pct(root.error)
        );
        for eps in [0.3, 0.15, 0.1, 0.01] {
            let r = evaluate(
                &stored,
                s1,
                s2,
                &EvalParams::new(eps * f0, BoundForm::Tight),
            )?;
            println!(
                "  eval ε = {:>4.1} % F0: bound {:.2e}, {:.2?} ({:.1}× the exact reference), {} exact sweeps",
                100.0 * eps,
                r.bound,
                r.stats.elapsed,
                exact_time.as_secs_f64() / r.stats.elapsed.as_secs_f64(),
                r.stats.h_exact + r.stats.exact_leaves
            );
        }
    }

    // 2–3. Exact per-angle values of the root (measurements, not proofs).
    let h = Hierarchy::build(&scene, BuildParams::default())?;
    let root = h.root();
    let (c, e) = (h.node(root).bbox.center(), h.node(root).bbox.extent());
    let half = (2.0f64 / 3.0).atan(); // Θ = [−half, half] for this pair.
    let samples = 2000;
    let step = 2.0 * half / samples as f64;
    let scale = step / (2.0 * s1.length()); // (1/2L1) dθ
    for k in [1usize, 4, 16, 64, 128] {
        let (mut bound, mut err) = (0.0, 0.0);
        for i in 0..samples {
            let th = -half + (i as f64 + 0.5) * step;
            let (s, co) = th.sin_cos();
            // W(θ) = proj S1 ∩ proj S2, in the root's centred frame.
            let off = c.x * co + c.y * s;
            let (wl, wh) = ((-co).max(3.0 * s - co) - off, co.min(3.0 * s + co) - off);
            let blocked = node_blocked_set(&h, root, th);
            let r = projection_half_width(e, th);
            let (mut est, mut b) = (0.0, 0.0);
            for j in 0..k {
                let a0 = -r + 2.0 * r * j as f64 / k as f64;
                let b0 = -r + 2.0 * r * (j + 1) as f64 / k as f64;
                let inside = (wh.min(b0) - wl.max(a0)).max(0.0);
                if inside <= 0.0 {
                    continue;
                }
                let (tbar, d) = bin_values(&blocked, a0, b0);
                est += inside * tbar;
                let m = inside.min(b0 - a0 - inside);
                b += d.min(m * tbar.max(1.0 - tbar));
            }
            let visible = (wh - wl) - intersection_measure(&blocked, &[Interval::new(wl, wh)]);
            err += (visible - est).abs();
            bound += b;
        }
        println!(
            "exact per-angle values, K = {k:>3} bins: root bound {:.2} % F0, actual ∫|error| {:.2} % F0",
            pct(bound * scale),
            pct(err * scale)
        );
    }
    Ok(())
}
