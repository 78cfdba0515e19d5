//! The figure of one run: the state plane (FRS, target, trajectory, intermediate targets, the
//! Dubins car's heading arrows, the start) and the control, with one legend.

use super::control::{self, BOUND_STROKE, Signal};
use super::encode::{Area, Drawing, Size};
use super::plane::{self, Target};
use super::style::{
    CONTROL, Chart, FRS, HEADING, Item, Mark, Marker, Stroke, TRAJ, X_INT, draw_marker, err,
    legend, legend_height, markers, polyline, range, short,
};
use super::{PlotError, SIZE};
use crate::experiment::Experiment;
use plotters::prelude::*;
use zonoreach_runtime::closed_loop::Status;
use zonoreach_runtime::trajectory::FrsSnapshot;

/// The FRS drawn: at most this many replans, evenly spread over the run.
const FRS_SHOWN: usize = 4;
/// An FRS smaller than this share of the plane's span on both axes is not drawn (it would be
/// a dot under the trajectory).
const FRS_MIN_SHARE: f64 = 0.01;
/// The FRS's translucent fill, as drawn and in the legend.
const FRS_ALPHA: f64 = 0.22;
/// Heading arrows along the Dubins car's path, evenly spaced by arc length.
const ARROWS: usize = 12;

/// One run's figure.
pub struct RunFigure<'a>(pub &'a Experiment);

impl Drawing for RunFigure<'_> {
    fn natural_size(&self) -> Size {
        Size::new(SIZE.0, SIZE.1)
    }

    fn draw(&self, area: &Area<'_>, layout: Size) -> Result<(), PlotError> {
        let scene = Scene::of(self.0);
        let items = scene.items();
        let (left, right, strip) =
            plane::split(area, layout, legend_height(&items, f64::from(layout.width)));
        scene.plane(&left)?;
        let signal = Signal {
            e: self.0,
            stroke: Stroke::solid(CONTROL, 2.0),
            title: String::new(),
        };
        let caption = format!("control u of {} (zero-order hold)", self.0.policy);
        control::draw(&right, &[signal], &caption)?;
        legend(&strip, &items)
    }
}

/// What the run's state plane shows.
pub(super) struct Scene<'a> {
    e: &'a Experiment,
    target: Target,
    start: (f64, f64),
    traj: Vec<(f64, f64)>,
    x_int: Vec<(f64, f64)>,
    frs: Vec<Vec<(f64, f64)>>,
    /// Whether every FRS drawn is nearly flat in the plane (it then looks like a line).
    flat: bool,
}

impl<'a> Scene<'a> {
    pub(super) fn of(e: &'a Experiment) -> Self {
        let traj: Vec<(f64, f64)> = e.rows.iter().map(|q| (q.x[0], q.x[1])).collect();
        let x_int: Vec<(f64, f64)> = e
            .rows
            .iter()
            .filter(|q| q.replan)
            .map(|q| (q.x_int[0], q.x_int[1]))
            .collect();
        let target = Target::of(e);
        let start = plane::start(e);
        let base: Vec<(f64, f64)> = traj
            .iter()
            .chain(&x_int)
            .chain(target.extent())
            .chain(std::iter::once(&start))
            .copied()
            .collect();
        let frs = visible_frs(&e.frs, &base);
        let flat = !frs.is_empty() && frs.iter().all(|f| thinness(f, &base, e.dim == 3) < 3.0);
        Self {
            e,
            target,
            start,
            traj,
            x_int,
            frs,
            flat,
        }
    }

