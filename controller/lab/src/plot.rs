//! Plots of closed-loop runs in the layout of the paper's Figs. 2–4, drawn with plotters (SVG,
//! and PNG with `--png`): on the left the trajectory in the state plane (the x–y plane with
//! heading marks for the Dubins car) with the target set, the FRS holding the intermediate
//! target at a few replans and the intermediate targets; on the right the control against time
//! (zero-order hold). [`render_compare`] draws every policy of a scenario in one figure, with one
//! legend.
//!
//! Text is measured and, in PNGs, drawn with DejaVu Sans, which ships with the crate
//! (`controller/lab/assets/`, Bitstream Vera licence), so a PNG renders the same on a machine
//! without system fonts; an SVG names the family and leaves the glyphs to its viewer.

use crate::experiment::Experiment;
use plotters::coord::Shift;
use plotters::prelude::*;
use zonoreach_contract::scenario::SystemKind;
use zonoreach_runtime::trajectory::{FrsSnapshot, Row};

/// The size of every figure (pixels).
pub const SIZE: (u32, u32) = (1200, 570);

/// The height of the legend strip under the two panels (pixels).
const LEGEND_STRIP: u32 = 50;

pub(crate) const FONT: &str = "sans-serif";
const BLUE: RGBColor = RGBColor(8, 81, 156);
pub(crate) const TARGET: RGBColor = RGBColor(49, 163, 84);
const FRS: RGBColor = RGBColor(49, 130, 189);
const HEADING: RGBColor = RGBColor(84, 39, 143);
const X_INT: RGBColor = RGBColor(253, 141, 60);
const CONTROL: RGBColor = RGBColor(165, 15, 21);
pub(crate) const GRID_LIGHT: RGBColor = RGBColor(238, 238, 238);
pub(crate) const GRID_BOLD: RGBColor = RGBColor(214, 214, 214);
pub(crate) const COLOURS: [RGBColor; 7] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(23, 190, 207),
];

/// Registers the shipped font (once) for measuring and drawing text.
pub(crate) fn fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../assets/DejaVuSans.ttf");
        // The font is the crate's own: a failure is a bug, and text would only be missing.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, bytes);
        let _ = plotters::style::register_font(FONT, FontStyle::Bold, bytes);
    });
}

/// Why a figure could not be drawn or encoded (the plots of runs, [`crate::sweep::figure`]).
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// plotters could not draw (its error is generic over the backend: kept as its text); a
    /// bug, or an output the backend cannot write.
    #[error("cannot draw the plot: {message}")]
    Draw {
        /// plotters' error (its `Debug` text).
        message: String,
    },
    /// The pixel buffer is not of the figure's size (a bug).
    #[error("the pixel buffer is not of the figure's size")]
    BufferSize,
    /// The PNG encoder failed.
    #[error("cannot encode the PNG: {0}")]
    Encode(#[source] image::ImageError),
}

/// A drawing error ([`PlotError::Draw`]).
pub(crate) fn err<E: std::fmt::Debug>(e: E) -> PlotError {
    PlotError::Draw {
        message: format!("{e:?}"),
    }
}

/// Axis labels with units of the state-plane panel: (x, y).
pub(crate) fn state_labels(system: &str) -> (&'static str, &'static str) {
    let [x, y, _] = labels(system);
    (x, y)
}

/// A system's plot labels from its declaration ([`SystemKind::spec`]); plain ones for an
/// unknown name.
fn labels(system: &str) -> [&'static str; 3] {
    SystemKind::from_name(system).map_or(["x1", "x2", "u"], |k| k.spec().labels)
}

/// The control axis label with units.
fn control_label(system: &str) -> &'static str {
    labels(system)[2]
}

/// The range of `vals` with 5 % of margin on each side (a unit range around a constant).
fn range(vals: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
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

/// Widens one of the ranges so that a unit is as long on both axes in a plot area of `w` by
/// `h` pixels (the x-y plane of the Dubins car, where a circle must look like one).
fn equal_aspect(
    xr: std::ops::Range<f64>,
    yr: std::ops::Range<f64>,
    w: f64,
    h: f64,
) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let (dx, dy) = (xr.end - xr.start, yr.end - yr.start);
    if dx / w > dy / h {
        let grow = (dx / w * h - dy) / 2.0;
        (xr, (yr.start - grow)..(yr.end + grow))
    } else {
        let grow = (dy / h * w - dx) / 2.0;
        ((xr.start - grow)..(xr.end + grow), yr)
    }
}

