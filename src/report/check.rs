//! Checking a stored directional function against the exact enclosure it
//! must contain (the storage laws of `mrvis_storage::DirectionalFunction`,
//! docs/design.md §2.7 and §4), at many angles: cell centres, cell edges and their
//! floating-point neighbours, the wrap-around, and seeded random angles and
//! windows. Used by `mrvis validate`.

use mrvis_storage::{ArcWindow, Circle, DirectionalFunction, Enclosure};

/// One broken law.
#[derive(Clone, Debug, PartialEq)]
pub struct Violation {
    /// Which law: `upper`, `lower`, `max_over` or `min_over`.
    pub law: &'static str,
    /// Where: the angle or the window.
    pub at: String,
    /// What the stored function answered.
    pub stored: f64,
    /// What the exact enclosure requires (the answer must be ≥ for upper
    /// laws, ≤ for lower laws).
    pub required: f64,
}

impl std::fmt::Display for Violation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let op = if self.law.starts_with("upper") || self.law.starts_with("max") {
            "≥"
        } else {
            "≤"
        };
        write!(
            f,
            "{} at {}: stored {:e}, must be {op} {:e}",
            self.law, self.at, self.stored, self.required
        )
    }
}

/// A small deterministic generator (SplitMix64), so checks are repeatable.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator from a seed.
    #[must_use]
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        crate::scene::rng::splitmix64(&mut self.0)
    }

    /// A uniform number in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// The next representable number above `x` (finite `x`).
fn ulp_up(x: f64) -> f64 {
    if x == 0.0 {
        f64::from_bits(1)
    } else if x > 0.0 {
        f64::from_bits(x.to_bits() + 1)
    } else {
        f64::from_bits(x.to_bits() - 1)
    }
}

/// The next representable number below `x` (finite `x`).
fn ulp_down(x: f64) -> f64 {
    -ulp_up(-x)
}

/// An upper envelope that is below what it must cover, or NaN.
fn breaks_upper(stored: f64, required: f64) -> bool {
    stored.is_nan() || stored < required
}

/// A lower envelope that is above what it must cover, or NaN.
fn breaks_lower(stored: f64, required: f64) -> bool {
    stored.is_nan() || stored > required
}

/// The angles at which point laws are checked: every cell's centre, both
/// edges, the edges' immediate floating-point neighbours and ±1e-13 rad, the
/// wrap-around (0, π and just below π), plus `random` seeded angles.
///
/// Memory is that of the angles returned: `11 · cells + 4 + random` values
/// (nothing is reserved for `random` up front, so a huge count costs only
/// what is actually produced; callers bound it, `mrvis validate` to 10^6).
#[must_use]
pub fn probe_angles(domain: &Circle, random: usize, seed: u64) -> Vec<f64> {
    let mut out = fixed_probe_angles(domain);
    for theta in random_angles(domain, random, seed) {
        out.push(theta);
    }
    out
}

/// The deterministic probes of [`probe_angles`]: 11 per cell and 4 at the wrap-around.
fn fixed_probe_angles(domain: &Circle) -> Vec<f64> {
    let mut out = Vec::with_capacity(domain.cells().saturating_mul(11).saturating_add(4));
    for c in 0..domain.cells() {
        let (a, b) = domain.cell_range(c);
        out.push(0.5 * (a + b));
        for e in [a, b] {
            out.extend([e, ulp_up(e), ulp_down(e), e + 1e-13, e - 1e-13]);
        }
    }
    let p = domain.period();
    out.extend([0.0, p, ulp_down(p), -1e-15]);
    out
}

/// `count` seeded uniform angles on the period, produced lazily.
fn random_angles(domain: &Circle, count: usize, seed: u64) -> impl Iterator<Item = f64> {
    let p = domain.period();
    let mut rng = SplitMix64::new(seed);
    (0..count).map(move |_| rng.next_f64() * p)
}

