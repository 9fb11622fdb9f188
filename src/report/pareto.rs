//! The Pareto front of a set of two-cost points (both costs minimised).

/// Indices of the points of `points` that no other point dominates, where
/// both coordinates are costs to minimise (for example ns per lookup and
/// bytes per cluster).
///
/// Point `j` dominates point `i` when `x_j ≤ x_i`, `y_j ≤ y_i` and at least
/// one of the two is strict; exact duplicates of a front point are all on the
/// front. Points with a NaN coordinate are never on the front. The result is
/// sorted by increasing `x` (so by decreasing `y`), ready to be drawn as a
/// staircase. Runs in O(n log n).
#[must_use]
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..points.len())
        .filter(|&i| !points[i].0.is_nan() && !points[i].1.is_nan())
        .collect();
    order.sort_by(|&a, &b| {
        let (pa, pb) = (points[a], points[b]);
        pa.0.total_cmp(&pb.0).then(pa.1.total_cmp(&pb.1))
    });
    let mut front = Vec::new();
    let mut best: Option<(f64, f64)> = None;
    for i in order {
        let p = points[i];
        match best {
            // Strictly lower y than every point with smaller or equal x.
            None => {
                front.push(i);
                best = Some(p);
            }
            Some(b) if p.1 < b.1 => {
                front.push(i);
                best = Some(p);
            }
            // An exact duplicate of the last front point.
            Some(b) if p == b => front.push(i),
            Some(_) => {}
        }
    }
    front
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn dominates(a: (f64, f64), b: (f64, f64)) -> bool {
        a.0 <= b.0 && a.1 <= b.1 && (a.0 < b.0 || a.1 < b.1)
    }

    #[test]
    fn hand_cases() {
        assert!(pareto_front(&[]).is_empty());
        assert_eq!(pareto_front(&[(1.0, 1.0)]), vec![0]);
        // A staircase with one dominated point in the middle.
        let pts = [(1.0, 5.0), (2.0, 3.0), (3.0, 4.0), (4.0, 1.0)];
        assert_eq!(pareto_front(&pts), vec![0, 1, 3]);
        // Equal x: only the lower y survives; equal y: only the lower x.
        assert_eq!(pareto_front(&[(1.0, 2.0), (1.0, 1.0)]), vec![1]);
        assert_eq!(pareto_front(&[(2.0, 1.0), (1.0, 1.0)]), vec![1]);
        // Duplicates of a front point are both kept.
        assert_eq!(
            pareto_front(&[(1.0, 1.0), (1.0, 1.0), (2.0, 2.0)]),
            vec![0, 1]
        );
        // NaN never on the front, and does not hide the others.
        assert_eq!(pareto_front(&[(f64::NAN, 0.0), (1.0, 1.0)]), vec![1]);
        // One point dominating everything.
        assert_eq!(pareto_front(&[(3.0, 3.0), (0.5, 0.5), (1.0, 0.7)]), vec![1]);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        #[test]
        fn front_is_exactly_the_non_dominated_set(
            pts in prop::collection::vec((0u8..20, 0u8..20), 0..40)
        ) {
            // Small integer grids make ties and duplicates common.
            let pts: Vec<(f64, f64)> = pts.iter().map(|&(x, y)| (f64::from(x), f64::from(y))).collect();
            let front = pareto_front(&pts);
            for &f in &front {
                for (j, &q) in pts.iter().enumerate() {
                    prop_assert!(!dominates(q, pts[f]), "front point {f} dominated by {j}");
                }
            }
            for (i, &p) in pts.iter().enumerate() {
                if !front.contains(&i) {
                    prop_assert!(pts.iter().any(|&q| dominates(q, p)), "point {i} off the front but not dominated");
                }
            }
            prop_assert!(front.windows(2).all(|w| pts[w[0]].0 <= pts[w[1]].0));
        }
    }
}