/// The plot area of a state-plane panel (pixels, approximately: the panel less its margins,
/// caption and label areas).
const PLANE_AREA: (f64, f64) = (548.0, 420.0);

/// Up to `k` snapshots evenly spread over the run.
fn pick(frs: &[FrsSnapshot], k: usize) -> Vec<&FrsSnapshot> {
    if frs.len() <= k {
        return frs.iter().collect();
    }
    (0..k)
        .map(|i| &frs[i * (frs.len() - 1) / (k - 1)])
        .collect()
}

/// How a legend entry is marked.
#[derive(Clone, Copy)]
enum Mark {
    /// A line (a trajectory, a control signal).
    Line,
    /// A dot (points).
    Dot,
    /// A filled patch (a set).
    Patch,
}

/// The figure's one legend, in a strip under both panels, where it hides no data: the entries
/// in rows, each a mark and its label.
fn legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    items: &[(String, RGBColor, Mark)],
) -> Result<(), PlotError> {
    let (w, _) = area.dim_in_pixel();
    let (mut x, mut y) = (80_i32, 12_i32);
    for (label, colour, mark) in items {
        // About 7 pixels a character at 13 px: enough room, never an overlap.
        let width = 34 + 7 * i32::try_from(label.chars().count()).unwrap_or(100);
        if x + width > i32::try_from(w).unwrap_or(1200) - 20 {
            x = 80;
            y += 20;
        }
        match mark {
            Mark::Line => area.draw(&PathElement::new(
                [(x, y), (x + 22, y)],
                colour.stroke_width(3),
            )),
            Mark::Dot => area.draw(&Circle::new((x + 11, y), 4, colour.filled())),
            Mark::Patch => area.draw(&Rectangle::new(
                [(x + 2, y - 6), (x + 20, y + 6)],
                colour.mix(0.45).filled(),
            )),
        }
        .map_err(err)?;
        area.draw(&Text::new(label.clone(), (x + 28, y - 7), (FONT, 13)))
            .map_err(err)?;
        x += width + 14;
    }
    Ok(())
}

/// The target ball's boundary in the state plane (a circle of the projection).
fn circle(c: [f64; 2], r: f64) -> Vec<(f64, f64)> {
    (0..=72)
        .map(|i| {
            let a = f64::from(i) / 72.0 * std::f64::consts::TAU;
            (c[0] + r * a.cos(), c[1] + r * a.sin())
        })
        .collect()
}

/// The target's centre on axes 0 and 1 at the end of the run and its path over the run's
/// times (one point per row; empty for a static target): a moving target's ball is drawn where
/// it was when the run ended.
fn target_and_path(e: &Experiment) -> ([f64; 2], Vec<(f64, f64)>) {
    let c2 = |c: Vec<f64>| [c[0], c[1]];
    if e.config.target_path.is_none() {
        return (c2(e.config.target.clone()), Vec::new());
    }
    let at = |t: f64| {
        c2(e.config
            .target_at(t)
            .unwrap_or_else(|| e.config.target.clone()))
    };
    let path: Vec<(f64, f64)> = e
        .rows
        .iter()
        .map(|q| {
            let c = at(q.t);
            (c[0], c[1])
        })
        .collect();
    let end = e.rows.last().map_or(0.0, |q| q.t);
    (at(end), path)
}

/// The moving target's path (a line, a dot at its start) with its legend entry.
fn draw_path<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    path: &[(f64, f64)],
    items: &mut Vec<(String, RGBColor, Mark)>,
) -> Result<(), PlotError> {
    if path.is_empty() {
        return Ok(());
    }
    chart
        .draw_series(LineSeries::new(
            path.iter().copied(),
            TARGET.stroke_width(2),
        ))
        .map_err(err)?;
    chart
        .draw_series(std::iter::once(Circle::new(path[0], 4, TARGET.filled())))
        .map_err(err)?;
    items.push((
        "target centre's path (dot: t = 0; ball: at the end)".into(),
        TARGET,
        Mark::Line,
    ));
    Ok(())
}

