//! `sweep.svg`: per policy the success rate and the mean excess over the minimum time
//! (horizontal bars, named by the policies' labels), and the distribution of the time to reach
//! (the share of runs in the target by time t, one step curve per policy in its colour, width
//! and dash, whose plateau is the success rate); for a 2-D system with more than one start, a
//! map of the starts per policy coloured by the time to reach (the median over seeds, a seed
//! that did not reach counting as infinite; a start whose median is infinite is marked with a
//! cross), under a colour bar with round ticks. Only the panels needed are laid out: a single
//! policy's map joins the top row.

use super::{PolicyStats, SweepPlan, SweepRow};
/// The figures' error, shared with [`crate::plot`].
pub use crate::plot::PlotError;
use crate::plot::style::{
    COLOURS, Chart, Item, Mark, Marker, RING, SS, chart, err, font, legend, legend_height, mesh,
    nice_ticks, plot_dims, policy_stroke_of, polyline, px, state_labels, text_width, tick, titled,
    width,
};
use crate::plot::{Area, Drawing, Figure, FigureArgs, Size, encode, png, svg};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::ops::Range;
use zonoreach_runtime::closed_loop::Status;

/// The width of the figure (pixels).
pub const WIDTH: u32 = 1200;
/// The height of the top row (bars and distribution).
const TOP: f64 = 380.0;
/// The height of one row of start maps.
const MAP_ROW: f64 = 330.0;
/// Start maps per row, at most.
const MAP_COLS: usize = 4;
/// The height of the colour bar strip.
const BAR_STRIP: f64 = 64.0;
/// Bars carry their figure as text up to this many policies (more would overlap; the table and
/// sweep.json have the figures).
const MAX_BAR_LABELS: usize = 10;
/// A start that did not reach.
const MISS: RGBColor = RGBColor(200, 30, 30);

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

/// `s` cut to at most `max` layout pixels at `size`, with an ellipsis where it was cut.
fn fit(s: &str, size: f64, max: f64) -> String {
    if text_width(s, size) <= max {
        return s.to_string();
    }
    let mut chars: Vec<char> = s.chars().collect();
    while !chars.is_empty() {
        chars.pop();
        let cut: String = chars.iter().collect::<String>() + "…";
        if text_width(&cut, size) <= max {
            return cut;
        }
    }
    "…".to_string()
}

/// Whether the map panels are drawn: a 2-D system and more than one start.
fn has_maps(plan: &SweepPlan) -> bool {
    plan.system.dim() == 2 && plan.starts.len() > 1
}

/// The rows and columns of the map grid: none, or a single map in the top row (0 rows), or
/// balanced rows of at most [`MAP_COLS`].
fn map_grid(plan: &SweepPlan) -> (usize, usize) {
    let n = plan.policies.len();
    if !has_maps(plan) || n < 2 {
        return (0, 0);
    }
    let rows = n.div_ceil(MAP_COLS);
    (rows, n.div_ceil(rows))
}

/// Whether any start of any policy did not reach (the cross is drawn and in the legend).
fn any_miss(plan: &SweepPlan, rows: &[SweepRow]) -> bool {
    has_maps(plan)
        && (0..plan.policies.len()).any(|p| medians(plan, rows, p).iter().any(|t| !t.is_finite()))
}

/// The legend: each policy's line (the distribution's; its bars are in its colour), and on a
/// figure with maps the target ring and, if drawn, the cross of a start that did not reach.
fn items(plan: &SweepPlan, rows: &[SweepRow]) -> Vec<Item> {
    let mut items: Vec<Item> = plan
        .policies
        .iter()
        .enumerate()
        .map(|(i, p)| {
            (
                Mark::Line(policy_stroke_of(i, plan.policies.len())),
                p.spec.label.clone(),
            )
        })
        .collect();
    if has_maps(plan) {
        items.push((
            Mark::Point(Marker::Ring),
            format!(
                "target set on the maps (radius {})",
                tick(&plan.target_radius)
            ),
        ));
        if any_miss(plan, rows) {
            items.push((
                Mark::Point(Marker::Cross(MISS)),
                "start that did not reach (median over seeds)".into(),
            ));
        }
    }
    items
}