    /// The legend: an entry for each thing drawn, in drawing order, then the control's.
    pub(super) fn items(&self) -> Vec<Item> {
        let mut items = Vec::new();
        if !self.frs.is_empty() {
            // Flat sets look like segments: drawn with a wider outline, shown as one.
            let mark = if self.flat {
                Mark::Line(self.frs_outline())
            } else {
                Mark::Patch {
                    colour: FRS,
                    alpha: FRS_ALPHA,
                }
            };
            items.push((
                mark,
                format!(
                    "FRS holding x_int at {} replan{} (projection on x0, x1{})",
                    self.frs.len(),
                    if self.frs.len() == 1 { "" } else { "s" },
                    if self.flat {
                        "; nearly flat: segments"
                    } else {
                        ""
                    }
                ),
            ));
        }
        items.extend(self.target.items());
        items.push((Mark::Line(Stroke::solid(TRAJ, 2.0)), "trajectory".into()));
        if !self.x_int.is_empty() {
            let c = self.target.centre;
            let at_centre = self
                .x_int
                .iter()
                .all(|p| (p.0 - c.0).abs() < 1e-9 && (p.1 - c.1).abs() < 1e-9);
            let label = if at_centre {
                format!(
                    "intermediate target x_int: the target centre (all {} replans)",
                    self.x_int.len()
                )
            } else {
                "intermediate targets x_int (at replans)".into()
            };
            items.push((Mark::Point(Marker::Dot(X_INT, 3.0)), label));
        }
        if self.e.dim == 3 {
            items.push((
                Mark::Point(Marker::Arrow(HEADING, 0.0)),
                format!("heading x2 ({ARROWS} arrows, evenly spaced along the path)"),
            ));
        }
        items.push(plane::start_item(self.e));
        items.push((Mark::Line(Stroke::solid(CONTROL, 2.0)), "control u".into()));
        let u_max = short(self.e.config.model.u_max);
        items.push((Mark::Line(BOUND_STROKE), format!("input bounds ±{u_max}")));
        items
    }

    /// The FRS's outline: wider for flat sets, which are seen by it.
    fn frs_outline(&self) -> Stroke {
        Stroke::solid(FRS, if self.flat { 2.5 } else { 1.5 })
    }

    /// The state plane, bottom to top: FRS, target, trajectory, headings, the target's centre,
    /// x_int (small dots, over the centre they may be at) and the start.
    fn plane(&self, area: &Area<'_>) -> Result<(), PlotError> {
        let caption = format!(
            "{}: {}, {}",
            self.e.config.system.name(),
            self.e.policy,
            outcome(self.e)
        );
        let area = super::style::titled(area, &caption)?;
        let pts: Vec<(f64, f64)> = self
            .traj
            .iter()
            .chain(&self.x_int)
            .chain(self.frs.iter().flatten())
            .chain(self.target.extent())
            .chain(std::iter::once(&self.start))
            .copied()
            .collect();
        let mut chart = plane::plane_chart(&area, self.e, &pts)?;
        for poly in &self.frs {
            chart
                .draw_series(std::iter::once(Polygon::new(
                    poly.clone(),
                    FRS.mix(FRS_ALPHA).filled(),
                )))
                .map_err(err)?;
            let mut closed = poly.clone();
            closed.push(poly[0]);
            polyline(&mut chart, &closed, &self.frs_outline())?;
        }
        self.target.draw(&mut chart)?;
        polyline(&mut chart, &self.traj, &Stroke::solid(TRAJ, 2.0))?;
        if self.e.dim == 3 {
            headings(&chart, self.e)?;
        }
        self.target.draw_centre(&chart)?;
        markers(&chart, Marker::Dot(X_INT, 3.0), &self.x_int)?;
        plane::draw_start(&chart, self.start)
    }
}

/// The run's outcome for the caption: "reached at 1.54 s", "unreachable at t = 0.50 s".
pub(super) fn outcome(e: &Experiment) -> String {
    match (e.outcome.status, e.outcome.time_to_reach) {
        (Status::Reached, Some(t)) => format!("reached at {t:.2} s"),
        (status, _) => {
            let end = e.rows.last().map_or(0.0, |r| r.t);
            format!("{} at t = {end:.2} s", status.name())
        }
    }
}

