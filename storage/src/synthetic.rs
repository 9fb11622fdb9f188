//! Seeded synthetic enclosures for tests, benches and size tables. This
//! crate knows no geometry, so the "canopy" input is computed here from
//! first principles in a few lines: the directional transmittance τ̄(θ)
//! (docs/design.md §2.3) of random opaque leaves in the unit box, each cell's
//! enclosure being the min/max of τ̄ at five angles of the cell. That is
//! *not* a rigorous enclosure of τ̄ (the root crate computes those); it is
//! a realistic, step- and kink-rich test signal.

use crate::domain::Circle;
use crate::enclosure::Enclosure;
use crate::error::StorageError;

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
/// 1 − |∪ proj segments| / |proj box| (docs/design.md §2.3, opaque case).
#[must_use]
pub fn canopy_tau(segs: &[[f64; 4]], theta: f64) -> f64 {
    canopy_tau_in(segs, [0.0, 0.0, 1.0, 1.0], theta)
}

/// τ̄(θ) of opaque segments inside the box `[x_min, y_min, x_max, y_max]`
/// (docs/design.md §2.3, opaque case; the box must contain the segments).
#[must_use]
pub fn canopy_tau_in(segs: &[[f64; 4]], bbox: [f64; 4], theta: f64) -> f64 {
    1.0 - canopy_opacity_in(segs, bbox, theta) / box_projection(bbox, theta)
}

/// `|proj box|` at θ: the length of the box's projection on `n(θ)`.
#[must_use]
pub fn box_projection(bbox: [f64; 4], theta: f64) -> f64 {
    (bbox[2] - bbox[0]) * theta.cos().abs() + (bbox[3] - bbox[1]) * theta.sin().abs()
}

/// `|∪ proj segments|` at θ, clipped to the box's projection.
fn canopy_opacity_in(segs: &[[f64; 4]], bbox: [f64; 4], theta: f64) -> f64 {
    let (c, s) = (theta.cos(), theta.sin());
    let proj = |x: f64, y: f64| x * c + y * s;
    let k = [
        proj(bbox[0], bbox[1]),
        proj(bbox[2], bbox[1]),
        proj(bbox[0], bbox[3]),
        proj(bbox[2], bbox[3]),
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
    union_len(iv, a, b)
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
/// opaque leaves (docs/design.md §2.3), `|P| = |cos θ| + |sin θ|` for the unit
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

/// A parent cluster and its two children, for measuring prediction from
/// the parent (predicting a cluster's function from its parent's): the
/// leaves of [`canopy`] split in two halves by `x`, each
/// half in its own bounding box, as a BVH would split them.
#[derive(Clone, Debug)]
pub struct CanopySplit {
    /// τ̄ of all the leaves in the unit box.
    pub parent: Enclosure<Circle>,
    /// τ̄ of the left half in its bounding box.
    pub first: Enclosure<Circle>,
    /// τ̄ of the right half in its bounding box.
    pub second: Enclosure<Circle>,
    /// What is left of `second` once predicted from `parent` and `first`
    /// by inclusion–exclusion: `τ̄_B − (1 − (o_P − o_A) / |P_B|)` with
    /// opacities `o_X = (1 − τ̄_X) |P_X|` (exact in θ, so an optimistic
    /// proxy: a decoder would predict from stored, slack-widened values).
    /// Since `o_P = o_A + o_B − |∪A ∩ ∪B|` (projections), it is
    /// `−|∪A ∩ ∪B| / |P_B| ≤ 0`: minus the projected overlap of the halves.
    pub second_given_parent_and_first: Enclosure<Circle>,
}

/// The [`CanopySplit`] of `leaf_count` leaves on `n` cells.
///
/// # Errors
/// As [`sampled`]; [`StorageError::BadParameter`] for fewer than 2 leaves.
pub fn canopy_split(leaf_count: usize, n: usize, seed: u64) -> Result<CanopySplit, StorageError> {
    if leaf_count < 2 {
        return Err(StorageError::BadParameter {
            name: "leaf_count",
            reason: format!("a split needs at least 2 leaves, found {leaf_count}"),
        });
    }
    let size = (30.0 / leaf_count as f64).sqrt().min(1.0);
    let mut segs = leaves(leaf_count, size, seed);
    segs.sort_by(|a, b| (a[0] + a[2]).total_cmp(&(b[0] + b[2])));
    let (a, b) = segs.split_at(leaf_count / 2);
    let bbox = |g: &[[f64; 4]]| {
        g.iter().fold(
            [
                f64::INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
            ],
            |m, s| {
                [
                    m[0].min(s[0].min(s[2])),
                    m[1].min(s[1].min(s[3])),
                    m[2].max(s[0].max(s[2])),
                    m[3].max(s[1].max(s[3])),
                ]
            },
        )
    };
    let (unit, ba, bb) = ([0.0, 0.0, 1.0, 1.0], bbox(a), bbox(b));
    Ok(CanopySplit {
        parent: sampled(n, |t| canopy_tau_in(&segs, unit, t))?,
        first: sampled(n, |t| canopy_tau_in(a, ba, t))?,
        second: sampled(n, |t| canopy_tau_in(b, bb, t))?,
        second_given_parent_and_first: sampled(n, |t| {
            let o_p = canopy_opacity_in(&segs, unit, t);
            let o_a = canopy_opacity_in(a, ba, t);
            let tau_b = canopy_tau_in(b, bb, t);
            tau_b - (1.0 - (o_p - o_a) / box_projection(bb, t))
        })?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_residual_is_the_projected_overlap() {
        let s = canopy_split(300, 64, 3).unwrap();
        // Minus the overlap: ≤ 0 (up to the sampling widening), and the
        // overlap is at most the second child's opacity 1 − τ̄_B.
        let r = &s.second_given_parent_and_first;
        let mut some_overlap = false;
        for c in 0..64 {
            assert!(r.hi()[c] <= 1e-6, "cell {c}: {}", r.hi()[c]);
            assert!(
                r.lo()[c] >= -(1.0 - s.second.lo()[c]) - 1e-6,
                "cell {c}: {}",
                r.lo()[c]
            );
            some_overlap |= r.lo()[c] < -1e-3;
        }
        assert!(
            some_overlap,
            "300 leaves in two halves overlap in projection"
        );
        // The unit-box τ̄ is the old formula.
        let g = leaves(30, 1.0, 5);
        for k in 0..20 {
            let t = k as f64 * 0.15;
            let (c, sn) = (t.cos(), t.sin());
            let iv: Vec<(f64, f64)> = g
                .iter()
                .map(|s| {
                    let (p, q) = (s[0] * c + s[1] * sn, s[2] * c + s[3] * sn);
                    (p.min(q), p.max(q))
                })
                .collect();
            let a = [0.0, c, sn, c + sn]
                .into_iter()
                .fold(f64::INFINITY, f64::min);
            let b = [0.0, c, sn, c + sn]
                .into_iter()
                .fold(f64::NEG_INFINITY, f64::max);
            let want = 1.0 - union_len(iv, a, b) / (b - a);
            assert!((canopy_tau(&g, t) - want).abs() < 1e-12);
        }
        assert!(canopy_split(1, 64, 0).is_err());
    }
}
