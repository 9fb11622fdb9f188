//! Shared test support for the storage crate: seeded synthetic enclosures
//! and THE conformance function every backend is run through
//! (STYLE.md: "one shared conformance function runs every backend").
#![allow(dead_code)]

use mrvis_storage::synthetic::canopy_tau;
use mrvis_storage::{
    AnyFunction, ArcWindow, CodecSpec, DirectionalFunction, Enclosure, StorageError,
};
use mrvis_storage::{Circle, wire};
use mrvis_storage::{Envelope, Precision, Target};
use serde::{Serialize, de::DeserializeOwned};

/// The crate's seeded generator, shared with its synthetic inputs.
pub use mrvis_storage::synthetic::SplitMix as Rng;

/// The kinds of synthetic input.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A few low harmonics, values in (0, 1).
    Smooth,
    /// τ̄ of a random canopy of opaque leaves in the unit box.
    Canopy(usize),
    /// Piecewise constant with many steps.
    Steps,
    /// Low baseline with narrow spikes.
    Spiky,
    /// Sawtooth repeating 4 times per period.
    Periodic,
    /// Constant 0.37.
    Constant,
    /// All 0.
    Zero,
    /// All 1.
    One,
    /// Random values with random widths (lo < hi).
    RandomWidth,
    /// An R2-like upper envelope ≥ 0 on a larger scale, zero in places.
    Scaled,
}

pub const ALL_KINDS: [Kind; 10] = [
    Kind::Smooth,
    Kind::Canopy(60),
    Kind::Steps,
    Kind::Spiky,
    Kind::Periodic,
    Kind::Constant,
    Kind::Zero,
    Kind::One,
    Kind::RandomWidth,
    Kind::Scaled,
];

/// A seeded synthetic enclosure of `kind` on `n` cells of the half turn.
pub fn enclosure(kind: Kind, n: usize, seed: u64) -> Enclosure<Circle> {
    let d = Circle::half_turn(n).unwrap();
    let w = d.cell_width();
    let mut r = Rng(seed ^ (n as u64) << 32);
    let (lo, hi): (Vec<f64>, Vec<f64>) = match kind {
        Kind::Smooth | Kind::Canopy(_) | Kind::Periodic | Kind::Spiky | Kind::Scaled => {
            let amps: Vec<(f64, f64)> = (1..=4)
                .map(|k| {
                    (
                        r.range(-0.12, 0.12) / k as f64,
                        r.range(-0.12, 0.12) / k as f64,
                    )
                })
                .collect();
            let segs: Vec<[f64; 4]> = match kind {
                Kind::Canopy(m) => (0..m)
                    .map(|_| {
                        let (x, y) = (r.range(0.05, 0.95), r.range(0.05, 0.95));
                        let phi = r.range(0.0, std::f64::consts::PI);
                        let l = r.range(0.01, 0.06);
                        [x, y, x + l * phi.cos(), y + l * phi.sin()]
                    })
                    .collect(),
                _ => Vec::new(),
            };
            let spikes: Vec<(f64, f64)> = (0..6)
                .map(|_| (r.range(0.0, std::f64::consts::PI), r.range(0.3, 0.9)))
                .collect();
            let f = |t: f64| -> f64 {
                match kind {
                    Kind::Smooth => {
                        0.5 + amps
                            .iter()
                            .enumerate()
                            .map(|(k, (a, b))| {
                                let x = 2.0 * (k + 1) as f64 * t;
                                a * x.cos() + b * x.sin()
                            })
                            .sum::<f64>()
                    }
                    Kind::Canopy(_) => canopy_tau(&segs, t),
                    Kind::Periodic => (4.0 * t / std::f64::consts::PI).fract(),
                    Kind::Spiky => {
                        0.05 + spikes
                            .iter()
                            .map(|&(c, h)| {
                                let dd = (t - c).abs().min(std::f64::consts::PI - (t - c).abs());
                                if dd < 0.02 {
                                    h * (1.0 - dd / 0.02)
                                } else {
                                    0.0
                                }
                            })
                            .sum::<f64>()
                    }
                    _ => {
                        let v = 20.0 * (3.0 * t).sin() + 5.0 * (7.0 * t).cos();
                        v.max(0.0)
                    }
                }
            };
            (0..n)
                .map(|c| {
                    let (a, b) = d.cell_range(c);
                    let vals = [
                        f(a),
                        f(0.5 * (a + b)),
                        f(b),
                        f(0.25 * a + 0.75 * b),
                        f(0.75 * a + 0.25 * b),
                    ];
                    let lo = vals.iter().cloned().fold(f64::INFINITY, f64::min);
                    let hi = vals.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
                    let m = 1e-9 * (1.0 + hi.abs());
                    let lo = if kind == Kind::Scaled {
                        (lo - m).max(0.0)
                    } else {
                        lo - m
                    };
                    (lo, hi + m)
                })
                .unzip()
        }
        Kind::Steps => {
            let mut v = r.unit();
            (0..n)
                .map(|_| {
                    if r.unit() < 0.08 {
                        v = r.unit();
                    }
                    (v, v)
                })
                .unzip()
        }
        Kind::Constant => (vec![0.37; n], vec![0.37; n]),
        Kind::Zero => (vec![0.0; n], vec![0.0; n]),
        Kind::One => (vec![1.0; n], vec![1.0; n]),
        Kind::RandomWidth => (0..n)
            .map(|_| {
                let a = r.range(-1.0, 2.0);
                let wdt = r.range(0.0, 0.3);
                (a, a + wdt)
            })
            .unzip(),
    };
    let _ = w;
    Enclosure::try_new(d, lo, hi).unwrap()
}