/// The FRS drawn: those whose projection spans at least [`FRS_MIN_SHARE`] of the span of
/// `base` (the rest of the plane) on an axis, at most [`FRS_SHOWN`] of them evenly spread.
fn visible_frs(frs: &[FrsSnapshot], base: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let (xr, yr) = (
        range(base.iter().map(|p| p.0)),
        range(base.iter().map(|p| p.1)),
    );
    let span = |vals: &mut dyn Iterator<Item = f64>| {
        let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
        hi - lo
    };
    let seen: Vec<&FrsSnapshot> = frs
        .iter()
        .filter(|f| {
            f.polygon.len() >= 3 && f.polygon.iter().flatten().all(|v| v.is_finite()) && {
                let sx = span(&mut f.polygon.iter().map(|p| p[0])) / (xr.end - xr.start);
                let sy = span(&mut f.polygon.iter().map(|p| p[1])) / (yr.end - yr.start);
                sx.max(sy) >= FRS_MIN_SHARE
            }
        })
        .collect();
    let picked: Vec<&FrsSnapshot> = if seen.len() <= FRS_SHOWN {
        seen
    } else {
        (0..FRS_SHOWN)
            .map(|i| seen[i * (seen.len() - 1) / (FRS_SHOWN - 1)])
            .collect()
    };
    picked
        .iter()
        .map(|f| f.polygon.iter().map(|p| (p[0], p[1])).collect())
        .collect()
}

/// About how many pixels across the thinnest direction of the convex polygon `poly` is, in a
/// plane that holds `base` and it (at the natural size; equal units on both axes if `equal`).
fn thinness(poly: &[(f64, f64)], base: &[(f64, f64)], equal: bool) -> f64 {
    let all = || base.iter().chain(poly);
    let (xr, yr) = (range(all().map(|p| p.0)), range(all().map(|p| p.1)));
    let (w, h) = (f64::from(SIZE.0) * 0.53 - 90.0, f64::from(SIZE.1) - 150.0);
    let (mut sx, mut sy) = (w / (xr.end - xr.start), h / (yr.end - yr.start));
    if equal {
        sx = sx.min(sy);
        sy = sx;
    }
    let p: Vec<(f64, f64)> = poly.iter().map(|(x, y)| (x * sx, y * sy)).collect();
    (0..p.len())
        .filter_map(|i| {
            let (a, b) = (p[i], p[(i + 1) % p.len()]);
            let (dx, dy) = (b.0 - a.0, b.1 - a.1);
            let len = dx.hypot(dy);
            (len > 0.0).then(|| {
                p.iter()
                    .map(|q| ((q.0 - a.0) * dy - (q.1 - a.1) * dx).abs() / len)
                    .fold(0.0, f64::max)
            })
        })
        .fold(f64::INFINITY, f64::min)
}

/// The Dubins car's heading (x2) as [`ARROWS`] arrowheads on its path, evenly spaced by arc
/// length, each pointing along the heading at its point.
fn headings<DB: DrawingBackend>(chart: &Chart<'_, DB>, e: &Experiment) -> Result<(), PlotError> {
    let rows = &e.rows;
    let mut along = vec![0.0];
    for w in rows.windows(2) {
        let d = (w[1].x[0] - w[0].x[0]).hypot(w[1].x[1] - w[0].x[1]);
        along.push(along.last().copied().unwrap_or(0.0) + d);
    }
    let total = along.last().copied().unwrap_or(0.0);
    if total <= 0.0 {
        return Ok(());
    }
    let (xr, _) = (chart.x_range(), chart.y_range());
    let eps = 0.1 * (xr.end - xr.start);
    let area = chart.plotting_area().strip_coord_spec();
    let (ox, oy) = chart.plotting_area().get_base_pixel();
    for k in 0..ARROWS {
        let s = (k as f64 + 0.5) / ARROWS as f64 * total;
        let i = along.partition_point(|&a| a < s).min(rows.len() - 1);
        let (x, y, th) = (rows[i].x[0], rows[i].x[1], rows[i].x[2]);
        let p = chart.backend_coord(&(x, y));
        let q = chart.backend_coord(&(x + eps * th.cos(), y + eps * th.sin()));
        let a = f64::from(q.1 - p.1).atan2(f64::from(q.0 - p.0));
        draw_marker(&area, Marker::Arrow(HEADING, a), (p.0 - ox, p.1 - oy))?;
    }
    Ok(())
}
