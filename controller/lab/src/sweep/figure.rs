//! `sweep.svg`: per policy the success rate and the mean excess over the minimum time (bars),
//! and the distribution of the time to reach
//! (the share of runs in the target by time t, one step curve per policy, whose plateau is the
//! success rate); for a 2-D system with more than one start, a map of the starts per policy
//! coloured by the time to reach (the median over seeds, a seed that did not reach counting as
//! infinite; a start whose median is infinite is marked with a cross).

use super::{PolicyStats, SweepPlan, SweepRow};
/// The figures' error, shared with [`crate::plot`].
pub use crate::plot::PlotError;
use crate::plot::{COLOURS, FONT, GRID_BOLD, GRID_LIGHT, TARGET, err, fonts, state_labels, tick};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::ops::Range;
use zonoreach_runtime::closed_loop::Status;

/// The width of the figure (pixels).
pub const WIDTH: u32 = 1200;
/// The height of the top row (bars and distribution).
const TOP: u32 = 380;
/// The height of one row of start maps.
const MAP_ROW: u32 = 330;
/// Start maps per row.
const MAP_COLS: usize = 4;
/// The height of the colour bar strip.
const BAR_STRIP: u32 = 56;
/// Bars carry their figure as text up to this many policies (more would overlap; the table and
/// sweep.json have the figures).
const MAX_BAR_LABELS: usize = 10;
/// Legend rows are this tall.
const LEGEND_ROW: u32 = 20;

/// Viridis at five stops (perceptually uniform, readable in grey).
const VIRIDIS: [(u8, u8, u8); 5] = [
    (68, 1, 84),
    (59, 82, 139),
    (33, 145, 140),
    (94, 201, 98),
    (253, 231, 37),
];

/// The colour of `t` in [0, 1] on the viridis scale.
fn viridis(t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0) * (VIRIDIS.len() - 1) as f64;
    let i = (t.floor() as usize).min(VIRIDIS.len() - 2);
    let f = t - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let mix = |x: u8, y: u8| (f64::from(x) + (f64::from(y) - f64::from(x)) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

fn colour(p: usize) -> RGBColor {
    COLOURS[p % COLOURS.len()]
}

/// The legend: one entry per policy, "#i label", in rows as wide as the figure allows; the
/// number of rows.
fn legend_rows(labels: &[String]) -> Vec<Vec<usize>> {
    let mut rows: Vec<Vec<usize>> = vec![Vec::new()];
    let mut x = 80_usize;
    for (i, l) in labels.iter().enumerate() {
        let width = 34 + 7 * (l.chars().count() + 4);
        if x + width > WIDTH as usize - 20 && rows.last().is_some_and(|r| !r.is_empty()) {
            rows.push(Vec::new());
            x = 80;
        }
        if let Some(r) = rows.last_mut() {
            r.push(i);
        }
        x += width + 14;
    }
    rows
}

fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    labels: &[String],
) -> Result<(), PlotError> {
    let mut y = 12_i32;
    for row in legend_rows(labels) {
        let mut x = 80_i32;
        for i in row {
            let text = format!("#{} {}", i + 1, labels[i]);
            let width = 34 + 7 * i32::try_from(text.chars().count()).unwrap_or(100);
            area.draw(&Rectangle::new(
                [(x + 2, y - 6), (x + 20, y + 6)],
                colour(i).filled(),
            ))
            .map_err(err)?;
            area.draw(&Text::new(text, (x + 28, y - 7), (FONT, 13)))
                .map_err(err)?;
            x += width + 14;
        }
        y += LEGEND_ROW as i32;
    }
    Ok(())
}

/// Whether the map panels are drawn: a 2-D system and more than one start.
fn has_maps(plan: &SweepPlan) -> bool {
    plan.system.dim() == 2 && plan.starts.len() > 1
}

/// The figure's height for `plan`.
#[must_use]
pub fn height(plan: &SweepPlan) -> u32 {
    let labels: Vec<String> = plan.policies.iter().map(|p| p.spec.label.clone()).collect();
    let legend = 10 + LEGEND_ROW * legend_rows(&labels).len() as u32;
    let maps = if has_maps(plan) {
        let rows = plan.policies.len().div_ceil(MAP_COLS) as u32;
        rows * MAP_ROW + BAR_STRIP
    } else {
        0
    };
    TOP + legend + maps
}

/// A bar chart with one bar per policy: its caption, y axis and top, and per policy the bar's
/// height (none: no bar drawn) and the label above it.
struct BarChart {
    caption: &'static str,
    y_desc: &'static str,
    top: f64,
    /// How far above its bar a label is drawn.
    label_dy: f64,
    height: fn(&PolicyStats) -> Option<f64>,
    label: fn(f64, &PolicyStats) -> String,
}

