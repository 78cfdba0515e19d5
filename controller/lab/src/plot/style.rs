//! What every figure shares: the drawing scale, the colours and line styles, the shipped font,
//! tick labels, the axis labels of a system, the mesh of a chart, markers and the legend strip.
//!
//! Lengths here are in layout pixels (the figure at its natural size, 1200 wide); the SVG is
//! drawn [`SS`] times larger, since plotters' backend coordinates are integers: at 4x, every
//! point of a trajectory is placed to a quarter of a pixel, and the document's `viewBox` maps
//! it back to the figure's size.

use super::PlotError;
use plotters::chart::MeshStyle;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Drawing units per layout pixel (the SVG's coordinates are integers in these units).
pub const SS: i32 = 4;

/// The font family every text is drawn in: DejaVu Sans, registered for measuring under this
/// name and mapped to it when a figure is rasterised or converted to PDF.
pub(crate) const FONT: &str = "sans-serif";
/// The shipped font (`controller/lab/assets/`, Bitstream Vera licence).
pub(crate) const FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// The trajectory of a single run.
pub(crate) const TRAJ: RGBColor = RGBColor(8, 81, 156);
/// The target set (fill and outline).
pub(crate) const TARGET: RGBColor = RGBColor(27, 158, 119);
/// The target's centre mark.
pub(crate) const TARGET_DARK: RGBColor = RGBColor(0, 90, 60);
/// The forward reachable sets (fill and outline).
pub(crate) const FRS: RGBColor = RGBColor(117, 112, 179);
/// The start marker x0.
pub(crate) const START: RGBColor = RGBColor(217, 95, 2);
/// The intermediate targets x_int.
pub(crate) const X_INT: RGBColor = RGBColor(231, 41, 138);
/// The Dubins car's heading arrows.
pub(crate) const HEADING: RGBColor = RGBColor(37, 37, 37);
/// The control of a single run.
pub(crate) const CONTROL: RGBColor = RGBColor(165, 15, 21);
/// The input bounds +-u_max.
pub(crate) const BOUND: RGBColor = RGBColor(120, 120, 120);
/// The minor grid.
pub(crate) const GRID_LIGHT: RGBColor = RGBColor(240, 240, 240);
/// The major grid.
pub(crate) const GRID_BOLD: RGBColor = RGBColor(218, 218, 218);
/// One colour per policy (Tableau 10), in order.
pub(crate) const COLOURS: [RGBColor; 7] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(23, 190, 207),
];

/// A length in layout pixels as drawing units.
pub(crate) fn px(v: f64) -> i32 {
    (v * f64::from(SS)).round() as i32
}

/// A stroke width in layout pixels as drawing units (at least 1).
pub(crate) fn width(v: f64) -> u32 {
    px(v).max(1).unsigned_abs()
}

/// The text style of `size` layout pixels (plotters' size: the font's height).
pub(crate) fn font(size: f64) -> TextStyle<'static> {
    TextStyle::from((FONT, size * f64::from(SS)).into_font())
}

/// The width of `text` at `size` in layout pixels (measured with the shipped font; a rough
/// estimate if the font cannot measure it).
pub(crate) fn text_width(text: &str, size: f64) -> f64 {
    fonts();
    (FONT, size).into_font().box_size(text).map_or_else(
        |_| 0.6 * size * text.chars().count() as f64,
        |(w, _)| f64::from(w),
    )
}

/// Registers the shipped font (once) for measuring text.
pub(crate) fn fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The font is the crate's own: a failure is a bug, and text would only be mismeasured.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES);
        let _ = plotters::style::register_font(FONT, FontStyle::Bold, FONT_BYTES);
    });
}

/// A drawing error ([`PlotError::Draw`]).
pub(crate) fn err<E: std::fmt::Debug>(e: E) -> PlotError {
    PlotError::Draw {
        message: format!("{e:?}"),
    }
}

/// A tick label: plotters' round tick values printed without float noise, and never "-0".
pub(crate) fn tick(v: &f64) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".to_string()
    } else {
        s.to_string()
    }
}

