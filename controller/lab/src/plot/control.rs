//! The control panel: the command against time (zero-order hold) with the input bounds
//! +-u_max; for several policies, one small panel each, stacked on a shared time axis (a
//! baseline that switches 155 times then hides no other policy's signal).

use super::PlotError;
use super::encode::Area;
use super::style::{
    BOUND, Chart, SS, Stroke, chart, control_label, err, font, mesh, plot_dims, polyline, px,
    titled, width,
};
use crate::experiment::Experiment;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// One signal: the run, its line and, in a stack, the title of its panel.
pub(super) struct Signal<'a> {
    pub e: &'a Experiment,
    pub stroke: Stroke,
    pub title: String,
}

/// The input bounds' line, as drawn and in the legend.
pub(super) const BOUND_STROKE: Stroke = Stroke {
    colour: BOUND,
    width: 1.0,
    dash: Some((6.0, 4.0)),
};

/// The x and y label areas of a control panel (layout pixels).
const LABEL_AREAS: (f64, f64) = (44.0, 64.0);
/// In a stack: the y label area of each panel, the shared label's strip and a panel's title.
const STACK_Y_AREA: f64 = 46.0;
const STACK_LABEL: f64 = 20.0;
const STACK_TITLE: f64 = 17.0;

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

/// The end of the time axis: the longest run.
fn t_end(signals: &[Signal<'_>]) -> f64 {
    signals
        .iter()
        .filter_map(|s| s.e.rows.last().map(|r| r.t + s.e.config.dt))
        .fold(signals.first().map_or(1.0, |s| s.e.config.dt), f64::max)
}

/// The bounds and the staircase on a panel's chart.
fn signal<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    s: &Signal<'_>,
    t_end: f64,
) -> Result<(), PlotError> {
    let u_max = s.e.config.model.u_max;
    for b in [-u_max, u_max] {
        polyline(chart, &[(0.0, b), (t_end, b)], &BOUND_STROKE)?;
    }
    let line = Stroke {
        dash: None,
        width: s.stroke.width.min(2.0),
        ..s.stroke
    };
    polyline(chart, &staircase(s.e), &line)
}

/// The control panel(s) on `area` under `caption`: one panel for one signal, else a stack.
pub(super) fn draw(
    area: &Area<'_>,
    signals: &[Signal<'_>],
    caption: &str,
) -> Result<(), PlotError> {
    let Some(first) = signals.first() else {
        return Ok(());
    };
    let area = titled(area, caption)?;
    let t_end = t_end(signals);
    let u_max = first.e.config.model.u_max;
    let label = control_label(first.e.config.system.name());
    if let [only] = signals {
        let yr = (-1.2 * u_max)..(1.2 * u_max);
        let mut c = chart(&area, LABEL_AREAS, 0.0..t_end, yr)?;
        mesh(&mut c.configure_mesh())
            .x_desc("time t (s)")
            .y_desc(label)
            .draw()
            .map_err(err)?;
        return signal(&mut c, only, t_end);
    }
    stack(&area, signals, t_end, &label)
}

/// One small panel per signal, stacked, the time axis shared (labelled on the bottom one), the
/// control's label once at the left.
fn stack(
    area: &Area<'_>,
    signals: &[Signal<'_>],
    t_end: f64,
    label: &str,
) -> Result<(), PlotError> {
    let (strip, rest) = area.split_horizontally(px(STACK_LABEL));
    let (_, h) = plot_dims(&strip, (0.0, 0.0));
    let style = font(14.0)
        .transform(FontTransform::Rotate270)
        .pos(Pos::new(HPos::Center, VPos::Center));
    strip
        .draw(&Text::new(
            label.to_string(),
            (px(STACK_LABEL / 2.0), px(h / 2.0)),
            style,
        ))
        .map_err(err)?;
    let n = signals.len();
    let total = f64::from(rest.dim_in_pixel().1) / f64::from(SS);
    let each = (total - LABEL_AREAS.0) / n as f64;
    let breaks: Vec<i32> = (1..n).map(|i| px(each * i as f64)).collect();
    let panels = rest.split_by_breakpoints([] as [i32; 0], breaks);
    let u_max = signals[0].e.config.model.u_max;
    for (i, (s, panel)) in signals.iter().zip(&panels).enumerate() {
        let last = i + 1 == n;
        let (head, body) = panel.split_vertically(px(STACK_TITLE));
        panel_title(&head, s)?;
        let x_area = if last { LABEL_AREAS.0 } else { 0.0 };
        let yr = (-1.3 * u_max)..(1.3 * u_max);
        let mut c = chart(&body, (x_area, STACK_Y_AREA), 0.0..t_end, yr)?;
        let mut m = c.configure_mesh();
        mesh(&mut m).y_labels(3).label_style(font(11.0));
        if last {
            m.x_desc("time t (s)");
        }
        m.draw().map_err(err)?;
        signal(&mut c, s, t_end)?;
    }
    Ok(())
}

/// A stacked panel's title: a sample of the policy's line and its name.
fn panel_title(head: &Area<'_>, s: &Signal<'_>) -> Result<(), PlotError> {
    let (x, y) = (STACK_Y_AREA + 8.0, STACK_TITLE / 2.0 + 1.0);
    let sample = Stroke {
        width: s.stroke.width.min(2.0),
        dash: None,
        ..s.stroke
    };
    head.draw(&PathElement::new(
        [(px(x), px(y)), (px(x + 24.0), px(y))],
        sample.colour.stroke_width(width(sample.width)),
    ))
    .map_err(err)?;
    let style = font(12.0).pos(Pos::new(HPos::Left, VPos::Center));
    head.draw(&Text::new(s.title.clone(), (px(x + 30.0), px(y)), style))
        .map_err(err)
}