/// Angles that probe cell `c`: both edges exactly, ±1 ulp, the centre, a
/// random interior point, and all of these shifted by ±π, +2π, −3π.
pub fn probe_angles(d: &Circle, c: usize, r: &mut Rng) -> Vec<f64> {
    let (a, b) = d.cell_range(c);
    let up = |x: f64| {
        f64::from_bits(if x >= 0.0 {
            x.to_bits() + 1
        } else {
            x.to_bits() - 1
        })
    };
    let down = |x: f64| -up(-x);
    let base = [
        a,
        up(a),
        if a > 0.0 { down(a) } else { a },
        0.5 * (a + b),
        b,
        down(b),
        up(b),
        r.range(a, b),
    ];
    let p = d.period();
    let mut out = Vec::with_capacity(base.len() * 5);
    for t in base {
        out.extend([t, t + p, t - p, t + 2.0 * p, t - 3.0 * p]);
    }
    out
}

/// A random window: any start in [−2π, 2π], lengths from zero to more than
/// the period (including exactly one period).
pub fn random_window(d: &Circle, r: &mut Rng) -> ArcWindow {
    let start = r.range(-2.0 * d.period(), 2.0 * d.period());
    let w = d.cell_width();
    let len = match r.below(7) {
        0 => 0.0,
        1 => r.range(0.0, w),
        2 => r.range(w, 5.0 * w),
        3 => r.range(0.0, d.period()),
        4 => d.period(),
        5 => r.range(d.period(), 3.0 * d.period()),
        _ => (r.below(d.cells() + 1)) as f64 * w,
    };
    ArcWindow::new(start, start + len)
}