/// A value for a caption or the legend: at most three decimals, no float noise.
pub(crate) fn short(v: f64) -> String {
    tick(&((v * 1000.0).round() / 1000.0))
}

/// A point for the legend: "(0.5, 0.25)".
pub(crate) fn point(x: &[f64]) -> String {
    let parts: Vec<String> = x.iter().map(|v| short(*v)).collect();
    format!("({})", parts.join(", "))
}

/// A system's declared labels (state plane x and y, control), none for an unknown name.
fn declared(system: &str) -> [&'static str; 3] {
    zonoreach_contract::scenario::SystemKind::from_name(system)
        .map_or(["", "", ""], |k| k.spec().labels)
}

/// An axis label in the form of trajectory.csv's columns, `column = quantity (unit)`, from a
/// system's declared label ("position (m)"), so the plot and the CSV name an axis alike; the
/// column alone for an empty label.
pub(crate) fn axis_label(declared: &str, column: &str) -> String {
    if declared.is_empty() {
        column.to_string()
    } else {
        format!("{column} = {declared}")
    }
}

/// The state plane's axis labels: (x, y).
pub(crate) fn state_labels(system: &str) -> (String, String) {
    let [x, y, _] = declared(system);
    (axis_label(x, "x0"), axis_label(y, "x1"))
}

/// The control axis label.
pub(crate) fn control_label(system: &str) -> String {
    axis_label(declared(system)[2], "u")
}

/// How a line is drawn: colour, width (layout pixels) and dash (on, off; layout pixels).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Stroke {
    pub colour: RGBColor,
    pub width: f64,
    pub dash: Option<(f64, f64)>,
}

impl Stroke {
    /// A solid line.
    pub(crate) const fn solid(colour: RGBColor, width: f64) -> Self {
        Self {
            colour,
            width,
            dash: None,
        }
    }

    /// Its plotters style.
    pub(crate) fn style(&self) -> ShapeStyle {
        self.colour.stroke_width(width(self.width))
    }
}

/// A ring that reads on any colour: black under white.
pub(crate) const RING: [Stroke; 2] = [Stroke::solid(BLACK, 3.5), Stroke::solid(WHITE, 1.5)];

/// Dash patterns of the policies after the first (solid): on, off in layout pixels.
const DASHES: [(f64, f64); 6] = [
    (10.0, 5.0),
    (3.0, 4.0),
    (16.0, 4.0),
    (6.0, 3.0),
    (1.5, 3.0),
    (22.0, 6.0),
];

/// The widths of the policies' lines (layout pixels), widest first; the last for the rest.
const WIDTHS: [f64; 7] = [5.5, 4.25, 3.25, 2.5, 1.9, 1.4, 1.2];

/// The line of policy `i` in the figures that draw several: its colour, a width that shrinks
/// from the first policy to the last and, after the first, a dash, so that paths that
/// coincide stay visible (the wider, earlier one is drawn under the later one).
pub(crate) fn policy_stroke(i: usize) -> Stroke {
    Stroke {
        colour: COLOURS[i % COLOURS.len()],
        width: WIDTHS[i.min(WIDTHS.len() - 1)],
        dash: (i > 0).then(|| DASHES[(i - 1) % DASHES.len()]),
    }
}

/// The line of policy `i` of `n`: [`policy_stroke`], or a plain 2.5 px line for a lone policy
/// (nothing to tell apart).
pub(crate) fn policy_stroke_of(i: usize, n: usize) -> Stroke {
    if n == 1 {
        Stroke::solid(COLOURS[0], 2.5)
    } else {
        policy_stroke(i)
    }
}

/// A chart with `f64` axes.
pub(crate) type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Draws a polyline in data coordinates with its stroke (dashed if it has a dash).
pub(crate) fn polyline<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    pts: &[(f64, f64)],
    stroke: &Stroke,
) -> Result<(), PlotError> {
    if pts.len() < 2 {
        return Ok(());
    }
    match stroke.dash {
        None => chart
            .draw_series(LineSeries::new(pts.iter().copied(), stroke.style()))
            .map(|_| ())
            .map_err(err),
        Some((on, off)) => chart
            .draw_series(std::iter::once(DashedPathElement::new(
                pts.iter().copied(),
                px(on),
                px(off),
                stroke.style(),
            )))
            .map(|_| ())
            .map_err(err),
    }
}

