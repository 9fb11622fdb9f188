//! What the best *linear* predictor of a function leaves to code: an
//! optimistic estimate of the bits per cell that a
//! predictive coder of that very function needs at a given slack.
//!
//! # The estimate
//! A predictive coder with one-sided slack `s` stores, per cell, a grid
//! point (step ≤ `s`) inside the cell's band `[hi_c, hi_c + s]`. Given its
//! prediction `p_c`, that costs about the information of the band index
//! `q_c = round((hi_c − p_c) / s)` (`p_c + s·q_c` is within `s/2` of
//! `hi_c`, so a band of width `s` holds one or two candidates). The oracle
//! of this module is the least-squares linear predictor fitted to the very
//! sequence it codes, and the estimate is the order-0 empirical entropy of
//! the `q_c` (Shannon: `−Σ n_v log₂(n_v/n)`), per cell:
//! - upper envelope, order `k`: `p_c = w₀ + Σ_{j=1..k} w_j hi_{c−j}`
//!   (indices periodic, as the domain is);
//! - lower envelope, coded after the upper one (as `dense-arith` does, so
//!   every `hi` is known): `p_c = w₀ + Σ_{j=−2..2} a_j hi_{c+j} +
//!   b₁ lo_{c−1} + b₂ lo_{c−2} + g · min(hi_{c−1}, hi_c, hi_{c+1})` (the
//!   last term is `dense-arith`'s edge-sharing predictor).
//!
//! It is optimistic three ways: the coefficients are free (a real coder
//! stores them), the prediction uses the exact values (a real coder has
//! only its own reconstructions, up to `s` off), and the entropy is that of
//! a code fitted to the residuals after the fact, without its table. So no
//! linear predictive coder (`dense-rice`, `dense-arith`) should expect
//! fewer bits. It is *not* a bound over every coder: a non-linear model of
//! the source could go below it.

use crate::backend::dense_arith::order0_entropy_bits;

/// Bits per cell the order-`order` linear oracle leaves for the upper
/// envelope `hi` at slack `step` (module docs).
///
/// `None` if `step` is not finite and positive, `order` is not below the
/// cell count, a value is not finite, or a residual is too large for the
/// grid (`≥ 2^53` steps).
#[must_use]
pub fn upper_oracle_bits(hi: &[f64], order: usize, step: f64) -> Option<f64> {
    let n = hi.len();
    if order >= n {
        return None;
    }
    let at = |c: usize, back: usize| hi[(c + n - back) % n];
    let rows: Vec<Vec<f64>> = (0..n)
        .map(|c| {
            std::iter::once(1.0)
                .chain((1..=order).map(|j| at(c, j)))
                .collect()
        })
        .collect();
    residual_bits(&rows, hi, step)
}

/// Bits per cell the linear oracle leaves for the lower envelope `lo`,
/// every `hi` known (module docs); `None` as [`upper_oracle_bits`], or if
/// the lengths differ or there are fewer than 3 cells.
#[must_use]
pub fn lower_oracle_bits(hi: &[f64], lo: &[f64], step: f64) -> Option<f64> {
    let n = hi.len();
    if lo.len() != n || n < 3 {
        return None;
    }
    let h = |c: usize, d: isize| hi[(c as isize + d).rem_euclid(n as isize) as usize];
    let l = |c: usize, back: usize| lo[(c + n - back) % n];
    let rows: Vec<Vec<f64>> = (0..n)
        .map(|c| {
            let edge = h(c, -1).min(h(c, 0)).min(h(c, 1));
            vec![
                1.0,
                h(c, -2),
                h(c, -1),
                h(c, 0),
                h(c, 1),
                h(c, 2),
                l(c, 1),
                l(c, 2),
                edge,
            ]
        })
        .collect();
    residual_bits(&rows, lo, step)
}

/// The least-squares fit of `y` on the feature rows, then the entropy per
/// value of the residuals rounded to `step`.
fn residual_bits(rows: &[Vec<f64>], y: &[f64], step: f64) -> Option<f64> {
    if !(step.is_finite() && step > 0.0) || y.is_empty() {
        return None;
    }
    if !y.iter().chain(rows.iter().flatten()).all(|v| v.is_finite()) {
        return None;
    }
    let w = least_squares(rows, y);
    let mut q = Vec::with_capacity(y.len());
    for (r, &v) in rows.iter().zip(y) {
        let p: f64 = r.iter().zip(&w).map(|(a, b)| a * b).sum();
        let k = ((v - p) / step).round();
        if k.is_nan() || k.abs() >= 2f64.powi(53) {
            return None;
        }
        q.push(k as i64);
    }
    Some(order0_entropy_bits(&q) / y.len() as f64)
}

