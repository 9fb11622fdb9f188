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