/// The control as a staircase (zero-order hold): (t, u) corners.
fn staircase(e: &Experiment) -> Vec<(f64, f64)> {
    let mut pts = Vec::new();
    for (i, row) in e.rows.iter().enumerate().filter(|(_, r)| r.commanded) {
        let t1 = e.rows.get(i + 1).map_or(row.t + e.config.dt, |n| n.t);
        pts.push((row.t, row.u));
        pts.push((t1, row.u));
    }
    pts
}

fn time_to_reach(e: &Experiment) -> String {
    e.outcome.time_to_reach.map_or_else(
        || e.outcome.status.name().to_string(),
        |t| format!("reached at {t:.2} s"),
    )
}

/// The control panel: every run's staircase from t = 0, the input box marked.
fn control_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    runs: &[(&Experiment, RGBColor)],
    caption: &str,
) -> Result<(), PlotError> {
    let Some((first, _)) = runs.first() else {
        return Ok(());
    };
    let system = first.config.system.name();
    let u_max = first.config.model.u_max;
    let t_end = runs
        .iter()
        .filter_map(|(e, _)| e.rows.last().map(|r| r.t + e.config.dt))
        .fold(first.config.dt, f64::max);
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FONT, 18))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..t_end, (-1.2 * u_max)..(1.2 * u_max))
        .map_err(err)?;
    chart
        .configure_mesh()
        .light_line_style(GRID_LIGHT)
        .bold_line_style(GRID_BOLD)
        .x_desc("time t (s)")
        .y_desc(control_label(system))
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 15))
        .draw()
        .map_err(err)?;
    for bound in [-u_max, u_max] {
        chart
            .draw_series(LineSeries::new(
                [(0.0, bound), (t_end, bound)],
                BLACK.mix(0.35).stroke_width(1),
            ))
            .map_err(err)?;
    }
    for (e, colour) in runs {
        chart
            .draw_series(LineSeries::new(staircase(e), colour.stroke_width(2)))
            .map_err(err)?;
    }
    Ok(())
}

/// The state-plane chart of both figures: caption, the ranges, the mesh with its labels.
fn plane_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    caption: &str,
    (xl, yl): (&str, &str),
    xr: std::ops::Range<f64>,
    yr: std::ops::Range<f64>,
) -> Result<
    ChartContext<
        'a,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    PlotError,
> {
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FONT, 18))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(xr, yr)
        .map_err(err)?;
    chart
        .configure_mesh()
        .light_line_style(GRID_LIGHT)
        .bold_line_style(GRID_BOLD)
        .x_desc(xl)
        .y_desc(yl)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 15))
        .draw()
        .map_err(err)?;
    Ok(chart)
}

/// The FRS holding x_int at up to four replans, filled and outlined (one legend entry).
fn draw_frs<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    frs: &[&FrsSnapshot],
    items: &mut Vec<(String, RGBColor, Mark)>,
) -> Result<(), PlotError> {
    for (i, f) in frs.iter().enumerate() {
        let pts: Vec<(f64, f64)> = f.polygon.iter().map(|p| (p[0], p[1])).collect();
        chart
            .draw_series(std::iter::once(Polygon::new(
                pts.clone(),
                FRS.mix(0.22).filled(),
            )))
            .map_err(err)?;
        if i == 0 {
            items.push((
                format!("FRS holding x_int ({} replans)", frs.len()),
                FRS,
                Mark::Patch,
            ));
        }
        let mut closed = pts;
        if let Some(p) = closed.first().copied() {
            closed.push(p);
        }
        chart
            .draw_series(LineSeries::new(closed, FRS.stroke_width(1)))
            .map_err(err)?;
    }
    Ok(())
}

/// Headings of the Dubins car, about fifteen along the path, as marks `len` long.
fn draw_headings<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    rows: &[Row],
    len: f64,
) -> Result<(), PlotError> {
    let step = (rows.len() / 15).max(1);
    let marks: Vec<_> = rows.iter().step_by(step).collect();
    for q in &marks {
        let tip = (q.x[0] + len * q.x[2].cos(), q.x[1] + len * q.x[2].sin());
        chart
            .draw_series(std::iter::once(PathElement::new(
                [(q.x[0], q.x[1]), tip],
                HEADING.stroke_width(2),
            )))
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(Circle::new(tip, 3, HEADING.filled())))
            .map_err(err)?;
    }
    Ok(())
}

