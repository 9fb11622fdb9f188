//! One concrete plotters axis type for linear, logarithmic and categorical
//! axes, so that every chart can choose its scales at run time.

use super::number::format_number;
use crate::MrvisError;
use plotters::coord::ranged1d::{KeyPointHint, NoDefaultFormatting, Ranged, ValueFormatter};
use std::ops::Range;

/// How an axis maps values to pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Scale {
    /// Logarithmic when every value is positive and they span at least two
    /// decades (max/min ≥ 100), linear otherwise.
    #[default]
    Auto,
    /// Linear.
    Linear,
    /// Logarithmic (base 10). Non-positive values are drawn just below the
    /// axis floor.
    Log,
}

/// A chart axis: a value range with a linear, logarithmic or categorical map.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    lo: f64,
    hi: f64,
    log: bool,
    categories: Option<usize>,
}

impl Axis {
    /// Fits an axis to `values` (non-finite values are ignored) with a small
    /// margin, choosing log or linear according to `scale`.
    ///
    /// # Errors
    /// [`MrvisError::BadParameter`] when no value is finite, or when `scale`
    /// is [`Scale::Log`] and no value is positive.
    pub fn fit(values: impl IntoIterator<Item = f64>, scale: Scale) -> Result<Axis, MrvisError> {
        let finite: Vec<f64> = values.into_iter().filter(|v| v.is_finite()).collect();
        if finite.is_empty() {
            return Err(MrvisError::BadParameter {
                name: "chart",
                reason: "an axis has no finite value to show".into(),
            });
        }
        let min = finite.iter().copied().fold(f64::INFINITY, f64::min);
        let max = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let min_pos = finite
            .iter()
            .copied()
            .filter(|&v| v > 0.0)
            .fold(f64::INFINITY, f64::min);
        let log = match scale {
            Scale::Linear => false,
            Scale::Log => true,
            Scale::Auto => min > 0.0 && max / min >= 100.0,
        };
        if log {
            if !min_pos.is_finite() {
                return Err(MrvisError::BadParameter {
                    name: "chart",
                    reason: "a logarithmic axis needs at least one positive value".into(),
                });
            }
            let (lo, hi) = if max > min_pos {
                (min_pos, max)
            } else {
                (min_pos / 2.0, min_pos * 2.0)
            };
            // A margin of 8% of the decades shown on each side. The decades
            // are a difference of logarithms (`hi / lo` overflows for data
            // spanning more than 308 decades), and the padded ends stay
            // positive and finite: [f64::MIN_POSITIVE, f64::MAX], widened
            // only to keep a subnormal datum inside the axis.
            let pad = ((hi.log10() - lo.log10()) * 0.08).max(0.05);
            let f = 10f64.powf(pad);
            Ok(Axis {
                lo: (lo / f).max(f64::MIN_POSITIVE.min(lo)),
                hi: (hi * f).min(f64::MAX),
                log: true,
                categories: None,
            })
        } else {
            let (mut lo, mut hi) = (min, max);
            if hi - lo <= f64::EPSILON * hi.abs().max(1.0) {
                let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
                lo -= d;
                hi += d;
            }
            // Start at zero when the data are non-negative and not far from it.
            if lo >= 0.0 && lo < 0.3 * hi {
                lo = 0.0;
            }
            // 5% on each side, without overflow for data near ±f64::MAX.
            let pad = hi * 0.05 - lo * 0.05;
            Ok(Axis {
                lo: if lo == 0.0 {
                    0.0
                } else {
                    (lo - pad).max(-f64::MAX)
                },
                hi: (hi + pad).min(f64::MAX),
                log: false,
                categories: None,
            })
        }
    }

    /// A categorical axis of `n` slots: slot `i` spans `[i, i+1]` and its tick
    /// sits at `i + 0.5`.
    #[must_use]
    pub fn categorical(n: usize) -> Axis {
        Axis {
            lo: 0.0,
            hi: n.max(1) as f64,
            log: false,
            categories: Some(n.max(1)),
        }
    }

    /// Whether the axis is logarithmic.
    #[must_use]
    pub fn is_log(&self) -> bool {
        self.log
    }

    /// The lowest value shown (bars on a log axis start here).
    #[must_use]
    pub fn floor(&self) -> f64 {
        self.lo
    }

    /// The axis coordinate of `v` in [0, 1] (may leave it for out-of-range
    /// values); non-positive values on a log axis map slightly below 0.
    #[must_use]
    pub fn fraction(&self, v: f64) -> f64 {
        if self.log {
            if v <= 0.0 {
                return -0.02;
            }
            (v.ln() - self.lo.ln()) / (self.hi.ln() - self.lo.ln())
        } else {
            // Halved first: hi − lo overflows for data near ±f64::MAX.
            (0.5 * v - 0.5 * self.lo) / (0.5 * self.hi - 0.5 * self.lo)
        }
    }

