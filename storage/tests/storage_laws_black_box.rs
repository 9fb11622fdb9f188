//! Outside probes of the storage laws (function.rs) with inputs the other
//! test files do not use: extreme magnitudes (±1e300, ±1e-300, subnormals,
//! `f32::MAX` and just above, `±f64::MAX`), f32 halfway points, degenerate
//! enclosures (all equal, `lo = hi`, `lo = −hi`, one spike, one outlier),
//! odd and large cell counts, angles at cell edges ±1..4 ulp, ±0, the
//! period, huge and non-finite angles, and windows of every awkward shape
//! (zero length, just under / exactly / over a period, wrapping, starting
//! on an edge, huge, non-finite ends). Only the public API is used.
//!
//! "Touches" is checked twice: against `Circle::span` (the domain's own
//! definition) and against an independent geometric computation of the
//! cells a closed arc definitely meets (with a margin, so that rounding at
//! edges cannot produce false alarms).

use mrvis_storage::container::{ContainerReader, ContainerWriter, Header, Limits};
use mrvis_storage::{
    AnyFunction, ArcWindow, Circle, CodecSpec, DirectionalFunction, Enclosure, StorageError,
    encode, plan, plan_budget, wire,
};
use mrvis_storage::{BudgetItem, Envelope, Precision, RELATIVE_FLOOR, Target};
use proptest::prelude::*;
use std::f64::consts::PI;
use std::panic::{AssertUnwindSafe, catch_unwind};

// ---------------------------------------------------------------------------
// Small helpers
// ---------------------------------------------------------------------------

/// A key that orders every non-NaN `f64` like its value (−0 just below +0).
fn ord_key(x: f64) -> i64 {
    let b = x.to_bits() as i64;
    b ^ ((((b >> 63) as u64) >> 1) as i64)
}

/// `x` moved by `k` representable steps (through −0 / +0), saturating at ±∞.
fn ulps(x: f64, k: i64) -> f64 {
    let key = ord_key(x).saturating_add(k);
    let y = f64::from_bits((key ^ ((((key >> 63) as u64) >> 1) as i64)) as u64);
    if y.is_nan() {
        if k > 0 {
            f64::INFINITY
        } else {
            f64::NEG_INFINITY
        }
    } else {
        y
    }
}

/// A deterministic generator (SplitMix64).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unit()
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

fn enc(lo: Vec<f64>, hi: Vec<f64>) -> Enclosure<Circle> {
    let d = Circle::half_turn(lo.len()).unwrap();
    Enclosure::try_new(d, lo, hi).unwrap()
}

fn exact(v: Vec<f64>) -> Enclosure<Circle> {
    let d = Circle::half_turn(v.len()).unwrap();
    Enclosure::exact(d, v).unwrap()
}

// ---------------------------------------------------------------------------
// Value distributions
// ---------------------------------------------------------------------------

/// Names of the value distributions of [`distribution`].
const DISTS: &[&str] = &[
    "zero",
    "neg-const",
    "huge-pos",
    "huge-neg",
    "tiny",
    "subnormal-mixed",
    "f32max",
    "f32max-up",
    "above-f32",
    "f32-halfway",
    "lo-eq-neg-hi",
    "spike-1e30",
    "spike-1e300",
    "outlier-neg",
    "mixed-magnitudes",
    "f64max-band",
    "random-width",
    "alternating",
    "neg-random",
    "zeros-and-ones",
];

/// An enclosure on `n` cells of distribution `name`.
fn distribution(name: &str, n: usize, seed: u64) -> Enclosure<Circle> {
    let mut r = Rng(seed ^ ((n as u64) << 20) ^ 0x5eed);
    let eq = |v: Vec<f64>| exact(v);
    match name {
        "zero" => eq(vec![0.0; n]),
        "neg-const" => eq(vec![-0.75; n]),
        "huge-pos" => eq(vec![1e300; n]),
        "huge-neg" => eq(vec![-1e300; n]),
        "tiny" => eq(vec![1e-300; n]),
        "subnormal-mixed" => eq((0..n)
            .map(|_| {
                let k = r.range(-1e6, 1e6).round();
                k * 5e-324
            })
            .collect()),
        "f32max" => eq(vec![f64::from(f32::MAX); n]),
        "f32max-up" => {
            let m = f64::from(f32::MAX);
            enc(vec![m; n], vec![ulps(m, 1); n])
        }
        "above-f32" => eq((0..n).map(|_| r.range(3.41e38, 3.5e38)).collect()),
        "f32-halfway" => eq((0..n)
            .map(|_| {
                let a = r.range(-10.0, 10.0) as f32;
                let b = f32::from_bits(if a >= 0.0 {
                    a.to_bits() + 1
                } else {
                    a.to_bits() - 1
                });
                0.5 * (f64::from(a) + f64::from(b))
            })
            .collect()),
        "lo-eq-neg-hi" => {
            let hi: Vec<f64> = (0..n).map(|_| r.range(0.0, 2.0)).collect();
            let lo = hi.iter().map(|h| -h).collect();
            enc(lo, hi)
        }
        "spike-1e30" | "spike-1e300" => {
            let mut v = vec![0.0; n];
            v[r.below(n)] = if name == "spike-1e30" { 1e30 } else { 1e300 };
            eq(v)
        }
        "outlier-neg" => {
            let mut lo: Vec<f64> = (0..n).map(|_| r.range(0.0, 1.0)).collect();
            let hi: Vec<f64> = lo.iter().map(|l| l + 0.01).collect();
            lo[r.below(n)] = -1e12;
            enc(lo, hi)
        }
        "mixed-magnitudes" => eq((0..n)
            .map(|_| {
                let s = if r.unit() < 0.5 { -1.0 } else { 1.0 };
                s * 10f64.powf(r.range(-300.0, 300.0))
            })
            .collect()),
        "f64max-band" => enc(vec![-f64::MAX; n], vec![f64::MAX; n]),
        "random-width" => {
            let lo: Vec<f64> = (0..n).map(|_| r.range(-1.0, 2.0)).collect();
            let hi = lo.iter().map(|l| l + r.range(0.0, 0.3)).collect();
            enc(lo, hi)
        }
        "alternating" => eq((0..n)
            .map(|c| if c % 2 == 0 { 1.0 } else { -1.0 })
            .collect()),
        "neg-random" => {
            let lo: Vec<f64> = (0..n).map(|_| r.range(-5.0, -1.0)).collect();
            let hi = lo.iter().map(|l| l + r.range(0.0, 0.5)).collect();
            enc(lo, hi)
        }
        "zeros-and-ones" => eq((0..n)
            .map(|_| if r.unit() < 0.3 { 0.0 } else { 1.0 })
            .collect()),
        other => panic!("unknown distribution {other}"),
    }
}

// ---------------------------------------------------------------------------
// Codecs
// ---------------------------------------------------------------------------

/// Every codec, with an absolute slack target `abs` and a relative one.
fn specs(abs: f64) -> Vec<CodecSpec> {
    let mut v = vec![
        CodecSpec::Exact,
        CodecSpec::Dense {
            bits: 0,
            downsample: 1,
        },
        CodecSpec::Dense {
            bits: 1,
            downsample: 1,
        },
        CodecSpec::Dense {
            bits: 8,
            downsample: 1,
        },
        CodecSpec::Dense {
            bits: 16,
            downsample: 1,
        },
        CodecSpec::Dense {
            bits: 8,
            downsample: 4,
        },
        CodecSpec::Haar {
            target: Target::Coefficients(2),
            block_shift: None,
            coeff_step: None,
        },
        CodecSpec::Haar {
            target: Target::Bytes(48),
            block_shift: None,
            coeff_step: None,
        },
        CodecSpec::Daubechies {
            taps: 6,
            target: Target::Coefficients(3),
            block_shift: Some(0),
            coeff_step: None,
        },
        CodecSpec::Harmonic {
            target: Target::Coefficients(3),
            continuous: false,
            block_shift: None,
            coeff_step: None,
        },
        CodecSpec::Harmonic {
            target: Target::Coefficients(4),
            continuous: true,
            block_shift: None,
            coeff_step: None,
        },
    ];
    for p in [Precision::Absolute(abs), Precision::Relative(0.05)] {
        v.push(CodecSpec::DenseFor {
            precision: p,
            max_downsample: 4,
        });
        v.push(CodecSpec::DenseRice {
            precision: p,
            max_downsample: 2,
        });
        v.push(CodecSpec::DenseArith {
            precision: p,
            max_downsample: 4,
        });
        let t = Target::Slack(p);
        v.push(CodecSpec::Haar {
            target: t,
            block_shift: None,
            coeff_step: None,
        });
        for taps in [4, 6] {
            v.push(CodecSpec::Daubechies {
                taps,
                target: t,
                block_shift: None,
                coeff_step: None,
            });
        }
        for continuous in [false, true] {
            v.push(CodecSpec::Harmonic {
                target: t,
                continuous,
                block_shift: None,
                coeff_step: None,
            });
        }
    }
    v
}

