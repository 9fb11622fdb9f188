//! Measuring every backend and parameter set on one scene: bytes per
//! cluster, ns per lookup, bound inflation (bound from stored values ÷ bound
//! from exact values, docs/design.md §5), evaluator time and the worst
//! |F̃ − F| / bound against the exact reference. This is what `mrvis
//! compare`, `choose` and `demo` print and chart.
//!
//! Nothing here re-implements the library: the hierarchy and enclosures come
//! from [`crate::stored::prepare`], the encodings from
//! [`crate::stored::encode_prepared`], the per-cluster bounds from
//! [`crate::formfactor::cluster_bound`], the form factors from
//! [`crate::formfactor::evaluate`] and the truth from
//! [`crate::formfactor::exact_form_factor`].

use super::comparison::Measurement;
use super::timing::upper_ns;
use crate::formfactor::exact_form_factor;
use crate::formfactor::{BoundForm, EvalParams, cluster_bound, evaluate};
use crate::stored::{
    Prepared, StoreParams, StoredHierarchy, backend_name, encode_prepared, exact_prepared,
};
use crate::{Aabb, DVec2, MrvisError, Scene, Segment};
use mrvis_storage::{AnyFunction, CodecSpec};
use mrvis_storage::{Circle, DirectionalFunction, Enclosure};
use serde::de::DeserializeOwned;
use std::time::Instant;

/// Every backend with a ladder of parameters (`--codec` syntax): the
/// uncompressed baseline, dense f32 and bit-packed widths, and three slack
/// targets of τ̄ for each compressed backend.
pub const FULL_LADDER: &[&str] = &[
    "exact",
    "dense:0",
    "dense:8",
    "dense:6",
    "dense:4",
    "dense-auto:0.004",
    "dense-rice:0.004",
    "dense-arith:0.004",
    "haar:0.01",
    "haar:0.004",
    "haar:0.001",
    "d4:0.01",
    "d4:0.004",
    "d4:0.001",
    "d6:0.004",
    "harmonic:0.01",
    "harmonic:0.004",
    "harmonic:0.001",
];

/// One configuration per backend plus the dense widths (fast: `demo` and
/// `--quick`).
pub const QUICK_LADDER: &[&str] = &[
    "exact",
    "dense:0",
    "dense:8",
    "dense:4",
    "dense-rice:0.004",
    "dense-arith:0.004",
    "haar:0.004",
    "d4:0.004",
    "harmonic:0.004",
];

/// A query: a pair of segments between which the form factor is wanted.
#[derive(Clone, Debug, PartialEq)]
pub struct Query {
    /// Short name.
    pub name: String,
    /// The emitter (the form factor is normalised by its length).
    pub s1: Segment,
    /// The receiver.
    pub s2: Segment,
}

/// What to measure and how hard.
#[derive(Clone, Debug, PartialEq)]
pub struct MeasureParams {
    /// ε of the evaluator runs, as a fraction of each query's F0.
    pub eps_fraction: f64,
    /// `upper(θ)` calls per timing repeat.
    pub lookups: usize,
    /// Timing repeats (the median is reported).
    pub repeats: usize,
    /// Largest number of clusters whose bounds are compared per query (the
    /// first ones in preorder, i.e. the top of the hierarchy first).
    pub max_clusters: usize,
}

impl Default for MeasureParams {
    /// ε = 1 % of F0, 50 000 lookups × 21 repeats, up to 512 clusters.
    fn default() -> Self {
        Self {
            eps_fraction: 0.01,
            lookups: 50_000,
            repeats: 21,
            max_clusters: 512,
        }
    }
}

fn seg(a: (f64, f64), b: (f64, f64)) -> Result<Segment, MrvisError> {
    Segment::try_new(DVec2::new(a.0, a.1), DVec2::new(b.0, b.1))
}

/// The bounding box of a scene's occluders.
///
/// # Errors
/// [`MrvisError::BadParameter`] for a scene without occluders.
pub fn scene_box(scene: &Scene) -> Result<Aabb, MrvisError> {
    scene
        .occluders
        .iter()
        .map(Segment::bounding_box)
        .reduce(|a, b| a.union(&b))
        .ok_or_else(|| MrvisError::BadParameter {
            name: "scene",
            reason: "the scene has no occluder".into(),
        })
}