/// Checks the four laws of `f` against `exact` and returns every violation
/// found (empty when the function is conservative at every probe).
///
/// Point laws are checked at [`probe_angles`]; window laws on `windows`
/// seeded random windows (lengths from a tiny fraction of a cell to the whole
/// period, wrapping included) and on every single-cell and two-cell window
/// that starts on a cell edge. The requirement is always taken on `exact`'s
/// own cells, so a function stored at another resolution is still judged
/// against the true enclosure.
pub fn check_function<F: DirectionalFunction<Domain = Circle>>(
    f: &F,
    exact: &Enclosure<Circle>,
    random: usize,
    windows: usize,
    seed: u64,
) -> Vec<Violation> {
    let d = *exact.domain();
    let (lo, hi) = (exact.lo(), exact.hi());
    let mut bad = Vec::new();
    // Lazily: memory stays O(cells) whatever `random` and `windows` are.
    for theta in fixed_probe_angles(&d)
        .into_iter()
        .chain(random_angles(&d, random, seed))
    {
        let c = d.cell_of_angle(theta);
        let up = f.upper(theta);
        if breaks_upper(up, hi[c]) {
            bad.push(Violation {
                law: "upper",
                at: format!("θ = {theta:.17} (cell {c})"),
                stored: up,
                required: hi[c],
            });
        }
        let dn = f.lower(theta);
        if breaks_lower(dn, lo[c]) {
            bad.push(Violation {
                law: "lower",
                at: format!("θ = {theta:.17} (cell {c})"),
                stored: dn,
                required: lo[c],
            });
        }
    }
    let w = d.cell_width();
    let mut rng = SplitMix64::new(seed ^ 0x5EED);
    let fixed = (0..d.cells()).flat_map(|c| {
        let a = c as f64 * w;
        [ArcWindow::new(a, a + w), ArcWindow::new(a, a + 2.0 * w)]
    });
    let random_windows = (0..windows).map(|_| {
        let start = rng.next_f64() * d.period();
        // Log-uniform lengths from 1e-3 cell to the whole period.
        let len = w * 1e-3 * (d.period() / (w * 1e-3)).powf(rng.next_f64());
        ArcWindow::new(start, start + len)
    });
    for win in fixed.chain(random_windows) {
        let span = d.span(win);
        let need_hi = span
            .cells(d.cells())
            .map(|c| hi[c])
            .fold(f64::NEG_INFINITY, f64::max);
        let need_lo = span
            .cells(d.cells())
            .map(|c| lo[c])
            .fold(f64::INFINITY, f64::min);
        let up = f.max_over(win);
        if breaks_upper(up, need_hi) {
            bad.push(Violation {
                law: "max_over",
                at: format!("[{:.17}, {:.17}]", win.start, win.end),
                stored: up,
                required: need_hi,
            });
        }
        let dn = f.min_over(win);
        if breaks_lower(dn, need_lo) {
            bad.push(Violation {
                law: "min_over",
                at: format!("[{:.17}, {:.17}]", win.start, win.end),
                stored: dn,
                required: need_lo,
            });
        }
    }
    bad
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A test function read straight from an enclosure, shifted outward by
    /// `shift` (a negative shift breaks every law).
    struct Shifted(Enclosure<Circle>, f64);

    impl DirectionalFunction for Shifted {
        type Domain = Circle;
        fn domain(&self) -> &Circle {
            self.0.domain()
        }
        fn upper(&self, p: f64) -> f64 {
            self.0.hi()[self.0.domain().cell_of_angle(p)] + self.1
        }
        fn lower(&self, p: f64) -> f64 {
            self.0.lo()[self.0.domain().cell_of_angle(p)] - self.1
        }
        fn max_over(&self, w: ArcWindow) -> f64 {
            let d = self.0.domain();
            let m = d
                .span(w)
                .cells(d.cells())
                .map(|c| self.0.hi()[c])
                .fold(f64::NEG_INFINITY, f64::max);
            m + self.1
        }
        fn min_over(&self, w: ArcWindow) -> f64 {
            let d = self.0.domain();
            let m = d
                .span(w)
                .cells(d.cells())
                .map(|c| self.0.lo()[c])
                .fold(f64::INFINITY, f64::min);
            m - self.1
        }
        fn serialized_bytes(&self) -> usize {
            0
        }
        fn resident_bytes(&self) -> usize {
            0
        }
    }

    fn enclosure() -> Enclosure<Circle> {
        let d = Circle::half_turn(64).unwrap();
        let hi: Vec<f64> = (0..64).map(|c| if c % 7 < 3 { 0.9 } else { 0.2 }).collect();
        let lo: Vec<f64> = hi.iter().map(|h| h - 0.05).collect();
        Enclosure::try_new(d, lo, hi).unwrap()
    }

    #[test]
    fn the_exact_enclosure_passes_its_own_check() {
        let e = enclosure();
        assert!(check_function(&Shifted(e.clone(), 0.0), &e, 500, 500, 7).is_empty());
        assert!(check_function(&Shifted(e.clone(), 1e-3), &e, 500, 500, 7).is_empty());
    }

    #[test]
    fn a_function_below_the_enclosure_is_caught_with_a_readable_report() {
        let e = enclosure();
        let bad = check_function(&Shifted(e.clone(), -1e-9), &e, 100, 100, 7);
        for law in ["upper", "lower", "max_over", "min_over"] {
            assert!(bad.iter().any(|v| v.law == law), "{law} not caught");
        }
        let text = bad[0].to_string();
        assert!(
            text.contains("upper at θ") && text.contains("must be ≥"),
            "{text}"
        );
    }

    #[test]
    fn probes_include_edges_and_wrap() {
        let d = Circle::half_turn(8).unwrap();
        let p = probe_angles(&d, 3, 1);
        let w = d.cell_width();
        assert!(p.contains(&(3.0 * w)) && p.contains(&ulp_down(3.0 * w)));
        assert!(p.contains(&ulp_down(std::f64::consts::PI)));
        assert_eq!(p.len(), 8 * 11 + 4 + 3);
    }
}
