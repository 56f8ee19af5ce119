//! What every picture shares: the pixel buffer and the font, the titles, the
//! equal-aspect chart of the floor, the robots' colours, and shapes drawn cut to
//! the view.

use super::view::{clip, clip_polygon, View};
use super::{Picture, PlotError};
use nalgebra::Point2;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::sync::OnceLock;
use swarm::geometry::Region;

pub(super) type Area<'b> = DrawingArea<BitMapBackend<'b>, Shift>;
pub(super) type PlotArea<'b> =
    DrawingArea<BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
pub(super) type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The family every text asks for, registered with the shipped font.
pub(super) const FONT: &str = "sans-serif";
static FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Grey of the walls and of the legend's entries that are not one robot's.
pub(super) const INK: RGBColor = RGBColor(40, 40, 40);

/// Registers the shipped font under the family every text asks for (once per
/// process); text measured or drawn before this would have no font.
pub(super) fn font(name: &'static str) -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let registered = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES).is_ok()
    });
    if registered {
        Ok(())
    } else {
        Err(PlotError::Draw(
            name,
            "the shipped font DejaVuSans.ttf does not parse".into(),
        ))
    }
}

/// A picture of `size` pixels drawn by `paint` on a white page.
pub(super) fn picture(
    name: &'static str,
    size: (u32, u32),
    paint: impl FnOnce(&Area) -> Result<(), PlotError>,
) -> Result<Picture, PlotError> {
    font(name)?;
    let (w, h) = size;
    let mut rgb = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        paint(&root)?;
        root.present().map_err(fail(name))?;
    }
    Ok(Picture {
        name,
        width: w,
        height: h,
        rgb,
    })
}

/// Plotters' error as ours, for `map_err`.
pub(super) fn fail<E: std::fmt::Display>(name: &'static str) -> impl Fn(E) -> PlotError {
    move |e| PlotError::Draw(name, e.to_string())
}

/// Text of `size` pixels in the shipped font.
pub(super) fn text(size: f64) -> TextStyle<'static> {
    TextStyle::from((FONT, size).into_font()).color(&INK)
}

/// The page's title (and a second line in smaller type, if any); the area below.
pub(super) fn titled<'b>(
    root: &Area<'b>,
    name: &'static str,
    title: &str,
    note: Option<&str>,
) -> Result<Area<'b>, PlotError> {
    let area = root.titled(title, text(22.0)).map_err(fail(name))?;
    match note {
        Some(note) => area.titled(note, text(15.0)).map_err(fail(name)),
        None => Ok(area),
    }
}

/// Margins and label areas of a floor chart, in pixels: (top, bottom, left, right,
/// x labels, y labels).
const FLOOR_FRAME: (u32, u32, u32, u32, u32, u32) = (8, 6, 6, 18, 44, 62);

/// A chart of the floor on `area` showing at least `view`, widened to equal aspect.
pub(super) fn floor_chart<'a, 'b>(
    area: &'a Area<'b>,
    name: &'static str,
    view: View,
    label_size: f64,
) -> Result<(Chart<'a, 'b>, View), PlotError> {
    let (top, bottom, left, right, xl, yl) = FLOOR_FRAME;
    let (w, h) = area.dim_in_pixel();
    let plot_w = w.saturating_sub(left + right + yl);
    let plot_h = h.saturating_sub(top + bottom + xl);
    let view = view.fit(plot_w, plot_h);
    let mut chart = ChartBuilder::on(area)
        .margin_top(top)
        .margin_bottom(bottom)
        .margin_left(left)
        .margin_right(right)
        .x_label_area_size(xl)
        .y_label_area_size(yl)
        .build_cartesian_2d(view.x.0..view.x.1, view.y.0..view.y.1)
        .map_err(fail(name))?;
    mesh(&mut chart, name, "x (m)", "y (m)", label_size)?;
    Ok((chart, view))
}

/// Grid, ticks and axis names.
pub(super) fn mesh(
    chart: &mut Chart,
    name: &'static str,
    x_desc: &str,
    y_desc: &str,
    label_size: f64,
) -> Result<(), PlotError> {
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(text(label_size))
        .axis_desc_style(text(label_size + 1.0))
        .bold_line_style(RGBColor(215, 215, 215))
        .light_line_style(RGBColor(244, 244, 244))
        .max_light_lines(4)
        .draw()
        .map_err(fail(name))
}

/// Draws `path` cut to `view`.
pub(super) fn polyline(
    area: &PlotArea,
    name: &'static str,
    view: &View,
    path: &[Point2<f64>],
    style: ShapeStyle,
) -> Result<(), PlotError> {
    for piece in clip(path, view) {
        area.draw(&PathElement::new(piece, style))
            .map_err(fail(name))?;
    }
    Ok(())
}

/// Draws the closed `line` filled with `fill` and stroked with `stroke`, cut to `view`.
pub(super) fn shape(
    area: &PlotArea,
    name: &'static str,
    view: &View,
    line: &[Point2<f64>],
    fill: RGBAColor,
    stroke: ShapeStyle,
) -> Result<(), PlotError> {
    let inside = clip_polygon(line, view);
    if inside.len() >= 3 {
        area.draw(&Polygon::new(inside, fill.filled()))
            .map_err(fail(name))?;
    }
    polyline(area, name, view, line, stroke)
}

/// The colour of the robot at `index` of `n`: Tableau's ten, then hues spread round
/// the wheel for a larger team.
pub(super) fn robot_colour(index: usize, n: usize) -> RGBColor {
    const TEN: [RGBColor; 10] = [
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
    if n <= TEN.len() {
        return TEN[index % TEN.len()];
    }
    // Golden-ratio steps round the wheel: consecutive ids (often neighbours) far apart.
    let hue = (index as f64 * 0.618_033_988_75).fract();
    let light = [0.36, 0.5, 0.43][index % 3];
    let (r, g, b) = HSLColor(hue, 0.8, light).rgb();
    RGBColor(r, g, b)
}

/// The outline of a region, as a closed list of points.
pub(super) fn outline(region: &Region) -> Vec<Point2<f64>> {
    const SIDES: usize = 120;
    let round = |c: Point2<f64>, a: f64, b: f64, turn: f64| {
        let (s, k) = turn.sin_cos();
        (0..=SIDES)
            .map(|i| {
                let u = std::f64::consts::TAU * i as f64 / SIDES as f64;
                let (x, y) = (a.max(0.0) * u.cos(), b.max(0.0) * u.sin());
                Point2::new(c.x + k * x - s * y, c.y + s * x + k * y)
            })
            .collect()
    };
    match region {
        Region::Circle { center, radius } => round(*center, *radius, *radius, 0.0),
        Region::Ellipse {
            center,
            a,
            b,
            orientation_rad,
        } => round(*center, *a, *b, *orientation_rad),
        Region::Box { min, max } => vec![
            *min,
            Point2::new(max.x, min.y),
            *max,
            Point2::new(min.x, max.y),
            *min,
        ],
        Region::Polygon { vertices } => {
            let mut v = vertices.clone();
            if let Some(first) = v.first().copied() {
                v.push(first);
            }
            v
        }
    }
}