/// The figure's height for `plan`.
#[must_use]
pub fn height(plan: &SweepPlan) -> u32 {
    let (map_rows, _) = map_grid(plan);
    let labels: Vec<Item> = plan
        .policies
        .iter()
        .enumerate()
        .map(|(i, p)| {
            (
                Mark::Line(policy_stroke_of(i, plan.policies.len())),
                p.spec.label.clone(),
            )
        })
        .collect();
    // The legend's height with the map entries it may have (the cross counted as drawn).
    let mut all = labels;
    if has_maps(plan) {
        all.push((Mark::Note, "target set on the maps (radius 0.000)".into()));
        all.push((
            Mark::Note,
            "start that did not reach (median over seeds)".into(),
        ));
    }
    let strip = if has_maps(plan) { BAR_STRIP } else { 0.0 };
    let h = TOP + legend_height(&all, f64::from(WIDTH)) + map_rows as f64 * MAP_ROW + strip;
    h.ceil() as u32
}

/// A bar chart with one bar per policy: its caption, x axis and end, and per policy the bar's
/// length (none: no bar drawn) and its label.
struct BarChart {
    caption: &'static str,
    x_desc: &'static str,
    top: f64,
    length: fn(&PolicyStats) -> Option<f64>,
    label: fn(f64, &PolicyStats) -> String,
}

