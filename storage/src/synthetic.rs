//! Seeded synthetic enclosures for tests, benches and size tables. This
//! crate knows no geometry, so the "canopy" input is computed here from
//! first principles in a few lines: the directional transmittance τ̄(θ)
//! (DESIGN.md §2.3) of random opaque leaves in the unit box, each cell's
//! enclosure being the min/max of τ̄ at five angles of the cell. That is
//! *not* a rigorous enclosure of τ̄ (the root crate computes those); it is
//! a realistic, step- and kink-rich test signal.

use crate::{Circle, Enclosure, StorageError};

/// SplitMix64, a tiny seeded generator.
#[derive(Clone, Debug)]
pub struct SplitMix(pub u64);

impl SplitMix {
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in `[a, b)`.
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unit()
    }

    /// Uniform in `0..n` (`n > 0`; modulo bias is irrelevant for tests).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

fn union_len(mut iv: Vec<(f64, f64)>, a: f64, b: f64) -> f64 {
    iv.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut total = 0.0;
    let mut cur: Option<(f64, f64)> = None;
    for (l, h) in iv {
        let (l, h) = (l.max(a), h.min(b));
        if h <= l {
            continue;
        }
        cur = match cur {
            Some((cl, ch)) if l <= ch => Some((cl, ch.max(h))),
            Some((cl, ch)) => {
                total += ch - cl;
                Some((l, h))
            }
            None => Some((l, h)),
        };
    }
    total + cur.map_or(0.0, |(cl, ch)| ch - cl)
}

/// τ̄(θ) of opaque segments `[x0, y0, x1, y1]` inside the unit box:
/// 1 − |∪ proj segments| / |proj box| (DESIGN.md §2.3, opaque case).
#[must_use]
pub fn canopy_tau(segs: &[[f64; 4]], theta: f64) -> f64 {
    let (c, s) = (theta.cos(), theta.sin());
    let proj = |x: f64, y: f64| x * c + y * s;
    let k = [
        proj(0.0, 0.0),
        proj(1.0, 0.0),
        proj(0.0, 1.0),
        proj(1.0, 1.0),
    ];
    let a = k.iter().copied().fold(f64::INFINITY, f64::min);
    let b = k.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let iv = segs
        .iter()
        .map(|g| {
            let (p, q) = (proj(g[0], g[1]), proj(g[2], g[3]));
            (p.min(q), p.max(q))
        })
        .collect();
    1.0 - union_len(iv, a, b) / (b - a)
}

/// Random leaves: `count` segments of length 0.01–0.06 (× `size`) in the box.
#[must_use]
pub fn leaves(count: usize, size: f64, seed: u64) -> Vec<[f64; 4]> {
    let mut r = SplitMix(seed);
    (0..count)
        .map(|_| {
            let (x, y) = (r.range(0.05, 0.95), r.range(0.05, 0.95));
            let phi = r.range(0.0, std::f64::consts::PI);
            let l = size * r.range(0.01, 0.06);
            [x, y, x + l * phi.cos(), y + l * phi.sin()]
        })
        .collect()
}

/// The enclosure of `f` on `n` cells of the half turn: per cell the min and
/// max of `f` at five angles, widened by 10⁻⁹ relative.
///
/// # Errors
/// [`StorageError::BadParameter`] for a bad `n`; [`StorageError::BadInput`]
/// if `f` is not finite.
pub fn sampled(n: usize, f: impl Fn(f64) -> f64) -> Result<Enclosure<Circle>, StorageError> {
    let d = Circle::half_turn(n)?;
    let (lo, hi) = (0..n)
        .map(|c| {
            let (a, b) = d.cell_range(c);
            let v = [
                f(a),
                f(0.75 * a + 0.25 * b),
                f(0.5 * (a + b)),
                f(0.25 * a + 0.75 * b),
                f(b),
            ];
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let m = 1e-9 * (1.0 + hi.abs());
            (lo - m, hi + m)
        })
        .unzip();
    Enclosure::try_new(d, lo, hi)
}

/// τ̄ of a random canopy of `leaves` leaves on `n` cells (step/kink rich).
///
/// # Errors
/// As [`sampled`].
pub fn canopy(leaf_count: usize, n: usize, seed: u64) -> Result<Enclosure<Circle>, StorageError> {
    // Leaf size shrinks with the count so that the box stays partly open.
    let size = (30.0 / leaf_count.max(1) as f64).sqrt().min(1.0);
    let segs = leaves(leaf_count, size, seed);
    sampled(n, |t| canopy_tau(&segs, t))
}

/// A smooth function: 0.5 plus four random low harmonics (values in (0, 1)).
///
/// # Errors
/// As [`sampled`].
pub fn smooth(n: usize, seed: u64) -> Result<Enclosure<Circle>, StorageError> {
    let mut r = SplitMix(seed);
    let amps: Vec<(f64, f64)> = (1..=4)
        .map(|k| {
            let s = 0.12 / f64::from(k);
            (r.range(-s, s), r.range(-s, s))
        })
        .collect();
    sampled(n, |t| {
        0.5 + amps
            .iter()
            .enumerate()
            .map(|(k, (a, b))| {
                let x = 2.0 * (k + 1) as f64 * t;
                a * x.cos() + b * x.sin()
            })
            .sum::<f64>()
    })
}

/// An R2-like upper envelope of a canopy: `R2 = √(|P| τ̄ (1 − τ̄))` for
/// opaque leaves (DESIGN.md §2.3), `|P| = |cos θ| + |sin θ|` for the unit
/// box. Non-negative, exactly 0 where the box is fully open or closed.
///
/// # Errors
/// As [`sampled`].
pub fn canopy_r2(
    leaf_count: usize,
    n: usize,
    seed: u64,
) -> Result<Enclosure<Circle>, StorageError> {
    let size = (30.0 / leaf_count.max(1) as f64).sqrt().min(1.0);
    let segs = leaves(leaf_count, size, seed);
    let e = sampled(n, |t| {
        let tau = canopy_tau(&segs, t);
        ((t.cos().abs() + t.sin().abs()) * tau * (1.0 - tau))
            .max(0.0)
            .sqrt()
    })?;
    let lo = e.lo().iter().map(|v| v.max(0.0)).collect();
    Enclosure::try_new(*e.domain(), lo, e.hi().to_vec())
}
