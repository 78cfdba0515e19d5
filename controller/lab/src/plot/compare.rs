//! Every policy of a scenario in one figure: their paths in the state plane, each in its own
//! colour, width and dash (wider ones under narrower, so coincident paths stay visible), and
//! one control panel per policy on a shared time axis.

use super::control::{self, BOUND_STROKE, Signal};
use super::encode::{Area, Drawing, Size};
use super::plane::{self, Target};
use super::run::outcome;
use super::style::{Item, Mark, legend, legend_height, policy_stroke_of, polyline, short, titled};
use super::{PlotError, SIZE};
use crate::experiment::Experiment;

/// Extra height per policy past the third (layout pixels): room for its control panel.
const PER_POLICY: u32 = 60;

/// Several runs of one scenario, one per policy.
pub struct CompareFigure<'a>(pub &'a [&'a Experiment]);

impl Drawing for CompareFigure<'_> {
    fn natural_size(&self) -> Size {
        let extra = u32::try_from(self.0.len().saturating_sub(3)).unwrap_or(0);
        Size::new(SIZE.0, SIZE.1 + PER_POLICY * extra.min(12))
    }

    fn draw(&self, area: &Area<'_>, layout: Size) -> Result<(), PlotError> {
        let runs = self.0;
        let Some(first) = runs.first() else {
            return Ok(());
        };
        let target = Target::of(first);
        let items = items(runs, &target);
        let (left, right, strip) =
            plane::split(area, layout, legend_height(&items, f64::from(layout.width)));
        let caption = format!("{}: every policy", first.config.system.name());
        let left = titled(&left, &caption)?;
        let start = plane::start(first);
        let pts: Vec<(f64, f64)> = runs
            .iter()
            .flat_map(|e| e.rows.iter().map(|q| (q.x[0], q.x[1])))
            .chain(target.extent().copied())
            .chain(std::iter::once(start))
            .collect();
        let mut chart = plane::plane_chart(&left, first, &pts)?;
        target.draw(&mut chart)?;
        for (i, e) in runs.iter().enumerate() {
            let path: Vec<(f64, f64)> = e.rows.iter().map(|q| (q.x[0], q.x[1])).collect();
            polyline(&mut chart, &path, &policy_stroke_of(i, runs.len()))?;
        }
        target.draw_centre(&chart)?;
        plane::draw_start(&chart, start)?;
        let signals: Vec<Signal<'_>> = runs
            .iter()
            .enumerate()
            .map(|(i, e)| {
                let (switches, _) = e.control_figures();
                Signal {
                    e,
                    stroke: policy_stroke_of(i, runs.len()),
                    title: format!(
                        "{}: {switches} switch{}",
                        e.policy,
                        if switches == 1 { "" } else { "es" }
                    ),
                }
            })
            .collect();
        control::draw(
            &right,
            &signals,
            "control u of each policy (zero-order hold)",
        )?;
        legend(&strip, &items)
    }
}

/// The legend: the target, each policy's line with its outcome, the start, the bounds, and
/// how coincident paths are kept visible.
pub(super) fn items(runs: &[&Experiment], target: &Target) -> Vec<Item> {
    let mut items = target.items();
    for (i, e) in runs.iter().enumerate() {
        items.push((
            Mark::Line(policy_stroke_of(i, runs.len())),
            format!("{} ({})", e.policy, outcome(e)),
        ));
    }
    if let Some(first) = runs.first() {
        items.push(plane::start_item(first));
        let u_max = short(first.config.model.u_max);
        items.push((Mark::Line(BOUND_STROKE), format!("input bounds ±{u_max}")));
    }
    if runs.len() > 1 {
        items.push((
            Mark::Note,
            "paths: each policy narrower and dashed over the one before, so coincident paths \
             stay visible"
                .into(),
        ));
    }
    items
}
