//! SVG plots of a closed-loop run, in the manner of the paper's Figs. 2–4: the trajectory in the
//! phase plane (x–y for the Dubins car, with heading arrows), the target set, the FRS holding
//! the intermediate target at a few replans, the intermediate targets, and the control against
//! time. Plain SVG, no dependencies.

use crate::experiment::{Experiment, FrsSnapshot};
use std::fmt::Write;

const W: f64 = 1100.0;
const H: f64 = 500.0;

struct Panel {
    x0: f64,
    y0: f64,
    w: f64,
    h: f64,
    xr: (f64, f64),
    yr: (f64, f64),
}

impl Panel {
    fn px(&self, x: f64) -> f64 {
        self.x0 + (x - self.xr.0) / (self.xr.1 - self.xr.0) * self.w
    }
    fn py(&self, y: f64) -> f64 {
        self.y0 + self.h - (y - self.yr.0) / (self.yr.1 - self.yr.0) * self.h
    }
    fn frame(&self, out: &mut String, xlabel: &str, ylabel: &str, title: &str) {
        let _ = write!(
            out,
            r##"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="none" stroke="#333"/>"##,
            self.x0, self.y0, self.w, self.h
        );
        for i in 0..=5 {
            let f = i as f64 / 5.0;
            let xv = self.xr.0 + f * (self.xr.1 - self.xr.0);
            let yv = self.yr.0 + f * (self.yr.1 - self.yr.0);
            let (x, y) = (self.px(xv), self.py(yv));
            let _ = write!(
                out,
                r##"<line x1="{x:.1}" y1="{:.1}" x2="{x:.1}" y2="{:.1}" stroke="#333"/><text x="{x:.1}" y="{:.1}" font-size="11" text-anchor="middle">{}</text>"##,
                self.y0 + self.h,
                self.y0 + self.h + 5.0,
                self.y0 + self.h + 18.0,
                tick(xv)
            );
            let _ = write!(
                out,
                r##"<line x1="{:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#333"/><text x="{:.1}" y="{:.1}" font-size="11" text-anchor="end">{}</text>"##,
                self.x0 - 5.0,
                self.x0,
                self.x0 - 8.0,
                y + 4.0,
                tick(yv)
            );
        }
        let _ = write!(
            out,
            r##"<text x="{:.1}" y="{:.1}" font-size="13" text-anchor="middle">{xlabel}</text><text x="{:.1}" y="{:.1}" font-size="13" text-anchor="middle" transform="rotate(-90 {:.1} {:.1})">{ylabel}</text><text x="{:.1}" y="{:.1}" font-size="14" text-anchor="middle" font-weight="bold">{title}</text>"##,
            self.x0 + self.w / 2.0,
            self.y0 + self.h + 38.0,
            self.x0 - 45.0,
            self.y0 + self.h / 2.0,
            self.x0 - 45.0,
            self.y0 + self.h / 2.0,
            self.x0 + self.w / 2.0,
            self.y0 - 10.0
        );
    }
}

fn tick(v: f64) -> String {
    if v.abs() < 1e-12 {
        "0".into()
    } else {
        format!("{v:.3}")
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    }
}

fn range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.06).max(1e-3);
    (lo - pad, hi + pad)
}

/// Axis labels (x, y) of the phase-plane panel for a scenario.
fn labels(system: &str) -> (&'static str, &'static str) {
    match system {
        "dubins" => ("x (m)", "y (m)"),
        "double-integrator" => ("x1 (position)", "x2 (velocity)"),
        _ => ("theta (rad)", "omega (rad/s)"),
    }
}

/// Up to `k` snapshots evenly spread over the run.
fn pick(frs: &[FrsSnapshot], k: usize) -> Vec<&FrsSnapshot> {
    if frs.len() <= k {
        return frs.iter().collect();
    }
    (0..k)
        .map(|i| &frs[i * (frs.len() - 1) / (k - 1)])
        .collect()
}