/// THE conformance check: the laws of `DirectionalFunction` against the
/// enclosure `enc` at probe angles of every cell and on random windows,
/// the exact serialised size, and a round trip through the wire format
/// that must answer identically.
pub fn check_function<F>(f: &F, enc: &Enclosure<Circle>, seed: u64, what: &str)
where
    F: DirectionalFunction<Domain = Circle> + Serialize + DeserializeOwned,
{
    let d = *enc.domain();
    assert_eq!(f.domain(), &d, "{what}: domain");
    let mut r = Rng(seed);
    let bytes = wire::to_bytes(f).unwrap();
    assert_eq!(
        f.serialized_bytes(),
        bytes.len(),
        "{what}: serialized_bytes"
    );
    assert!(
        f.resident_bytes() >= std::mem::size_of::<F>(),
        "{what}: resident"
    );
    let (g, used): (F, usize) = wire::from_bytes(&bytes).unwrap();
    assert_eq!(used, bytes.len(), "{what}: decode length");
    assert_eq!(g.serialized_bytes(), bytes.len(), "{what}: decoded size");
    let same = |x: f64, y: f64| x.to_bits() == y.to_bits();
    for c in 0..d.cells() {
        for t in probe_angles(&d, c, &mut r) {
            let cell = d.cell_of_angle(t);
            let (u, l) = (f.upper(t), f.lower(t));
            assert!(!u.is_nan() && !l.is_nan(), "{what}: NaN at θ = {t}");
            assert!(
                u >= enc.hi()[cell],
                "{what}: upper({t:e}) = {u:e} < hi[{cell}] = {:e}",
                enc.hi()[cell]
            );
            assert!(
                l <= enc.lo()[cell],
                "{what}: lower({t:e}) = {l:e} > lo[{cell}] = {:e}",
                enc.lo()[cell]
            );
            assert!(
                same(u, g.upper(t)) && same(l, g.lower(t)),
                "{what}: round trip at {t}"
            );
        }
    }
    for _ in 0..200 {
        let w = random_window(&d, &mut r);
        let span = d.span(w);
        let (mut hmax, mut lmin) = (f64::NEG_INFINITY, f64::INFINITY);
        for c in span.cells(d.cells()) {
            hmax = hmax.max(enc.hi()[c]);
            lmin = lmin.min(enc.lo()[c]);
        }
        let (mx, mn) = (f.max_over(w), f.min_over(w));
        assert!(!mx.is_nan() && !mn.is_nan(), "{what}: NaN window");
        assert!(mx >= hmax, "{what}: max_over({w:?}) = {mx} < {hmax}");
        assert!(mn <= lmin, "{what}: min_over({w:?}) = {mn} > {lmin}");
        // A window answer is at least as large as the point answer inside it.
        assert!(
            same(mx, g.max_over(w)) && same(mn, g.min_over(w)),
            "{what}: round trip window"
        );
    }
}

/// Conformance of a planned + encoded function, also through [`AnyFunction`].
pub fn check_spec(
    spec: &CodecSpec,
    enc: &Enclosure<Circle>,
    env: Envelope,
    seed: u64,
) -> Result<AnyFunction, StorageError> {
    let plan = mrvis_storage::plan(spec, enc, env)?;
    let f = mrvis_storage::encode(&plan, enc)?;
    let what = format!("{spec:?} / {env:?} / {} cells", enc.len());
    assert_eq!(
        f.serialized_bytes(),
        plan.predicted_bytes,
        "{what}: predicted bytes"
    );
    if let Target::Slack(p) = target_of(spec) {
        let slack = f.slack_per_cell(enc, env).unwrap();
        for (c, s) in slack.iter().enumerate() {
            let allowed = match p {
                Precision::Absolute(a) => a,
                Precision::Relative(rr) => {
                    let m = enc.hi().iter().fold(0.0f64, |a, h| a.max(h.abs()));
                    rr * enc.hi()[c].abs().max(mrvis_storage::RELATIVE_FLOOR * m)
                }
            };
            assert!(*s <= allowed, "{what}: slack {s} > {allowed} at cell {c}");
        }
    }
    check_function(&f, enc, seed, &what);
    Ok(f)
}

fn target_of(spec: &CodecSpec) -> Target {
    match spec {
        CodecSpec::Haar { target, .. }
        | CodecSpec::Daubechies { target, .. }
        | CodecSpec::Harmonic { target, .. } => *target,
        CodecSpec::DenseFor { precision, .. } => Target::Slack(*precision),
        _ => Target::Coefficients(0),
    }
}