/// One run: the state plane with its overlays, and the control.
fn draw_run<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    e: &Experiment,
) -> Result<(), PlotError> {
    fonts();
    root.fill(&WHITE).map_err(err)?;
    let (panels, strip) = root.split_vertically(SIZE.1 - LEGEND_STRIP);
    let (left, right) = panels.split_horizontally(SIZE.0 * 53 / 100);
    let system = e.config.system.name();
    let (xl, yl) = state_labels(system);
    let rows = &e.rows;
    let frs = pick(&e.frs, 4);
    let (c, path) = target_and_path(e);
    let r = e.config.target_radius;
    let ball = circle(c, r);
    let traj: Vec<(f64, f64)> = rows.iter().map(|q| (q.x[0], q.x[1])).collect();
    let x_int: Vec<(f64, f64)> = rows
        .iter()
        .filter(|q| q.replan)
        .map(|q| (q.x_int[0], q.x_int[1]))
        .collect();
    let poly: Vec<(f64, f64)> = frs
        .iter()
        .flat_map(|f| f.polygon.iter().map(|p| (p[0], p[1])))
        .collect();
    let all = || {
        traj.iter()
            .chain(&x_int)
            .chain(&poly)
            .chain(&ball)
            .chain(&path)
    };
    let (mut xr, mut yr) = (range(all().map(|p| p.0)), range(all().map(|p| p.1)));
    if e.dim == 3 {
        (xr, yr) = equal_aspect(xr, yr, PLANE_AREA.0, PLANE_AREA.1);
    }
    let caption = format!("{system}: trajectory, {}", time_to_reach(e));
    let mut chart = plane_chart(&left, &caption, (xl, yl), xr.clone(), yr)?;
    let mut items: Vec<(String, RGBColor, Mark)> = Vec::new();
    draw_frs(&mut chart, &frs, &mut items)?;
    chart
        .draw_series(std::iter::once(Polygon::new(
            ball.clone(),
            TARGET.mix(0.3).filled(),
        )))
        .map_err(err)?;
    items.push((format!("target set (radius {r})"), TARGET, Mark::Patch));
    chart
        .draw_series(LineSeries::new(ball, TARGET.stroke_width(1)))
        .map_err(err)?;
    draw_path(&mut chart, &path, &mut items)?;
    chart
        .draw_series(LineSeries::new(traj.clone(), BLUE.stroke_width(2)))
        .map_err(err)?;
    items.push(("trajectory (dot: x0)".into(), BLUE, Mark::Line));
    if let Some(&p0) = traj.first() {
        chart
            .draw_series(std::iter::once(Circle::new(p0, 5, BLUE.filled())))
            .map_err(err)?;
    }
    if e.dim == 3 {
        draw_headings(&mut chart, rows, 0.04 * (xr.end - xr.start))?;
    }
    chart
        .draw_series(x_int.iter().map(|&p| Circle::new(p, 3, X_INT.filled())))
        .map_err(err)?;
    items.push((
        "intermediate targets x_int (replans)".into(),
        X_INT,
        Mark::Dot,
    ));
    if e.dim == 3 {
        items.push((
            "heading (a mark every 1/15 of the run)".into(),
            HEADING,
            Mark::Line,
        ));
    }
    control_panel(
        &right,
        &[(e, CONTROL)],
        "control u = -u_max sign(B^T grad V) (eq. 21)",
    )?;
    items.push(("control u".into(), CONTROL, Mark::Line));
    legend(&strip, &items)?;
    root.present().map_err(err)
}