impl BarChart {
    /// The success rate per policy.
    fn success() -> Self {
        Self {
            caption: "success rate per policy",
            x_desc: "runs that reached the target (%)",
            top: 100.0,
            length: |s| Some(100.0 * s.success_rate),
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
            * 1.1;
        Self {
            caption: "mean excess over the minimum time",
            x_desc: "reached runs: mean excess (%)",
            top,
            length: |s| s.mean_excess_pct,
            label: |h, _| format!("{h:.1} %"),
        }
    }
}

/// Black or white, whichever reads on `c`.
fn ink_on(c: RGBColor) -> RGBColor {
    let l = 0.299 * f64::from(c.0) + 0.587 * f64::from(c.1) + 0.114 * f64::from(c.2);
    if l > 150.0 { BLACK } else { WHITE }
}

/// Horizontal bars, the policies' names at their left (first policy on top), each bar's
/// figure inside its end (or after it when the bar is short).
fn bars(area: &Area<'_>, stats: &[PolicyStats], bar: &BarChart) -> Result<(), PlotError> {
    let area = titled(area, bar.caption)?;
    let n = stats.len().max(1);
    let (w, _) = plot_dims(&area, (0.0, 0.0));
    let longest = stats
        .iter()
        .map(|s| text_width(&s.policy, 13.0))
        .fold(0.0, f64::max);
    let y_area = (longest + 16.0).clamp(40.0, 0.42 * w);
    let mut c = chart(&area, (44.0, y_area), 0.0..bar.top, -0.5..(n as f64 - 0.5))?;
    mesh(&mut c.configure_mesh())
        .disable_y_mesh()
        .y_labels(0)
        .x_labels(6)
        .x_desc(bar.x_desc)
        .draw()
        .map_err(err)?;
    let slot = |i: usize| (n - 1 - i) as f64;
    // Bars at most 40 px thick, however few.
    let (_, plot_h) = plot_dims(&area, (44.0, y_area));
    let half = 0.32_f64.min(20.0 / (plot_h / n as f64));
    for (i, s) in stats.iter().enumerate() {
        let name = fit(&s.policy, 13.0, y_area - 14.0);
        text_at(
            &area,
            &c,
            (0.0, slot(i)),
            (-8.0, 0.0),
            &name,
            HPos::Right,
            BLACK,
        )?;
        let Some(h) = (bar.length)(s) else {
            text_at(
                &area,
                &c,
                (0.0, slot(i)),
                (5.0, 0.0),
                "none",
                HPos::Left,
                BLACK,
            )?;
            continue;
        };
        c.draw_series(std::iter::once(Rectangle::new(
            [(0.0, slot(i) - half), (h, slot(i) + half)],
            colour(i).filled(),
        )))
        .map_err(err)?;
        if stats.len() > MAX_BAR_LABELS {
            continue;
        }
        let label = (bar.label)(h, s);
        let (x0, _) = c.backend_coord(&(0.0, 0.0));
        let (x1, _) = c.backend_coord(&(h, 0.0));
        let room = f64::from(x1 - x0) / f64::from(SS);
        if room >= text_width(&label, 12.0) + 12.0 {
            text_at(
                &area,
                &c,
                (h, slot(i)),
                (-5.0, 0.0),
                &label,
                HPos::Right,
                ink_on(colour(i)),
            )?;
        } else {
            text_at(
                &area,
                &c,
                (h, slot(i)),
                (5.0, 0.0),
                &label,
                HPos::Left,
                BLACK,
            )?;
        }
    }
    Ok(())
}

/// Text on `area` at a data point of its chart, offset by `(dx, dy)` layout pixels, anchored
/// `h` and vertically centred (it may lie outside the plot, as the policies' names do).
fn text_at<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    c: &Chart<'_, DB>,
    at: (f64, f64),
    (dx, dy): (f64, f64),
    text: &str,
    h: HPos,
    ink: RGBColor,
) -> Result<(), PlotError> {
    let (x, y) = c.backend_coord(&at);
    let (ox, oy) = area.get_base_pixel();
    let style = font(12.0).color(&ink).pos(Pos::new(h, VPos::Center));
    area.draw(&Text::new(
        text.to_string(),
        (x - ox + px(dx), y - oy + px(dy)),
        style,
    ))
    .map_err(err)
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

fn distribution(area: &Area<'_>, plan: &SweepPlan, rows: &[SweepRow]) -> Result<(), PlotError> {
    let t_max = rows
        .iter()
        .filter(|r| r.status == Status::Reached)
        .filter_map(|r| r.time_to_reach_s)
        .fold(0.0, f64::max);
    let t_end = if t_max > 0.0 { t_max * 1.08 } else { 1.0 };
    let area = titled(area, "time to reach: runs in the target by time t")?;
    let mut c = chart(&area, (44.0, 64.0), 0.0..t_end, 0.0..105.0)?;
    mesh(&mut c.configure_mesh())
        .x_desc("time to reach t (s)")
        .y_desc("runs in the target by t (%)")
        .draw()
        .map_err(err)?;
    for p in 0..plan.policies.len() {
        let mine: Vec<&SweepRow> = rows.iter().filter(|r| r.policy_index == p).collect();
        let stroke = policy_stroke_of(p, plan.policies.len());
        polyline(&mut c, &cdf(&mine, t_end), &stroke)?;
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

/// What every map shares: the colour scale, the cell layout and the ranges.
struct MapScale {
    scale: (f64, f64),
    layout: Option<(f64, f64)>,
    xr: Range<f64>,
    yr: Range<f64>,
}

impl MapScale {
    fn of(plan: &SweepPlan, meds: &[Vec<f64>]) -> Self {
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
        let (px_, py_) = layout.unwrap_or((0.0, 0.0));
        Self {
            scale,
            layout,
            xr: axis_range(plan.starts.iter().map(|s| s[0]), px_),
            yr: axis_range(plan.starts.iter().map(|s| s[1]), py_),
        }
    }

    fn norm(&self, t: f64) -> f64 {
        let (lo, hi) = self.scale;
        if hi > lo { (t - lo) / (hi - lo) } else { 0.5 }
    }
}

fn map_panel(
    area: &Area<'_>,
    plan: &SweepPlan,
    p: usize,
    med: &[f64],
    m: &MapScale,
) -> Result<(), PlotError> {
    let (xl, yl) = state_labels(plan.system.name());
    let (w, _) = plot_dims(area, (0.0, 0.0));
    let caption = format!(
        "{}: time to reach from each start",
        plan.policies[p].spec.label
    );
    let area = titled(area, &fit(&caption, 16.0, w - 10.0))?;
    let mut chart = chart(&area, (40.0, 54.0), m.xr.clone(), m.yr.clone())?;
    mesh(&mut chart.configure_mesh())
        .disable_mesh()
        .x_labels(5)
        .y_labels(5)
        .x_desc(xl)
        .y_desc(yl)
        .label_style(font(11.0))
        .axis_desc_style(font(13.0))
        .draw()
        .map_err(err)?;
    let mut misses = Vec::new();
    for (s, &t) in plan.starts.iter().zip(med) {
        let (x, y) = (s[0], s[1]);
        let fill = if t.is_finite() {
            viridis(m.norm(t))
        } else {
            misses.push((x, y));
            RGBColor(250, 250, 250)
        };
        match m.layout {
            Some((hx, hy)) => chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(x - hx, y - hy), (x + hx, y + hy)],
                    fill.filled(),
                )))
                .map(|_| ())
                .map_err(err)?,
            None if t.is_finite() => {
                crate::plot::style::markers(&chart, Marker::Dot(fill, 4.0), &[(x, y)])?;
            }
            None => {}
        }
    }
    crate::plot::style::markers(&chart, Marker::Cross(MISS), &misses)?;
    // The target ball, where it lies inside the panel (a moving target's: where it is at t = 0).
    let c = &plan.policies[p].config.target;
    let r = plan.policies[p].config.target_radius;
    let (xr, yr) = (&m.xr, &m.yr);
    if xr.start <= c[0] - r && c[0] + r <= xr.end && yr.start <= c[1] - r && c[1] + r <= yr.end {
        let ring: Vec<(f64, f64)> = (0..=96)
            .map(|i| {
                let a = std::f64::consts::TAU * f64::from(i) / 96.0;
                (c[0] + r * a.cos(), c[1] + r * a.sin())
            })
            .collect();
        for s in &RING {
            polyline(&mut chart, &ring, s)?;
        }
    }
    Ok(())
}

