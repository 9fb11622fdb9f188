//! Reports for people: SVG charts (plotters, SVG backend), aligned text
//! tables, CSV files, and the Pareto front used to mark the best trade-offs
//! between two costs (DESIGN.md §1: "every comparison between backends or
//! bound forms is shown as a chart of one against the other").
//!
//! The charts ([`BarChart`], [`LineChart`], [`ScatterChart`], their axes and
//! the chart builders of [`sweep`] and [`comparison`]) need the `charts`
//! feature (on by default, through `cli`); tables, CSV, measurements,
//! checks and [`choose`] are always there.
//!
//! Every file is written atomically through
//! [`mrvis_storage::atomic::write_atomic`]: charts are rendered to a `String`
//! first, then written, so a failed run never leaves a half-written file.
//!
//! # Example
//! ```
//! use mrvis::report::{pareto_front, Table};
//! // (ns per lookup, bytes): the second point is dominated by the first.
//! let pts = [(4.0, 200.0), (5.0, 300.0), (20.0, 80.0)];
//! assert_eq!(pareto_front(&pts), vec![0, 2]);
//! let mut t = Table::new(["backend", "bytes"]);
//! t.push_row(["dense", "200"]).unwrap();
//! assert!(t.render().contains("dense"));
//! ```

#[cfg(feature = "charts")]
mod axis;
#[cfg(feature = "charts")]
mod bars;
#[cfg(feature = "charts")]
mod chart;
pub mod check;
pub mod choose;
pub mod comparison;
#[cfg(feature = "charts")]
mod lines;
pub mod measure;
mod number;
mod pareto;
#[cfg(feature = "charts")]
mod scatter;
pub mod sweep;
mod table;
pub mod timing;
mod write;

#[cfg(feature = "charts")]
pub use axis::{Axis, Scale};
#[cfg(feature = "charts")]
pub use bars::{BarChart, BarSeries};
#[cfg(feature = "charts")]
pub use chart::CHART_SIZE;
#[cfg(feature = "charts")]
pub use lines::{LineChart, LineSeries, Panel};
pub use number::format_number;
pub use pareto::pareto_front;
#[cfg(feature = "charts")]
pub use scatter::{ScatterChart, ScatterPoint, ScatterSeries};
pub use table::Table;
pub use write::write_text;

#[cfg(test)]
mod golden_tmp {
    use super::comparison::*;
    use super::sweep::*;
    use super::*;

    #[test]
    fn golden_dump() {
        let Ok(dir) = std::env::var("GOLDEN_DIR") else {
            return;
        };
        std::fs::create_dir_all(&dir).unwrap();
        let w = |n: &str, s: String| std::fs::write(format!("{dir}/{n}.svg"), s).unwrap();
        let rows: Vec<SweepRow> = [1e-4, 1e-3, 1e-2, 1e-1]
            .iter()
            .flat_map(|&e| {
                ["tight", "paper"].map(|f| SweepRow {
                    bound_form: f.into(),
                    eps: e,
                    form_factor: 0.5 + e * 0.01,
                    bound: e * 0.5,
                    exact: 0.5,
                    unoccluded: 0.8,
                    elapsed_us: 10.0 / e.sqrt(),
                    clusters: (1.0 / e).log2() as u64,
                    certified: true,
                })
            })
            .collect();
        w("sweep", sweep_chart(&rows, "sweep").render_svg().unwrap());
        let b = [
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
        ];
        w("bounds", bounds_chart(&b, "bounds").render_svg().unwrap());
        let mut lin = bounds_chart(&b, "bounds lin");
        lin.y_scale = Scale::Linear;
        w("bounds_lin", lin.render_svg().unwrap());
        let m = |backend: &str, params: &str, bytes: f64, ns: f64, infl: f64| Measurement {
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
        };
        let ms = [
            m("dense", "bits=8", 300.0, 4.0, 1.01),
            m("dense", "bits=4", 150.0, 4.5, 1.1),
            m("haar", "s=0.01", 100.0, 20.0, 1.3),
            m("exact", "", 5000.0, 2.0, 1.0),
        ];
        w("access", access_chart(&ms, "canopy").render_svg().unwrap());
        w(
            "inflation",
            inflation_chart(&ms, "canopy").render_svg().unwrap(),
        );
        let mut nf = access_chart(&ms, "no front");
        nf.mark_pareto = false;
        w("access_nofront", nf.render_svg().unwrap());
    }
}