/// Queries around a scene, as a user of a canopy would ask them: ground
/// segments under the occluders' box and sky segments over it (full width,
/// offset, narrow, tilted), and a pair of walls left and right of it.
///
/// # Errors
/// [`MrvisError::BadParameter`] for a scene without occluders.
pub fn default_queries(scene: &Scene) -> Result<Vec<Query>, MrvisError> {
    let b = scene_box(scene)?;
    let e = b.extent();
    let w = e.x.max(e.y * 0.1).max(1e-6);
    let h = e.y.max(e.x * 0.1).max(1e-6);
    let (x0, x1) = (b.min.x - 0.05 * w, b.max.x + 0.05 * w);
    let xm = 0.5 * (x0 + x1);
    let ground = b.min.y - 0.5 * h;
    let sky = b.max.y + 0.5 * h;
    let q = |name: &str, s1: Segment, s2: Segment| Query {
        name: name.into(),
        s1,
        s2,
    };
    Ok(vec![
        q(
            "ground-sky",
            seg((x0, ground), (x1, ground))?,
            seg((x0, sky), (x1, sky))?,
        ),
        q(
            "left-ground to right-sky",
            seg((x0, ground), (x0 + 0.35 * w, ground))?,
            seg((x1 - 0.35 * w, sky), (x1, sky))?,
        ),
        q(
            "narrow",
            seg((xm - 0.05 * w, ground), (xm + 0.05 * w, ground))?,
            seg((xm - 0.05 * w, sky), (xm + 0.05 * w, sky))?,
        ),
        q(
            "half-width",
            seg((x0 + 0.25 * w, ground), (x1 - 0.25 * w, ground))?,
            seg((x0 + 0.25 * w, sky), (x1 - 0.25 * w, sky))?,
        ),
        q(
            "tilted",
            seg((x0, ground - 0.2 * h), (xm, ground))?,
            seg((xm, sky + 0.1 * h), (x1, sky - 0.1 * h))?,
        ),
        q(
            "walls",
            seg(
                (b.min.x - 0.5 * w, b.min.y - 0.1 * h),
                (b.min.x - 0.5 * w, b.max.y + 0.1 * h),
            )?,
            seg(
                (b.max.x + 0.5 * w, b.min.y - 0.1 * h),
                (b.max.x + 0.5 * w, b.max.y + 0.1 * h),
            )?,
        ),
    ])
}

/// The exact reference for each query on the whole scene.
///
/// # Errors
/// The reference's errors (unsupported pairs).
pub fn exact_answers(scene: &Scene, queries: &[Query]) -> Result<Vec<f64>, MrvisError> {
    queries
        .iter()
        .map(|q| Ok(exact_form_factor(q.s1, q.s2, &scene.occluders)?.form_factor))
        .collect()
}