/// proptest strategies shared by the law tests.
pub mod strategies {
    use mrvis_storage::Envelope;
    use mrvis_storage::{Circle, Enclosure};
    use proptest::prelude::*;

    /// A random enclosure: `n` cells (powers of two up to 128, or any size
    /// in 1..=100 when `pow2` is false), a random walk or step signal with
    /// random widths (some zero), on a random scale and offset.
    pub fn enclosure(pow2: bool) -> impl Strategy<Value = Enclosure<Circle>> {
        let n = if pow2 {
            (0u32..=7).prop_map(|k| 1usize << k).boxed()
        } else {
            (1usize..=100).boxed()
        };
        (
            n,
            any::<u64>(),
            0u8..4,
            prop_oneof![Just(1.0), Just(1e-3), Just(40.0)],
            -1.0f64..1.0,
        )
            .prop_map(|(n, seed, mode, scale, shift)| {
                let mut r = super::Rng(seed);
                let mut v = r.unit();
                let (lo, hi) = (0..n)
                    .map(|_| {
                        match mode {
                            0 => v += r.range(-0.1, 0.1),
                            1 if r.unit() < 0.1 => v = r.unit(),
                            2 => v = r.unit(),
                            _ => {}
                        }
                        let w = if r.unit() < 0.3 {
                            0.0
                        } else {
                            r.range(0.0, 0.05)
                        };
                        (scale * (v + shift), scale * (v + shift + w))
                    })
                    .unzip();
                Enclosure::try_new(Circle::half_turn(n).unwrap(), lo, hi).unwrap()
            })
    }

    /// A random enclosure with `0 ≤ lo ≤ hi` (an R1/R2/D-like upper
    /// envelope), exact zeros included.
    pub fn nonneg_enclosure() -> impl Strategy<Value = Enclosure<Circle>> {
        enclosure(false).prop_map(|e| {
            let lo: Vec<f64> = e.lo().iter().map(|v| v.max(0.0)).collect();
            let hi: Vec<f64> = e.hi().iter().map(|v| v.max(0.0)).collect();
            Enclosure::try_new(*e.domain(), lo, hi).unwrap()
        })
    }

    /// Either envelope.
    pub fn envelope() -> impl Strategy<Value = Envelope> {
        prop_oneof![Just(Envelope::TwoSided), Just(Envelope::UpperOnly)]
    }

    /// A probe: (cell fraction, where in the cell, ulp nudge, wrap count).
    /// `kind` 0 = interior at `frac`, 1 = left edge, 2 = right edge.
    pub fn probe() -> impl Strategy<Value = (f64, u8, i8, i32)> {
        (0.0f64..1.0, 0u8..3, -1i8..=1, -3i32..=3)
    }

    /// A window: (start fraction of the period, length in periods).
    pub fn window() -> impl Strategy<Value = (f64, f64)> {
        (
            -2.0f64..2.0,
            prop_oneof![Just(0.0), 0.0f64..0.05, 0.0f64..1.0, Just(1.0), 1.0f64..3.0],
        )
    }

    /// The angle a probe designates for `enc`'s domain.
    pub fn angle(d: &Circle, (frac, kind, nudge, wrap): (f64, u8, i8, i32)) -> f64 {
        let n = d.cells();
        let c = ((frac * n as f64) as usize).min(n - 1);
        let (a, b) = d.cell_range(c);
        let mut t = match kind {
            0 => a + (b - a) * (frac * n as f64).fract(),
            1 => a,
            _ => b,
        };
        let step = |x: f64, up: bool| {
            if x == 0.0 {
                if up {
                    f64::from_bits(1)
                } else {
                    -f64::from_bits(1)
                }
            } else if (x > 0.0) == up {
                f64::from_bits(x.to_bits() + 1)
            } else {
                f64::from_bits(x.to_bits() - 1)
            }
        };
        if nudge != 0 {
            t = step(t, nudge > 0);
        }
        t + f64::from(wrap) * d.period()
    }
}
