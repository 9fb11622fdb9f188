//! Choosing a backend under constraints: the smallest objective among the
//! measured configurations that satisfy every constraint, with the reason
//! (which constraint binds) and the runner-up.

use super::comparison::Measurement;
use super::number::format_number;
use crate::MrvisError;

/// A measured quantity a user can constrain or minimise.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// Serialised bytes per cluster.
    Bytes,
    /// Nanoseconds per lookup.
    Ns,
    /// Median bound inflation (stored ÷ exact).
    Inflation,
}

impl Quantity {
    /// The value of this quantity in a measurement.
    #[must_use]
    pub fn of(self, m: &Measurement) -> f64 {
        match self {
            Quantity::Bytes => m.bytes_per_cluster,
            Quantity::Ns => m.ns_per_lookup,
            Quantity::Inflation => m.inflation,
        }
    }

    /// A human name with its unit.
    #[must_use]
    pub fn describe(self) -> &'static str {
        match self {
            Quantity::Bytes => "bytes/cluster",
            Quantity::Ns => "ns/lookup",
            Quantity::Inflation => "bound inflation",
        }
    }

    /// The command-line flag that sets an upper limit on this quantity.
    #[must_use]
    pub fn flag(self) -> &'static str {
        match self {
            Quantity::Bytes => "--max-bytes",
            Quantity::Ns => "--max-ns",
            Quantity::Inflation => "--max-inflation",
        }
    }
}

/// An upper limit on one quantity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Constraint {
    /// The quantity limited.
    pub quantity: Quantity,
    /// Its largest acceptable value.
    pub max: f64,
}

impl Constraint {
    fn holds(&self, m: &Measurement) -> bool {
        self.quantity.of(m) <= self.max
    }
}

/// The recommendation.
#[derive(Clone, Debug, PartialEq)]
pub struct Choice<'a> {
    /// The configuration recommended.
    pub best: &'a Measurement,
    /// The next best feasible configuration, if any.
    pub runner_up: Option<&'a Measurement>,
    /// What was minimised.
    pub objective: Quantity,
    /// The constraints that bind, each with the configuration that would be
    /// chosen without it (strictly better in the objective).
    pub binding: Vec<(Constraint, &'a Measurement)>,
    /// The constraints given.
    pub constraints: Vec<Constraint>,
}

/// The default objective: bound inflation unless it is constrained, then
/// bytes, then time.
#[must_use]
pub fn default_objective(constraints: &[Constraint]) -> Quantity {
    [Quantity::Inflation, Quantity::Bytes, Quantity::Ns]
        .into_iter()
        .find(|q| constraints.iter().all(|c| c.quantity != *q))
        .unwrap_or(Quantity::Inflation)
}

/// Configurations whose objective is within this relative margin of the
/// best are treated as equally good, and the tie is broken by the other
/// costs (measurements of this kind do not resolve finer differences).
pub const TIE_MARGIN: f64 = 0.01;

/// The other two costs, in the order that breaks ties of `objective`.
fn secondary(m: &Measurement, objective: Quantity) -> [f64; 2] {
    match objective {
        Quantity::Inflation => [m.ns_per_lookup, m.bytes_per_cluster],
        Quantity::Bytes => [m.inflation, m.ns_per_lookup],
        Quantity::Ns => [m.inflation, m.bytes_per_cluster],
    }
}

fn lexicographic(a: &[f64], b: &[f64]) -> std::cmp::Ordering {
    a.iter()
        .zip(b)
        .map(|(x, y)| x.total_cmp(y))
        .find(|o| o.is_ne())
        .unwrap_or(std::cmp::Ordering::Equal)
}

/// The feasible configurations, best first: those within [`TIE_MARGIN`] of
/// the best objective, ordered by the other costs; then the rest by
/// objective.
fn ranked<'a>(
    rows: &'a [Measurement],
    constraints: &[Constraint],
    objective: Quantity,
) -> Vec<&'a Measurement> {
    let ok: Vec<&Measurement> = rows
        .iter()
        // A configuration whose bounds failed against the exact reference is
        // never recommended.
        .filter(|m| m.worst_error_ratio.is_none_or(|r| r <= 1.0))
        .filter(|m| constraints.iter().all(|c| c.holds(m)))
        .filter(|m| {
            !objective.of(m).is_nan() && secondary(m, objective).iter().all(|v| !v.is_nan())
        })
        .collect();
    let best = ok
        .iter()
        .map(|m| objective.of(m))
        .fold(f64::INFINITY, f64::min);
    let tied = |m: &Measurement| objective.of(m) <= best + TIE_MARGIN * best.abs();
    let mut ranked = ok;
    ranked.sort_by(|a, b| {
        let key = |m: &Measurement| -> [f64; 4] {
            let s = secondary(m, objective);
            if tied(m) {
                [0.0, s[0], s[1], objective.of(m)]
            } else {
                [1.0, objective.of(m), s[0], s[1]]
            }
        };
        lexicographic(&key(a), &key(b))
    });
    ranked
}

