//! Scatter charts of one cost against another, with labelled points per
//! series and the Pareto front marked (e.g. ns per lookup against bytes).

use super::axis::{Axis, Scale};
use super::chart::{
    CHART_SIZE, Frame, color, draw_error, legend, line_swatch, mesh, plot, render, require,
};
use super::pareto::pareto_front;
use super::write::write_text;
use crate::MrvisError;
use plotters::prelude::*;
use std::path::Path;

/// One point of a scatter series, with an optional short label drawn next to
/// it (e.g. the codec parameters).
#[derive(Clone, Debug, PartialEq)]
pub struct ScatterPoint {
    /// Horizontal value.
    pub x: f64,
    /// Vertical value.
    pub y: f64,
    /// Text drawn beside the point.
    pub label: Option<String>,
}

/// A named set of points drawn in one colour (e.g. one backend).
#[derive(Clone, Debug, PartialEq)]
pub struct ScatterSeries {
    /// Legend name.
    pub name: String,
    /// The points.
    pub points: Vec<ScatterPoint>,
}

/// A scatter chart; both axes are costs when `mark_pareto` is set (the front
/// minimises both, see [`pareto_front`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ScatterChart {
    /// Caption.
    pub title: String,
    /// Horizontal axis description.
    pub x_label: String,
    /// Vertical axis description.
    pub y_label: String,
    /// Horizontal scale.
    pub x_scale: Scale,
    /// Vertical scale.
    pub y_scale: Scale,
    /// The series.
    pub series: Vec<ScatterSeries>,
    /// Whether to draw the Pareto front over all series' points.
    pub mark_pareto: bool,
}

impl ScatterChart {
    /// Indices `(series, point)` of the points on the Pareto front over all
    /// series, sorted by increasing x.
    #[must_use]
    pub fn front(&self) -> Vec<(usize, usize)> {
        let ids: Vec<(usize, usize)> = self
            .series
            .iter()
            .enumerate()
            .flat_map(|(s, ser)| (0..ser.points.len()).map(move |p| (s, p)))
            .collect();
        let pts: Vec<(f64, f64)> = ids
            .iter()
            .map(|&(s, p)| {
                let q = &self.series[s].points[p];
                (q.x, q.y)
            })
            .collect();
        pareto_front(&pts).into_iter().map(|i| ids[i]).collect()
    }

    /// Renders the chart as an SVG document.
    ///
    /// # Errors
    /// [`MrvisError::BadParameter`] when there is no finite point, or a log
    /// axis has no positive value.
    pub fn render_svg(&self) -> Result<String, MrvisError> {
        let all: Vec<&ScatterPoint> = self.series.iter().flat_map(|s| &s.points).collect();
        require(!all.is_empty(), "a scatter chart needs at least one point")?;
        let xa = Axis::fit(all.iter().map(|p| p.x), self.x_scale)?;
        let ya = Axis::fit(all.iter().map(|p| p.y), self.y_scale)?;
        render(CHART_SIZE, |root| {
            let mut chart = plot(root, Frame::Captioned(&self.title), xa, ya)?;
            mesh(&mut chart, &self.x_label, &self.y_label, None)?;
            for (i, s) in self.series.iter().enumerate() {
                let c = color(i);
                chart
                    .draw_series(
                        s.points
                            .iter()
                            .map(|p| Circle::new((p.x, p.y), 5, c.filled())),
                    )
                    .map_err(draw_error)?
                    .label(s.name.as_str())
                    .legend(move |(x, y)| Circle::new((x, y), 5, c.filled()));
                let font = ("sans-serif", 12).into_font().color(&c);
                chart
                    .draw_series(s.points.iter().filter_map(|p| {
                        p.label.as_ref().map(|l| {
                            EmptyElement::at((p.x, p.y))
                                + Text::new(l.clone(), (7, -14), font.clone())
                        })
                    }))
                    .map_err(draw_error)?;
            }
            if self.mark_pareto {
                let front: Vec<(f64, f64)> = self
                    .front()
                    .iter()
                    .map(|&(s, p)| {
                        let q = &self.series[s].points[p];
                        (q.x, q.y)
                    })
                    .collect();
                // The staircase of points that no other configuration beats
                // on both costs.
                let mut stairs = Vec::with_capacity(2 * front.len());
                for (k, &p) in front.iter().enumerate() {
                    if k > 0 {
                        stairs.push((p.0, front[k - 1].1));
                    }
                    stairs.push(p);
                }
                chart
                    .draw_series(DashedLineSeries::new(stairs, 8, 5, BLACK.stroke_width(2)))
                    .map_err(draw_error)?
                    .label("Pareto front")
                    .legend(line_swatch(BLACK.stroke_width(2)));
                chart
                    .draw_series(
                        front
                            .iter()
                            .map(|&p| Circle::new(p, 9, BLACK.stroke_width(2))),
                    )
                    .map_err(draw_error)?;
            }
            legend(&mut chart, SeriesLabelPosition::UpperRight)
        })
    }

