//! Multi-series line charts in stacked panels sharing one horizontal axis
//! (the paper's §8.2 chart: |error| and bound against ε above, time and
//! clusters used against ε below).

use super::axis::{Axis, Scale};
use super::chart::{
    CHART_SIZE, Frame, TITLE_FONT, color, draw_error, legend, line_swatch, mesh, plot, render,
    require,
};
use super::write::write_text;
use crate::MrvisError;
use plotters::prelude::*;
use std::path::Path;

/// A named polyline.
#[derive(Clone, Debug, PartialEq)]
pub struct LineSeries {
    /// Legend name.
    pub name: String,
    /// The vertices, drawn in the given order, each with a marker.
    pub points: Vec<(f64, f64)>,
    /// Dashed instead of solid (e.g. for reference lines such as y = ε).
    pub dashed: bool,
}

/// One panel: its own vertical axis and series.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    /// Vertical axis description.
    pub y_label: String,
    /// Vertical scale.
    pub y_scale: Scale,
    /// The series.
    pub series: Vec<LineSeries>,
}

/// Panels stacked top to bottom over one horizontal axis.
#[derive(Clone, Debug, PartialEq)]
pub struct LineChart {
    /// Caption over the whole chart.
    pub title: String,
    /// Horizontal axis description (shown on every panel).
    pub x_label: String,
    /// Horizontal scale, shared by all panels.
    pub x_scale: Scale,
    /// The panels.
    pub panels: Vec<Panel>,
}

impl LineChart {
    /// Renders the chart as an SVG document.
    ///
    /// # Errors
    /// [`MrvisError::BadParameter`] when there is no panel, a panel has no
    /// finite point, or a log axis has no positive value.
    pub fn render_svg(&self) -> Result<String, MrvisError> {
        require(
            !self.panels.is_empty(),
            "a line chart needs at least one panel",
        )?;
        for p in &self.panels {
            require(
                p.series.iter().any(|s| !s.points.is_empty()),
                "every panel of a line chart needs at least one point",
            )?;
        }
        let xa = Axis::fit(
            self.panels
                .iter()
                .flat_map(|p| &p.series)
                .flat_map(|s| s.points.iter().map(|q| q.0)),
            self.x_scale,
        )?;
        let height = CHART_SIZE.1.max(300 * self.panels.len() as u32);
        render((CHART_SIZE.0, height), |root| {
            let root = root.titled(&self.title, TITLE_FONT).map_err(draw_error)?;
            let areas = root.split_evenly((self.panels.len(), 1));
            let mut colour_index = 0;
            for (panel, area) in self.panels.iter().zip(&areas) {
                let ya = Axis::fit(
                    panel
                        .series
                        .iter()
                        .flat_map(|s| s.points.iter().map(|q| q.1)),
                    panel.y_scale,
                )?;
                let mut chart = plot(area, Frame::Panel, xa.clone(), ya)?;
                mesh(&mut chart, &self.x_label, &panel.y_label, None)?;
                for s in &panel.series {
                    let c = color(colour_index);
                    colour_index += 1;
                    let style = c.stroke_width(2);
                    let drawn = if s.dashed {
                        chart.draw_series(DashedLineSeries::new(s.points.clone(), 8, 5, style))
                    } else {
                        chart
                            .draw_series(plotters::series::LineSeries::new(s.points.clone(), style))
                    };
                    drawn
                        .map_err(draw_error)?
                        .label(s.name.as_str())
                        .legend(line_swatch(style));
                    chart
                        .draw_series(s.points.iter().map(|&p| Circle::new(p, 3, c.filled())))
                        .map_err(draw_error)?;
                }
                legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
            }
            Ok(())
        })
    }

    /// Renders and writes the chart to `path` atomically.
    ///
    /// # Errors
    /// As [`LineChart::render_svg`], or [`MrvisError::Storage`] naming the
    /// path if writing fails.
    pub fn write_svg(&self, path: &Path) -> Result<(), MrvisError> {
        write_text(path, &self.render_svg()?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(name: &str, pts: &[(f64, f64)], dashed: bool) -> LineSeries {
        LineSeries {
            name: name.into(),
            points: pts.to_vec(),
            dashed,
        }
    }

    #[test]
    fn renders_every_panel_and_series() {
        let eps = [1e-4, 1e-3, 1e-2, 1e-1];
        let c = LineChart {
            title: "epsilon sweep".into(),
            x_label: "epsilon".into(),
            x_scale: Scale::Log,
            panels: vec![
                Panel {
                    y_label: "error".into(),
                    y_scale: Scale::Log,
                    series: vec![
                        series(
                            "|error|",
                            &[(1e-4, 1e-6), (1e-3, 1e-5), (1e-2, 1e-4), (1e-1, 2e-3)],
                            false,
                        ),
                        series(
                            "bound",
                            &[(1e-4, 5e-5), (1e-3, 4e-4), (1e-2, 6e-3), (1e-1, 0.05)],
                            false,
                        ),
                        series("epsilon", &eps.map(|e| (e, e)), true),
                    ],
                },
                Panel {
                    y_label: "time (us)".into(),
                    y_scale: Scale::Auto,
                    series: vec![series(
                        "time",
                        &[(1e-4, 900.0), (1e-3, 300.0), (1e-2, 80.0), (1e-1, 10.0)],
                        false,
                    )],
                },
                Panel {
                    y_label: "clusters".into(),
                    y_scale: Scale::Linear,
                    series: vec![series(
                        "clusters",
                        &[(1e-4, 40.0), (1e-3, 21.0), (1e-2, 7.0), (1e-1, 1.0)],
                        false,
                    )],
                },
            ],
        };
        let svg = c.render_svg().unwrap();
        for needle in [
            "|error|",
            "bound",
            "epsilon",
            "time (us)",
            "clusters",
            "epsilon sweep",
        ] {
            assert!(svg.contains(needle), "missing {needle}");
        }
        // One marker per vertex: 5 series × 4 points.
        assert_eq!(svg.matches("<circle").count(), 20);
        assert!(svg.matches("<polyline").count() >= 4, "solid lines drawn");
    }

    #[test]
    fn empty_panel_is_an_error() {
        let c = LineChart {
            title: "t".into(),
            x_label: "x".into(),
            x_scale: Scale::Auto,
            panels: vec![Panel {
                y_label: "y".into(),
                y_scale: Scale::Auto,
                series: vec![series("a", &[], false)],
            }],
        };
        assert!(c.render_svg().is_err());
    }
}
