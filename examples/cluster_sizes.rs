//! `dense-arith` against bit-packed dense on the τ̄ of *real* clusters
//! (the 2× size goal of storage/README.md): the rigorous per-cell
//! enclosures the precompute stores (docs/design.md §2.3, §4), not the storage
//! crate's five-sample synthetic canopies.
//!
//! `cargo run --release --example cluster_sizes [-- COUNT:LENGTH ...]`
//! (default `3000:0.005 3000:0.01 10000:0.003 1000:0.03`). Each scene is
//! `mrvis generate canopy --seed 11 --count COUNT --leaf-length LENGTH
//! --box=0,0,1,1`, its hierarchy built with leaf size 8 and N = 256 cells.
//! For up to 12 clusters in each size class (20–45, 200–450 and
//! 2000–4500 leaves, first in node order) it prints, per envelope and
//! absolute slack, how many reach 2× below `dense-packed` and below its
//! lean form ([`lean_packed_bytes`]), and the smallest and median ratio.
#![allow(missing_docs)]

use mrvis::scene::generate::{CanopyParams, canopy};
use mrvis::stored::{StoreParams, prepare};
use mrvis::{Aabb, DVec2};
use mrvis_storage::report::{lean_packed_bytes, packed_dense_baseline};
use mrvis_storage::{Circle, Enclosure};
use mrvis_storage::{CodecSpec, Envelope, PlanChoice, Precision};

const CLASSES: [(usize, usize); 3] = [(20, 45), (200, 450), (2000, 4500)];
const PER_CLASS: usize = 12;

/// `(dense-packed, lean packed, dense-arith)` bytes, or `None` if a planner
/// cannot meet the target.
fn sizes(e: &Enclosure<Circle>, s: f64, env: Envelope) -> Option<(usize, usize, usize)> {
    let t = Precision::Absolute(s);
    let base = packed_dense_baseline(e, t, env)?;
    let PlanChoice::Dense { bits, .. } = base.choice else {
        return None;
    };
    let spec = CodecSpec::DenseArith {
        precision: t,
        max_downsample: 8,
    };
    let arith = mrvis_storage::plan(&spec, e, env).ok()?;
    Some((
        base.predicted_bytes,
        lean_packed_bytes(e.len(), bits, env),
        arith.predicted_bytes,
    ))
}

/// `met/count, min, median` of the ratios.
fn summary(mut r: Vec<f64>) -> String {
    if r.is_empty() {
        return "— | — | —".into();
    }
    r.sort_by(f64::total_cmp);
    let met = r.iter().filter(|&&x| x >= 2.0).count();
    format!("{met}/{} | {:.2} | {:.2}", r.len(), r[0], r[r.len() / 2])
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let configs: Vec<String> = if args.is_empty() {
        ["3000:0.005", "3000:0.01", "10000:0.003", "1000:0.03"]
            .map(String::from)
            .to_vec()
    } else {
        args
    };
    println!(
        "| scene | cluster leaves | envelope | slack | 2× packed | min | median | 2× lean | min | median | τ̄ range |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for cfg in &configs {
        let (count, length) = cfg
            .split_once(':')
            .ok_or_else(|| format!("expected COUNT:LENGTH, found {cfg:?}"))?;
        let scene = canopy(&CanopyParams {
            seed: 11,
            count: count.parse()?,
            region: Aabb::new(DVec2::new(0.0, 0.0), DVec2::new(1.0, 1.0)),
            leaf_length: length.parse()?,
            ..CanopyParams::default()
        })?;
        let p = prepare(&scene, &StoreParams::new(CodecSpec::Exact), None)?;
        let h = &p.hierarchy;
        for (lo_n, hi_n) in CLASSES {
            let ids: Vec<usize> = (0..h.len())
                .filter(|&i| (lo_n..=hi_n).contains(&h.occluders_of(i as u32).len()))
                .take(PER_CLASS)
                .collect();
            if ids.is_empty() {
                continue;
            }
            let encs: Vec<&Enclosure<Circle>> = ids
                .iter()
                .map(|&i| &p.precomputed.clusters[i].transmittance)
                .collect();
            let (vmin, vmax) = encs.iter().fold((f64::INFINITY, 0.0f64), |(a, b), e| {
                let lo = e.lo().iter().copied().fold(f64::INFINITY, f64::min);
                let hi = e.hi().iter().copied().fold(0.0, f64::max);
                (a.min(lo), b.max(hi))
            });
            for env in [Envelope::UpperOnly, Envelope::TwoSided] {
                for s in [0.001, 0.004, 0.01] {
                    let (mut packed, mut lean) = (Vec::new(), Vec::new());
                    for e in &encs {
                        if let Some((b, l, a)) = sizes(e, s, env) {
                            packed.push(b as f64 / a as f64);
                            lean.push(l as f64 / a as f64);
                        }
                    }
                    println!(
                        "| {cfg} | {lo_n}–{hi_n} | {env:?} | {s} | {} | {} | {vmin:.3}–{vmax:.3} |",
                        summary(packed),
                        summary(lean)
                    );
                }
            }
        }
    }
    Ok(())
}
