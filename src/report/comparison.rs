//! Backend comparison: one measured row per (backend, parameters), the
//! table users read, and charts (a) access time against memory and (b) bound
//! inflation against bytes (docs/design.md §5 "what matters is inflation").

#[cfg(feature = "charts")]
use super::axis::Scale;
use super::number::format_number;
#[cfg(feature = "charts")]
use super::scatter::{ScatterChart, ScatterPoint, ScatterSeries};
use super::table::Table;
use serde::Serialize;

/// What was measured for one backend and parameter set on one scene.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Measurement {
    /// Backend name (`exact`, `dense`, `haar`, `daubechies`, `harmonic`).
    pub backend: String,
    /// The parameters in words (e.g. `8 bits`, `slack 0.004`); may be empty.
    pub params: String,
    /// The `--codec` argument that reproduces this configuration.
    pub codec: String,
    /// Serialised bytes of all directional functions, per cluster (what a
    /// file or a transfer costs).
    pub bytes_per_cluster: f64,
    /// Resident bytes in memory of all directional functions, per cluster
    /// (some backends decode to tables at load time: RAM can exceed the
    /// serialised size).
    pub resident_per_cluster: f64,
    /// Median nanoseconds per `upper(θ)` lookup.
    pub ns_per_lookup: f64,
    /// Median bound inflation over the queries: bound from stored values ÷
    /// bound from exact values (≥ 1 when the backend is conservative).
    pub inflation: f64,
    /// Worst bound inflation over the queries.
    pub worst_inflation: f64,
    /// Median evaluator time per query, microseconds, when measured.
    pub eval_us: Option<f64>,
    /// Worst |F̃ − F| / bound over the queries (≤ 1 when every bound holds),
    /// when measured against the exact reference.
    pub worst_error_ratio: Option<f64>,
}

impl Measurement {
    /// The label of the configuration, `backend params`.
    #[must_use]
    pub fn name(&self) -> String {
        if self.params.is_empty() {
            self.backend.clone()
        } else {
            format!("{} {}", self.backend, self.params)
        }
    }
}

/// The comparison table, one row per measurement, in the given order.
#[must_use]
pub fn comparison_table(rows: &[Measurement]) -> Table {
    let mut t = Table::new([
        "backend",
        "params",
        "bytes/cluster",
        "resident/cluster",
        "ns/lookup",
        "inflation (median)",
        "inflation (worst)",
        "eval us",
        "worst |err|/bound",
    ]);
    let opt = |v: Option<f64>| v.map_or_else(|| "-".to_string(), format_number);
    for m in rows {
        t.push_row([
            m.backend.clone(),
            if m.params.is_empty() {
                "-".into()
            } else {
                m.params.clone()
            },
            format!("{:.1}", m.bytes_per_cluster),
            format!("{:.1}", m.resident_per_cluster),
            format!("{:.2}", m.ns_per_lookup),
            format!("{:.4}", m.inflation),
            format!("{:.4}", m.worst_inflation),
            opt(m.eval_us),
            opt(m.worst_error_ratio),
        ])
        .expect("a row has one cell per header");
    }
    t
}

#[cfg(feature = "charts")]
fn by_backend(
    rows: &[Measurement],
    x: impl Fn(&Measurement) -> f64,
    y: impl Fn(&Measurement) -> f64,
) -> Vec<ScatterSeries> {
    let mut series: Vec<ScatterSeries> = Vec::new();
    for m in rows {
        let point = ScatterPoint {
            x: x(m),
            y: y(m),
            label: (!m.params.is_empty()).then(|| m.params.clone()),
        };
        match series.iter_mut().find(|s| s.name == m.backend) {
            Some(s) => s.points.push(point),
            None => series.push(ScatterSeries {
                name: m.backend.clone(),
                points: vec![point],
            }),
        }
    }
    series
}

/// Chart (a): ns per lookup against *resident* bytes per cluster (the memory
/// a lookup runs in; some backends decode to tables at load time), one
/// series per backend, Pareto front marked.
#[cfg(feature = "charts")]
#[must_use]
pub fn access_chart(rows: &[Measurement], scene: &str) -> ScatterChart {
    ScatterChart {
        title: format!("Access time against memory ({scene})"),
        x_label: "resident bytes per cluster in memory (log scale)".into(),
        y_label: "ns per upper(θ) lookup (median, log scale)".into(),
        x_scale: Scale::Log,
        y_scale: Scale::Log,
        series: by_backend(rows, |m| m.resident_per_cluster, |m| m.ns_per_lookup),
        mark_pareto: true,
    }
}

/// Chart (b): median bound inflation against serialised bytes per cluster
/// (what storage and transfer cost), Pareto front marked (both are costs).
#[cfg(feature = "charts")]
#[must_use]
pub fn inflation_chart(rows: &[Measurement], scene: &str) -> ScatterChart {
    ScatterChart {
        title: format!("Bound inflation against memory ({scene})"),
        x_label: "bytes per cluster (serialised, log scale)".into(),
        y_label: "bound from stored ÷ bound from exact values (median)".into(),
        x_scale: Scale::Log,
        y_scale: Scale::Auto,
        series: by_backend(rows, |m| m.bytes_per_cluster, |m| m.inflation),
        mark_pareto: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(backend: &str, params: &str, bytes: f64, ns: f64, infl: f64) -> Measurement {
        Measurement {
            backend: backend.into(),
            params: params.into(),
            codec: backend.into(),
            bytes_per_cluster: bytes,
            resident_per_cluster: bytes * 2.0,
            ns_per_lookup: ns,
            inflation: infl,
            worst_inflation: infl * 1.5,
            eval_us: Some(12.0),
            worst_error_ratio: None,
        }
    }

    #[test]
    fn table_has_one_row_per_measurement() {
        let rows = [
            m("dense", "bits=8", 300.0, 4.0, 1.01),
            m("haar", "", 100.0, 20.0, 1.2),
        ];
        let s = comparison_table(&rows).render();
        assert_eq!(s.lines().count(), 4);
        assert!(s.contains("bits=8") && s.contains("1.2000") && s.contains("12"));
    }

    #[cfg(feature = "charts")]
    #[test]
    fn charts_group_by_backend_and_render() {
        let rows = [
            m("dense", "bits=8", 300.0, 4.0, 1.01),
            m("dense", "bits=4", 150.0, 4.5, 1.1),
            m("haar", "s=0.01", 100.0, 20.0, 1.3),
        ];
        let a = access_chart(&rows, "canopy");
        assert_eq!(a.series.len(), 2);
        assert_eq!(a.series[0].points.len(), 2);
        let svg = a.render_svg().unwrap();
        assert!(svg.contains("bits=4") && svg.contains("haar"));
        let b = inflation_chart(&rows, "canopy");
        assert_eq!(b.front().len(), 3, "all three trade memory for inflation");
        b.render_svg().unwrap();
    }
}