/// Recommends the configuration minimising `objective` (default:
/// [`default_objective`]) among those meeting every constraint; near ties
/// (within [`TIE_MARGIN`]) go to the configuration better in the other costs.
///
/// # Errors
/// [`MrvisError::BadParameter`] when a limit is not a finite positive number
/// or no configuration meets every constraint (the message names the
/// closest one).
pub fn choose<'a>(
    rows: &'a [Measurement],
    constraints: &[Constraint],
    objective: Option<Quantity>,
) -> Result<Choice<'a>, MrvisError> {
    for c in constraints {
        if !(c.max.is_finite() && c.max > 0.0) {
            return Err(MrvisError::BadParameter {
                name: "constraint",
                reason: format!(
                    "{} must be a positive number, found {}",
                    c.quantity.flag(),
                    c.max
                ),
            });
        }
    }
    let objective = objective.unwrap_or_else(|| default_objective(constraints));
    let feasible = ranked(rows, constraints, objective);
    let Some(&best) = feasible.first() else {
        // The closest: smallest total relative excess over the limits.
        let excess = |m: &Measurement| -> f64 {
            constraints
                .iter()
                .map(|c| (c.quantity.of(m) / c.max - 1.0).max(0.0))
                .sum()
        };
        let closest = rows
            .iter()
            .min_by(|a, b| excess(a).total_cmp(&excess(b)))
            .map_or_else(
                || "none was measured".to_string(),
                |m| format!("the closest is {}", summary(m)),
            );
        let limits: Vec<String> = constraints
            .iter()
            .map(|c| format!("{} ≤ {}", c.quantity.describe(), format_number(c.max)))
            .collect();
        return Err(MrvisError::BadParameter {
            name: "constraint",
            reason: format!(
                "no configuration satisfies {}; {closest}",
                limits.join(" and ")
            ),
        });
    };
    let runner_up = feasible.get(1).copied();
    let mut binding = Vec::new();
    for (i, c) in constraints.iter().enumerate() {
        let others: Vec<Constraint> = constraints
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != i)
            .map(|(_, c)| *c)
            .collect();
        if let Some(&free) = ranked(rows, &others, objective).first()
            && objective.of(free) + TIE_MARGIN * objective.of(best).abs() < objective.of(best)
        {
            binding.push((*c, free));
        }
    }
    Ok(Choice {
        best,
        runner_up,
        objective,
        binding,
        constraints: constraints.to_vec(),
    })
}

/// `name (bytes, ns, inflation)` for messages.
#[must_use]
pub fn summary(m: &Measurement) -> String {
    format!(
        "{} ({} bytes/cluster, {} ns/lookup, inflation {})",
        m.name(),
        format_number(m.bytes_per_cluster),
        format_number(m.ns_per_lookup),
        format_number(m.inflation)
    )
}