/// The slack target a spec promises, if any.
fn slack_target(spec: &CodecSpec) -> Option<Precision> {
    match spec {
        CodecSpec::DenseFor { precision, .. }
        | CodecSpec::DenseRice { precision, .. }
        | CodecSpec::DenseArith { precision, .. } => Some(*precision),
        CodecSpec::Haar {
            target: Target::Slack(p),
            ..
        }
        | CodecSpec::Daubechies {
            target: Target::Slack(p),
            ..
        }
        | CodecSpec::Harmonic {
            target: Target::Slack(p),
            ..
        } => Some(*p),
        _ => None,
    }
}

/// The documented allowance (README, codec.rs `RELATIVE_FLOOR`).
fn allowed(p: Precision, e: &Enclosure<Circle>, c: usize) -> f64 {
    match p {
        Precision::Absolute(a) => a,
        Precision::Relative(r) => {
            let m = e.hi().iter().fold(0.0f64, |a, h| a.max(h.abs()));
            r * e.hi()[c].abs().max(RELATIVE_FLOOR * m)
        }
    }
}

/// A slack target on the scale of the data (0.01 of the largest magnitude),
/// so that plans succeed on extreme inputs too.
fn scaled_abs(e: &Enclosure<Circle>) -> f64 {
    let m = e
        .lo()
        .iter()
        .chain(e.hi())
        .fold(0.0f64, |a, v| a.max(v.abs()));
    if m.is_finite() && m > 0.0 {
        (0.01 * m).max(f64::MIN_POSITIVE)
    } else {
        0.004
    }
}

// ---------------------------------------------------------------------------
// Probe angles and windows
// ---------------------------------------------------------------------------

/// Angles probing cell `c`: both edges, ±1..4 ulp, the centre, and the
/// same shifted by whole periods (small and huge shifts).
fn cell_probes(d: &Circle, c: usize, out: &mut Vec<f64>) {
    let (a, b) = d.cell_range(c);
    let p = d.period();
    let mut base = vec![0.5 * (a + b)];
    for e in [a, b] {
        for k in -4..=4 {
            base.push(ulps(e, k));
        }
    }
    for t in base {
        out.push(t);
        for s in [-3.0, -1.0, 1.0, 2.0, 1e6] {
            out.push(t + s * p);
        }
    }
}

/// Angles independent of the cells: zeros, the period and its neighbours,
/// negative, huge and tiny angles.
fn special_angles(d: &Circle) -> Vec<f64> {
    let p = d.period();
    let mut v = vec![
        0.0,
        -0.0,
        p,
        -p,
        2.0 * p,
        5e-324,
        -5e-324,
        f64::MIN_POSITIVE,
        -f64::MIN_POSITIVE,
        1e-300,
        -1e-300,
        -1e-17,
        1e6,
        -1e6,
        1e15,
        -1e15,
        1e17,
        1e300,
        -1e300,
        f64::MAX,
        -f64::MAX,
        p * 1e15,
        -p * 1e15,
    ];
    for k in 1..=4 {
        v.extend([ulps(p, -k), ulps(p, k), ulps(-p, k), ulps(-p, -k)]);
        v.extend([ulps(0.0, k), ulps(-0.0, -k)]);
    }
    v
}

/// Windows of every awkward shape for domain `d`.
fn windows(d: &Circle, r: &mut Rng) -> Vec<ArcWindow> {
    let p = d.period();
    let w = d.cell_width();
    let n = d.cells();
    let raw = |start: f64, end: f64| ArcWindow { start, end };
    let mut v = vec![
        raw(0.0, 0.0),
        raw(-0.0, -0.0),
        raw(0.0, p),
        raw(0.0, ulps(p, -1)),
        raw(-0.0, p),
        raw(p, 2.0 * p),
        raw(-p, 0.0),
        raw(0.0, 10.0 * p),
        raw(1e15, 1e15 + 0.3),
        raw(-1e15, -1e15 + 0.3),
        raw(1e300, 1e300),
        raw(-f64::MAX, f64::MAX),
        raw(f64::NEG_INFINITY, f64::INFINITY),
        raw(0.0, f64::INFINITY),
        raw(f64::NEG_INFINITY, 0.0),
        raw(f64::NAN, 1.0),
        raw(0.0, f64::NAN),
        raw(f64::NAN, f64::NAN),
        raw(p - 0.5 * w, p + 0.5 * w),
        raw(-0.5 * w, 0.5 * w),
    ];
    for _ in 0..12 {
        let c = r.below(n);
        let (a, b) = d.cell_range(c);
        let k = r.below(n + 2) as f64;
        for start in [a, b, ulps(a, 1), ulps(a, -1), ulps(b, -2)] {
            for len in [
                0.0,
                w,
                ulps(w, -1),
                k * w,
                p,
                ulps(p, -1),
                ulps(p, 1),
                p - 0.5 * w,
                p - 0.01 * w,
                1.5 * p,
            ] {
                v.push(raw(start, start + len));
            }
        }
        let s = r.range(-3.0 * p, 3.0 * p);
        v.push(raw(s, s + r.range(0.0, p)));
        v.push(raw(s, s + r.range(0.0, 3.0 * w)));
    }
    v
}

/// The cells a closed arc `[start, end]` (`end ≥ start`, finite) definitely
/// meets: a cell counts when a point at least `margin` inside it lies at
/// least `margin` inside the arc (so edge rounding cannot matter).
fn definitely_touched(d: &Circle, w: ArcWindow) -> Vec<usize> {
    let (p, cw, n) = (d.period(), d.cell_width(), d.cells());
    let len = w.end - w.start;
    if !(w.start.is_finite() && w.end.is_finite()) || len.is_nan() {
        return (0..n).collect();
    }
    if len < 0.0 {
        return Vec::new();
    }
    if len >= p {
        return (0..n).collect();
    }
    let s0 = w.start.rem_euclid(p);
    let e0 = s0 + len;
    // Margins relative to the angle magnitudes involved (the ends of a
    // window at 1e15 are known only to an ulp of 1e15).
    let scale = w.start.abs().max(w.end.abs()).max(p);
    let m = 64.0 * f64::EPSILON * scale + 1e-9 * cw;
    let mut out = Vec::new();
    for c in 0..n {
        let (a, b) = (c as f64 * cw, (c + 1) as f64 * cw);
        let hit = [0.0, p].iter().any(|&k| {
            let (ca, cb) = (a + k + m, b + k - m);
            let (wa, wb) = (s0 + m, e0 - m);
            ca <= cb && wa <= wb && ca.max(wa) <= cb.min(wb)
        });
        if hit {
            out.push(c);
        }
    }
    out
}

// ---------------------------------------------------------------------------
// The checker
// ---------------------------------------------------------------------------

/// Every probe angle used for `d` (cells sampled when `d` is large).
fn all_angles(d: &Circle, r: &mut Rng) -> Vec<f64> {
    let n = d.cells();
    let mut v = special_angles(d);
    let cells: Vec<usize> = if n <= 512 {
        (0..n).collect()
    } else {
        let mut c: Vec<usize> = (0..8).chain(n - 8..n).collect();
        c.extend((0..200).map(|_| r.below(n)));
        c
    };
    for c in cells {
        cell_probes(d, c, &mut v);
    }
    // Shifts by whole periods overflow on huge periods: non-finite angles
    // are probed separately.
    v.retain(|t| t.is_finite());
    v
}