/// Renders the run as an SVG document.
#[must_use]
pub fn render(e: &Experiment) -> String {
    let system = e.config.system.name();
    let (xl, yl) = labels(system);
    let rows = &e.rows;
    let frs = pick(&e.frs, 4);
    let c = [e.config.target[0], e.config.target[1]];
    let r = e.config.target_radius;
    let xs = rows
        .iter()
        .map(|r| r.x[0])
        .chain(rows.iter().filter(|r| r.commanded).map(|r| r.x_int[0]));
    let ys = rows
        .iter()
        .map(|r| r.x[1])
        .chain(rows.iter().filter(|r| r.commanded).map(|r| r.x_int[1]));
    let fx = frs.iter().flat_map(|f| f.polygon.iter().map(|p| p[0]));
    let fy = frs.iter().flat_map(|f| f.polygon.iter().map(|p| p[1]));
    let xr = range(xs.chain(fx).chain([c[0] - r, c[0] + r]));
    let yr = range(ys.chain(fy).chain([c[1] - r, c[1] + r]));
    let left = Panel {
        x0: 80.0,
        y0: 50.0,
        w: 430.0,
        h: 380.0,
        xr,
        yr,
    };
    let t_end = rows.last().map_or(1.0, |r| r.t).max(e.config.dt);
    let u_max = e.config.model.u_max;
    let right = Panel {
        x0: 620.0,
        y0: 50.0,
        w: 440.0,
        h: 380.0,
        xr: (0.0, t_end),
        yr: (-1.15 * u_max, 1.15 * u_max),
    };
    let mut s = String::new();
    let _ = write!(
        s,
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" font-family="sans-serif"><rect width="100%" height="100%" fill="white"/>"##
    );
    // FRS snapshots.
    for f in &frs {
        let pts: Vec<String> = f
            .polygon
            .iter()
            .map(|p| format!("{:.2},{:.2}", left.px(p[0]), left.py(p[1])))
            .collect();
        let _ = write!(
            s,
            r##"<polygon points="{}" fill="#9ecae1" fill-opacity="0.35" stroke="#3182bd" stroke-width="0.8"/>"##,
            pts.join(" ")
        );
    }
    // Target set (a disc of radius r in this projection).
    let _ = write!(
        s,
        r##"<ellipse cx="{:.2}" cy="{:.2}" rx="{:.2}" ry="{:.2}" fill="#a1d99b" fill-opacity="0.5" stroke="#31a354"/>"##,
        left.px(c[0]),
        left.py(c[1]),
        (left.px(c[0] + r) - left.px(c[0])).abs(),
        (left.py(c[1] + r) - left.py(c[1])).abs()
    );
    // Trajectory.
    let pts: Vec<String> = rows
        .iter()
        .map(|r| format!("{:.2},{:.2}", left.px(r.x[0]), left.py(r.x[1])))
        .collect();
    let _ = write!(
        s,
        r##"<polyline points="{}" fill="none" stroke="#08519c" stroke-width="1.8"/>"##,
        pts.join(" ")
    );
    // Heading arrows for the Dubins car.
    if e.dim == 3 {
        let step = (rows.len() / 15).max(1);
        let len = 0.04 * (xr.1 - xr.0);
        for row in rows.iter().step_by(step) {
            let (x, y) = (left.px(row.x[0]), left.py(row.x[1]));
            let (x2, y2) = (
                left.px(row.x[0] + len * row.x[2].cos()),
                left.py(row.x[1] + len * row.x[2].sin()),
            );
            let _ = write!(
                s,
                r##"<line x1="{x:.2}" y1="{y:.2}" x2="{x2:.2}" y2="{y2:.2}" stroke="#e6550d" stroke-width="1.5"/><circle cx="{x2:.2}" cy="{y2:.2}" r="2" fill="#e6550d"/>"##
            );
        }
    }
    // Intermediate targets at replans.
    for row in rows.iter().filter(|r| r.replan) {
        let _ = write!(
            s,
            r##"<circle cx="{:.2}" cy="{:.2}" r="2.5" fill="#fd8d3c"/>"##,
            left.px(row.x_int[0]),
            left.py(row.x_int[1])
        );
    }
    if let Some(first) = rows.first() {
        let _ = write!(
            s,
            r##"<circle cx="{:.2}" cy="{:.2}" r="4" fill="#08519c"/>"##,
            left.px(first.x[0]),
            left.py(first.x[1])
        );
    }
    left.frame(
        &mut s,
        xl,
        yl,
        &format!("{system}: trajectory ({})", e.outcome.status.name()),
    );
    // Legend.
    let items: [(&str, &str); 4] = [
        ("#08519c", "trajectory (dot: x0)"),
        ("#31a354", "target set"),
        ("#3182bd", "FRS holding x_int (4 replans)"),
        ("#fd8d3c", "intermediate targets x_int"),
    ];
    for (i, (col, text)) in items.iter().enumerate() {
        let y = left.y0 + 14.0 + 16.0 * i as f64;
        let _ = write!(
            s,
            r##"<rect x="{:.1}" y="{:.1}" width="10" height="10" fill="{col}"/><text x="{:.1}" y="{:.1}" font-size="11">{text}</text>"##,
            left.x0 + 8.0,
            y - 9.0,
            left.x0 + 22.0,
            y
        );
    }
    // Control against time (zero-order hold).
    let mut pts = Vec::new();
    for (i, row) in rows.iter().enumerate().filter(|(_, r)| r.commanded) {
        let t1 = rows.get(i + 1).map_or(row.t + e.config.dt, |n| n.t);
        pts.push(format!("{:.2},{:.2}", right.px(row.t), right.py(row.u)));
        pts.push(format!("{:.2},{:.2}", right.px(t1), right.py(row.u)));
    }
    let _ = write!(
        s,
        r##"<polyline points="{}" fill="none" stroke="#a50f15" stroke-width="1.2"/>"##,
        pts.join(" ")
    );
    let reach = e
        .outcome
        .time_to_reach
        .map_or("not reached".to_string(), |t| {
            format!("reached at {t:.2} s")
        });
    right.frame(
        &mut s,
        "t (s)",
        "u",
        &format!("control u = -u_max sign(B^T grad V), {reach}"),
    );
    s.push_str("</svg>\n");
    s
}