    fn ticks(&self, max_points: usize) -> Vec<f64> {
        let max_points = max_points.max(2);
        if let Some(n) = self.categories {
            return (0..n).map(|i| i as f64 + 0.5).collect();
        }
        if self.log {
            // Decade exponents, clamped to the range of f64 (−324 ..= 308)
            // whatever the ends are, so at most ~630 decades are looked at.
            let exponent = |v: f64| v.log10().clamp(-330.0, 310.0);
            let first = exponent(self.lo).ceil() as i32;
            let last = exponent(self.hi).floor() as i32;
            let decades = (last - first + 1).max(0) as usize;
            let mut out = Vec::new();
            if decades < 3 {
                // Few decades: add 2× and 5× ticks.
                let lo_e = exponent(self.lo).floor() as i32;
                for e in lo_e..=last {
                    for m in [1.0, 2.0, 5.0] {
                        let v = m * 10f64.powi(e);
                        if v >= self.lo && v <= self.hi {
                            out.push(v);
                        }
                    }
                }
            } else {
                // At most `max_points` ticks, never a list of every decade.
                let step = decades.div_ceil(max_points).max(1);
                out = (first..=last)
                    .step_by(step)
                    .map(|e| 10f64.powi(e))
                    .collect();
            }
            out
        } else {
            let span = self.hi - self.lo; // inf near ±f64::MAX: the ends are the ticks
            let raw = span / max_points.min(10) as f64;
            let mag = 10f64.powf(raw.log10().floor());
            let step = [1.0, 2.0, 5.0, 10.0]
                .iter()
                .map(|m| m * mag)
                .find(|&s| s >= raw)
                .unwrap_or(10.0 * mag);
            if !(step.is_finite() && step > 0.0) {
                return vec![self.lo, self.hi];
            }
            // Ticks k·step from the first multiple of `step` in range; at
            // most 2·max_points + 2 of them (a step below the resolution of
            // the ends' doubles would otherwise never advance).
            let k0 = (self.lo / step).ceil();
            let mut out: Vec<f64> = Vec::new();
            for i in 0..(2 * max_points.min(10) + 2) {
                let v = (k0 + i as f64) * step;
                if v > self.hi + step * 1e-9 {
                    break;
                }
                let v = if v.abs() < step * 1e-9 { 0.0 } else { v };
                if out.last() != Some(&v) {
                    out.push(v);
                }
            }
            out
        }
    }
}

impl Ranged for Axis {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let t = self.fraction(*value).clamp(-1.0, 2.0);
        let (a, b) = (f64::from(limit.0), f64::from(limit.1));
        (a + t * (b - a)).round() as i32
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        self.ticks(hint.max_num_points())
    }

    fn range(&self) -> Range<f64> {
        self.lo..self.hi
    }
}

impl ValueFormatter<f64> for Axis {
    fn format(value: &f64) -> String {
        format_number(*value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_scale_goes_log_over_decades_only() {
        assert!(Axis::fit([1.0, 1000.0], Scale::Auto).unwrap().is_log());
        assert!(!Axis::fit([1.0, 50.0], Scale::Auto).unwrap().is_log());
        assert!(!Axis::fit([0.0, 1000.0], Scale::Auto).unwrap().is_log());
        assert!(Axis::fit([f64::NAN], Scale::Auto).is_err());
        assert!(Axis::fit([-1.0, 0.0], Scale::Log).is_err());
    }

    #[test]
    fn data_lie_inside_the_axis() {
        for scale in [Scale::Linear, Scale::Log] {
            let ax = Axis::fit([3.0, 7.0, 4000.0], scale).unwrap();
            for v in [3.0, 7.0, 4000.0] {
                let t = ax.fraction(v);
                assert!((0.0..=1.0).contains(&t), "{scale:?} {v} -> {t}");
            }
        }
        let flat = Axis::fit([2.0, 2.0], Scale::Linear).unwrap();
        assert!((0.0..=1.0).contains(&flat.fraction(2.0)));
    }

    #[test]
    fn ticks_are_inside_and_increasing() {
        for (vals, scale) in [
            (vec![0.1, 0.9], Scale::Linear),
            (vec![1e-6, 1.0], Scale::Log),
            (vec![3.0, 9.0], Scale::Log),
            (vec![-5.0, 12.0], Scale::Linear),
        ] {
            let ax = Axis::fit(vals, scale).unwrap();
            let t = ax.ticks(10);
            assert!(t.len() >= 2, "{t:?}");
            assert!(t.windows(2).all(|w| w[0] < w[1]));
            let r = ax.range();
            assert!(
                t.iter()
                    .all(|v| *v >= r.start && *v <= r.end * (1.0 + 1e-9))
            );
        }
    }

    #[test]
    fn extreme_ranges_give_finite_ends_and_few_ticks() {
        for (vals, scale) in [
            (vec![1e-303, 1.0], Scale::Log),
            (vec![5e-324, 1e308], Scale::Log),
            (vec![f64::MIN_POSITIVE, f64::MAX], Scale::Auto),
            (vec![-f64::MAX, f64::MAX], Scale::Linear),
            (
                vec![1e300, 1e300 * (1.0 + 4.0 * f64::EPSILON)],
                Scale::Linear,
            ),
        ] {
            let ax = Axis::fit(vals.clone(), scale).unwrap();
            let r = ax.range();
            assert!(r.start.is_finite() && r.end.is_finite(), "{vals:?}: {r:?}");
            if ax.is_log() {
                assert!(r.start > 0.0, "{vals:?}: {r:?}");
            }
            for v in &vals {
                let t = ax.fraction(*v);
                assert!((-1e-9..=1.0 + 1e-9).contains(&t), "{vals:?}: {v} -> {t}");
            }
            let t = ax.ticks(10);
            assert!(t.len() <= 22, "{vals:?}: {} ticks", t.len());
            assert!(t.windows(2).all(|w| w[0] < w[1]), "{vals:?}: {t:?}");
        }
    }
}