/// Checks laws 1–5 (and the wire round trip, and the slack target when
/// `target` is given) of `f` against `e`; returns every violation found.
fn check(
    f: &AnyFunction,
    e: &Enclosure<Circle>,
    env: Envelope,
    target: Option<Precision>,
    predicted_slack: Option<f64>,
    seed: u64,
    geometric: bool,
) -> Vec<String> {
    let d = *e.domain();
    let mut bad = Vec::new();
    let mut r = Rng(seed);
    let mut say = |s: String| {
        if bad.len() < 6 {
            bad.push(s);
        }
    };
    if f.domain() != &d {
        say(format!("domain {:?} != {:?}", f.domain(), d));
        return bad;
    }
    // Law 5 and the wire round trip.
    let bytes = match wire::to_bytes(f) {
        Ok(b) => b,
        Err(err) => {
            say(format!("to_bytes failed: {err}"));
            return bad;
        }
    };
    if f.serialized_bytes() != bytes.len() {
        say(format!(
            "serialized_bytes {} != wire length {}",
            f.serialized_bytes(),
            bytes.len()
        ));
    }
    if f.resident_bytes() < std::mem::size_of::<AnyFunction>() {
        say(format!("resident_bytes {} too small", f.resident_bytes()));
    }
    let g: AnyFunction = match wire::from_bytes::<AnyFunction>(&bytes) {
        Ok((g, used)) => {
            if used != bytes.len() {
                say(format!("decoded {used} of {} bytes", bytes.len()));
            }
            g
        }
        Err(err) => {
            say(format!("round trip decode failed: {err}"));
            return bad;
        }
    };
    let same = |x: f64, y: f64| x.to_bits() == y.to_bits();
    // Laws 1 and 2 at every probe angle.
    for t in all_angles(&d, &mut r) {
        let c = d.cell_of_angle(t);
        let (u, l) = (f.upper(t), f.lower(t));
        if u.is_nan() || l.is_nan() {
            say(format!("NaN at θ = {t:e}: upper {u}, lower {l}"));
            continue;
        }
        if u < e.hi()[c] {
            say(format!(
                "law 1: upper({t:e}) = {u:e} < hi[{c}] = {:e}",
                e.hi()[c]
            ));
        }
        if l > e.lo()[c] {
            say(format!(
                "law 2: lower({t:e}) = {l:e} > lo[{c}] = {:e}",
                e.lo()[c]
            ));
        }
        if !same(u, g.upper(t)) || !same(l, g.lower(t)) {
            say(format!("wire round trip changes the answer at θ = {t:e}"));
        }
        if let Some(p) = target {
            let a = allowed(p, e, c);
            let s = u - e.hi()[c];
            if s > a {
                say(format!(
                    "slack target {p:?}: upper({t:e}) − hi[{c}] = {s:e} > {a:e}"
                ));
            }
            if env == Envelope::TwoSided && e.lo()[c] - l > a {
                say(format!(
                    "slack target {p:?}: lo[{c}] − lower({t:e}) = {:e} > {a:e}",
                    e.lo()[c] - l
                ));
            }
            if let Some(ps) = predicted_slack {
                if s > ps {
                    say(format!(
                        "predicted slack {ps:e} < upper({t:e}) − hi[{c}] = {s:e}"
                    ));
                }
            }
        }
    }
    // Non-finite angles: no NaN, no panic, and (cell_of maps them to cell 0)
    // the law against cell 0.
    for t in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -f64::NAN] {
        let (u, l) = (f.upper(t), f.lower(t));
        let c = d.cell_of_angle(t);
        if u.is_nan() || l.is_nan() {
            say(format!("NaN at non-finite θ = {t}: upper {u}, lower {l}"));
        } else if u < e.hi()[c] || l > e.lo()[c] {
            say(format!(
                "non-finite θ = {t}: [{l:e}, {u:e}] misses cell {c} [{:e}, {:e}]",
                e.lo()[c],
                e.hi()[c]
            ));
        }
    }
    // Laws 3 and 4.
    for w in windows(&d, &mut r) {
        let (mx, mn) = (f.max_over(w), f.min_over(w));
        if mx.is_nan() || mn.is_nan() {
            say(format!("NaN window {w:?}: max {mx}, min {mn}"));
            continue;
        }
        let mut cells: Vec<usize> = d.span(w).cells(d.cells()).collect();
        if geometric {
            cells.extend(definitely_touched(&d, w));
        }
        for c in cells {
            if mx < e.hi()[c] {
                say(format!(
                    "law 3: max_over({w:?}) = {mx:e} < hi[{c}] = {:e} (span {:?})",
                    e.hi()[c],
                    d.span(w)
                ));
                break;
            }
            if mn > e.lo()[c] {
                say(format!(
                    "law 4: min_over({w:?}) = {mn:e} > lo[{c}] = {:e} (span {:?})",
                    e.lo()[c],
                    d.span(w)
                ));
                break;
            }
        }
        if !same(mx, g.max_over(w)) || !same(mn, g.min_over(w)) {
            say(format!("wire round trip changes the window answer {w:?}"));
        }
    }
    bad
}

/// Plans, encodes and checks one (spec, enclosure, envelope). `Ok(None)`:
/// the codec refused with an acceptable error; `Ok(Some(f))`: built and
/// clean; `Err(report)`: a violation, a panic or a bad error.
fn probe_one(
    spec: &CodecSpec,
    e: &Enclosure<Circle>,
    env: Envelope,
    seed: u64,
) -> Result<Option<AnyFunction>, String> {
    let run = catch_unwind(AssertUnwindSafe(|| {
        let p = match plan(spec, e, env) {
            Ok(p) => p,
            Err(err) => return Ok(Err(err)),
        };
        if p.cells != e.len() {
            return Err(format!("plan for {} cells", p.cells));
        }
        let _ = p.to_string();
        let f = encode(&p, e).map_err(|err| format!("plan succeeded, encode failed: {err}"))?;
        if f.serialized_bytes() != p.predicted_bytes {
            return Err(format!(
                "predicted bytes {} != serialized {}",
                p.predicted_bytes,
                f.serialized_bytes()
            ));
        }
        let bad = check(
            &f,
            e,
            env,
            slack_target(spec),
            Some(p.predicted_slack),
            seed,
            false,
        );
        if bad.is_empty() {
            Ok(Ok(f))
        } else {
            Err(bad.join("\n    "))
        }
    }));
    match run {
        Err(panic) => {
            let msg = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| (*s).to_string()))
                .unwrap_or_default();
            Err(format!("PANIC: {msg}"))
        }
        Ok(Err(m)) => Err(m),
        Ok(Ok(Ok(f))) => Ok(Some(f)),
        Ok(Ok(Err(err))) => {
            let text = err.to_string();
            let useful = text.len() > 20;
            if std::env::var("LAWS_OUTSIDE_VERBOSE").is_ok() {
                eprintln!("REFUSED {} {spec:?} {env:?}: {text}", e.len());
            }
            match err {
                StorageError::BadParameter { .. } | StorageError::BadInput(_) if useful => Ok(None),
                _ => Err(format!("unexpected or useless error: {err:?}")),
            }
        }
    }
}

/// Runs every spec on `e` in both envelopes; pushes violations to `fails`,
/// and round-trips the built functions through the container.
fn sweep(label: &str, e: &Enclosure<Circle>, fails: &mut Vec<String>, built: &mut usize) {
    let mut funcs = Vec::new();
    let abs_targets = [0.004, scaled_abs(e)];
    let mut list = specs(abs_targets[0]);
    if abs_targets[1] != abs_targets[0] {
        list.extend(
            specs(abs_targets[1])
                .into_iter()
                .filter(|s| matches!(slack_target(s), Some(Precision::Absolute(_)))),
        );
    }
    for (si, spec) in list.iter().enumerate() {
        for env in [Envelope::TwoSided, Envelope::UpperOnly] {
            match probe_one(spec, e, env, si as u64 * 7 + 1) {
                Ok(Some(f)) => {
                    *built += 1;
                    funcs.push(f);
                }
                Ok(None) => {}
                Err(m) => fails.push(format!("{label} / {spec:?} / {env:?}:\n    {m}")),
            }
        }
    }
    if let Err(m) = container_round_trip(&funcs) {
        fails.push(format!("{label}: container: {m}"));
    }
}