    /// Renders and writes the chart to `path` atomically.
    ///
    /// # Errors
    /// As [`ScatterChart::render_svg`], or [`MrvisError::Storage`] naming
    /// the path if writing fails.
    pub fn write_svg(&self, path: &Path) -> Result<(), MrvisError> {
        write_text(path, &self.render_svg()?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(x: f64, y: f64, l: &str) -> ScatterPoint {
        ScatterPoint {
            x,
            y,
            label: Some(l.into()),
        }
    }

    fn chart() -> ScatterChart {
        ScatterChart {
            title: "access time against memory".into(),
            x_label: "bytes per cluster".into(),
            y_label: "ns per lookup".into(),
            x_scale: Scale::Auto,
            y_scale: Scale::Auto,
            series: vec![
                ScatterSeries {
                    name: "dense".into(),
                    points: vec![pt(1000.0, 4.0, "f32"), pt(300.0, 5.0, "b8")],
                },
                ScatterSeries {
                    name: "haar".into(),
                    points: vec![pt(120.0, 25.0, "s=0.01"), pt(400.0, 30.0, "s=0.001")],
                },
            ],
            mark_pareto: true,
        }
    }

    #[test]
    fn renders_names_labels_points_and_front() {
        let c = chart();
        assert_eq!(c.front(), vec![(1, 0), (0, 1), (0, 0)]);
        let svg = c.render_svg().unwrap();
        assert!(svg.starts_with("<svg"), "{}", &svg[..80]);
        for needle in [
            "dense",
            "haar",
            "f32",
            "s=0.001",
            "Pareto front",
            "bytes per cluster",
        ] {
            assert!(svg.contains(needle), "missing {needle}");
        }
        // 4 points + 2 legend markers + 3 rings around the front points.
        assert_eq!(svg.matches("<circle").count(), 4 + 2 + 3);
    }

    #[test]
    fn without_front_there_are_no_rings() {
        let mut c = chart();
        c.mark_pareto = false;
        let svg = c.render_svg().unwrap();
        assert!(!svg.contains("Pareto front"));
        assert_eq!(svg.matches("<circle").count(), 4 + 2);
    }

    #[test]
    fn empty_or_non_finite_data_is_an_error() {
        let mut c = chart();
        c.series.clear();
        assert!(c.render_svg().is_err());
        let mut c = chart();
        for s in &mut c.series {
            for p in &mut s.points {
                p.x = f64::NAN;
            }
        }
        assert!(c.render_svg().unwrap_err().to_string().contains("finite"));
    }

    #[test]
    fn writes_the_file() {
        let dir = std::env::temp_dir().join(format!("mrvis-scatter-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.svg");
        chart().write_svg(&p).unwrap();
        assert!(std::fs::read_to_string(&p).unwrap().contains("dense"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
