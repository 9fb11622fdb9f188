//! Many query pairs at once: the error-bounded evaluator and the exact
//! reference over a list of pairs, in parallel with rayon.
//!
//! Each pair is answered independently, by exactly the same computation as a
//! single call ([`crate::formfactor::evaluate`],
//! [`crate::formfactor::exact_form_factor`]). Nothing is shared between
//! pairs but the stored hierarchy, whose lazily decoded frames and profile
//! chunks decode to the same values whichever thread asks first. So every
//! answer (estimate, bound, counters) is the same for every thread count and
//! every order of completion; only the wall-clock field
//! [`EvalStats::elapsed`](crate::formfactor::EvalStats::elapsed)
//! differs between runs. The results come back in input order, one per pair,
//! and a pair that is refused (degenerate, crossing) is an `Err` in its place
//! without stopping the others.

use rayon::prelude::*;
use serde::de::DeserializeOwned;

use mrvis_storage::{Circle, DirectionalFunction};

use crate::error::MrvisError;
use crate::formfactor::{EvalParams, EvalResult, evaluate};
use crate::formfactor::{ExactFormFactor, exact_form_factor};
use crate::geometry::Segment;
use crate::stored::StoredHierarchy;

/// One query: the emitter `S1` and the receiver `S2`.
pub type Pair = (Segment, Segment);

/// [`evaluate`] for every pair of `pairs`, in parallel; the `i`-th result
/// answers `pairs[i]` (module docs: independent of the thread count).
#[must_use]
pub fn evaluate_many<F>(
    stored: &StoredHierarchy<F>,
    pairs: &[Pair],
    params: &EvalParams,
) -> Vec<Result<EvalResult, MrvisError>>
where
    F: DirectionalFunction<Domain = Circle> + DeserializeOwned + Send + Sync,
{
    pairs
        .par_iter()
        .map(|&(s1, s2)| evaluate(stored, s1, s2, params))
        .collect()
}

/// [`exact_form_factor`] for every pair of `pairs` through `occluders`, in
/// parallel; the `i`-th result answers `pairs[i]`.
#[must_use]
pub fn exact_many(
    pairs: &[Pair],
    occluders: &[Segment],
) -> Vec<Result<ExactFormFactor, MrvisError>> {
    pairs
        .par_iter()
        .map(|&(s1, s2)| exact_form_factor(s1, s2, occluders))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formfactor::BoundForm;
    use crate::scene::generate::{PaperParams, paper};
    use crate::stored::{StoreParams, build_stored};
    use glam::DVec2;

    fn seg(x0: f64, y0: f64, x1: f64, y1: f64) -> Segment {
        Segment {
            a: DVec2::new(x0, y0),
            b: DVec2::new(x1, y1),
        }
    }

    /// The same answers, in input order, on one thread and on four, and
    /// equal to one call per pair; a refused pair is an error in its place.
    #[test]
    fn many_pairs_match_single_calls_on_any_thread_count() {
        let setup = paper(&PaperParams {
            leaves: 30,
            ..PaperParams::default()
        })
        .unwrap();
        let mut sp = StoreParams::new("dense:8".parse().unwrap());
        sp.cells = 32;
        let stored = build_stored(&setup.scene, &sp, None).unwrap();
        let mut pairs = vec![(setup.s1, setup.s2)];
        for k in 0..5 {
            let x = -0.4 + 0.15 * f64::from(k);
            pairs.push((seg(x, 0.0, x + 0.3, 0.0), seg(-0.5, 3.0, 0.5, 3.0)));
        }
        // Degenerate emitter: refused, in third place.
        pairs.insert(2, (seg(0.0, 0.0, 0.0, 0.0), setup.s2));
        let params = EvalParams::new(0.02, BoundForm::Tight);
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| evaluate_many(&stored, &pairs, &params))
        };
        let (one, four) = (run(1), run(4));
        assert_eq!(one.len(), pairs.len());
        for (i, ((a, b), &(s1, s2))) in one.iter().zip(&four).zip(&pairs).enumerate() {
            if i == 2 {
                assert!(a.is_err() && b.is_err(), "pair {i} must be refused");
                continue;
            }
            let (a, b) = (a.as_ref().unwrap(), b.as_ref().unwrap());
            let single = evaluate(&stored, s1, s2, &params).unwrap();
            for r in [a, b] {
                assert_eq!(r.form_factor.to_bits(), single.form_factor.to_bits());
                assert_eq!(r.bound.to_bits(), single.bound.to_bits());
                assert_eq!(r.stats.clusters_visited, single.stats.clusters_visited);
            }
        }
        let exact = exact_many(&pairs, &setup.scene.occluders);
        assert!(exact[2].is_err());
        for (i, (e, r)) in exact.iter().zip(&one).enumerate().filter(|(i, _)| *i != 2) {
            let (e, r) = (e.as_ref().unwrap(), r.as_ref().unwrap());
            assert!(
                (r.form_factor - e.form_factor).abs() <= r.bound,
                "pair {i}: |{} - {}| > {}",
                r.form_factor,
                e.form_factor,
                r.bound
            );
        }
    }
}