/// Writes `funcs` into a container (one frame) and reads them back; the
/// answers must be bit-identical.
fn container_round_trip(funcs: &[AnyFunction]) -> Result<(), String> {
    if funcs.is_empty() {
        return Ok(());
    }
    let mut w = ContainerWriter::new(Header::new("laws-outside", "any").with_count("functions", 1));
    w.push_frame(funcs).map_err(|e| e.to_string())?;
    let bytes = w.to_bytes().map_err(|e| e.to_string())?;
    let r = ContainerReader::from_bytes(bytes, Limits::default()).map_err(|e| e.to_string())?;
    let back: Vec<AnyFunction> = r.read_frame(0).map_err(|e| e.to_string())?;
    if back.len() != funcs.len() {
        return Err(format!("{} of {} functions", back.len(), funcs.len()));
    }
    for (f, g) in funcs.iter().zip(&back) {
        let d = *f.domain();
        let p = d.period();
        for k in 0..64 {
            let t = -p + k as f64 * (3.0 * p / 63.0);
            if f.upper(t).to_bits() != g.upper(t).to_bits()
                || f.lower(t).to_bits() != g.lower(t).to_bits()
            {
                return Err(format!("{} differs at θ = {t}", f.backend_name()));
            }
            let w = ArcWindow::new(t, t + 0.37 * k as f64);
            if f.max_over(w).to_bits() != g.max_over(w).to_bits()
                || f.min_over(w).to_bits() != g.min_over(w).to_bits()
            {
                return Err(format!("{} window differs at {w:?}", f.backend_name()));
            }
        }
        if f.serialized_bytes() != g.serialized_bytes() {
            return Err("serialized bytes changed".into());
        }
    }
    Ok(())
}

fn report(fails: &[String]) {
    assert!(
        fails.is_empty(),
        "{} violations:\n{}",
        fails.len(),
        fails.join("\n")
    );
}

// ---------------------------------------------------------------------------
// Deterministic sweeps
// ---------------------------------------------------------------------------

#[test]
fn sweep_small_and_odd_cell_counts() {
    let mut fails = Vec::new();
    let mut built = 0;
    for &n in &[1usize, 2, 3, 5, 7, 16, 100] {
        for (k, name) in DISTS.iter().enumerate() {
            let e = distribution(name, n, k as u64);
            sweep(&format!("{name}/N={n}"), &e, &mut fails, &mut built);
        }
    }
    assert!(built > 1000, "only {built} functions built");
    report(&fails);
}

#[test]
fn sweep_medium_cell_counts() {
    let mut fails = Vec::new();
    let mut built = 0;
    for &n in &[257usize] {
        for (k, name) in DISTS.iter().enumerate() {
            let e = distribution(name, n, 100 + k as u64);
            sweep(&format!("{name}/N={n}"), &e, &mut fails, &mut built);
        }
    }
    assert!(built > 150, "only {built} functions built");
    report(&fails);
}

/// N = 4096 and 5000 (not a power of two): every codec whose planning is
/// fast at this size (the slack-searching wavelet and harmonic planners
/// take seconds per call here and are covered at smaller N).
#[test]
fn sweep_large_cell_counts() {
    let mut fails = Vec::new();
    let mut built = 0;
    for &n in &[4096usize, 5000] {
        for (k, name) in [
            "random-width",
            "spike-1e300",
            "f32-halfway",
            "mixed-magnitudes",
        ]
        .iter()
        .enumerate()
        {
            let e = distribution(name, n, 40 + k as u64);
            let mut funcs = Vec::new();
            for (si, spec) in specs(scaled_abs(&e)).iter().enumerate() {
                let slow = matches!(
                    spec,
                    CodecSpec::Haar {
                        target: Target::Slack(_) | Target::Bytes(_),
                        ..
                    } | CodecSpec::Daubechies {
                        target: Target::Slack(_),
                        ..
                    } | CodecSpec::Harmonic {
                        target: Target::Slack(_),
                        ..
                    }
                );
                if slow {
                    continue;
                }
                let env = if si % 2 == 0 {
                    Envelope::TwoSided
                } else {
                    Envelope::UpperOnly
                };
                match probe_one(spec, &e, env, si as u64) {
                    Ok(Some(f)) => {
                        built += 1;
                        funcs.push(f);
                    }
                    Ok(None) => {}
                    Err(m) => fails.push(format!("{name}/N={n} / {spec:?} / {env:?}:\n    {m}")),
                }
            }
            if let Err(m) = container_round_trip(&funcs) {
                fails.push(format!("{name}/N={n}: container: {m}"));
            }
        }
    }
    assert!(built > 40, "only {built} functions built");
    report(&fails);
}

// ---------------------------------------------------------------------------
// Windows: the domain's own notion of "touches"
// ---------------------------------------------------------------------------

/// Every codec built on `e` (both envelopes) that the planner accepts.
fn build_all(e: &Enclosure<Circle>) -> Vec<(String, AnyFunction)> {
    let mut out = Vec::new();
    for spec in specs(0.004) {
        for env in [Envelope::TwoSided, Envelope::UpperOnly] {
            if let Ok(p) = plan(&spec, e, env) {
                out.push((format!("{spec:?}/{env:?}"), encode(&p, e).unwrap()));
            }
        }
    }
    out
}

/// A window a little shorter than the period whose end wraps round into
/// the cell it starts in covers (almost) the whole circle, but
/// `Circle::span` returns only that one cell (domain.rs, `span`: when
/// `cell_of_angle(end) == cell_of_angle(start)` the `last >= first` branch
/// gives `count = 1`; the comment there claims this "cannot happen"), so
/// every backend's `max_over` / `min_over` — all of which enumerate cells
/// through `span` — misses every other cell (laws 3 and 4).
#[test]
fn window_just_shorter_than_a_period_touches_every_cell() {
    let n = 8;
    let d = Circle::half_turn(n).unwrap();
    let w = d.cell_width();
    // [3.9 w, 3.9 w + π − 0.05 w] = [3.9 w, π) ∪ [0, 3.85 w] (mod π).
    let win = ArcWindow::new(3.9 * w, 3.9 * w + PI - 0.05 * w);
    let touched = definitely_touched(&d, win);
    assert_eq!(touched, (0..n).collect::<Vec<_>>(), "independent geometry");
    let span = d.span(win);
    assert_eq!(
        span.len, n,
        "Circle::span({win:?}) = {span:?}: the arc meets all {n} cells"
    );
    let mut v = vec![0.0; n];
    v[0] = 1.0;
    let e = exact(v);
    for (name, f) in build_all(&e) {
        assert!(f.max_over(win) >= 1.0, "{name}: max_over({win:?})");
        assert!(f.min_over(win) <= 0.0, "{name}: min_over({win:?})");
    }
}

/// The same defect on every cell count and start cell: sweep the codecs
/// with the independent geometric notion of the cells a window meets.
#[test]
fn windows_meet_every_geometrically_touched_cell() {
    let mut fails = Vec::new();
    for &n in &[1usize, 2, 3, 8, 64] {
        let e = distribution("zeros-and-ones", n, 3);
        for (name, f) in build_all(&e) {
            let bad = check(&f, &e, Envelope::UpperOnly, None, None, 11, true);
            if !bad.is_empty() {
                fails.push(format!("N={n} {name}:\n    {}", bad.join("\n    ")));
            }
        }
    }
    report(&fails);
}

// ---------------------------------------------------------------------------
// Relative precision, dense-arith steps, budgets
// ---------------------------------------------------------------------------

