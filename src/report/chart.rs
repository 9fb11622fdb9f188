//! The frame every chart of this module is drawn in: the SVG surface, the
//! chart area with its caption and label areas, the axis mesh, the legend
//! box, the series colours, and the errors a chart can report.
//!
//! [`BarChart`](super::BarChart), [`LineChart`](super::LineChart) and
//! [`ScatterChart`](super::ScatterChart) draw only their data; everything
//! around the data comes from here, so the three look alike.

use super::axis::Axis;
use crate::MrvisError;
use plotters::coord::Shift;
use plotters::prelude::*;

/// Chart width and height in pixels used by every chart of this module.
pub const CHART_SIZE: (u32, u32) = (960, 640);

/// The font of a chart's caption (or of the title over stacked panels).
pub(crate) const TITLE_FONT: (&str, i32) = ("sans-serif", 22);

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
pub(crate) fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Maps a plotters drawing error (which can only come from bad data, since
/// the backend writes to a `String`) to a bad-parameter error.
pub(crate) fn draw_error<E: std::fmt::Display>(e: E) -> MrvisError {
    MrvisError::BadParameter {
        name: "chart",
        reason: format!("could not draw the chart: {e}"),
    }
}

/// Rejects an empty title-less or data-less chart early with a clear message.
pub(crate) fn require(cond: bool, reason: &str) -> Result<(), MrvisError> {
    if cond {
        Ok(())
    } else {
        Err(MrvisError::BadParameter {
            name: "chart",
            reason: reason.to_string(),
        })
    }
}

/// The whole drawing surface of a chart: an SVG document written to a
/// `String`.
pub(crate) type Surface<'b> = DrawingArea<SVGBackend<'b>, Shift>;

/// A chart area with an [`Axis`] each way, drawn on a [`Surface`].
pub(crate) type Plot<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<Axis, Axis>>;

/// Renders an SVG document of `size` pixels: a white surface, whatever
/// `draw` puts on it, then the finished document.
///
/// # Errors
/// What `draw` returns, or [`MrvisError::BadParameter`] when plotters
/// cannot draw.
pub(crate) fn render(
    size: (u32, u32),
    draw: impl FnOnce(&Surface<'_>) -> Result<(), MrvisError>,
) -> Result<String, MrvisError> {
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, size).into_drawing_area();
        root.fill(&WHITE).map_err(draw_error)?;
        draw(&root)?;
        root.present().map_err(draw_error)?;
    }
    Ok(buf)
}

/// Where a chart area sits on its surface.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Frame<'t> {
    /// A whole chart under its caption (bar and scatter charts).
    Captioned(&'t str),
    /// One of several panels stacked under a common title (line charts).
    Panel,
}

/// The chart area on `area` with the horizontal axis `x` and the vertical
/// axis `y`, placed as `frame` says.
///
/// # Errors
/// [`MrvisError::BadParameter`] when plotters cannot lay the area out.
pub(crate) fn plot<'a, 'b>(
    area: &'a Surface<'b>,
    frame: Frame<'_>,
    x: Axis,
    y: Axis,
) -> Result<Plot<'a, 'b>, MrvisError> {
    let mut builder = ChartBuilder::on(area);
    match frame {
        Frame::Captioned(title) => builder
            .caption(title, TITLE_FONT)
            .margin(16)
            .x_label_area_size(48),
        Frame::Panel => builder.margin(14).x_label_area_size(44),
    };
    builder
        .y_label_area_size(64)
        .build_cartesian_2d(x, y)
        .map_err(draw_error)
}