/// The colour bar: the viridis gradient over the maps' times with four to six round ticks,
/// and its description.
fn colour_bar(area: &Area<'_>, scale: (f64, f64), seeds: usize) -> Result<(), PlotError> {
    let (x0, y0, w, h) = (80.0, 12.0, 420.0, 14.0);
    let steps = px(w);
    for i in 0..steps {
        let c = viridis(f64::from(i) / f64::from(steps - 1));
        // Two units wide, one apart: no seam shows between neighbours.
        let x = px(x0) + i;
        area.draw(&Rectangle::new(
            [(x, px(y0)), (x + 2, px(y0 + h))],
            c.filled(),
        ))
        .map_err(err)?;
    }
    let (lo, hi) = scale;
    let at = |t: f64| {
        if hi > lo {
            x0 + w * (t - lo) / (hi - lo)
        } else {
            x0 + w / 2.0
        }
    };
    let ticks = if hi > lo {
        nice_ticks(lo, hi)
    } else {
        vec![lo]
    };
    let style = font(12.0).pos(Pos::new(HPos::Center, VPos::Top));
    for t in ticks {
        let x = px(at(t));
        area.draw(&PathElement::new(
            [(x, px(y0 + h)), (x, px(y0 + h + 5.0))],
            BLACK.stroke_width(width(1.0)),
        ))
        .map_err(err)?;
        area.draw(&Text::new(tick(&t), (x, px(y0 + h + 7.0)), style.clone()))
            .map_err(err)?;
    }
    let what = if seeds > 1 {
        format!("time to reach (s), median over {seeds} seeds")
    } else {
        "time to reach (s)".to_string()
    };
    let style = font(13.0).pos(Pos::new(HPos::Left, VPos::Center));
    area.draw(&Text::new(
        what,
        (px(x0 + w + 16.0), px(y0 + h / 2.0)),
        style,
    ))
    .map_err(err)
}

