//! The state plane of a run's figure and of a comparison: the split of the figure into the
//! plane, the control and the legend strip, the plane's ranges (equal units on both axes for
//! the Dubins car's x–y plane), the target set with its centre (and a moving target's path) and
//! the start x0.

use super::PlotError;
use super::encode::{Area, Size};
use super::style::{
    Chart, Item, Mark, Marker, START, Stroke, TARGET, TARGET_DARK, chart, err, markers, plot_dims,
    point, polyline, px, short, state_labels,
};
use crate::experiment::Experiment;
use plotters::prelude::*;
use std::ops::Range;

/// The state plane's x and y label areas (layout pixels).
pub(super) const LABEL_AREAS: (f64, f64) = (44.0, 64.0);

/// The share of the figure's width the state plane takes.
const PLANE_SHARE: f64 = 0.53;

/// The figure split into the plane (left), the control (right) and the legend strip (bottom),
/// the strip `legend` layout pixels high.
pub(super) fn split<'a>(
    root: &Area<'a>,
    layout: Size,
    legend: f64,
) -> (Area<'a>, Area<'a>, Area<'a>) {
    let panels_h = (f64::from(layout.height) - legend).max(1.0);
    let (panels, strip) = root.split_vertically(px(panels_h));
    let (left, right) = panels.split_horizontally(px(f64::from(layout.width) * PLANE_SHARE));
    (left, right, strip)
}

/// The target as drawn: its centre and radius on axes 0 and 1, its ball's boundary, and a
/// moving target's centre over the run (one point per row; empty for a static target), whose
/// ball is drawn where it was when the run ended.
pub(super) struct Target {
    pub centre: (f64, f64),
    pub radius: f64,
    pub ball: Vec<(f64, f64)>,
    pub path: Vec<(f64, f64)>,
}

impl Target {
    pub(super) fn of(e: &Experiment) -> Self {
        let c2 = |c: &[f64]| (c[0], c[1]);
        let radius = e.config.target_radius;
        let (centre, path) = if e.config.target_path.is_none() {
            (c2(&e.config.target), Vec::new())
        } else {
            let at = |t: f64| {
                e.config
                    .target_at(t)
                    .map_or_else(|| c2(&e.config.target), |c| c2(&c))
            };
            let path: Vec<(f64, f64)> = e.rows.iter().map(|q| at(q.t)).collect();
            (at(e.rows.last().map_or(0.0, |q| q.t)), path)
        };
        let ball = (0..=96)
            .map(|i| {
                let a = f64::from(i) / 96.0 * std::f64::consts::TAU;
                (centre.0 + radius * a.cos(), centre.1 + radius * a.sin())
            })
            .collect();
        Self {
            centre,
            radius,
            ball,
            path,
        }
    }

    /// The points the plane's ranges must hold.
    pub(super) fn extent(&self) -> impl Iterator<Item = &(f64, f64)> {
        self.ball.iter().chain(&self.path)
    }

    /// The translucent fill of the ball, as drawn and in the legend.
    pub(super) const ALPHA: f64 = 0.25;

    /// Draws the ball (fill and outline) and a moving target's path, under the data.
    pub(super) fn draw<DB: DrawingBackend>(
        &self,
        chart: &mut Chart<'_, DB>,
    ) -> Result<(), PlotError> {
        chart
            .draw_series(std::iter::once(Polygon::new(
                self.ball.clone(),
                TARGET.mix(Self::ALPHA).filled(),
            )))
            .map_err(err)?;
        polyline(chart, &self.ball, &Stroke::solid(TARGET, 1.5))?;
        polyline(chart, &self.path, &Stroke::solid(TARGET, 2.0))?;
        if let Some(&p0) = self.path.first() {
            markers(chart, Marker::Dot(TARGET, 3.5), &[p0])?;
        }
        Ok(())
    }

    /// Marks the centre, over the data.
    pub(super) fn draw_centre<DB: DrawingBackend>(
        &self,
        chart: &Chart<'_, DB>,
    ) -> Result<(), PlotError> {
        markers(chart, Marker::Plus(TARGET_DARK), &[self.centre])
    }

    /// The legend's entries: the set, its centre, a moving target's path.
    pub(super) fn items(&self) -> Vec<Item> {
        let moving = !self.path.is_empty();
        let mut items = vec![
            (
                Mark::Patch {
                    colour: TARGET,
                    alpha: Self::ALPHA,
                },
                format!(
                    "target set (radius {}{})",
                    short(self.radius),
                    if moving { ", at the end" } else { "" }
                ),
            ),
            (
                Mark::Point(Marker::Plus(TARGET_DARK)),
                format!("target centre {}", point(&[self.centre.0, self.centre.1])),
            ),
        ];
        if moving {
            items.push((
                Mark::Line(Stroke::solid(TARGET, 2.0)),
                "target centre's path (dot: t = 0)".into(),
            ));
        }
        items
    }
}

/// The start x0 on axes 0 and 1.
pub(super) fn start(e: &Experiment) -> (f64, f64) {
    (e.config.x0[0], e.config.x0[1])
}

/// The start's legend entry, with every coordinate of x0.
pub(super) fn start_item(e: &Experiment) -> Item {
    (
        Mark::Point(Marker::Square(START)),
        format!("start x0 = {}", point(&e.config.x0)),
    )
}

/// Draws the start marker (over everything).
pub(super) fn draw_start<DB: DrawingBackend>(
    chart: &Chart<'_, DB>,
    p: (f64, f64),
) -> Result<(), PlotError> {
    markers(chart, Marker::Square(START), &[p])
}

/// Widens one of the ranges so that a unit is as long on both axes in a plot area of `w` by
/// `h` pixels (the x-y plane of the Dubins car, where a circle must look like one).
pub(super) fn equal_aspect(
    xr: Range<f64>,
    yr: Range<f64>,
    w: f64,
    h: f64,
) -> (Range<f64>, Range<f64>) {
    let (dx, dy) = (xr.end - xr.start, yr.end - yr.start);
    if dx / w > dy / h {
        let grow = (dx / w * h - dy) / 2.0;
        (xr, (yr.start - grow)..(yr.end + grow))
    } else {
        let grow = (dy / h * w - dx) / 2.0;
        ((xr.start - grow)..(xr.end + grow), yr)
    }
}

/// The plane's chart on `area` under `caption`: ranges from `pts` (with a margin), equal units
/// on both axes for a 3-state system (the Dubins car's x–y plane), the mesh and the labels.
pub(super) fn plane_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, plotters::coord::Shift>,
    e: &Experiment,
    pts: &[(f64, f64)],
) -> Result<Chart<'a, DB>, PlotError> {
    let (mut xr, mut yr) = (
        super::style::range(pts.iter().map(|p| p.0)),
        super::style::range(pts.iter().map(|p| p.1)),
    );
    if e.dim == 3 {
        let (w, h) = plot_dims(area, LABEL_AREAS);
        (xr, yr) = equal_aspect(xr, yr, w, h);
    }
    let (xl, yl) = state_labels(e.config.system.name());
    let mut c = chart(area, LABEL_AREAS, xr, yr)?;
    super::style::mesh(&mut c.configure_mesh())
        .x_desc(xl)
        .y_desc(yl)
        .draw()
        .map_err(err)?;
    Ok(c)
}