/// Relative targets on negative, zero and mixed-sign functions: an error
/// with a useful message, or a function meeting the documented allowance
/// `r · max(|hi_c|, RELATIVE_FLOOR · max|hi|)` at every probe angle.
#[test]
fn relative_precision_on_zeros_and_negatives() {
    let mut fails = Vec::new();
    let mut built = 0;
    for &n in &[1usize, 4, 33, 64] {
        for name in [
            "zero",
            "neg-const",
            "neg-random",
            "lo-eq-neg-hi",
            "alternating",
        ] {
            let e = distribution(name, n, 9);
            for r in [1e-9, 0.01, 0.5, 2.0] {
                for spec in specs(0.004) {
                    if !matches!(slack_target(&spec), Some(Precision::Relative(_))) {
                        continue;
                    }
                    let spec = spec.with_target(Target::Slack(Precision::Relative(r)));
                    for env in [Envelope::TwoSided, Envelope::UpperOnly] {
                        match probe_one(&spec, &e, env, 5) {
                            Ok(Some(_)) => built += 1,
                            Ok(None) => {}
                            Err(m) => fails.push(format!("{name}/N={n} {spec:?} {env:?}: {m}")),
                        }
                    }
                }
            }
        }
    }
    assert!(built > 100, "only {built} built");
    report(&fails);
}

/// `dense-arith` stores its grid step as a 16-bit float ("bf16") and its
/// base as a whole number of steps: slack targets at and around the
/// bf16 / f32 limits (subnormal, f32::MAX, beyond) and around powers of
/// two, on data scaled with the target.
#[test]
fn dense_arith_step_edges() {
    let mut fails = Vec::new();
    let mut built = 0;
    let mut slacks = vec![1e-45, 1.5e-45, 1e-40, 1.2e-38, 1e-30, 3e38, 3.4e38, 1e39];
    for k in [-20i32, -7, 0, 1, 13] {
        let p = 2f64.powi(k);
        slacks.extend([
            ulps(p, -1),
            p,
            ulps(p, 1),
            p * (1.0 + 1.0 / 256.0),
            p * (1.0 - 1.0 / 512.0),
        ]);
    }
    for (i, &s) in slacks.iter().enumerate() {
        for &n in &[3usize, 64] {
            for (name, scale) in [
                ("random-width", 20.0 * s),
                ("random-width", 2.0 * s),
                ("zeros-and-ones", 300.0 * s),
            ] {
                let base = distribution(name, n, i as u64);
                let lo: Vec<f64> = base.lo().iter().map(|v| v * scale).collect();
                let hi: Vec<f64> = base.hi().iter().map(|v| v * scale).collect();
                if lo.iter().chain(&hi).any(|v| !v.is_finite()) {
                    continue;
                }
                let e = enc(lo, hi);
                for ds in [1, 8] {
                    let spec = CodecSpec::DenseArith {
                        precision: Precision::Absolute(s),
                        max_downsample: ds,
                    };
                    for env in [Envelope::TwoSided, Envelope::UpperOnly] {
                        match probe_one(&spec, &e, env, 3) {
                            Ok(Some(_)) => built += 1,
                            Ok(None) => {}
                            Err(m) => fails.push(format!(
                                "slack {s:e} {name}×{scale:e} N={n} {spec:?} {env:?}: {m}"
                            )),
                        }
                    }
                }
            }
        }
    }
    assert!(built > 100, "only {built} built");
    report(&fails);
}

/// `plan_budget` with no items, a zero budget, tiny and huge budgets, and
/// extreme enclosures among the items: errors not panics, the budget
/// respected, every chosen plan encodes to a lawful function of exactly
/// the predicted size.
#[test]
fn plan_budget_tiny_and_huge() {
    assert_eq!(plan_budget(&[], 0).unwrap().len(), 0);
    let encs: Vec<Enclosure<Circle>> = [
        "random-width",
        "spike-1e30",
        "tiny",
        "neg-random",
        "f32-halfway",
        "zeros-and-ones",
    ]
    .iter()
    .enumerate()
    .map(|(k, name)| distribution(name, 64, k as u64))
    .collect();
    let names = [
        "exact",
        "dense",
        "dense-auto",
        "dense-rice",
        "dense-arith",
        "haar",
        "d4",
        "d6",
        "harmonic",
        "harmonic-continuous",
    ];
    let mut fails = Vec::new();
    for name in names {
        let spec: CodecSpec = name.parse().unwrap();
        let items: Vec<BudgetItem<'_>> = encs
            .iter()
            .enumerate()
            .map(|(k, e)| BudgetItem {
                spec: spec.clone(),
                enclosure: e,
                envelope: if k % 2 == 0 {
                    Envelope::TwoSided
                } else {
                    Envelope::UpperOnly
                },
            })
            .collect();
        match plan_budget(&items, 0) {
            Err(StorageError::LimitExceeded { .. }) => {}
            other => fails.push(format!("{name}: budget 0 gave {other:?}")),
        }
        let mut last_slack = f64::INFINITY;
        for budget in [1usize, 64, 400, 2000, 1 << 20, usize::MAX] {
            let plans = match catch_unwind(AssertUnwindSafe(|| plan_budget(&items, budget))) {
                Err(_) => {
                    fails.push(format!("{name}: plan_budget({budget}) panicked"));
                    continue;
                }
                Ok(Err(StorageError::LimitExceeded { .. })) => continue,
                Ok(Err(err)) => {
                    fails.push(format!("{name}: plan_budget({budget}) error {err}"));
                    continue;
                }
                Ok(Ok(p)) => p,
            };
            let bytes: usize = plans.iter().map(|p| p.predicted_bytes).sum();
            if bytes > budget {
                fails.push(format!("{name}: {bytes} bytes > budget {budget}"));
            }
            let slack: f64 = plans.iter().map(|p| p.predicted_slack).sum();
            if slack > last_slack {
                fails.push(format!(
                    "{name}: budget {budget} total slack {slack} > {last_slack}"
                ));
            }
            last_slack = slack;
            for ((p, e), item) in plans.iter().zip(&encs).zip(&items) {
                match encode(p, e) {
                    Ok(f) => {
                        if f.serialized_bytes() != p.predicted_bytes {
                            fails.push(format!(
                                "{name}: predicted {} != {}",
                                p.predicted_bytes,
                                f.serialized_bytes()
                            ));
                        }
                        let bad = check(&f, e, item.envelope, None, None, 1, false);
                        if !bad.is_empty() {
                            fails.push(format!("{name} budget {budget}: {}", bad.join("; ")));
                        }
                    }
                    Err(err) => {
                        fails.push(format!("{name}: encode of a budget plan failed: {err}"))
                    }
                }
            }
        }
    }
    // Extreme items: an error (or plans), never a panic.
    let wild = [
        distribution("f64max-band", 16, 0),
        distribution("huge-neg", 16, 0),
        distribution("subnormal-mixed", 16, 0),
    ];
    for name in names {
        let spec: CodecSpec = name.parse().unwrap();
        let items: Vec<BudgetItem<'_>> = wild
            .iter()
            .map(|e| BudgetItem {
                spec: spec.clone(),
                enclosure: e,
                envelope: Envelope::TwoSided,
            })
            .collect();
        if catch_unwind(AssertUnwindSafe(|| plan_budget(&items, 1 << 16))).is_err() {
            fails.push(format!("{name}: plan_budget on extreme items panicked"));
        }
    }
    report(&fails);
}

/// A slack target looser than one the codec meets must be met too (the
/// function that meets the tighter target meets the looser one).
///
/// Fails for `dense-rice`: `quantize.rs` `feasible_codes` computes
/// `((b − base) / step).floor() as i64 + 1`; for a band top far above the
/// grid (`hi + 1e25` on data in `[−1, 2]`) the cast saturates to
/// `i64::MAX` and the `+ 1` overflows — a panic ("attempt to add with
/// overflow", line 773) in debug builds, a wrap to `i64::MIN`, clamped to
/// code 0, in release, so every band looks empty and the planner answers
/// "cannot reach Absolute(1e25)". And for a constant two-sided enclosure
/// whose value is not an `f32` (0.1): the shared grid over
/// `[min lo, max hi]` is degenerate (`Quantized::upper` of a constant
/// stores one point, `f32_up(0.1) > 0.1`), so no lower band holds a grid
/// point at any slack.
#[test]
fn looser_targets_stay_reachable() {
    let mut fails = Vec::new();
    let inputs = [
        ("random-width", distribution("random-width", 64, 2)),
        ("constant-0.1", exact(vec![0.1; 64])),
        ("zeros-and-ones", distribution("zeros-and-ones", 64, 2)),
    ];
    for (name, e) in &inputs {
        for spec in specs(0.004) {
            let Some(Precision::Absolute(_)) = slack_target(&spec) else {
                continue;
            };
            for env in [Envelope::TwoSided, Envelope::UpperOnly] {
                let mut ok_at: Option<f64> = None;
                for s in [0.004, 0.05, 1.0, 1e3, 1e10, 1e25, 1e300] {
                    let sp = spec.with_target(Target::Slack(Precision::Absolute(s)));
                    let r = catch_unwind(AssertUnwindSafe(|| plan(&sp, e, env)));
                    match (r, ok_at) {
                        (Err(_), _) => fails.push(format!("{name} {sp:?} {env:?}: panic")),
                        (Ok(Ok(_)), None) => ok_at = Some(s),
                        (Ok(Err(err)), Some(t)) => fails.push(format!(
                            "{name} {sp:?} {env:?}: met {t:e} but not {s:e}: {err}"
                        )),
                        _ => {}
                    }
                }
                if ok_at.is_none() {
                    fails.push(format!(
                        "{name} {spec:?} {env:?}: no target from 0.004 to 1e300 reachable"
                    ));
                }
            }
        }
    }
    report(&fails);
}