/// A sweep's figure: its plan, rows and per-policy figures.
pub struct SweepFigure<'a> {
    /// The plan.
    pub plan: &'a SweepPlan,
    /// Its rows.
    pub rows: &'a [SweepRow],
    /// Its per-policy figures.
    pub stats: &'a [PolicyStats],
}

impl Drawing for SweepFigure<'_> {
    fn natural_size(&self) -> Size {
        Size::new(WIDTH, height(self.plan))
    }

    fn draw(&self, root: &Area<'_>, layout: Size) -> Result<(), PlotError> {
        let (plan, rows) = (self.plan, self.rows);
        let items = items(plan, rows);
        let legend_h = legend_height(&items, f64::from(layout.width));
        let (map_rows, cols) = map_grid(plan);
        let strip = if has_maps(plan) { BAR_STRIP } else { 0.0 };
        // Extra height (a taller size than the natural one) goes to the panels.
        let fixed = legend_h + strip;
        let natural = TOP + map_rows as f64 * MAP_ROW;
        let k = ((f64::from(layout.height) - fixed) / natural).max(0.1);
        let (top, rest) = root.split_vertically(px(TOP * k));
        let (legend_area, rest) = rest.split_vertically(px(legend_h));
        let meds: Vec<Vec<f64>> = (0..plan.policies.len())
            .map(|p| medians(plan, rows, p))
            .collect();
        let scale = MapScale::of(plan, &meds);
        self.top_row(&top, layout, &meds, &scale)?;
        legend(&legend_area, &items)?;
        if !has_maps(plan) {
            return Ok(());
        }
        let (grid, bar) = rest.split_vertically(px(map_rows as f64 * MAP_ROW * k));
        if map_rows > 0 {
            let h_breaks: Vec<i32> = (1..cols)
                .map(|c| px(f64::from(layout.width) * c as f64 / cols as f64))
                .collect();
            let v_breaks: Vec<i32> = (1..map_rows).map(|r| px(MAP_ROW * k * r as f64)).collect();
            let cells = grid.split_by_breakpoints(h_breaks, v_breaks);
            for (p, med) in meds.iter().enumerate() {
                map_panel(&cells[p], plan, p, med, &scale)?;
            }
        }
        colour_bar(&bar, scale.scale, plan.seeds.len())
    }
}

impl SweepFigure<'_> {
    /// The top row: the bars and the distribution, and a single policy's map.
    fn top_row(
        &self,
        top: &Area<'_>,
        layout: Size,
        meds: &[Vec<f64>],
        scale: &MapScale,
    ) -> Result<(), PlotError> {
        let w = f64::from(layout.width);
        let single_map = has_maps(self.plan) && self.plan.policies.len() == 1;
        let shares: &[f64] = if single_map {
            &[0.22, 0.22, 0.28, 0.28]
        } else {
            &[0.3, 0.3, 0.4]
        };
        let mut at = 0.0;
        let breaks: Vec<i32> = shares[..shares.len() - 1]
            .iter()
            .map(|s| {
                at += s * w;
                px(at)
            })
            .collect();
        let panels = top.split_by_breakpoints(breaks, [] as [i32; 0]);
        bars(&panels[0], self.stats, &BarChart::success())?;
        bars(&panels[1], self.stats, &BarChart::excess(self.stats))?;
        distribution(&panels[2], self.plan, self.rows)?;
        if single_map {
            map_panel(&panels[3], self.plan, 0, &meds[0], scale)?;
        }
        Ok(())
    }
}

/// The sweep's figure as a file in `args`' format and size.
///
/// # Errors
/// As [`crate::plot::encode`].
pub fn figure(
    plan: &SweepPlan,
    rows: &[SweepRow],
    stats: &[PolicyStats],
    args: &FigureArgs,
) -> Result<Figure, PlotError> {
    encode(&SweepFigure { plan, rows, stats }, args)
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
    svg(&SweepFigure { plan, rows, stats }, None)
}