/// Draws the axes with their descriptions and tick labels, without light
/// grid lines. With `categories`, the horizontal tick labels are category
/// names (this function maps a tick to its name) and the vertical grid
/// lines are left out.
///
/// # Errors
/// [`MrvisError::BadParameter`] when plotters cannot draw.
pub(crate) fn mesh(
    plot: &mut Plot<'_, '_>,
    x_desc: &str,
    y_desc: &str,
    categories: Option<&dyn Fn(&f64) -> String>,
) -> Result<(), MrvisError> {
    let mut mesh = plot.configure_mesh();
    mesh.x_desc(x_desc).y_desc(y_desc);
    if let Some(name_of) = categories {
        mesh.x_label_formatter(name_of).disable_x_mesh();
    }
    mesh.light_line_style(WHITE).draw().map_err(draw_error)
}

/// Draws the legend of every labelled series in a boxed, lightly opaque
/// panel at `position`.
///
/// # Errors
/// [`MrvisError::BadParameter`] when plotters cannot draw.
pub(crate) fn legend<'a, 'b: 'a>(
    plot: &mut Plot<'a, 'b>,
    position: SeriesLabelPosition,
) -> Result<(), MrvisError> {
    plot.configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(draw_error)
}

/// The legend swatch of a line drawn with `style`: a 20-pixel stroke.
pub(crate) fn line_swatch(style: ShapeStyle) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x - 10, y), (x + 10, y)], style)
}

#[cfg(test)]
mod tests {
    use super::super::{
        BarChart, BarSeries, LineChart, LineSeries, Panel, Scale, ScatterChart, ScatterPoint,
        ScatterSeries,
    };
    use super::*;

    fn count(svg: &str, tag: &str) -> usize {
        svg.matches(tag).count()
    }