/// Plans `spec` at slack `s` on `e`; the error text on failure.
fn plan_at(
    spec: &CodecSpec,
    s: f64,
    e: &Enclosure<Circle>,
    env: Envelope,
) -> Result<AnyFunction, String> {
    let sp = spec.with_target(Target::Slack(Precision::Absolute(s)));
    let p = plan(&sp, e, env).map_err(|err| err.to_string())?;
    let f = encode(&p, e).map_err(|err| err.to_string())?;
    let bad = check(
        &f,
        e,
        env,
        slack_target(&sp),
        Some(p.predicted_slack),
        1,
        false,
    );
    if bad.is_empty() {
        Ok(f)
    } else {
        Err(bad.join("; "))
    }
}

/// Minimal: `dense-rice` meets 0.004 on four cells of `[0, 1]` but not
/// 1e25 (`feasible_codes` overflow, see [`looser_targets_stay_reachable`];
/// a debug build panics here).
#[test]
fn dense_rice_huge_slack_is_reachable() {
    let e = exact(vec![0.0, 1.0, 0.5, 0.25]);
    let spec: CodecSpec = "dense-rice".parse().unwrap();
    for env in [Envelope::TwoSided, Envelope::UpperOnly] {
        plan_at(&spec, 0.004, &e, env).unwrap();
        let r = catch_unwind(AssertUnwindSafe(|| plan_at(&spec, 1e25, &e, env)));
        assert!(
            matches!(r, Ok(Ok(_))),
            "{env:?}: slack 1e25: {:?}",
            r.map_err(|_| "panic")
        );
    }
}

/// Minimal: two-sided `dense-rice` cannot store a constant that is not an
/// `f32` at any slack (degenerate shared grid, see
/// [`looser_targets_stay_reachable`]); `dense-f32` stores it trivially.
#[test]
fn dense_rice_two_sided_constant() {
    let e = exact(vec![0.1; 8]);
    plan_at(&"dense-f32".parse().unwrap(), 0.004, &e, Envelope::TwoSided).unwrap();
    let spec: CodecSpec = "dense-rice".parse().unwrap();
    let r = plan_at(&spec, 0.004, &e, Envelope::TwoSided);
    assert!(
        r.is_ok(),
        "dense-rice on constant 0.1, slack 0.004: {:?}",
        r.err()
    );
}

/// Minimal: the wavelet and harmonic planners meet 0.004 on a 0/1 signal
/// but not the looser 1.0: `codec.rs` `search` ranks candidates by
/// *estimated* bytes and builds only the first 8 (`tried >= 8`); at a
/// loose target those are all near-empty encodings whose estimated slack
/// (`ev.within + quant(b)`, headroom × 0.999) is just under 1.0 but whose
/// built slack is just over it (`best slack found 1.000e0`), and there is
/// no fallback to the candidates that do meet it. Measured: at 1.001 the
/// plan is 28 bytes with slack `1 + 2⁻²³` (the f32 outward rounding of
/// the offsets, which the estimate leaves out); at 0.999 it is 42 bytes,
/// slack 0.666; at exactly 1.0, an error.
#[test]
fn wavelet_loose_target_after_tight_target() {
    let e = distribution("zeros-and-ones", 64, 2);
    let mut fails = Vec::new();
    for name in ["haar", "d4", "d6", "harmonic", "harmonic-continuous"] {
        let spec: CodecSpec = name.parse().unwrap();
        for env in [Envelope::TwoSided, Envelope::UpperOnly] {
            if plan_at(&spec, 0.004, &e, env).is_ok() {
                if let Err(m) = plan_at(&spec, 1.0, &e, env) {
                    fails.push(format!("{name} {env:?}: 0.004 met, 1.0 not: {m}"));
                }
            }
        }
    }
    report(&fails);
}

/// Minimal: an absurdly loose but finite slack (1e300) makes every
/// compressed planner fail on data in `[0, 1]`, with a `BadInput` that
/// blames the input ("value range [.., 1e300] too wide to quantise"):
/// in `search` the `BlockOffsets::fit_rice(..)?` of one candidate (room
/// `allowed − 2·dev` = 1e300 is put on an f32 grid) aborts the whole
/// search instead of skipping that candidate; `dense-arith` builds its
/// one grid from the bottom of the lowest lower band `lo − 1e300`, whose
/// step overflows the 16-bit float.
#[test]
fn absurdly_loose_slack_is_met() {
    let e = exact(vec![0.0, 1.0, 0.5, 0.25]);
    let mut fails = Vec::new();
    for name in [
        "dense-auto",
        "dense-arith",
        "haar",
        "d4",
        "harmonic",
        "harmonic-continuous",
    ] {
        let spec: CodecSpec = name.parse().unwrap();
        for env in [Envelope::TwoSided, Envelope::UpperOnly] {
            if let Err(m) = plan_at(&spec, 1e300, &e, env) {
                fails.push(format!("{name} {env:?}: {m}"));
            }
        }
    }
    report(&fails);
}

// ---------------------------------------------------------------------------
// Parameters at their limits, other periods, the harmonic cell cache
// ---------------------------------------------------------------------------

