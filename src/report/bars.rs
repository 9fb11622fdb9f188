//! Grouped bar charts: several quantities side by side per category (e.g.
//! the paper's bound, the tight bound and the true error per configuration).

use super::axis::{Axis, Scale};
use super::chart::{CHART_SIZE, Frame, color, draw_error, legend, mesh, plot, render, require};
use super::write::write_text;
use crate::MrvisError;
use plotters::prelude::*;
use std::path::Path;

/// One quantity, one value per category.
#[derive(Clone, Debug, PartialEq)]
pub struct BarSeries {
    /// Legend name.
    pub name: String,
    /// One value per category (same order as [`BarChart::categories`]).
    pub values: Vec<f64>,
}

/// Grouped bars: for each category, one bar per series.
#[derive(Clone, Debug, PartialEq)]
pub struct BarChart {
    /// Caption.
    pub title: String,
    /// Horizontal axis description.
    pub x_label: String,
    /// Vertical axis description.
    pub y_label: String,
    /// Vertical scale; on a log scale bars start at the axis floor and a zero
    /// value is drawn as an empty bar.
    pub y_scale: Scale,
    /// Category names, shown under each group.
    pub categories: Vec<String>,
    /// The series.
    pub series: Vec<BarSeries>,
}

impl BarChart {
    /// Renders the chart as an SVG document.
    ///
    /// # Errors
    /// [`MrvisError::BadParameter`] when there is no category or series, a
    /// series does not have one value per category, or no value can be shown.
    pub fn render_svg(&self) -> Result<String, MrvisError> {
        require(
            !self.categories.is_empty() && !self.series.is_empty(),
            "a bar chart needs at least one category and one series",
        )?;
        for s in &self.series {
            require(
                s.values.len() == self.categories.len(),
                "every bar series needs one value per category",
            )?;
        }
        let values: Vec<f64> = self
            .series
            .iter()
            .flat_map(|s| s.values.iter().copied())
            .collect();
        let top = values
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(f64::NEG_INFINITY, f64::max);
        let probe = Axis::fit(values.iter().copied(), self.y_scale)?;
        // Headroom above the tallest bar for the legend.
        let headroom = if probe.is_log() { top * 8.0 } else { top * 1.3 };
        let ya = match self.y_scale {
            // Bars on a linear axis start at zero.
            Scale::Linear => {
                Axis::fit(values.iter().copied().chain([0.0, headroom]), Scale::Linear)?
            }
            s => Axis::fit(values.iter().copied().chain([headroom]), s)?,
        };
        let base = if ya.is_log() { ya.floor() } else { 0.0 };
        let n = self.categories.len();
        let names = self.categories.clone();
        let name_of = move |v: &f64| {
            let i = v.floor();
            if i >= 0.0 && (i as usize) < names.len() {
                names[i as usize].clone()
            } else {
                String::new()
            }
        };
        render(CHART_SIZE, |root| {
            let mut chart = plot(
                root,
                Frame::Captioned(&self.title),
                Axis::categorical(n),
                ya,
            )?;
            mesh(&mut chart, &self.x_label, &self.y_label, Some(&name_of))?;
            let k = self.series.len() as f64;
            let width = 0.8 / k;
            for (si, s) in self.series.iter().enumerate() {
                let c = color(si);
                chart
                    .draw_series(
                        s.values
                            .iter()
                            .enumerate()
                            .filter(|(_, v)| v.is_finite())
                            .map(|(ci, &v)| {
                                let x0 = ci as f64 + 0.1 + si as f64 * width;
                                let top = if v > base { v } else { base };
                                Rectangle::new([(x0, base), (x0 + width * 0.92, top)], c.filled())
                            }),
                    )
                    .map_err(draw_error)?
                    .label(s.name.as_str())
                    .legend(move |(x, y)| {
                        Rectangle::new([(x - 6, y - 6), (x + 6, y + 6)], c.filled())
                    });
            }
            legend(&mut chart, SeriesLabelPosition::UpperRight)
        })
    }

    /// Renders and writes the chart to `path` atomically.
    ///
    /// # Errors
    /// As [`BarChart::render_svg`], or [`MrvisError::Storage`] naming the
    /// path if writing fails.
    pub fn write_svg(&self, path: &Path) -> Result<(), MrvisError> {
        write_text(path, &self.render_svg()?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chart(scale: Scale) -> BarChart {
        BarChart {
            title: "bounds per configuration".into(),
            x_label: "configuration".into(),
            y_label: "error".into(),
            y_scale: scale,
            categories: vec!["c1".into(), "c2".into(), "c3".into()],
            series: vec![
                BarSeries {
                    name: "paper bound".into(),
                    values: vec![0.5, 0.2, 0.9],
                },
                BarSeries {
                    name: "tight bound".into(),
                    values: vec![0.05, 0.02, 0.1],
                },
                BarSeries {
                    name: "true error".into(),
                    values: vec![0.001, 0.0, 0.004],
                },
            ],
        }
    }

    #[test]
    fn renders_one_bar_per_value_and_the_names() {
        for scale in [Scale::Linear, Scale::Log, Scale::Auto] {
            let svg = chart(scale).render_svg().unwrap();
            for needle in ["paper bound", "tight bound", "true error", "c1", "c3"] {
                assert!(svg.contains(needle), "missing {needle}");
            }
            // 9 bars + 3 legend swatches + background + legend box.
            assert!(svg.matches("<rect").count() >= 12, "{scale:?}");
        }
    }

    #[test]
    fn mismatched_series_is_an_error() {
        let mut c = chart(Scale::Linear);
        c.series[0].values.pop();
        assert!(
            c.render_svg()
                .unwrap_err()
                .to_string()
                .contains("one value per category")
        );
    }
}