/// Splits `name:value` into the backend name of the spec and a short
/// description of the parameters.
#[must_use]
pub fn describe_codec(codec: &str, spec: &CodecSpec) -> (String, String) {
    let (name, value) = match codec.split_once(':') {
        Some((n, v)) => (n.trim().to_ascii_lowercase(), Some(v.trim().to_string())),
        None => (codec.trim().to_ascii_lowercase(), None),
    };
    let backend = backend_name(spec).to_string();
    let params = match (name.as_str(), value) {
        ("exact", _) => String::new(),
        ("dense", Some(v)) if v == "0" => "f32".into(),
        ("dense", Some(v)) => format!("{v} bits"),
        ("dense", None) => "8 bits".into(),
        ("dense-f32", _) => "f32".into(),
        ("dense-auto", v) => format!("auto, slack {}", v.unwrap_or_else(|| "default".into())),
        ("dense-rice", v) => format!("rice, slack {}", v.unwrap_or_else(|| "default".into())),
        ("dense-arith", v) => format!(
            "range-coded, slack {}",
            v.unwrap_or_else(|| "default".into())
        ),
        ("harmonic-continuous", v) => format!(
            "continuous, slack {}",
            v.unwrap_or_else(|| "default".into())
        ),
        ("d6", v) => format!("D6, slack {}", v.unwrap_or_else(|| "default".into())),
        ("d4", v) | ("daubechies", v) => {
            format!("D4, slack {}", v.unwrap_or_else(|| "default".into()))
        }
        (_, Some(v)) => format!("slack {v}"),
        (_, None) => "default".into(),
    };
    (backend, params)
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The τ̄ functions of every node of an in-memory stored hierarchy.
fn transmittances<F>(stored: &StoredHierarchy<F>) -> Result<Vec<&F>, MrvisError>
where
    F: DirectionalFunction<Domain = Circle> + DeserializeOwned,
{
    (0..stored.len() as u32)
        .map(|id| Ok(&stored.node(id)?.functions.transmittance))
        .collect()
}

/// Per-cluster bounds (tight form) of `stored` and of the exact baseline on
/// the first `max_clusters` clusters inside each query's hull: (median,
/// worst) inflation.
fn inflation<F>(
    stored: &StoredHierarchy<F>,
    exact: &StoredHierarchy<Enclosure<Circle>>,
    queries: &[Query],
    max_clusters: usize,
) -> Result<(f64, f64), MrvisError>
where
    F: DirectionalFunction<Domain = Circle> + DeserializeOwned,
{
    let mut ratios = Vec::new();
    let n = (stored.len() as u32).min(max_clusters as u32);
    for q in queries {
        for id in 0..n {
            let Some(b) = cluster_bound(stored, q.s1, q.s2, id, BoundForm::Tight)? else {
                continue;
            };
            let Some(be) = cluster_bound(exact, q.s1, q.s2, id, BoundForm::Tight)? else {
                continue;
            };
            // Bounds below 1e-12 are rounding allowances, not information.
            if be.error > 1e-12 {
                ratios.push(b.error / be.error);
            }
        }
    }
    let worst = ratios.iter().copied().fold(f64::NAN, f64::max);
    Ok((median(&mut ratios), worst))
}

/// Measures one encoded configuration.
///
/// # Errors
/// Evaluator, geometry and storage errors, naming the query.
#[allow(clippy::too_many_arguments)]
pub fn measure_one<F>(
    stored: &StoredHierarchy<F>,
    exact: &StoredHierarchy<Enclosure<Circle>>,
    backend: String,
    params: String,
    codec: String,
    queries: &[Query],
    truth: &[f64],
    p: &MeasureParams,
) -> Result<Measurement, MrvisError>
where
    F: DirectionalFunction<Domain = Circle> + DeserializeOwned,
{
    let clusters = stored.len().max(1);
    let bytes_per_cluster = stored.function_bytes() as f64 / clusters as f64;
    let mut resident = 0usize;
    for id in 0..stored.len() as u32 {
        let f = &stored.node(id)?.functions;
        resident += f.transmittance.resident_bytes()
            + f.r2.resident_bytes()
            + f.discrepancy.resident_bytes()
            + f.r1
                .iter()
                .map(DirectionalFunction::resident_bytes)
                .sum::<usize>();
    }
    // Seeded angles over [0, π): the lookups a walk over the hierarchy makes.
    let mut rng = super::check::SplitMix64::new(0x00AC_CE55);
    let angles: Vec<f64> = (0..4096)
        .map(|_| rng.next_f64() * std::f64::consts::PI)
        .collect();
    let taus = transmittances(stored)?;
    let ns_per_lookup = upper_ns(&taus, &angles, p.lookups, p.repeats);
    let (inflation, worst_inflation) = inflation(stored, exact, queries, p.max_clusters)?;
    let mut times = Vec::with_capacity(queries.len());
    let mut worst = 0.0f64;
    for (q, &f) in queries.iter().zip(truth) {
        let f0 = exact_form_factor(q.s1, q.s2, &[])?.unoccluded;
        let eps = (p.eps_fraction * f0).max(1e-12);
        let t = Instant::now();
        let r =
            evaluate(stored, q.s1, q.s2, &EvalParams::new(eps, BoundForm::Tight)).map_err(|e| {
                MrvisError::BadParameter {
                    name: "query",
                    reason: format!("evaluating `{}` failed: {e}", q.name),
                }
            })?;
        times.push(t.elapsed().as_secs_f64() * 1e6);
        let err = (r.form_factor - f).abs();
        let ratio = if r.bound > 0.0 {
            err / r.bound
        } else if err > 0.0 {
            f64::INFINITY
        } else {
            0.0
        };
        worst = worst.max(ratio);
    }
    Ok(Measurement {
        backend,
        params,
        codec,
        bytes_per_cluster,
        resident_per_cluster: resident as f64 / clusters as f64,
        ns_per_lookup,
        inflation,
        worst_inflation,
        eval_us: Some(median(&mut times)),
        worst_error_ratio: Some(worst),
    })
}

/// Encodes `prepared` with every codec of `codecs` (`--codec` syntax) and
/// measures each; `progress` receives one line per step.
///
/// # Errors
/// A bad codec name (naming it), codec, evaluator and storage errors.
pub fn measure_all(
    prepared: &Prepared,
    base: &StoreParams,
    codecs: &[String],
    queries: &[Query],
    truth: &[f64],
    p: &MeasureParams,
    progress: &dyn Fn(&str),
) -> Result<Vec<Measurement>, MrvisError> {
    let exact = exact_prepared(prepared, base)?;
    let mut rows = Vec::with_capacity(codecs.len());
    for (i, codec) in codecs.iter().enumerate() {
        let spec: CodecSpec = codec.parse().map_err(|e| MrvisError::BadParameter {
            name: "codecs",
            reason: format!("`{codec}`: {e}"),
        })?;
        let (backend, params) = describe_codec(codec, &spec);
        let t = Instant::now();
        let row = if matches!(spec, CodecSpec::Exact) {
            measure_one(
                &exact,
                &exact,
                backend,
                params,
                codec.clone(),
                queries,
                truth,
                p,
            )?
        } else {
            let store = StoreParams {
                codec: spec,
                upper_codec: None,
                ..base.clone()
            };
            let stored: StoredHierarchy<AnyFunction> = encode_prepared(prepared, &store, None)?;
            let enc = t.elapsed();
            progress(&format!(
                "[{}/{}] {codec}: encoded in {:.1} s, measuring",
                i + 1,
                codecs.len(),
                enc.as_secs_f64()
            ));
            measure_one(
                &stored,
                &exact,
                backend,
                params,
                codec.clone(),
                queries,
                truth,
                p,
            )?
        };
        progress(&format!(
            "[{}/{}] {codec}: {:.0} bytes/cluster, {:.1} ns/lookup, inflation {:.3} ({:.1} s)",
            i + 1,
            codecs.len(),
            row.bytes_per_cluster,
            row.ns_per_lookup,
            row.inflation,
            t.elapsed().as_secs_f64()
        ));
        rows.push(row);
    }
    Ok(rows)
}

/// Chart (d)'s data: for each query, the top-most cluster inside the query's
/// hull and its first child (when inside too), with the paper's bound
/// (§2.5), the tight bound (§2.6) — both from exact values — and the true
/// error |F̃_C − F_C| of the tight form's estimate against the exact
/// reference on that cluster's occluders.
///
/// # Errors
/// Geometry, evaluator and storage errors.
pub fn bound_comparison(
    prepared: &Prepared,
    exact: &StoredHierarchy<Enclosure<Circle>>,
    queries: &[Query],
) -> Result<Vec<super::sweep::BoundRow>, MrvisError> {
    let h = &prepared.hierarchy;
    let mut rows = Vec::new();
    for q in queries {
        let mut picked: Vec<u32> = Vec::new();
        for id in 0..exact.len() as u32 {
            if cluster_bound(exact, q.s1, q.s2, id, BoundForm::Tight)?.is_some() {
                picked.push(id);
                if let Some([c, _]) = h.node(id).children
                    && cluster_bound(exact, q.s1, q.s2, c, BoundForm::Tight)?.is_some()
                {
                    picked.push(c);
                }
                break;
            }
        }
        for id in picked {
            let Some(tight) = cluster_bound(exact, q.s1, q.s2, id, BoundForm::Tight)? else {
                continue;
            };
            let paper = cluster_bound(exact, q.s1, q.s2, id, BoundForm::Paper)?;
            let occluders = h.occluders_of(id);
            let truth = exact_form_factor(q.s1, q.s2, occluders)?.form_factor;
            rows.push(super::sweep::BoundRow {
                name: format!("c{}", rows.len() + 1),
                description: format!("{}: cluster {id} ({} occluders)", q.name, occluders.len()),
                paper_bound: paper.map(|b| b.error),
                tight_bound: tight.error,
                true_error: (tight.estimate - truth).abs(),
            });
        }
    }
    Ok(rows)
}