impl Choice<'_> {
    /// A few lines a person can read: the recommendation, the objective,
    /// which constraint binds and what relaxing it would give, the runner-up.
    #[must_use]
    pub fn explain(&self) -> String {
        let mut s = format!("recommended: {}\n", summary(self.best));
        s.push_str(&format!("  use: --codec {}\n", self.best.codec));
        let limits: Vec<String> = self
            .constraints
            .iter()
            .map(|c| format!("{} ≤ {}", c.quantity.describe(), format_number(c.max)))
            .collect();
        s.push_str(&format!(
            "objective: smallest {}{}\n",
            self.objective.describe(),
            if limits.is_empty() {
                String::new()
            } else {
                format!(" subject to {}", limits.join(" and "))
            }
        ));
        if self.binding.is_empty() {
            s.push_str("binding: no constraint binds; this is also the best without any limit\n");
        } else {
            for (c, free) in &self.binding {
                s.push_str(&format!(
                    "binding: {} ≤ {} — without it the choice would be {}\n",
                    c.quantity.describe(),
                    format_number(c.max),
                    summary(free)
                ));
            }
        }
        match self.runner_up {
            Some(r) => s.push_str(&format!("runner-up: {}\n", summary(r))),
            None => s.push_str("runner-up: none (no other configuration meets the limits)\n"),
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(backend: &str, bytes: f64, ns: f64, infl: f64) -> Measurement {
        Measurement {
            backend: backend.into(),
            params: String::new(),
            codec: backend.into(),
            bytes_per_cluster: bytes,
            resident_per_cluster: bytes,
            ns_per_lookup: ns,
            inflation: infl,
            worst_inflation: infl,
            eval_us: None,
            worst_error_ratio: None,
        }
    }

    fn rows() -> Vec<Measurement> {
        vec![
            m("exact", 4096.0, 3.0, 1.0),
            m("dense8", 300.0, 4.0, 1.05),
            m("dense4", 160.0, 4.0, 1.3),
            m("haar", 100.0, 20.0, 1.6),
        ]
    }

    #[test]
    fn max_bytes_minimises_inflation_and_names_the_binding_limit() {
        let r = rows();
        let c = choose(
            &r,
            &[Constraint {
                quantity: Quantity::Bytes,
                max: 350.0,
            }],
            None,
        )
        .unwrap();
        assert_eq!(c.best.backend, "dense8");
        assert_eq!(c.runner_up.unwrap().backend, "dense4");
        assert_eq!(c.objective, Quantity::Inflation);
        assert_eq!(c.binding.len(), 1);
        assert_eq!(c.binding[0].1.backend, "exact");
        let text = c.explain();
        assert!(text.contains("binding: bytes/cluster ≤ 350"), "{text}");
        assert!(text.contains("runner-up: dense4"), "{text}");
    }

    #[test]
    fn max_inflation_minimises_bytes() {
        let r = rows();
        let c = choose(
            &r,
            &[Constraint {
                quantity: Quantity::Inflation,
                max: 1.4,
            }],
            None,
        )
        .unwrap();
        assert_eq!(c.best.backend, "dense4");
        assert_eq!(c.binding[0].1.backend, "haar");
    }

    #[test]
    fn a_loose_limit_does_not_bind() {
        let r = rows();
        let c = choose(
            &r,
            &[Constraint {
                quantity: Quantity::Ns,
                max: 100.0,
            }],
            None,
        )
        .unwrap();
        assert_eq!(c.best.backend, "exact");
        assert!(c.binding.is_empty());
        assert!(c.explain().contains("no constraint binds"));
    }

    #[test]
    fn near_ties_are_broken_by_time_then_bytes() {
        let r = vec![
            m("slow", 1400.0, 150.0, 1.014),
            m("fast", 1430.0, 7.0, 1.015),
            m("loose", 1000.0, 5.0, 1.2),
        ];
        let c = choose(
            &r,
            &[Constraint {
                quantity: Quantity::Bytes,
                max: 1500.0,
            }],
            None,
        )
        .unwrap();
        assert_eq!(
            c.best.backend, "fast",
            "within 1 % of the best inflation, 20× faster"
        );
        assert_eq!(c.runner_up.unwrap().backend, "slow");
        assert!(
            c.binding.is_empty(),
            "the limit does not exclude anything better"
        );
    }

    #[test]
    fn failed_configurations_are_never_chosen() {
        let mut r = rows();
        r[0].worst_error_ratio = Some(1.5);
        let c = choose(&r, &[], None).unwrap();
        assert_eq!(c.best.backend, "dense8");
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(128))]
        /// The recommendation meets every limit, nothing feasible beats it
        /// by more than the tie margin, and a binding limit really excludes
        /// a better configuration.
        #[test]
        fn recommendation_is_feasible_and_optimal(
            rows in proptest::collection::vec((1.0f64..5000.0, 1.0f64..300.0, 1.0f64..3.0), 1..12),
            limit in 1.0f64..5000.0,
            which in 0usize..3,
        ) {
            let rows: Vec<Measurement> = rows
                .iter()
                .enumerate()
                .map(|(i, &(b, n, f))| m(&format!("c{i}"), b, n, f))
                .collect();
            let q = [Quantity::Bytes, Quantity::Ns, Quantity::Inflation][which];
            let max = if q == Quantity::Inflation { 1.0 + limit / 2500.0 } else { limit };
            let limits = [Constraint { quantity: q, max }];
            match choose(&rows, &limits, None) {
                Ok(c) => {
                    proptest::prop_assert!(q.of(c.best) <= max);
                    let obj = c.objective;
                    for r in rows.iter().filter(|r| q.of(r) <= max) {
                        proptest::prop_assert!(
                            obj.of(r) + TIE_MARGIN * obj.of(c.best) >= obj.of(c.best),
                            "{} beats the choice {}", r.backend, c.best.backend
                        );
                    }
                    for (lim, free) in &c.binding {
                        proptest::prop_assert!(lim.quantity.of(free) > lim.max);
                        proptest::prop_assert!(obj.of(free) < obj.of(c.best));
                    }
                    if let Some(r) = c.runner_up {
                        proptest::prop_assert!(q.of(r) <= max && r.backend != c.best.backend);
                    }
                }
                Err(_) => proptest::prop_assert!(rows.iter().all(|r| q.of(r) > max)),
            }
        }
    }

    #[test]
    fn infeasible_and_bad_limits_are_errors() {
        let r = rows();
        let e = choose(
            &r,
            &[Constraint {
                quantity: Quantity::Bytes,
                max: 10.0,
            }],
            None,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("no configuration satisfies") && e.contains("closest is haar"),
            "{e}"
        );
        let e = choose(
            &r,
            &[Constraint {
                quantity: Quantity::Ns,
                max: -1.0,
            }],
            None,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("--max-ns"), "{e}");
    }
}