/// `sweep.png`: [`render`] rasterised with the shipped DejaVu Sans.
///
/// # Errors
/// [`PlotError::Draw`], [`PlotError::Svg`] or [`PlotError::Png`] (none is expected).
pub fn render_png(
    plan: &SweepPlan,
    rows: &[SweepRow],
    stats: &[PolicyStats],
) -> Result<Vec<u8>, PlotError> {
    png(&render(plan, rows, stats)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::tests::{count, png_size, sweep, sweep_with};

    const GRID: &str = "grid:-0.6,0.6,3;-0.6,0.6,3";

    #[test]
    fn the_bars_and_maps_are_named_by_the_policies() {
        let (plan, report, rows) = sweep(GRID, &["zonoreach", "time-optimal", "mpc"]);
        let svg = render(&plan, &rows, &report.per_policy).unwrap();
        for p in ["zonoreach", "time-optimal", "mpc"] {
            // The name by each of the two bars, in the legend, over its map.
            let n = svg.matches(&format!(">\n{p}\n<")).count();
            assert_eq!(n, 3, "{p}");
            assert!(
                svg.contains(&format!("{p}: time to reach from each start")),
                "{p}"
            );
        }
        assert!(!svg.contains(">\n#1") && !svg.contains("legend below"));
        assert!(
            !svg.contains("did not reach"),
            "every start reached: no cross listed"
        );
        let size = Size::new(WIDTH, height(&plan));
        assert_eq!(
            png_size(&render_png(&plan, &rows, &report.per_policy).unwrap()),
            size
        );
        let (buf, got) = crate::plot::rgb(&svg).unwrap();
        assert_eq!(got, size);
        for p in 0..3 {
            assert!(count(&buf, colour(p)) > 500, "policy {p}'s bars and line");
        }
    }

    #[test]
    fn one_policy_lays_out_its_map_in_the_top_row() {
        let (one, report, rows) = sweep(GRID, &["zonoreach"]);
        let (three, _, _) = sweep(GRID, &["zonoreach", "time-optimal", "mpc"]);
        assert_eq!(map_grid(&one), (0, 0));
        assert_eq!(map_grid(&three), (1, 3));
        assert!(
            height(&one) + 300 < height(&three),
            "no map row for one policy"
        );
        let svg = render(&one, &rows, &report.per_policy).unwrap();
        assert_eq!(svg.matches("time to reach from each start").count(), 1);
        let (buf, size) = crate::plot::rgb(&svg).unwrap();
        // The right quarter of the top row holds the map: viridis cells, not white.
        let w = size.width as usize;
        let inked = (60..300)
            .flat_map(|y| (w * 3 / 4 + 40..w - 20).map(move |x| (y, x)))
            .filter(|&(y, x)| buf[3 * (y * w + x)..3 * (y * w + x) + 3] != [255, 255, 255])
            .count();
        assert!(
            inked > 20_000,
            "the map fills the top row's last panel: {inked}"
        );
    }

    #[test]
    fn starts_that_did_not_reach_are_crossed_and_listed() {
        let (plan, report, rows) = sweep_with(GRID, &["zonoreach"], &["time_limit=0.6"]);
        assert!(rows.iter().any(|r| r.status != Status::Reached));
        let svg = render(&plan, &rows, &report.per_policy).unwrap();
        assert!(svg.contains("start that did not reach"));
        let crosses = svg.matches("stroke=\"#C81E1E\"").count();
        assert!(
            crosses >= 2 * 2 + 2,
            "two strokes a cross, on the map and in the legend"
        );
    }

    #[test]
    fn the_colour_bar_has_round_ticks() {
        let (plan, report, rows) = sweep(GRID, &["zonoreach"]);
        let meds = medians(&plan, &rows, 0);
        let m = MapScale::of(&plan, &[meds]);
        let ticks = nice_ticks(m.scale.0, m.scale.1);
        assert!((4..=6).contains(&ticks.len()), "{ticks:?}");
        let svg = render(&plan, &rows, &report.per_policy).unwrap();
        for t in ticks {
            assert!(svg.contains(&format!(">\n{}\n<", tick(&t))), "{t}");
        }
    }
}