    /// The document header every chart starts with: its pixel size.
    fn assert_size(svg: &str, (w, h): (u32, u32)) {
        let header = format!(r#"<svg width="{w}" height="{h}" viewBox="0 0 {w} {h}""#);
        assert!(svg.starts_with(&header), "{}", &svg[..80]);
    }

    #[test]
    fn frame_draws_surface_caption_axes_and_legend() {
        let svg = render(CHART_SIZE, |root| {
            let x = Axis::fit([0.0, 10.0], Scale::Linear)?;
            let y = Axis::fit([1.0, 1000.0], Scale::Log)?;
            let mut p = plot(root, Frame::Captioned("frame caption"), x, y)?;
            mesh(&mut p, "x description", "y description", None)?;
            let style = color(0).stroke_width(2);
            p.draw_series(plotters::series::LineSeries::new(
                [(0.0, 1.0), (10.0, 1000.0)],
                style,
            ))
            .map_err(draw_error)?
            .label("one line")
            .legend(line_swatch(style));
            legend(&mut p, SeriesLabelPosition::UpperLeft)
        })
        .unwrap();
        assert_size(&svg, CHART_SIZE);
        // The white surface comes first, over the whole chart.
        let background = svg.lines().nth(1).unwrap();
        assert!(
            background.starts_with(r#"<rect x="0" y="0" width="960" height="640""#)
                && background.contains(r##"fill="#FFFFFF""##),
            "{background}"
        );
        for needle in [
            "frame caption",
            "x description",
            "y description",
            "one line",
        ] {
            assert!(svg.contains(needle), "missing {needle}");
        }
        // Surface, legend fill and legend border.
        assert_eq!(count(&svg, "<rect"), 1 + 2);
    }

    #[test]
    fn categorical_mesh_names_the_categories() {
        let names = ["first", "second", "third"];
        let name_of = |v: &f64| names[v.floor() as usize].to_string();
        let svg = render((400, 300), |root| {
            let y = Axis::fit([0.0, 1.0], Scale::Linear)?;
            let mut p = plot(root, Frame::Panel, Axis::categorical(3), y)?;
            mesh(&mut p, "category", "value", Some(&name_of))
        })
        .unwrap();
        assert_size(&svg, (400, 300));
        for needle in ["first", "second", "third", "category", "value"] {
            assert!(svg.contains(needle), "missing {needle}");
        }
    }

    #[test]
    fn errors_of_a_drawing_are_returned() {
        let e = render(CHART_SIZE, |_| Err(draw_error("no room"))).unwrap_err();
        assert!(e.to_string().contains("could not draw the chart: no room"));
        assert!(require(false, "needs data").is_err());
        assert!(require(true, "needs data").is_ok());
    }

    #[test]
    fn colours_cycle_through_the_palette() {
        assert_eq!(color(0), color(PALETTE.len()));
        assert_ne!(color(0), color(1));
    }

    /// Bar, line and scatter charts on fixed data: each has its size, title,
    /// axis descriptions, legend names and one mark per value.
    #[test]
    fn each_chart_kind_has_title_axis_labels_legend_and_every_point() {
        let bars = BarChart {
            title: "bar title".into(),
            x_label: "bar x".into(),
            y_label: "bar y".into(),
            y_scale: Scale::Linear,
            categories: vec!["cat a".into(), "cat b".into()],
            series: vec![
                BarSeries {
                    name: "bars one".into(),
                    values: vec![1.0, 2.0],
                },
                BarSeries {
                    name: "bars two".into(),
                    values: vec![3.0, f64::NAN],
                },
            ],
        }
        .render_svg()
        .unwrap();
        assert_size(&bars, CHART_SIZE);
        for needle in [
            "bar title",
            "bar x",
            "bar y",
            "cat a",
            "cat b",
            "bars one",
            "bars two",
        ] {
            assert!(bars.contains(needle), "missing {needle}");
        }
        // Surface, 3 finite bars, 2 legend swatches, legend fill and border.
        assert_eq!(count(&bars, "<rect"), 1 + 3 + 2 + 2);

        let lines = LineChart {
            title: "line title".into(),
            x_label: "line x".into(),
            x_scale: Scale::Linear,
            panels: vec![
                Panel {
                    y_label: "upper y".into(),
                    y_scale: Scale::Linear,
                    series: vec![LineSeries {
                        name: "solid".into(),
                        points: vec![(0.0, 1.0), (1.0, 2.0), (2.0, 1.5)],
                        dashed: false,
                    }],
                },
                Panel {
                    y_label: "lower y".into(),
                    y_scale: Scale::Linear,
                    series: vec![LineSeries {
                        name: "dashed".into(),
                        points: vec![(0.0, 5.0), (2.0, 6.0)],
                        dashed: true,
                    }],
                },
            ],
        }
        .render_svg()
        .unwrap();
        assert_size(&lines, CHART_SIZE);
        for needle in [
            "line title",
            "line x",
            "upper y",
            "lower y",
            "solid",
            "dashed",
        ] {
            assert!(lines.contains(needle), "missing {needle}");
        }
        assert_eq!(count(&lines, "<circle"), 3 + 2, "one marker per vertex");
        // Surface and one legend box (fill and border) per panel.
        assert_eq!(count(&lines, "<rect"), 1 + 2 * 2);

        let scatter = ScatterChart {
            title: "scatter title".into(),
            x_label: "scatter x".into(),
            y_label: "scatter y".into(),
            x_scale: Scale::Linear,
            y_scale: Scale::Linear,
            series: vec![ScatterSeries {
                name: "dots".into(),
                points: vec![
                    ScatterPoint {
                        x: 1.0,
                        y: 3.0,
                        label: Some("p1".into()),
                    },
                    ScatterPoint {
                        x: 2.0,
                        y: 1.0,
                        label: None,
                    },
                    ScatterPoint {
                        x: 3.0,
                        y: 2.0,
                        label: None,
                    },
                ],
            }],
            mark_pareto: false,
        }
        .render_svg()
        .unwrap();
        assert_size(&scatter, CHART_SIZE);
        for needle in ["scatter title", "scatter x", "scatter y", "dots", "p1"] {
            assert!(scatter.contains(needle), "missing {needle}");
        }
        // 3 points and 1 legend marker.
        assert_eq!(count(&scatter, "<circle"), 3 + 1);
        assert_eq!(count(&scatter, "<rect"), 1 + 2);
    }
}