/// Every policy of a scenario: trajectories in the state plane with the target, and controls.
fn draw_compare<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    runs: &[&Experiment],
) -> Result<(), PlotError> {
    fonts();
    root.fill(&WHITE).map_err(err)?;
    let Some(first) = runs.first() else {
        return root.present().map_err(err);
    };
    let (panels, strip) = root.split_vertically(SIZE.1 - LEGEND_STRIP);
    let (left, right) = panels.split_horizontally(SIZE.0 * 53 / 100);
    let system = first.config.system.name();
    let (xl, yl) = state_labels(system);
    let (c, path) = target_and_path(first);
    let r = first.config.target_radius;
    let ball = circle(c, r);
    let coloured: Vec<(&Experiment, RGBColor)> = runs
        .iter()
        .enumerate()
        .map(|(i, e)| (*e, COLOURS[i % COLOURS.len()]))
        .collect();
    let pts: Vec<(f64, f64)> = runs
        .iter()
        .flat_map(|e| e.rows.iter().map(|q| (q.x[0], q.x[1])))
        .collect();
    let (mut xr, mut yr) = (
        range(pts.iter().chain(&ball).chain(&path).map(|p| p.0)),
        range(pts.iter().chain(&ball).chain(&path).map(|p| p.1)),
    );
    if first.dim == 3 {
        (xr, yr) = equal_aspect(xr, yr, PLANE_AREA.0, PLANE_AREA.1);
    }
    let caption = format!("{system}: every policy");
    let mut chart = plane_chart(&left, &caption, (xl, yl), xr, yr)?;
    chart
        .draw_series(std::iter::once(Polygon::new(
            ball.clone(),
            TARGET.mix(0.3).filled(),
        )))
        .map_err(err)?;
    let mut items: Vec<(String, RGBColor, Mark)> =
        vec![(format!("target set (radius {r})"), TARGET, Mark::Patch)];
    chart
        .draw_series(LineSeries::new(ball, TARGET.stroke_width(1)))
        .map_err(err)?;
    draw_path(&mut chart, &path, &mut items)?;
    for (e, colour) in &coloured {
        let colour = *colour;
        chart
            .draw_series(LineSeries::new(
                e.rows.iter().map(|q| (q.x[0], q.x[1])),
                colour.stroke_width(2),
            ))
            .map_err(err)?;
        items.push((
            format!("{} ({})", e.policy, time_to_reach(e)),
            colour,
            Mark::Line,
        ));
    }
    control_panel(
        &right,
        &coloured,
        "control of every policy (zero-order hold)",
    )?;
    legend(&strip, &items)?;
    root.present().map_err(err)
}

/// Renders the run as an SVG document.
///
/// # Errors
/// [`PlotError::Draw`], plotters' error (none is expected: the drawing is into a string).
pub fn render(e: &Experiment) -> Result<String, PlotError> {
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, SIZE).into_drawing_area();
        draw_run(&root, e)?;
    }
    Ok(s)
}

/// Renders the run as an RGB pixel buffer of [`SIZE`] (3 bytes a pixel).
///
/// # Errors
/// [`PlotError::Draw`], plotters' error.
pub fn render_pixels(e: &Experiment) -> Result<Vec<u8>, PlotError> {
    let mut buf = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, SIZE).into_drawing_area();
        draw_run(&root, e)?;
    }
    Ok(buf)
}

/// The run as PNG bytes.
///
/// # Errors
/// [`PlotError::Draw`] for plotters' error, [`PlotError::BufferSize`] or
/// [`PlotError::Encode`] for the encoder's.
pub fn render_png(e: &Experiment) -> Result<Vec<u8>, PlotError> {
    png(render_pixels(e)?)
}

/// Encodes an RGB buffer of [`SIZE`] as PNG.
fn png(pixels: Vec<u8>) -> Result<Vec<u8>, PlotError> {
    let img = image::RgbImage::from_raw(SIZE.0, SIZE.1, pixels).ok_or(PlotError::BufferSize)?;
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageOutputFormat::Png)
        .map_err(PlotError::Encode)?;
    Ok(out.into_inner())
}

/// Renders several runs of one scenario (one per policy) as an SVG document, as in the paper's
/// Figs. 2 and 3.
///
/// # Errors
/// [`PlotError::Draw`], plotters' error.
pub fn render_compare(runs: &[&Experiment]) -> Result<String, PlotError> {
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, SIZE).into_drawing_area();
        draw_compare(&root, runs)?;
    }
    Ok(s)
}

/// [`render_compare`] as an RGB pixel buffer of [`SIZE`].
///
/// # Errors
/// [`PlotError::Draw`], plotters' error.
pub fn render_compare_pixels(runs: &[&Experiment]) -> Result<Vec<u8>, PlotError> {
    let mut buf = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, SIZE).into_drawing_area();
        draw_compare(&root, runs)?;
    }
    Ok(buf)
}

