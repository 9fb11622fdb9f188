//! Reports for people: SVG charts (plotters, SVG backend), aligned text
//! tables, CSV files, and the Pareto front used to mark the best trade-offs
//! between two costs (docs/design.md §1: "every comparison between backends or
//! bound forms is shown as a chart of one against the other").
//!
//! The charts (`BarChart`, `LineChart`, `ScatterChart`, their axes, and the
//! chart builders of [`sweep`] and [`comparison`]) need the `charts`
//! feature (on by default, through `cli`); tables, CSV, measurements,
//! checks and [`choose`] are always there.
//!
//! Every file is written atomically through
//! [`mrvis_storage::write_atomic`]: charts are rendered to a `String`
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