/// Codec parameters at and past their documented limits: an error with a
/// useful message, or a lawful function — never a panic or a hang.
#[test]
fn parameter_extremes() {
    let odd = |t| CodecSpec::Haar {
        target: t,
        block_shift: None,
        coeff_step: None,
    };
    let mut list = vec![
        CodecSpec::Dense {
            bits: 17,
            downsample: 1,
        },
        CodecSpec::Dense {
            bits: 255,
            downsample: 1,
        },
        CodecSpec::Dense {
            bits: 8,
            downsample: 0,
        },
        CodecSpec::Dense {
            bits: 8,
            downsample: 3,
        },
        CodecSpec::Dense {
            bits: 8,
            downsample: 64,
        },
        CodecSpec::Dense {
            bits: 8,
            downsample: u32::MAX,
        },
        CodecSpec::Dense {
            bits: 0,
            downsample: 1 << 31,
        },
        CodecSpec::DenseFor {
            precision: Precision::Absolute(0.01),
            max_downsample: 0,
        },
        CodecSpec::DenseFor {
            precision: Precision::Absolute(0.01),
            max_downsample: 3,
        },
        CodecSpec::DenseFor {
            precision: Precision::Absolute(0.01),
            max_downsample: u32::MAX,
        },
        CodecSpec::DenseRice {
            precision: Precision::Absolute(0.01),
            max_downsample: u32::MAX,
        },
        CodecSpec::DenseArith {
            precision: Precision::Absolute(0.01),
            max_downsample: u32::MAX,
        },
        CodecSpec::DenseArith {
            precision: Precision::Absolute(f64::NAN),
            max_downsample: 1,
        },
        CodecSpec::DenseRice {
            precision: Precision::Relative(-0.1),
            max_downsample: 1,
        },
        CodecSpec::DenseFor {
            precision: Precision::Absolute(f64::INFINITY),
            max_downsample: 1,
        },
        CodecSpec::DenseArith {
            precision: Precision::Absolute(5e-324),
            max_downsample: 1,
        },
        CodecSpec::DenseRice {
            precision: Precision::Absolute(5e-324),
            max_downsample: 1,
        },
        CodecSpec::DenseFor {
            precision: Precision::Relative(5e-324),
            max_downsample: 1,
        },
        odd(Target::Coefficients(u32::MAX)),
        odd(Target::Bytes(u32::MAX)),
        odd(Target::Bytes(1)),
        odd(Target::Slack(Precision::Absolute(0.0))),
        odd(Target::Slack(Precision::Absolute(-1.0))),
        odd(Target::Slack(Precision::Relative(f64::NAN))),
        odd(Target::Slack(Precision::Absolute(5e-324))),
        CodecSpec::Haar {
            target: Target::Coefficients(3),
            block_shift: Some(20),
            coeff_step: None,
        },
        CodecSpec::Haar {
            target: Target::Coefficients(3),
            block_shift: Some(21),
            coeff_step: None,
        },
        CodecSpec::Haar {
            target: Target::Coefficients(3),
            block_shift: Some(255),
            coeff_step: None,
        },
        CodecSpec::Haar {
            target: Target::Coefficients(3),
            block_shift: None,
            coeff_step: Some(5e-324),
        },
        CodecSpec::Haar {
            target: Target::Coefficients(3),
            block_shift: None,
            coeff_step: Some(1e300),
        },
        CodecSpec::Haar {
            target: Target::Coefficients(3),
            block_shift: None,
            coeff_step: Some(f64::NAN),
        },
        CodecSpec::Haar {
            target: Target::Coefficients(3),
            block_shift: None,
            coeff_step: Some(-1.0),
        },
        CodecSpec::Daubechies {
            taps: 5,
            target: Target::Coefficients(3),
            block_shift: None,
            coeff_step: None,
        },
        CodecSpec::Daubechies {
            taps: 0,
            target: Target::Coefficients(3),
            block_shift: None,
            coeff_step: None,
        },
        CodecSpec::Daubechies {
            taps: 8,
            target: Target::Coefficients(3),
            block_shift: None,
            coeff_step: None,
        },
        CodecSpec::Daubechies {
            taps: 4,
            target: Target::Coefficients(u32::MAX),
            block_shift: Some(9),
            coeff_step: Some(1e-30),
        },
    ];
    for continuous in [false, true] {
        for (t, shift, step) in [
            (Target::Coefficients(u32::MAX), None, None),
            (Target::Coefficients(0), Some(0), None),
            (Target::Coefficients(40), Some(30), None),
            (Target::Coefficients(3), None, Some(5e-324)),
            (Target::Coefficients(3), None, Some(1e300)),
            (Target::Bytes(1), None, None),
            (Target::Bytes(u32::MAX), None, None),
            (Target::Slack(Precision::Absolute(5e-324)), None, None),
        ] {
            list.push(CodecSpec::Harmonic {
                target: t,
                continuous,
                block_shift: shift,
                coeff_step: step,
            });
        }
    }
    let mut fails = Vec::new();
    for &n in &[1usize, 3, 64] {
        for name in ["random-width", "spike-1e30", "zero"] {
            let e = distribution(name, n, 5);
            for spec in &list {
                for env in [Envelope::TwoSided, Envelope::UpperOnly] {
                    if let Err(m) = probe_one(spec, &e, env, 2) {
                        fails.push(format!("{name}/N={n} {spec:?} {env:?}: {m}"));
                    }
                }
            }
        }
    }
    report(&fails);
}

/// Circles of other periods (the laws are stated for any `Circle`):
/// 1, 2π, 1e-300, 1e300, and one cell of 5e-324.
#[test]
fn other_periods() {
    let mut fails = Vec::new();
    for &(n, period) in &[
        (8usize, 1.0),
        (7, std::f64::consts::TAU),
        (16, 1e-300),
        (16, 1e300),
        (1, 5e-324),
        (4, 5e-324),
    ] {
        let d = Circle::new(n, period).unwrap();
        let base = distribution("random-width", n, 8);
        let e = Enclosure::try_new(d, base.lo().to_vec(), base.hi().to_vec()).unwrap();
        let mut funcs = Vec::new();
        for spec in specs(0.01) {
            for env in [Envelope::TwoSided, Envelope::UpperOnly] {
                match probe_one(&spec, &e, env, 4) {
                    Ok(Some(f)) => funcs.push(f),
                    Ok(None) => {}
                    Err(m) => fails.push(format!("N={n} period {period:e} {spec:?} {env:?}: {m}")),
                }
            }
        }
        if let Err(m) = container_round_trip(&funcs) {
            fails.push(format!("period {period:e}: container: {m}"));
        }
    }
    report(&fails);
}

/// The continuous harmonic backend on a circle of period 1e300 violates
/// laws 1 and 2 at cell edges. Root cause: the between-sample bound
/// `|f′(t_c)|·h + M₂ h²/2` is computed as `M₂ = Σ k² |c_k| · ω · ω`
/// (`backend/harmonic.rs` `bounds`, `m2 * omega * omega`; the same in
/// `codec.rs` `search`, `st.m2 * omega * omega`) and only then multiplied
/// by `h · h` (`base_and_dev`: `0.5 * m2 * h * h`). With ω = 2π/1e300 the
/// product ω² ≈ 4e-599 underflows to 0, so the curvature term vanishes
/// although `(ω h)²` ≈ (π/N)² is of order 1e-2; the build check
/// (`verify_cells`) does not probe the cell edges, so the function ships.
/// Fix: form `(ω·h)` first (`0.5 * m2_no_omega * (omega * h).powi(2)`),
/// which is period-independent.
#[test]
fn harmonic_continuous_on_a_huge_period() {
    let n = 16;
    let d = Circle::new(n, 1e300).unwrap();
    let base = distribution("random-width", n, 8);
    let e = Enclosure::try_new(d, base.lo().to_vec(), base.hi().to_vec()).unwrap();
    let spec = CodecSpec::Harmonic {
        target: Target::Coefficients(4),
        continuous: true,
        block_shift: None,
        coeff_step: None,
    };
    for env in [Envelope::TwoSided, Envelope::UpperOnly] {
        let f = encode(&plan(&spec, &e, env).unwrap(), &e).unwrap();
        for c in 0..n {
            let (a, b) = d.cell_range(c);
            for t in [a, b, ulps(a, 1), ulps(b, -1)] {
                let k = d.cell_of_angle(t);
                assert!(
                    f.upper(t) >= e.hi()[k],
                    "{env:?}: upper({t:e}) = {} < hi[{k}] = {}",
                    f.upper(t),
                    e.hi()[k]
                );
                if env == Envelope::TwoSided {
                    assert!(
                        f.lower(t) <= e.lo()[k],
                        "lower({t:e}) = {} > lo[{k}] = {}",
                        f.lower(t),
                        e.lo()[k]
                    );
                }
            }
        }
    }
}

/// The opt-in harmonic cell cache answers bit-identically to the uncached
/// function at every probe angle and window.
#[test]
fn harmonic_cell_cache_is_identical() {
    let mut checked = 0;
    for &n in &[1usize, 5, 64, 2048] {
        let e = distribution("random-width", n, 12);
        for spec in specs(0.05) {
            let CodecSpec::Harmonic { .. } = spec else {
                continue;
            };
            for env in [Envelope::TwoSided, Envelope::UpperOnly] {
                let Ok(p) = plan(&spec, &e, env) else {
                    continue;
                };
                let AnyFunction::Harmonic(h) = encode(&p, &e).unwrap() else {
                    panic!("harmonic plan built another backend")
                };
                let cached = AnyFunction::Harmonic(h.clone().with_cell_cache());
                let plain = AnyFunction::Harmonic(h);
                let d = *e.domain();
                let mut r = Rng(3);
                for t in all_angles(&d, &mut r) {
                    assert_eq!(
                        cached.upper(t).to_bits(),
                        plain.upper(t).to_bits(),
                        "{spec:?} θ = {t:e}"
                    );
                    assert_eq!(
                        cached.lower(t).to_bits(),
                        plain.lower(t).to_bits(),
                        "{spec:?} θ = {t:e}"
                    );
                }
                for w in windows(&d, &mut r) {
                    assert_eq!(
                        cached.max_over(w).to_bits(),
                        plain.max_over(w).to_bits(),
                        "{spec:?} {w:?}"
                    );
                    assert_eq!(
                        cached.min_over(w).to_bits(),
                        plain.min_over(w).to_bits(),
                        "{spec:?} {w:?}"
                    );
                }
                let bad = check(&cached, &e, env, None, None, 6, false);
                assert!(bad.is_empty(), "{spec:?}: {}", bad.join("; "));
                checked += 1;
            }
        }
    }
    assert!(checked > 10, "only {checked} checked");
}