/// [`render_compare`] as PNG bytes.
///
/// # Errors
/// [`PlotError::Draw`] for plotters' error, [`PlotError::BufferSize`] or
/// [`PlotError::Encode`] for the encoder's.
pub fn render_compare_png(runs: &[&Experiment]) -> Result<Vec<u8>, PlotError> {
    png(render_compare_pixels(runs)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::simulate_policy;
    use zonoreach_contract::scenario::ScenarioConfig;
    use zonoreach_runtime::harness::PolicyChoice;

    fn run(name: &str, policy: PolicyChoice) -> Experiment {
        let cfg = ScenarioConfig::load(name, None, &[]).unwrap();
        simulate_policy(&cfg, policy).unwrap()
    }

    /// Pixels of `c` (within 24 of each channel: lines are anti-aliased).
    fn count(buf: &[u8], c: RGBColor) -> usize {
        buf.chunks(3)
            .filter(|p| {
                p.iter()
                    .zip([c.0, c.1, c.2])
                    .all(|(a, b)| a.abs_diff(b) <= 24)
            })
            .count()
    }

    fn check_pixels(buf: &[u8], what: &str) {
        assert_eq!(buf.len(), (SIZE.0 * SIZE.1 * 3) as usize, "{what}");
        let ink = buf.chunks(3).filter(|p| p != &[255, 255, 255]).count();
        let share = ink as f64 / f64::from(SIZE.0 * SIZE.1);
        // Not blank, not a filled rectangle: axes, grid, labels and data take a few per cent.
        assert!(
            (0.02..0.6).contains(&share),
            "{what}: {share} of the pixels inked"
        );
    }

    fn check_png(png: &[u8], what: &str) {
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{what}");
        let w = u32::from_be_bytes(png[16..20].try_into().unwrap());
        let h = u32::from_be_bytes(png[20..24].try_into().unwrap());
        assert_eq!((w, h), SIZE, "{what}");
    }

    #[test]
    fn every_figure_renders_to_a_png_of_its_size_with_its_data_on_it() {
        let di = run("double-integrator", PolicyChoice::ZonoReach);
        let dubins = run("dubins", PolicyChoice::ZonoReach);
        for (e, what) in [(&di, "double integrator"), (&dubins, "Dubins car")] {
            let buf = render_pixels(e).unwrap();
            check_pixels(&buf, what);
            // The trajectory, the control staircase and the x0 dot are drawn in their colours.
            assert!(count(&buf, BLUE) > 60, "{what}: trajectory");
            assert!(count(&buf, CONTROL) > 200, "{what}: control");
            check_png(&render_png(e).unwrap(), what);
            let svg = render(e).unwrap();
            assert!(
                svg.starts_with("<svg") && svg.contains("time t (s)"),
                "{what}"
            );
        }
        assert!(
            count(&render_pixels(&dubins).unwrap(), HEADING) > 50,
            "Dubins headings"
        );
        let tuned = run("double-integrator", PolicyChoice::TimeOptimal);
        let runs = [&di, &tuned];
        let buf = render_compare_pixels(&runs).unwrap();
        check_pixels(&buf, "compare");
        assert!(count(&buf, COLOURS[0]) > 200 && count(&buf, COLOURS[1]) > 200);
        check_png(&render_compare_png(&runs).unwrap(), "compare");
        let svg = render_compare(&runs).unwrap();
        assert!(svg.contains("zonoreach (reached at") && svg.contains("time-optimal"));
    }

    #[test]
    fn ticks_are_round_and_never_minus_zero() {
        assert_eq!(tick(&-0.0), "0");
        assert_eq!(tick(&-1e-9), "0");
        assert_eq!(tick(&0.30000000000000004), "0.3");
        assert_eq!(tick(&-1.5), "-1.5");
        assert_eq!(tick(&2.0), "2");
    }

    #[test]
    fn equal_aspect_makes_a_unit_as_long_on_both_axes() {
        let (x, y) = equal_aspect(0.0..2.0, 0.0..1.0, 400.0, 400.0);
        assert_eq!((x.end - x.start, y.end - y.start), (2.0, 2.0));
        assert_eq!(y.start, -0.5);
        let (x, y) = equal_aspect(0.0..1.0, 0.0..3.0, 600.0, 300.0);
        assert!(((x.end - x.start) / 600.0 - (y.end - y.start) / 300.0).abs() < 1e-12);
    }
}
