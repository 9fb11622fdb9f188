//! The ε sweep (the paper's §8.2 experiment, docs/design.md §2.9) and the
//! bound-form comparison: their rows, tables (and CSV) and charts (c), (d).

#[cfg(feature = "charts")]
use super::axis::Scale;
#[cfg(feature = "charts")]
use super::bars::{BarChart, BarSeries};
#[cfg(feature = "charts")]
use super::lines::{LineChart, LineSeries, Panel};
use super::number::format_number;
use super::table::Table;
use serde::Serialize;

/// One evaluation of the sweep at one ε.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepRow {
    /// The bound form of the refinement test (`tight` or `paper`).
    pub bound_form: String,
    /// The error budget asked for.
    pub eps: f64,
    /// The evaluator's estimate F̃.
    pub form_factor: f64,
    /// The bound it reported (proved when `certified`).
    pub bound: f64,
    /// The exact form factor F (the reference).
    pub exact: f64,
    /// The unoccluded form factor F0.
    pub unoccluded: f64,
    /// Evaluator wall time, microseconds (median of repeats).
    pub elapsed_us: f64,
    /// Clusters the evaluator visited.
    pub clusters: u64,
    /// Whether the bound is a proof.
    pub certified: bool,
}

impl SweepRow {
    /// |F̃ − F|.
    #[must_use]
    pub fn error(&self) -> f64 {
        (self.form_factor - self.exact).abs()
    }

    /// Whether the contract holds: |F̃ − F| ≤ bound ≤ ε (the bound may exceed
    /// ε by rounding of 1e-15 relative, never more).
    #[must_use]
    pub fn holds(&self) -> bool {
        self.error() <= self.bound && self.bound <= self.eps * (1.0 + 1e-12) + 1e-15
    }
}

/// The sweep as a table (and CSV): one row per ε.
#[must_use]
pub fn sweep_table(rows: &[SweepRow]) -> Table {
    let mut t = Table::new([
        "bound_form",
        "eps",
        "form_factor",
        "exact",
        "abs_error",
        "bound",
        "unoccluded",
        "elapsed_us",
        "clusters",
        "certified",
        "holds",
    ]);
    for r in rows {
        t.push_row([
            r.bound_form.clone(),
            format!("{:.6e}", r.eps),
            format!("{:.12}", r.form_factor),
            format!("{:.12}", r.exact),
            format!("{:.6e}", r.error()),
            format!("{:.6e}", r.bound),
            format!("{:.12}", r.unoccluded),
            format!("{:.1}", r.elapsed_us),
            r.clusters.to_string(),
            r.certified.to_string(),
            r.holds().to_string(),
        ])
        .expect("a row has one cell per header");
    }
    t
}

/// Chart (c): |error|, bound and the line y = ε against ε (top); evaluator
/// time (middle) and clusters used (bottom) against ε; one set of lines per
/// bound form present in `rows`. Zero errors are drawn at the floor of the
/// log axis.
#[cfg(feature = "charts")]
#[must_use]
pub fn sweep_chart(rows: &[SweepRow], title: &str) -> LineChart {
    let mut forms: Vec<&str> = Vec::new();
    for r in rows {
        if !forms.contains(&r.bound_form.as_str()) {
            forms.push(&r.bound_form);
        }
    }
    let pts = |form: &str, f: &dyn Fn(&SweepRow) -> f64| -> Vec<(f64, f64)> {
        rows.iter()
            .filter(|r| r.bound_form == form)
            .map(|r| (r.eps, f(r)))
            .collect()
    };
    let line = |name: String, points: Vec<(f64, f64)>, dashed: bool| LineSeries {
        name,
        points,
        dashed,
    };
    let mut errors = Vec::new();
    let mut times = Vec::new();
    let mut clusters = Vec::new();
    for form in &forms {
        errors.push(line(
            format!("|F̃ − F|, {form} bound"),
            pts(form, &|r| r.error()),
            false,
        ));
        errors.push(line(
            format!("reported bound, {form}"),
            pts(form, &|r| r.bound),
            false,
        ));
        times.push(line(
            format!("time, {form}"),
            pts(form, &|r| r.elapsed_us),
            false,
        ));
        clusters.push(line(
            format!("clusters, {form}"),
            pts(form, &|r| r.clusters as f64),
            false,
        ));
    }
    if let Some(form) = forms.first() {
        errors.push(line("ε".into(), pts(form, &|r| r.eps), true));
    }
    LineChart {
        title: title.into(),
        x_label: "ε (error budget)".into(),
        x_scale: Scale::Auto,
        panels: vec![
            Panel {
                y_label: "error (log scale; 0 drawn below the axis)".into(),
                y_scale: Scale::Log,
                series: errors,
            },
            Panel {
                y_label: "evaluator time (µs)".into(),
                y_scale: Scale::Auto,
                series: times,
            },
            Panel {
                y_label: "clusters visited".into(),
                y_scale: Scale::Auto,
                series: clusters,
            },
        ],
    }
}