/// The common look of a chart's mesh: light grid, round tick labels, the shipped font at
/// 13 px (labels) and 15 px (axis descriptions), 1 px axes and 5 px ticks.
pub(crate) fn mesh<'m, 'a, 'b, DB: DrawingBackend>(
    m: &'m mut MeshStyle<'a, 'b, RangedCoordf64, RangedCoordf64, DB>,
) -> &'m mut MeshStyle<'a, 'b, RangedCoordf64, RangedCoordf64, DB> {
    m.light_line_style(GRID_LIGHT.stroke_width(width(1.0)))
        .bold_line_style(GRID_BOLD.stroke_width(width(1.0)))
        .axis_style(BLACK.stroke_width(width(1.0)))
        .set_all_tick_mark_size(px(5.0))
        .max_light_lines(4)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .label_style(font(13.0))
        .axis_desc_style(font(15.0))
}

/// The margins of a chart inside its area (layout pixels): top, bottom, left, right.
pub(crate) const MARGIN: (f64, f64, f64, f64) = (8.0, 6.0, 6.0, 16.0);

/// The height of a caption's band (layout pixels): its text (16 px) and the space around.
pub(crate) const CAPTION: f64 = 28.0;

/// `area` less a caption centred at its top (none for an empty one).
pub(crate) fn titled<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    caption: &str,
) -> Result<DrawingArea<DB, Shift>, PlotError> {
    if caption.is_empty() {
        return Ok(area.clone());
    }
    let (w, _) = area.dim_in_pixel();
    let style = font(16.0).pos(Pos::new(HPos::Center, VPos::Top));
    let x = i32::try_from(w / 2).unwrap_or(0);
    area.draw(&Text::new(caption.to_string(), (x, px(7.0)), style))
        .map_err(err)?;
    Ok(area.split_vertically(px(CAPTION)).1)
}

/// A chart on `area` with the common margins and x and y label areas (layout pixels).
pub(crate) fn chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    (x_area, y_area): (f64, f64),
    xr: std::ops::Range<f64>,
    yr: std::ops::Range<f64>,
) -> Result<Chart<'a, DB>, PlotError> {
    ChartBuilder::on(area)
        .margin_top(px(MARGIN.0))
        .margin_bottom(px(MARGIN.1))
        .margin_left(px(MARGIN.2))
        .margin_right(px(MARGIN.3))
        .x_label_area_size(px(x_area))
        .y_label_area_size(px(y_area))
        .build_cartesian_2d(xr, yr)
        .map_err(err)
}

/// The plot area of [`chart`] on `area` (layout pixels: width, height).
pub(crate) fn plot_dims<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (x_area, y_area): (f64, f64),
) -> (f64, f64) {
    let (w, h) = area.dim_in_pixel();
    let (w, h) = (f64::from(w) / f64::from(SS), f64::from(h) / f64::from(SS));
    (
        (w - MARGIN.2 - MARGIN.3 - y_area).max(1.0),
        (h - MARGIN.0 - MARGIN.1 - x_area).max(1.0),
    )
}

/// A marker: what a point is drawn as, on a chart and in the legend.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Marker {
    /// A filled disc of this radius (layout pixels).
    Dot(RGBColor, f64),
    /// A filled square with a dark edge (the start).
    Square(RGBColor),
    /// A "+" (the target's centre).
    Plus(RGBColor),
    /// An "x" (a start that did not reach).
    Cross(RGBColor),
    /// An arrowhead pointing along this angle (radians, pixel frame: y down).
    Arrow(RGBColor, f64),
    /// A white ring edged in black (the target on the sweep's maps).
    Ring,
}

