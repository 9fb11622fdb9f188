//! Reports for people: SVG charts (plotters, SVG backend), aligned text
//! tables, CSV files, and the Pareto front used to mark the best trade-offs
//! between two costs (DESIGN.md §1: "every comparison between backends or
//! bound forms is shown as a chart of one against the other").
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

mod axis;
mod bars;
pub mod check;
pub mod choose;
pub mod comparison;
mod lines;
pub mod measure;
mod pareto;
mod scatter;
pub mod sweep;
mod table;
pub mod timing;

pub use axis::{Axis, Scale, format_number};
pub use bars::{BarChart, BarSeries};
pub use lines::{LineChart, LineSeries, Panel};
pub use pareto::pareto_front;
pub use scatter::{ScatterChart, ScatterPoint, ScatterSeries};
pub use table::Table;

use crate::MrvisError;
use plotters::style::RGBColor;
use std::path::Path;

/// Writes a text file atomically (temporary file, then rename).
///
/// # Errors
/// [`MrvisError::Storage`] wrapping the I/O error, which names the path.
pub fn write_text(path: &Path, text: &str) -> Result<(), MrvisError> {
    mrvis_storage::write_atomic(path, text.as_bytes())?;
    Ok(())
}

/// Chart width and height in pixels used by every chart of this module.
pub const CHART_SIZE: (u32, u32) = (960, 640);

/// The series colours (Tableau 10), cycled.
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// The colour of series number `i`.
fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Maps a plotters drawing error (which can only come from bad data, since
/// the backend writes to a `String`) to a bad-parameter error.
fn draw_error<E: std::fmt::Display>(e: E) -> MrvisError {
    MrvisError::BadParameter {
        name: "chart",
        reason: format!("could not draw the chart: {e}"),
    }
}

/// Rejects an empty title-less or data-less chart early with a clear message.
fn require(cond: bool, reason: &str) -> Result<(), MrvisError> {
    if cond {
        Ok(())
    } else {
        Err(MrvisError::BadParameter {
            name: "chart",
            reason: reason.to_string(),
        })
    }
}