/// The bound forms side by side on one configuration.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BoundRow {
    /// Short name of the configuration (shown under its bars).
    pub name: String,
    /// What the configuration is, for the table.
    pub description: String,
    /// The paper's bound (§2.5) at the evaluated cluster, when it applies.
    pub paper_bound: Option<f64>,
    /// Our tight bound (§2.6).
    pub tight_bound: f64,
    /// The true error |F̃ − F| against the exact reference.
    pub true_error: f64,
}

/// The bound comparison as a table, with the ratios bound ÷ true error.
#[must_use]
pub fn bounds_table(rows: &[BoundRow]) -> Table {
    let mut t = Table::new([
        "config",
        "description",
        "paper_bound",
        "tight_bound",
        "true_error",
        "paper/true",
        "tight/true",
    ]);
    let ratio = |b: f64, e: f64| {
        if e > 0.0 {
            format_number(b / e)
        } else {
            "inf".into()
        }
    };
    for r in rows {
        t.push_row([
            r.name.clone(),
            r.description.clone(),
            r.paper_bound
                .map_or_else(|| "n/a".into(), |b| format!("{b:.3e}")),
            format!("{:.3e}", r.tight_bound),
            format!("{:.3e}", r.true_error),
            r.paper_bound
                .map_or_else(|| "n/a".into(), |b| ratio(b, r.true_error)),
            ratio(r.tight_bound, r.true_error),
        ])
        .expect("a row has one cell per header");
    }
    t
}

/// Chart (d): paper bound, tight bound and true error side by side per
/// configuration (log scale; a missing paper bound is an empty slot).
#[cfg(feature = "charts")]
#[must_use]
pub fn bounds_chart(rows: &[BoundRow], title: &str) -> BarChart {
    BarChart {
        title: title.into(),
        x_label: "configuration".into(),
        y_label: "error (log scale)".into(),
        y_scale: Scale::Log,
        categories: rows.iter().map(|r| r.name.clone()).collect(),
        series: vec![
            BarSeries {
                name: "paper bound (§2.5)".into(),
                values: rows
                    .iter()
                    .map(|r| r.paper_bound.unwrap_or(f64::NAN))
                    .collect(),
            },
            BarSeries {
                name: "tight bound (§2.6)".into(),
                values: rows.iter().map(|r| r.tight_bound).collect(),
            },
            BarSeries {
                name: "true error".into(),
                values: rows.iter().map(|r| r.true_error).collect(),
            },
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(eps: f64, err: f64, bound: f64) -> SweepRow {
        SweepRow {
            bound_form: "tight".into(),
            eps,
            form_factor: 0.5 + err,
            bound,
            exact: 0.5,
            unoccluded: 0.8,
            elapsed_us: 10.0 / eps.sqrt(),
            clusters: (1.0 / eps).log2() as u64,
            certified: true,
        }
    }

    #[test]
    fn contract_and_table() {
        assert!(row(0.01, 0.001, 0.005).holds());
        assert!(!row(0.01, 0.006, 0.005).holds(), "error above bound");
        assert!(!row(0.01, 0.001, 0.02).holds(), "bound above eps");
        let csv = sweep_table(&[row(0.01, 0.001, 0.005)]).to_csv();
        assert!(csv.starts_with("bound_form,eps,form_factor,exact,abs_error,bound"));
        assert!(csv.lines().nth(1).unwrap().ends_with(",true,true"));
    }

    fn bound_rows() -> [BoundRow; 2] {
        [
            BoundRow {
                name: "c1".into(),
                description: "canopy".into(),
                paper_bound: Some(0.3),
                tight_bound: 0.02,
                true_error: 0.001,
            },
            BoundRow {
                name: "c2".into(),
                description: "partial".into(),
                paper_bound: None,
                tight_bound: 0.01,
                true_error: 0.0,
            },
        ]
    }

    #[cfg(feature = "charts")]
    #[test]
    fn charts_render() {
        let rows: Vec<SweepRow> = [1e-4, 1e-3, 1e-2, 1e-1]
            .iter()
            .map(|&e| row(e, e * 0.01, e * 0.5))
            .collect();
        let svg = sweep_chart(&rows, "sweep").render_svg().unwrap();
        assert!(svg.contains("reported bound, tight") && svg.contains("clusters visited"));
        let svg = bounds_chart(&bound_rows(), "bounds").render_svg().unwrap();
        assert!(svg.contains("paper bound") && svg.contains("c2"));
    }

    #[test]
    fn bounds_table_shows_ratios_missing_paper_bounds_and_zero_errors() {
        let t = bounds_table(&bound_rows()).render();
        assert!(
            t.contains("300") && t.contains("n/a") && t.contains("inf"),
            "{t}"
        );
    }
}
