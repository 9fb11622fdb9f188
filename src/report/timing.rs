//! Access-time measurement for the comparison table: median nanoseconds per
//! lookup over repeats, measured with `std::time::Instant` (criterion benches
//! are the rigorous measurement; this is the quick one a user's scene gets).

use mrvis_storage::{Circle, DirectionalFunction};
use std::hint::black_box;
use std::time::Instant;

/// Median over `repeats` runs of the nanoseconds per call of `body`, which is
/// run `calls` times per repeat. The result of every call is passed through
/// [`black_box`] so that nothing is optimised away. Returns 0 when `calls` or
/// `repeats` is 0.
pub fn median_ns_per_call(calls: usize, repeats: usize, mut body: impl FnMut(usize) -> f64) -> f64 {
    if calls == 0 || repeats == 0 {
        return 0.0;
    }
    let mut per_call: Vec<f64> = (0..repeats)
        .map(|_| {
            let t = Instant::now();
            let mut acc = 0.0;
            for i in 0..calls {
                acc += body(black_box(i));
            }
            black_box(acc);
            t.elapsed().as_nanos() as f64 / calls as f64
        })
        .collect();
    per_call.sort_by(f64::total_cmp);
    per_call[repeats / 2]
}

/// Median ns per `upper(θ)` over `functions` and `angles`: call `i` queries
/// function `i mod functions.len()` at angle `i mod angles.len()`, so the
/// working set is every function (as a query walking the hierarchy sees it).
pub fn upper_ns<F: DirectionalFunction<Domain = Circle>>(
    functions: &[&F],
    angles: &[f64],
    calls: usize,
    repeats: usize,
) -> f64 {
    if functions.is_empty() || angles.is_empty() {
        return 0.0;
    }
    median_ns_per_call(calls, repeats, |i| {
        functions[i % functions.len()].upper(angles[i % angles.len()])
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn measures_something_positive_and_finite() {
        let v: Vec<f64> = (0..1000).map(|i| f64::from(i).sqrt()).collect();
        let ns = median_ns_per_call(10_000, 5, |i| v[i % v.len()] * 1.5);
        assert!(ns.is_finite() && ns >= 0.0);
        assert_eq!(median_ns_per_call(0, 5, |_| 0.0), 0.0);
    }
}