impl BarChart {
    /// The success rate per policy.
    fn success() -> Self {
        Self {
            caption: "success rate per policy",
            y_desc: "runs that reached the target (%)",
            top: 110.0,
            label_dy: 7.0,
            height: |s| Some(100.0 * s.success_rate),
            label: |h, s| format!("{h:.1} % of {}", s.runs),
        }
    }

    /// The mean excess of the time to reach over the minimum time per policy (none drawn for a
    /// policy without a reached run that has a minimum time).
    fn excess(stats: &[PolicyStats]) -> Self {
        let top = stats
            .iter()
            .filter_map(|s| s.mean_excess_pct)
            .fold(1.0_f64, f64::max)
            * 1.2;
        Self {
            caption: "mean excess over the minimum time",
            y_desc: "reached runs: mean excess (%)",
            top,
            label_dy: top * 0.04,
            height: |s| s.mean_excess_pct,
            label: |h, _| format!("{h:.1} %"),
        }
    }
}

fn bars<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    stats: &[PolicyStats],
    bar_chart: &BarChart,
) -> Result<(), PlotError> {
    let n = stats.len();
    let mut chart = ChartBuilder::on(area)
        .caption(bar_chart.caption, (FONT, 18))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(-0.5..(n as f64 - 0.5), 0.0..bar_chart.top)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .light_line_style(GRID_LIGHT)
        .bold_line_style(GRID_BOLD)
        .x_labels(n.max(1))
        .x_label_formatter(&|v: &f64| {
            let i = v.round();
            if (v - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < n {
                format!("#{}", i as usize + 1)
            } else {
                String::new()
            }
        })
        .y_label_formatter(&tick)
        .x_desc("policy (legend below)")
        .y_desc(bar_chart.y_desc)
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 15))
        .draw()
        .map_err(err)?;
    for (i, s) in stats.iter().enumerate() {
        let x = i as f64;
        let Some(h) = (bar_chart.height)(s) else {
            continue;
        };
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(x - 0.35, 0.0), (x + 0.35, h)],
                colour(i).filled(),
            )))
            .map_err(err)?;
        if n > MAX_BAR_LABELS {
            continue;
        }
        chart
            .draw_series(std::iter::once(Text::new(
                (bar_chart.label)(h, s),
                (x - 0.3, h + bar_chart.label_dy),
                (FONT, 12),
            )))
            .map_err(err)?;
    }
    Ok(())
}

/// The share of runs in the target by time t: (t, %) corners of the step curve, to `t_end`.
fn cdf(rows: &[&SweepRow], t_end: f64) -> Vec<(f64, f64)> {
    let mut times: Vec<f64> = rows
        .iter()
        .filter(|r| r.status == Status::Reached)
        .filter_map(|r| r.time_to_reach_s)
        .collect();
    times.sort_by(f64::total_cmp);
    let n = rows.len().max(1) as f64;
    let mut pts = vec![(0.0, 0.0)];
    for (i, t) in times.iter().enumerate() {
        pts.push((*t, 100.0 * i as f64 / n));
        pts.push((*t, 100.0 * (i + 1) as f64 / n));
    }
    pts.push((t_end, 100.0 * times.len() as f64 / n));
    pts
}

fn distribution<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    plan: &SweepPlan,
    rows: &[SweepRow],
) -> Result<(), PlotError> {
    let t_max = rows
        .iter()
        .filter(|r| r.status == Status::Reached)
        .filter_map(|r| r.time_to_reach_s)
        .fold(0.0, f64::max);
    let t_end = if t_max > 0.0 { t_max * 1.08 } else { 1.0 };
    let mut chart = ChartBuilder::on(area)
        .caption("time to reach: runs in the target by time t", (FONT, 18))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..t_end, 0.0..105.0)
        .map_err(err)?;
    chart
        .configure_mesh()
        .light_line_style(GRID_LIGHT)
        .bold_line_style(GRID_BOLD)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .x_desc("time to reach t (s)")
        .y_desc("runs in the target by t (%)")
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 15))
        .draw()
        .map_err(err)?;
    for p in 0..plan.policies.len() {
        let mine: Vec<&SweepRow> = rows.iter().filter(|r| r.policy_index == p).collect();
        chart
            .draw_series(LineSeries::new(
                cdf(&mine, t_end),
                colour(p).stroke_width(2),
            ))
            .map_err(err)?;
    }
    Ok(())
}