/// Draws `m` at backend position `(x, y)` (drawing units) on `area`.
pub(crate) fn draw_marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    m: Marker,
    (x, y): (i32, i32),
) -> Result<(), PlotError> {
    match m {
        Marker::Dot(c, r) => area.draw(&Circle::new((x, y), px(r), c.filled())),
        Marker::Square(c) => {
            let r = px(4.5);
            area.draw(&Rectangle::new(
                [(x - r, y - r), (x + r, y + r)],
                c.filled(),
            ))
            .map_err(err)?;
            area.draw(&Rectangle::new(
                [(x - r, y - r), (x + r, y + r)],
                BLACK.stroke_width(width(1.0)),
            ))
        }
        Marker::Plus(c) => {
            let r = px(6.0);
            let s = c.stroke_width(width(2.0));
            area.draw(&PathElement::new([(x - r, y), (x + r, y)], s))
                .map_err(err)?;
            area.draw(&PathElement::new([(x, y - r), (x, y + r)], s))
        }
        Marker::Cross(c) => {
            let r = px(4.0);
            let s = c.stroke_width(width(2.0));
            area.draw(&PathElement::new([(x - r, y - r), (x + r, y + r)], s))
                .map_err(err)?;
            area.draw(&PathElement::new([(x - r, y + r), (x + r, y - r)], s))
        }
        Marker::Arrow(c, a) => area.draw(&Polygon::new(arrow((x, y), a), c.filled())),
        Marker::Ring => {
            for s in RING {
                area.draw(&Circle::new((x, y), px(6.0), s.style()))
                    .map_err(err)?;
            }
            Ok(())
        }
    }
    .map_err(err)
}

/// An arrowhead's corners centred on `(x, y)` pointing along `a` (pixel frame, y down): 11 px
/// long, 8 px wide.
fn arrow((x, y): (i32, i32), a: f64) -> Vec<(i32, i32)> {
    let (len, half) = (f64::from(px(11.0)), f64::from(px(4.0)));
    let (d, n) = ((a.cos(), a.sin()), (-a.sin(), a.cos()));
    let at = |along: f64, across: f64| {
        (
            x + (along * d.0 + across * n.0).round() as i32,
            y + (along * d.1 + across * n.1).round() as i32,
        )
    };
    vec![
        at(0.55 * len, 0.0),
        at(-0.45 * len, half),
        at(-0.2 * len, 0.0),
        at(-0.45 * len, -half),
    ]
}

/// Draws `m` at each data point on the chart.
pub(crate) fn markers<DB: DrawingBackend>(
    chart: &Chart<'_, DB>,
    m: Marker,
    pts: &[(f64, f64)],
) -> Result<(), PlotError> {
    let area = chart.plotting_area().strip_coord_spec();
    let (ox, oy) = chart.plotting_area().get_base_pixel();
    for p in pts {
        let (x, y) = chart.backend_coord(p);
        draw_marker(&area, m, (x - ox, y - oy))?;
    }
    Ok(())
}

/// What a legend entry shows before its label.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Mark {
    /// A line sample in the series' stroke.
    Line(Stroke),
    /// A set: its fill (translucent, as drawn) and outline.
    Patch { colour: RGBColor, alpha: f64 },
    /// A marker.
    Point(Marker),
    /// No mark: a note.
    Note,
}

/// A legend entry.
pub(crate) type Item = (Mark, String);

/// The legend's font size, row height and left edge (layout pixels).
const LEGEND_FONT: f64 = 13.0;
const LEGEND_ROW: f64 = 20.0;
const LEGEND_LEFT: f64 = 60.0;
/// The width of an entry's mark and the gaps (layout pixels).
const MARK_W: f64 = 40.0;
const GAP: f64 = 8.0;
const ENTRY_GAP: f64 = 22.0;