// ---------------------------------------------------------------------------
// Decoding: validation of what comes off the wire
// ---------------------------------------------------------------------------

/// Every single-bit flip of every codec's wire form: a flip that still
/// decodes must still answer without NaN (function.rs: "never NaN"; README:
/// "Deserialisation validates everything: a corrupt value is an error").
#[test]
fn single_bit_flips_never_decode_to_nan_answers() {
    let e = distribution("random-width", 16, 77);
    let mut fails = Vec::new();
    for (name, f) in build_all(&e) {
        let bytes = wire::to_bytes(&f).unwrap();
        let mut nan_flips = 0usize;
        let mut example = String::new();
        for i in 0..bytes.len() {
            for bit in 0..8 {
                let mut b = bytes.clone();
                b[i] ^= 1 << bit;
                let Ok((g, _)) = wire::from_bytes::<AnyFunction>(&b) else {
                    continue;
                };
                let r = catch_unwind(AssertUnwindSafe(|| {
                    let d = *g.domain();
                    let mut nan = false;
                    for k in 0..=32 {
                        let t = k as f64 * d.period() / 32.0;
                        nan |= g.upper(t).is_nan() || g.lower(t).is_nan();
                        let w = ArcWindow::new(t, t + 0.1 * k as f64);
                        nan |= g.max_over(w).is_nan() || g.min_over(w).is_nan();
                    }
                    nan
                }));
                match r {
                    Err(_) => {
                        fails.push(format!("{name}: panic after flipping byte {i} bit {bit}"))
                    }
                    Ok(true) => {
                        nan_flips += 1;
                        if example.is_empty() {
                            example = format!("byte {i} bit {bit}");
                        }
                    }
                    Ok(false) => {}
                }
            }
        }
        if nan_flips > 0 {
            fails.push(format!("{name}: {nan_flips} single-bit flips decode to a function answering NaN (e.g. {example})"));
        }
    }
    report(&fails);
}

/// A wire-decoded exact enclosure is not re-validated: NaN bounds and
/// `lo > hi` come back as a function (exact.rs: "A deserialised enclosure
/// is not re-validated"), whose `lower` then answers NaN.
#[test]
fn decoded_exact_enclosure_is_validated() {
    let e = exact(vec![0.125, 0.25, 0.5, 0.75]);
    let f = AnyFunction::Exact(e);
    let mut bytes = wire::to_bytes(&f).unwrap();
    let pat = 0.25f64.to_le_bytes();
    let at = bytes.windows(8).position(|w| w == pat).unwrap();
    bytes[at..at + 8].copy_from_slice(&f64::NAN.to_le_bytes());
    match wire::from_bytes::<AnyFunction>(&bytes) {
        Err(_) => {}
        Ok((g, _)) => {
            let d = *g.domain();
            let t = 1.5 * d.cell_width();
            panic!(
                "a NaN bound decoded into a function: upper {}, lower {}",
                g.upper(t),
                g.lower(t)
            );
        }
    }
}

// ---------------------------------------------------------------------------
// Random probing
// ---------------------------------------------------------------------------

/// An angle: any bit pattern (NaN and ±∞ included), or a cell edge of a
/// random cell moved by −4..=4 ulp and shifted by a random number of
/// periods (up to ±1e15).
fn angle_strategy() -> impl Strategy<Value = (u8, u64, f64, i64, f64)> {
    (
        0u8..3,
        any::<u64>(),
        0.0f64..1.0,
        -4i64..=4,
        prop_oneof![Just(0.0), -3.0f64..3.0, Just(1e6), Just(-1e15), Just(1e15)],
    )
}

fn angle_of(d: &Circle, (kind, bits, frac, ulp, shift): (u8, u64, f64, i64, f64)) -> f64 {
    match kind {
        0 => f64::from_bits(bits),
        _ => {
            let c = ((frac * d.cells() as f64) as usize).min(d.cells() - 1);
            let (a, b) = d.cell_range(c);
            let e = if kind == 1 { a } else { b };
            ulps(e + shift.round() * d.period(), ulp)
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]
    #[test]
    fn random_codec_input_angle_window(
        spec_i in 0usize..64,
        n in prop_oneof![1usize..=40, 41usize..=300, (0u32..=11).prop_map(|k| 1usize << k)],
        dist_i in 0usize..DISTS.len(),
        scale in prop_oneof![Just(1.0), Just(1e-300), Just(1e300), Just(1e-40), Just(3e38), Just(-7.0)],
        seed in any::<u64>(),
        two in any::<bool>(),
        angles in proptest::collection::vec(angle_strategy(), 1..48),
        wins in proptest::collection::vec((angle_strategy(), prop_oneof![Just(0.0), 0.0f64..1.0, Just(1.0), 1.0f64..4.0, Just(f64::NAN)]), 1..24),
    ) {
        let base = distribution(DISTS[dist_i], n, seed);
        let lo: Vec<f64> = base.lo().iter().map(|v| v * scale).collect();
        let hi: Vec<f64> = base.hi().iter().map(|v| v * scale).collect();
        let (lo, hi) = if scale < 0.0 { (hi, lo) } else { (lo, hi) };
        prop_assume!(lo.iter().chain(&hi).all(|v| v.is_finite()));
        let e = enc(lo, hi);
        let d = *e.domain();
        let list = specs(scaled_abs(&e));
        let spec = &list[spec_i % list.len()];
        let env = if two { Envelope::TwoSided } else { Envelope::UpperOnly };
        let f = match catch_unwind(AssertUnwindSafe(|| plan(spec, &e, env).and_then(|p| encode(&p, &e)))) {
            Err(_) => return Err(TestCaseError::fail(format!("{spec:?} panicked"))),
            Ok(Err(_)) => return Ok(()),
            Ok(Ok(f)) => f,
        };
        let bytes = wire::to_bytes(&f).unwrap();
        prop_assert_eq!(f.serialized_bytes(), bytes.len());
        let (g, _): (AnyFunction, usize) = wire::from_bytes(&bytes).unwrap();
        for a in angles {
            let t = angle_of(&d, a);
            let c = d.cell_of_angle(t);
            let (u, l) = (f.upper(t), f.lower(t));
            prop_assert!(!u.is_nan() && !l.is_nan(), "NaN at {t:e}");
            prop_assert!(u >= e.hi()[c], "upper({t:e}) = {u:e} < hi[{c}] = {:e}", e.hi()[c]);
            prop_assert!(l <= e.lo()[c], "lower({t:e}) = {l:e} > lo[{c}] = {:e}", e.lo()[c]);
            prop_assert_eq!(u.to_bits(), g.upper(t).to_bits());
            prop_assert_eq!(l.to_bits(), g.lower(t).to_bits());
        }
        for (a, len) in wins {
            let s = angle_of(&d, a);
            let w = ArcWindow::new(s, s + len * d.period());
            let (mx, mn) = (f.max_over(w), f.min_over(w));
            prop_assert!(!mx.is_nan() && !mn.is_nan(), "NaN window {w:?}");
            for c in d.span(w).cells(d.cells()) {
                prop_assert!(mx >= e.hi()[c], "max_over({w:?}) = {mx:e} < hi[{c}]");
                prop_assert!(mn <= e.lo()[c], "min_over({w:?}) = {mn:e} > lo[{c}]");
            }
            prop_assert_eq!(mx.to_bits(), g.max_over(w).to_bits());
            prop_assert_eq!(mn.to_bits(), g.min_over(w).to_bits());
        }
    }
}
