//! Compensated summation of the exact integrals (docs/design.md §9: the
//! exact reference sums many pieces of mixed sign and size).
//!
//! Neumaier's variant of Kahan summation: after `t = s + v`, the rounding
//! error of that addition is `(s − t) + v` when `|s| ≥ |v|`, else
//! `(v − t) + s`, both computed exactly in floating point; the errors are
//! accumulated separately and added back once at the end, so the result is
//! as accurate as summing in twice the precision, whatever the order of
//! magnitudes.

/// A running sum with its Neumaier compensation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct CompensatedSum {
    total: f64,
    comp: f64,
}

impl CompensatedSum {
    /// Adds `v`.
    pub(super) fn add(&mut self, v: f64) {
        let t = self.total + v;
        self.comp += if self.total.abs() >= v.abs() {
            (self.total - t) + v
        } else {
            (v - t) + self.total
        };
        self.total = t;
    }

    /// The compensated value of the sum.
    pub(super) fn value(&self) -> f64 {
        self.total + self.comp
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cancellation_that_loses_a_plain_sum_is_kept() {
        let mut s = CompensatedSum::default();
        let mut plain = 0.0;
        for v in [1.0, 1e100, 1.0, -1e100] {
            s.add(v);
            plain += v;
        }
        assert_eq!(plain, 0.0);
        assert_eq!(s.value(), 2.0);
    }

    #[test]
    fn exact_sums_are_unchanged() {
        let mut s = CompensatedSum::default();
        (1..=100).for_each(|k| s.add(f64::from(k)));
        assert_eq!(s.value(), 5050.0);
    }
}