/// The median over seeds of each start's time to reach for policy `p` (a seed that did not
/// reach counts as infinite), indexed by start.
fn medians(plan: &SweepPlan, rows: &[SweepRow], p: usize) -> Vec<f64> {
    let mut per: Vec<Vec<f64>> = vec![Vec::new(); plan.starts.len()];
    for r in rows.iter().filter(|r| r.policy_index == p) {
        let t = match (r.status, r.time_to_reach_s) {
            (Status::Reached, Some(t)) => t,
            _ => f64::INFINITY,
        };
        per[r.start_index].push(t);
    }
    per.into_iter()
        .map(|mut v| {
            if v.is_empty() {
                return f64::INFINITY;
            }
            v.sort_by(f64::total_cmp);
            let n = v.len();
            if n % 2 == 1 {
                v[n / 2]
            } else {
                0.5 * (v[n / 2 - 1] + v[n / 2])
            }
        })
        .collect()
}

/// Half the smallest gap between the distinct values of one axis (half the range's 5 % when
/// there is one value).
fn half_cell(values: &mut Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    values.dedup();
    let gap = values
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min);
    if gap.is_finite() && gap > 0.0 {
        gap / 2.0
    } else {
        0.05
    }
}

/// How the starts are drawn: cells of (half-width, half-height) when they are a full product
/// of their distinct axis values (a grid, lists), else dots.
fn cells(starts: &[Vec<f64>]) -> Option<(f64, f64)> {
    let mut xs: Vec<f64> = starts.iter().map(|s| s[0]).collect();
    let mut ys: Vec<f64> = starts.iter().map(|s| s[1]).collect();
    let (hx, hy) = (half_cell(&mut xs), half_cell(&mut ys));
    let mut distinct: Vec<(u64, u64)> = starts
        .iter()
        .map(|s| (s[0].to_bits(), s[1].to_bits()))
        .collect();
    distinct.sort_unstable();
    distinct.dedup();
    (xs.len() * ys.len() == distinct.len()).then_some((hx, hy))
}

fn axis_range(v: impl Iterator<Item = f64>, pad: f64) -> Range<f64> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in v {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    let pad = pad.max((hi - lo) * 0.03).max(1e-3);
    (lo - pad)..(hi + pad)
}

#[allow(clippy::too_many_arguments)]
fn map_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    plan: &SweepPlan,
    p: usize,
    med: &[f64],
    scale: (f64, f64),
    layout: Option<(f64, f64)>,
    xr: Range<f64>,
    yr: Range<f64>,
) -> Result<(), PlotError> {
    let (xl, yl) = state_labels(plan.system.name());
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!("#{}: time to reach from each start", p + 1),
            (FONT, 15),
        )
        .margin(10)
        .x_label_area_size(38)
        .y_label_area_size(52)
        .build_cartesian_2d(xr.clone(), yr.clone())
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(5)
        .y_labels(5)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .x_desc(xl)
        .y_desc(yl)
        .label_style((FONT, 11))
        .axis_desc_style((FONT, 12))
        .draw()
        .map_err(err)?;
    let (lo, hi) = scale;
    let norm = |t: f64| if hi > lo { (t - lo) / (hi - lo) } else { 0.5 };
    for (s, &t) in plan.starts.iter().zip(med) {
        let (x, y) = (s[0], s[1]);
        match layout {
            Some((hx, hy)) => {
                let style = if t.is_finite() {
                    viridis(norm(t)).filled()
                } else {
                    RGBColor(250, 250, 250).filled()
                };
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(x - hx, y - hy), (x + hx, y + hy)],
                        style,
                    )))
                    .map_err(err)?;
            }
            None if t.is_finite() => {
                chart
                    .draw_series(std::iter::once(Circle::new(
                        (x, y),
                        4,
                        viridis(norm(t)).filled(),
                    )))
                    .map_err(err)?;
            }
            None => {}
        }
        if !t.is_finite() {
            chart
                .draw_series(std::iter::once(Cross::new(
                    (x, y),
                    4,
                    RGBColor(200, 30, 30).stroke_width(2),
                )))
                .map_err(err)?;
        }
    }
    // The target ball, where it lies inside the panel (a moving target's: where it is at t = 0).
    let c = &plan.policies[p].config.target;
    let r = plan.policies[p].config.target_radius;
    if xr.start <= c[0] - r && c[0] + r <= xr.end && yr.start <= c[1] - r && c[1] + r <= yr.end {
        let ring: Vec<(f64, f64)> = (0..=96)
            .map(|i| {
                let a = std::f64::consts::TAU * f64::from(i) / 96.0;
                (c[0] + r * a.cos(), c[1] + r * a.sin())
            })
            .collect();
        chart
            .draw_series(LineSeries::new(ring, TARGET.stroke_width(2)))
            .map_err(err)?;
    }
    Ok(())
}

fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    scale: (f64, f64),
    seeds: usize,
) -> Result<(), PlotError> {
    let (x0, y0, w, h) = (80_i32, 14_i32, 360_i32, 14_i32);
    for i in 0..w {
        let c = viridis(f64::from(i) / f64::from(w - 1));
        area.draw(&Rectangle::new(
            [(x0 + i, y0), (x0 + i + 1, y0 + h)],
            c.filled(),
        ))
        .map_err(err)?;
    }
    let what = if seeds > 1 {
        format!("time to reach (s), median over {seeds} seeds")
    } else {
        "time to reach (s)".to_string()
    };
    for (x, text) in [
        (x0, format!("{:.3}", scale.0)),
        (x0 + w - 40, format!("{:.3}", scale.1)),
    ] {
        area.draw(&Text::new(text, (x, y0 + h + 4), (FONT, 12)))
            .map_err(err)?;
    }
    area.draw(&Text::new(what, (x0 + w + 16, y0), (FONT, 13)))
        .map_err(err)?;
    let xc = x0 + w + 380;
    area.draw(&Cross::new(
        (xc, y0 + h / 2),
        4,
        RGBColor(200, 30, 30).stroke_width(2),
    ))
    .map_err(err)?;
    area.draw(&Text::new(
        "not reached (median over seeds)",
        (xc + 12, y0),
        (FONT, 13),
    ))
    .map_err(err)?;
    Ok(())
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    plan: &SweepPlan,
    rows: &[SweepRow],
    stats: &[PolicyStats],
) -> Result<(), PlotError> {
    fonts();
    root.fill(&WHITE).map_err(err)?;
    let labels: Vec<String> = plan.policies.iter().map(|p| p.spec.label.clone()).collect();
    let (top, rest) = root.split_vertically(TOP);
    let (left, right) = top.split_horizontally(WIDTH * 30 / 100);
    let (middle, right) = right.split_horizontally(WIDTH * 30 / 100);
    bars(&left, stats, &BarChart::success())?;
    bars(&middle, stats, &BarChart::excess(stats))?;
    distribution(&right, plan, rows)?;
    let legend_h = 10 + LEGEND_ROW * legend_rows(&labels).len() as u32;
    let (legend, maps) = rest.split_vertically(legend_h);
    draw_legend(&legend, &labels)?;
    if has_maps(plan) {
        let meds: Vec<Vec<f64>> = (0..plan.policies.len())
            .map(|p| medians(plan, rows, p))
            .collect();
        let finite = meds.iter().flatten().copied().filter(|t| t.is_finite());
        let scale = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), t| {
            (a.min(t), b.max(t))
        });
        let scale = if scale.0.is_finite() {
            scale
        } else {
            (0.0, 1.0)
        };
        let layout = cells(&plan.starts);
        let (px, py) = layout.unwrap_or((0.0, 0.0));
        let xr = axis_range(plan.starts.iter().map(|s| s[0]), px);
        let yr = axis_range(plan.starts.iter().map(|s| s[1]), py);
        let n_rows = plan.policies.len().div_ceil(MAP_COLS) as u32;
        let (grid, bar) = maps.split_vertically(n_rows * MAP_ROW);
        let cols = plan.policies.len().min(MAP_COLS);
        let panel_w = WIDTH / cols as u32;
        for (p, med) in meds.iter().enumerate() {
            let (r, c) = ((p / MAP_COLS) as u32, (p % MAP_COLS) as u32);
            let cell = grid.clone().shrink(
                (c * panel_w, r * MAP_ROW),
                (panel_w.min(MAP_ROW + 60), MAP_ROW),
            );
            map_panel(&cell, plan, p, med, scale, layout, xr.clone(), yr.clone())?;
        }
        colour_bar(&bar, scale, plan.seeds.len())?;
    }
    root.present().map_err(err)
}

/// `sweep.svg` of a sweep: its plan, rows and per-policy figures.
///
/// # Errors
/// [`PlotError::Draw`], plotters' error (none is expected: the drawing is into a string).
pub fn render(
    plan: &SweepPlan,
    rows: &[SweepRow],
    stats: &[PolicyStats],
) -> Result<String, PlotError> {
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, (WIDTH, height(plan))).into_drawing_area();
        draw(&root, plan, rows, stats)?;
    }
    Ok(s)
}

/// `sweep.png`: [`render`] as PNG bytes, drawn with the shipped DejaVu Sans.
///
/// # Errors
/// [`PlotError::Draw`] for plotters' error, [`PlotError::BufferSize`] or
/// [`PlotError::Encode`] for the encoder's.
pub fn render_png(
    plan: &SweepPlan,
    rows: &[SweepRow],
    stats: &[PolicyStats],
) -> Result<Vec<u8>, PlotError> {
    let size = (WIDTH, height(plan));
    let mut buf = vec![0u8; (size.0 as usize) * (size.1 as usize) * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        draw(&root, plan, rows, stats)?;
    }
    let img = image::RgbImage::from_raw(size.0, size.1, buf).ok_or(PlotError::BufferSize)?;
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageOutputFormat::Png)
        .map_err(PlotError::Encode)?;
    Ok(out.into_inner())
}