/// The entries of each row of a legend `width` layout pixels wide.
fn legend_rows(items: &[Item], width: f64) -> Vec<Vec<usize>> {
    let mut rows: Vec<Vec<usize>> = vec![Vec::new()];
    let mut x = LEGEND_LEFT;
    for (i, (_, label)) in items.iter().enumerate() {
        let w = MARK_W + GAP + text_width(label, LEGEND_FONT);
        if x + w > width - 20.0 && rows.last().is_some_and(|r| !r.is_empty()) {
            rows.push(Vec::new());
            x = LEGEND_LEFT;
        }
        if let Some(r) = rows.last_mut() {
            r.push(i);
        }
        x += w + ENTRY_GAP;
    }
    rows
}

/// The height of the legend strip of `items` in a figure `width` layout pixels wide.
pub(crate) fn legend_height(items: &[Item], width: f64) -> f64 {
    if items.is_empty() {
        return 0.0;
    }
    12.0 + LEGEND_ROW * legend_rows(items, width).len() as f64
}

/// The legend in its strip, where it hides no data: rows of entries, each a mark and its label.
pub(crate) fn legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    items: &[Item],
) -> Result<(), PlotError> {
    let w = f64::from(area.dim_in_pixel().0) / f64::from(SS);
    let mut y = 14.0;
    for row in legend_rows(items, w) {
        let mut x = LEGEND_LEFT;
        for i in row {
            let (mark, label) = &items[i];
            legend_mark(area, mark, x, y)?;
            let style = font(LEGEND_FONT).pos(Pos::new(HPos::Left, VPos::Center));
            area.draw(&Text::new(
                label.clone(),
                (px(x + MARK_W + GAP), px(y)),
                style,
            ))
            .map_err(err)?;
            x += MARK_W + GAP + text_width(label, LEGEND_FONT) + ENTRY_GAP;
        }
        y += LEGEND_ROW;
    }
    Ok(())
}

/// One entry's mark, `MARK_W` wide from `x`, centred on `y` (layout pixels).
fn legend_mark<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    mark: &Mark,
    x: f64,
    y: f64,
) -> Result<(), PlotError> {
    match *mark {
        Mark::Line(s) => {
            let pts = [(px(x), px(y)), (px(x + MARK_W), px(y))];
            match s.dash {
                None => area.draw(&PathElement::new(pts, s.style())),
                Some((on, off)) => {
                    area.draw(&DashedPathElement::new(pts, px(on), px(off), s.style()))
                }
            }
            .map_err(err)
        }
        Mark::Patch { colour, alpha } => {
            let r = [
                (px(x + 8.0), px(y - 7.0)),
                (px(x + MARK_W - 8.0), px(y + 7.0)),
            ];
            area.draw(&Rectangle::new(r, colour.mix(alpha).filled()))
                .map_err(err)?;
            area.draw(&Rectangle::new(r, colour.stroke_width(width(1.5))))
                .map_err(err)
        }
        Mark::Point(m) => draw_marker(area, m, (px(x + MARK_W / 2.0), px(y))),
        Mark::Note => Ok(()),
    }
}

/// The range of `vals` with 5 % of margin on each side (a unit range around a constant).
pub(crate) fn range(vals: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return -1.0..1.0;
    }
    let pad = ((hi - lo) * 0.05).max(1e-3);
    (lo - pad)..(hi + pad)
}

/// Round values from `lo` to `hi`, four to six of them where the range allows (steps of 1, 2,
/// 2.5 or 5 times a power of ten, five ticks preferred): the ticks of a colour bar.
pub(crate) fn nice_ticks(lo: f64, hi: f64) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo {
        return vec![lo];
    }
    let mag = 10f64.powf(((hi - lo) / 5.0).log10().floor());
    let count = |s: f64| (hi / s).floor() - (lo / s).ceil() + 1.0;
    let step = [0.1, 1.0, 10.0]
        .iter()
        .flat_map(|k| [1.0, 2.0, 2.5, 5.0].map(|m| m * k * mag))
        .min_by(|a, b| {
            let score = |s: f64| {
                let n = count(s);
                let miss = if (4.0..=6.0).contains(&n) { 0.0 } else { 10.0 };
                miss + (n - 5.0).abs()
            };
            score(*a).total_cmp(&score(*b))
        })
        .unwrap_or(mag);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}