const COLOURS: [&str; 7] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf",
];

/// Renders several runs of one scenario (one per policy) as an SVG document: the trajectories
/// in the phase plane (x–y for the Dubins car) with the target ball, and the control signals
/// against time, as in the paper's Figs. 2 and 3.
#[must_use]
pub fn render_compare(runs: &[&Experiment]) -> String {
    let mut out = String::new();
    let Some(first) = runs.first() else {
        return out;
    };
    let system = first.config.system.name();
    let (xl, yl) = labels(system);
    let c = [first.config.target[0], first.config.target[1]];
    let r = first.config.target_radius;
    let all = || runs.iter().flat_map(|e| e.rows.iter());
    let phase = Panel {
        x0: 70.0,
        y0: 40.0,
        w: 440.0,
        h: 380.0,
        xr: range(all().map(|q| q.x[0]).chain([c[0] - r, c[0] + r])),
        yr: range(all().map(|q| q.x[1]).chain([c[1] - r, c[1] + r])),
    };
    let u_max = first.config.model.u_max;
    let control = Panel {
        x0: 620.0,
        y0: 40.0,
        w: 440.0,
        h: 380.0,
        xr: range(all().map(|q| q.t)),
        yr: (-1.15 * u_max, 1.15 * u_max),
    };
    let _ = write!(
        out,
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" font-family="sans-serif"><rect width="100%" height="100%" fill="white"/>"##
    );
    phase.frame(
        &mut out,
        xl,
        yl,
        &format!("{system}: trajectories of every policy"),
    );
    control.frame(&mut out, "t (s)", "u", "control");
    let rx = (phase.px(c[0] + r) - phase.px(c[0])).abs();
    let ry = (phase.py(c[1] + r) - phase.py(c[1])).abs();
    let _ = write!(
        out,
        r##"<ellipse cx="{:.1}" cy="{:.1}" rx="{rx:.1}" ry="{ry:.1}" fill="#2ca02c" fill-opacity="0.2" stroke="#2ca02c"/>"##,
        phase.px(c[0]),
        phase.py(c[1])
    );
    for (i, e) in runs.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let pts: Vec<String> = e
            .rows
            .iter()
            .map(|q| format!("{:.1},{:.1}", phase.px(q.x[0]), phase.py(q.x[1])))
            .collect();
        let _ = write!(
            out,
            r##"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="1.6"/>"##,
            pts.join(" ")
        );
        // The control as a staircase (zero-order hold).
        let mut steps = Vec::new();
        let cmds: Vec<_> = e.rows.iter().filter(|q| q.commanded).collect();
        for (j, q) in cmds.iter().enumerate() {
            let t1 = cmds.get(j + 1).map_or(q.t + e.config.dt, |n| n.t);
            steps.push(format!("{:.1},{:.1}", control.px(q.t), control.py(q.u)));
            steps.push(format!("{:.1},{:.1}", control.px(t1), control.py(q.u)));
        }
        let _ = write!(
            out,
            r##"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="1.2"/>"##,
            steps.join(" ")
        );
        let reach = e
            .outcome
            .time_to_reach
            .map_or(e.outcome.status.name().to_string(), |t| format!("{t:.2} s"));
        let (lx, ly) = (80.0 + (i % 4) as f64 * 250.0, 450.0 + (i / 4) as f64 * 20.0);
        let _ = write!(
            out,
            r##"<line x1="{lx:.1}" y1="{ly:.1}" x2="{:.1}" y2="{ly:.1}" stroke="{colour}" stroke-width="3"/><text x="{:.1}" y="{:.1}" font-size="12">{} ({reach})</text>"##,
            lx + 20.0,
            lx + 26.0,
            ly + 4.0,
            e.policy,
        );
    }
    out.push_str("</svg>\n");
    out
}