/// The coefficients minimising `Σ (y − row·w)²`: the normal equations
/// `(XᵀX) w = Xᵀy` by Gaussian elimination with partial pivoting. A column
/// whose pivot vanishes (`≤ 1e-12` of the largest diagonal) depends on the
/// columns before it, so the least-squares minimum is reached without it:
/// its coefficient is 0. A constant input therefore needs the intercept
/// alone.
fn least_squares(rows: &[Vec<f64>], y: &[f64]) -> Vec<f64> {
    let p = rows.first().map_or(0, Vec::len);
    let mut a = vec![vec![0.0; p + 1]; p];
    for (r, &v) in rows.iter().zip(y) {
        for i in 0..p {
            for j in 0..p {
                a[i][j] += r[i] * r[j];
            }
            a[i][p] += r[i] * v;
        }
    }
    let scale = (0..p).map(|i| a[i][i]).fold(0.0, f64::max);
    let mut pivot_of = vec![None; p];
    let mut row = 0;
    for col in 0..p {
        let Some(best) = (row..p).max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs()))
        else {
            break;
        };
        if a[best][col].abs() <= 1e-12 * scale {
            continue;
        }
        a.swap(row, best);
        let pivot_row = a[row].clone();
        for (r, other) in a.iter_mut().enumerate() {
            let f = other[col] / pivot_row[col];
            if r != row && f != 0.0 {
                for (x, y) in other[col..].iter_mut().zip(&pivot_row[col..]) {
                    *x -= f * y;
                }
            }
        }
        pivot_of[col] = Some(row);
        row += 1;
    }
    pivot_of
        .iter()
        .enumerate()
        .map(|(col, r)| r.map_or(0.0, |r| a[r][p] / a[r][col]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::SplitMix;

    #[test]
    fn a_sampled_sinusoid_is_free_at_order_two_only() {
        // x_t = sin(ωt + φ) obeys x_t = 2 cos ω · x_{t−1} − x_{t−2} exactly,
        // and ω = 2π·3/N keeps it periodic over the N cells.
        let n = 256;
        let w = 2.0 * std::f64::consts::PI * 3.0 / n as f64;
        let x: Vec<f64> = (0..n).map(|t| 0.4 * (w * t as f64 + 0.3).sin()).collect();
        let step = 1e-4;
        assert_eq!(upper_oracle_bits(&x, 2, step), Some(0.0));
        let one = upper_oracle_bits(&x, 1, step).expect("order 1");
        assert!(one > 2.0, "order 1 leaves {one} bits");
    }

    #[test]
    fn white_noise_costs_its_entropy_whatever_the_order() {
        // Uniform on 32 grid steps: about 5 bits per cell, which no linear
        // predictor can remove.
        let mut r = SplitMix(7);
        let step = 0.001;
        let x: Vec<f64> = (0..4096).map(|_| r.range(0.0, 32.0 * step)).collect();
        for order in [1, 4, 16] {
            let b = upper_oracle_bits(&x, order, step).expect("noise");
            assert!((4.7..=5.3).contains(&b), "order {order}: {b} bits");
        }
    }

    #[test]
    fn a_lower_envelope_on_the_edge_minimum_is_free() {
        let mut r = SplitMix(3);
        let hi: Vec<f64> = (0..128).map(|_| r.range(0.0, 1.0)).collect();
        let n = hi.len();
        let lo: Vec<f64> = (0..n)
            .map(|c| hi[(c + n - 1) % n].min(hi[c]).min(hi[(c + 1) % n]) - 0.25)
            .collect();
        assert_eq!(lower_oracle_bits(&hi, &lo, 1e-3), Some(0.0));
        // The same lower envelope shuffled is no longer predictable.
        let mut shuffled = lo.clone();
        for i in (1..n).rev() {
            shuffled.swap(i, r.below(i + 1));
        }
        let b = lower_oracle_bits(&hi, &shuffled, 1e-3).expect("shuffled");
        assert!(b > 4.0, "shuffled lower envelope: {b} bits");
    }

    #[test]
    fn constants_and_bad_arguments() {
        let c = vec![0.37; 64];
        assert_eq!(upper_oracle_bits(&c, 8, 1e-3), Some(0.0));
        assert_eq!(lower_oracle_bits(&c, &c, 1e-3), Some(0.0));
        assert_eq!(upper_oracle_bits(&c, 64, 1e-3), None);
        assert_eq!(upper_oracle_bits(&c, 2, 0.0), None);
        assert_eq!(upper_oracle_bits(&c, 2, f64::NAN), None);
        let mut bad = c.clone();
        bad[5] = f64::INFINITY;
        assert_eq!(upper_oracle_bits(&bad, 2, 1e-3), None);
        assert_eq!(lower_oracle_bits(&c, &c[..10], 1e-3), None);
        assert_eq!(upper_oracle_bits(&[1.0, 2e300], 0, 1e-300), None);
    }
}
