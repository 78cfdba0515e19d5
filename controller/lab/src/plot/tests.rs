use super::plane::{Target, equal_aspect};
use super::style::{
    COLOURS, CONTROL, FRS, HEADING, Mark, Marker, START, TARGET_DARK, TRAJ, X_INT, axis_label,
    nice_ticks, policy_stroke, tick, width,
};
use super::*;
use crate::experiment::simulate_policy;
use crate::sweep::{SweepInput, SweepPlan, SweepReport, SweepRow, figure as sweep_figure, pool};
use plotters::style::RGBColor;
use zonoreach_contract::scenario::ScenarioConfig;
use zonoreach_runtime::harness::PolicyChoice;

fn run_with(name: &str, policy: PolicyChoice, set: &[&str]) -> Experiment {
    let set: Vec<String> = set.iter().map(|s| (*s).to_string()).collect();
    let cfg = ScenarioConfig::load(name, None, &set).unwrap();
    simulate_policy(&cfg, policy).unwrap()
}

fn run(name: &str, policy: PolicyChoice) -> Experiment {
    run_with(name, policy, &[])
}

/// A small sweep of the double integrator: its plan, report (for the per-policy figures) and
/// rows.
pub(crate) fn sweep(starts: &str, policies: &[&str]) -> (SweepPlan, SweepReport, Vec<SweepRow>) {
    sweep_with(starts, policies, &[])
}

/// [`sweep`] with `--set`s.
pub(crate) fn sweep_with(
    starts: &str,
    policies: &[&str],
    set: &[&str],
) -> (SweepPlan, SweepReport, Vec<SweepRow>) {
    let policies: Vec<String> = policies.iter().map(|s| (*s).to_string()).collect();
    let set: Vec<String> = set.iter().map(|s| (*s).to_string()).collect();
    let plan = SweepPlan::new(&SweepInput {
        scenario: "double-integrator",
        file: None,
        set: &set,
        starts,
        start_seed: 0,
        seeds: "1",
        policies: &policies,
        min_time: true,
    })
    .unwrap();
    let result = plan.run(&pool(Some(1)).unwrap(), &|| {});
    let report = SweepReport::new(&plan, &result, None);
    let rows = result.rows.clone();
    (plan, report, rows)
}

/// Pixels of `c` (within 24 of each channel: lines are anti-aliased).
pub(crate) fn count(buf: &[u8], c: RGBColor) -> usize {
    buf.chunks(3)
        .filter(|p| {
            p.iter()
                .zip([c.0, c.1, c.2])
                .all(|(a, b)| a.abs_diff(b) <= 24)
        })
        .count()
}

/// Not blank, not a filled rectangle: axes, grid, labels and data take a few per cent.
fn check_ink(buf: &[u8], size: Size, what: &str) {
    assert_eq!(buf.len(), (size.width * size.height * 3) as usize, "{what}");
    let ink = buf.chunks(3).filter(|p| p != &[255, 255, 255]).count();
    let share = ink as f64 / f64::from(size.width * size.height);
    assert!(
        (0.02..0.6).contains(&share),
        "{what}: {share} of the pixels inked"
    );
}

/// The width and height in a PNG's header.
pub(crate) fn png_size(png: &[u8]) -> Size {
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let w = u32::from_be_bytes(png[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(png[20..24].try_into().unwrap());
    Size::new(w, h)
}

/// The hex text of a colour as plotters writes it in an SVG.
fn hex(c: RGBColor) -> String {
    format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
}

/// Writes every figure (SVG, PNG, PDF) into `$FIGURE_DIR` to be looked at:
/// `FIGURE_DIR=/tmp/fig cargo test -p zonoreach-lab figures_for_a_look -- --ignored`.
#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored (writes files to look at)"]
fn figures_for_a_look() {
    // Without FIGURE_DIR (the slow tier) the figures go to a temporary directory, removed after.
    let given = std::env::var_os("FIGURE_DIR");
    let dir = given.clone().map_or_else(
        || std::env::temp_dir().join(format!("zonoreach-figures-{}", std::process::id())),
        std::path::PathBuf::from,
    );
    std::fs::create_dir_all(&dir).unwrap();
    let write = |name: &str, d: &dyn Drawing, size: Option<Size>| {
        for format in [FigureFormat::Svg, FigureFormat::Png, FigureFormat::Pdf] {
            let f = encode(d, &FigureArgs { format, size }).unwrap();
            std::fs::write(dir.join(format!("{name}.{}", f.extension)), f.bytes).unwrap();
        }
    };
    let paper = ["zonoreach.plan.preset=paper"];
    for (name, set) in [
        ("double-integrator", &[][..]),
        ("pendulum", &[]),
        ("dubins", &[]),
        ("double-integrator", &paper[..]),
        ("dubins", &paper),
        ("double-integrator-chase", &[]),
    ] {
        let e = run_with(name, PolicyChoice::ZonoReach, set);
        let tag = if set.is_empty() { "" } else { "-paper" };
        write(&format!("{name}{tag}"), &RunFigure(&e), None);
    }
    let unreachable = run_with(
        "double-integrator",
        PolicyChoice::ZonoReach,
        &["x0=[3,2]", "time_limit=2.5", "zonoreach.plan.preset=paper"],
    );
    write("unreachable", &RunFigure(&unreachable), None);
    let policies = [
        PolicyChoice::ZonoReach,
        PolicyChoice::TimeOptimal,
        PolicyChoice::Mpc,
        PolicyChoice::MpcQDiag,
        PolicyChoice::MpcNoTerminal,
        PolicyChoice::MpcTuned,
    ];
    let runs: Vec<Experiment> = policies
        .iter()
        .map(|p| run("double-integrator", *p))
        .collect();
    let refs: Vec<&Experiment> = runs.iter().collect();
    write("compare", &CompareFigure(&refs), None);
    write(
        "compare-wide",
        &CompareFigure(&refs),
        Some(Size::new(1800, 700)),
    );
    for (name, policies) in [
        ("sweep1", &["zonoreach"][..]),
        ("sweep3", &["zonoreach", "time-optimal", "mpc"][..]),
    ] {
        let (plan, report, rows) = sweep("grid:-0.6,0.6,5;-0.6,0.6,5", policies);
        let fig = sweep_figure::SweepFigure {
            plan: &plan,
            rows: &rows,
            stats: &report.per_policy,
        };
        write(name, &fig, None);
    }
    if given.is_none() {
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

/// Every legend entry's style is in the SVG at least twice: in the legend and on the data.
fn check_legend_matches(svg: &str, items: &[(Mark, String)], what: &str) {
    for (mark, label) in items {
        let (needle, what_kind) = match mark {
            Mark::Line(s) => (
                format!(
                    "stroke=\"{}\" stroke-width=\"{}\"",
                    hex(s.colour),
                    width(s.width)
                ),
                "line",
            ),
            Mark::Patch { colour, alpha } => (
                format!("opacity=\"{alpha}\" fill=\"{}\"", hex(*colour)),
                "set",
            ),
            Mark::Point(Marker::Dot(c, _) | Marker::Square(c) | Marker::Arrow(c, _)) => {
                (format!("fill=\"{}\"", hex(*c)), "marker")
            }
            Mark::Point(Marker::Plus(c) | Marker::Cross(c)) => {
                (format!("stroke=\"{}\"", hex(*c)), "marker")
            }
            Mark::Point(Marker::Ring) | Mark::Note => continue,
        };
        let n = svg.matches(&needle).count();
        assert!(
            n >= 2,
            "{what}: the legend's {what_kind} \"{label}\" ({needle}) is drawn {n} times"
        );
    }
}

#[test]
fn a_run_figure_shows_start_target_trajectory_and_control_in_the_legend_s_styles() {
    let di = run("double-integrator", PolicyChoice::ZonoReach);
    let dubins = run("dubins", PolicyChoice::ZonoReach);
    let natural = Size::new(SIZE.0, SIZE.1);
    for (e, what) in [(&di, "double integrator"), (&dubins, "Dubins car")] {
        let buf = render_pixels(e).unwrap();
        check_ink(&buf, natural, what);
        // The trajectory, the control staircase, the start and the target's centre are drawn
        // in their colours.
        assert!(count(&buf, TRAJ) > 150, "{what}: trajectory");
        assert!(count(&buf, CONTROL) > 300, "{what}: control");
        assert!(count(&buf, START) > 40, "{what}: start marker");
        assert!(count(&buf, TARGET_DARK) > 15, "{what}: target centre");
        assert_eq!(png_size(&render_png(e).unwrap()), natural, "{what}");
        let svg = render(e).unwrap();
        assert!(
            svg.starts_with("<svg width=\"1200\" height=\"570\""),
            "{what}"
        );
        for label in [
            "time t (s)",
            "start x0 = (",
            "target set (radius",
            "target centre (",
        ] {
            assert!(svg.contains(label), "{what}: {label}");
        }
        check_legend_matches(&svg, &run::Scene::of(e).items(), what);
    }
    // The axes are named like trajectory.csv's columns, with the system's names.
    let svg = render(&di).unwrap();
    assert!(svg.contains("x0 = position (m)") && svg.contains("x1 = velocity (m/s)"));
    assert!(svg.contains("u = acceleration (m/s²)"));
    let svg = render(&dubins).unwrap();
    assert!(svg.contains("x0 = x (m)") && svg.contains("u = turn rate (rad/s)"));
    // Dubins: twelve heading arrows (filled polygons in their colour), not a mark per step.
    let arrows = svg.matches(&format!("fill=\"{}\"", hex(HEADING))).count();
    assert_eq!(arrows, 12 + 1, "12 arrows and the legend's");
    assert!(count(&render_pixels(&dubins).unwrap(), HEADING) > 150);
}

#[test]
fn the_legend_lists_the_frs_only_when_they_are_drawn_and_as_drawn() {
    // Algorithm 1 as printed: FRS at every replan, four of them drawn, filled and outlined.
    let paper = run_with(
        "double-integrator",
        PolicyChoice::ZonoReach,
        &["zonoreach.plan.preset=paper"],
    );
    let svg = render(&paper).unwrap();
    assert!(svg.contains("FRS holding x_int at 4 replans"));
    assert_eq!(svg.matches("<polygon opacity=\"0.22\"").count(), 4);
    assert!(
        count(&render_pixels(&paper).unwrap(), FRS) > 200,
        "FRS outlines"
    );
    check_legend_matches(&svg, &run::Scene::of(&paper).items(), "paper");
    // Given up far from the target: its FRS are too small to see, so neither drawn nor listed.
    let unreachable = run_with(
        "double-integrator",
        PolicyChoice::ZonoReach,
        &["x0=[3,2]", "time_limit=2.5", "zonoreach.plan.preset=paper"],
    );
    assert!(!unreachable.frs.is_empty());
    let svg = render(&unreachable).unwrap();
    assert!(
        svg.contains("unreachable at t = "),
        "the caption says how it ended"
    );
    assert!(!svg.contains("FRS"), "no FRS drawn, none listed");
    check_legend_matches(&svg, &run::Scene::of(&unreachable).items(), "unreachable");
    // The default plan: every intermediate target is the target's centre, and says so.
    let di = run("double-integrator", PolicyChoice::ZonoReach);
    let svg = render(&di).unwrap();
    assert!(svg.contains("x_int: the target centre (all"));
    assert!(
        count(&render_pixels(&di).unwrap(), X_INT) > 10,
        "x_int over the centre"
    );
}

#[test]
fn a_comparison_has_a_control_panel_per_policy_and_lines_that_differ() {
    let runs: Vec<Experiment> = [
        PolicyChoice::ZonoReach,
        PolicyChoice::TimeOptimal,
        PolicyChoice::MpcQDiag,
        PolicyChoice::MpcTuned,
    ]
    .iter()
    .map(|p| run("double-integrator", *p))
    .collect();
    let refs: Vec<&Experiment> = runs.iter().collect();
    let svg = render_compare(&refs).unwrap();
    for e in &refs {
        assert!(
            svg.contains(&format!("{} (reached at", e.policy)),
            "{}",
            e.policy
        );
        // Its own panel, titled with its switches.
        assert!(
            svg.contains(&format!("{}: ", e.policy)),
            "{} panel",
            e.policy
        );
    }
    assert_eq!(svg.matches("time t (s)").count(), 1, "one shared time axis");
    assert!(
        svg.contains("coincident paths"),
        "the legend says how they stay visible"
    );
    let target = Target::of(refs[0]);
    check_legend_matches(&svg, &compare::items(&refs, &target), "compare");
    let (buf, size) = render_compare_pixels(&refs).unwrap();
    assert_eq!(size, Size::new(1200, 630), "taller for a fourth policy");
    check_ink(&buf, size, "compare");
    for c in &COLOURS[..4] {
        assert!(count(&buf, *c) > 200, "{c:?}");
    }
    assert_eq!(png_size(&render_compare_png(&refs).unwrap()), size);
    // No two of the first seven policies are drawn alike; widths shrink, the first is solid.
    for i in 0..7 {
        let a = policy_stroke(i);
        assert_eq!(a.dash.is_none(), i == 0);
        for j in (i + 1)..7 {
            let b = policy_stroke(j);
            assert!(a.width >= b.width && (a.colour != b.colour || a.dash != b.dash));
        }
    }
}

#[test]
fn every_format_and_size_is_the_one_asked_for() {
    let e = run("double-integrator", PolicyChoice::ZonoReach);
    let size = Size::new(800, 500);
    let png = figure(
        &e,
        &FigureArgs {
            format: FigureFormat::Png,
            size: Some(size),
        },
    )
    .unwrap();
    assert_eq!((png.extension, png.size), ("png", size));
    assert_eq!(png_size(&png.bytes), size);
    let pdf = figure(
        &e,
        &FigureArgs {
            format: FigureFormat::Pdf,
            size: Some(size),
        },
    )
    .unwrap();
    assert_eq!(pdf.extension, "pdf");
    assert!(pdf.bytes.starts_with(b"%PDF"));
    let text = String::from_utf8_lossy(&pdf.bytes);
    assert!(text.contains("DejaVuSans"), "the shipped font is embedded");
    let svg = figure(&e, &FigureArgs::default()).unwrap();
    assert_eq!((svg.extension, svg.size), ("svg", Size::new(1200, 570)));
    let svg = figure(
        &e,
        &FigureArgs {
            format: FigureFormat::Svg,
            size: Some(size),
        },
    )
    .unwrap();
    let text = String::from_utf8(svg.bytes).unwrap();
    assert!(text.starts_with("<svg width=\"800\" height=\"500\" viewBox=\"0 0 "));
    // The same drawing every time: PNG bytes do not depend on the machine or the run.
    let again = figure(
        &e,
        &FigureArgs {
            format: FigureFormat::Png,
            size: Some(size),
        },
    )
    .unwrap();
    assert_eq!(again.bytes, png.bytes);
    let e = figure(
        &e,
        &FigureArgs {
            format: FigureFormat::Png,
            size: Some(Size::new(0, 500)),
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("WIDTHxHEIGHT"), "{e}");
}

#[test]
fn bad_sizes_are_refused_naming_the_form() {
    assert_eq!(parse_size("1200x570"), Ok(Size::new(1200, 570)));
    assert_eq!(parse_size("100X10000"), Ok(Size::new(100, 10_000)));
    assert_eq!("640x480".parse::<Size>(), Ok(Size::new(640, 480)));
    for bad in [
        "12x",
        "x5",
        "1200",
        "abc",
        "1200x570x2",
        "-5x5",
        "12.5x40",
        "",
        "1200 x 570",
    ] {
        let e = parse_size(bad).unwrap_err();
        assert!(matches!(e, SizeError::Malformed { .. }), "{bad}: {e:?}");
        assert!(e.to_string().contains("WIDTHxHEIGHT"), "{e}");
    }
    for bad in [
        "0x500",
        "500x0",
        "99x500",
        "10001x500",
        "500x99999999999999999999",
    ] {
        let e = parse_size(bad).unwrap_err();
        assert!(matches!(e, SizeError::OutOfRange { .. }), "{bad}: {e:?}");
        assert!(e.to_string().contains("from 100 to 10000"), "{e}");
    }
}

#[test]
fn the_options_flatten_into_a_command() {
    use clap::Parser;
    #[derive(Parser, Debug)]
    struct Cmd {
        #[command(flatten)]
        figure: FigureArgs,
    }
    let c = Cmd::try_parse_from(["cmd", "--format", "pdf", "--size", "800x600"]).unwrap();
    assert_eq!(c.figure.format, FigureFormat::Pdf);
    assert_eq!(c.figure.size, Some(Size::new(800, 600)));
    assert_eq!(
        Cmd::try_parse_from(["cmd"]).unwrap().figure,
        FigureArgs::default()
    );
    let e = Cmd::try_parse_from(["cmd", "--size", "12x"]).unwrap_err();
    assert!(e.to_string().contains("WIDTHxHEIGHT"), "{e}");
    assert!(Cmd::try_parse_from(["cmd", "--format", "jpeg"]).is_err());
}

#[test]
fn a_size_of_another_aspect_lays_the_panels_out_to_fill_it() {
    let n = Size::new(1200, 570);
    assert_eq!(layout_size(n, n), n);
    assert_eq!(
        layout_size(n, Size::new(2400, 1140)),
        n,
        "same aspect: scaled"
    );
    assert_eq!(layout_size(n, Size::new(600, 600)), Size::new(1200, 1200));
    assert_eq!(
        layout_size(n, Size::new(2400, 570)),
        Size::new(2400, 570),
        "wider panels"
    );
    assert_eq!(
        layout_size(n, Size::new(600, 570)),
        Size::new(1200, 1140),
        "taller panels"
    );
}

#[test]
fn ticks_are_round_and_never_minus_zero() {
    assert_eq!(tick(&-0.0), "0");
    assert_eq!(tick(&-1e-9), "0");
    assert_eq!(tick(&0.30000000000000004), "0.3");
    assert_eq!(tick(&-1.5), "-1.5");
    assert_eq!(tick(&2.0), "2");
    for (lo, hi) in [
        (0.21, 3.34),
        (0.0, 2.22),
        (1.0, 1.3),
        (0.4, 17.0),
        (123.0, 9876.0),
    ] {
        let t = nice_ticks(lo, hi);
        assert!((4..=6).contains(&t.len()), "{lo}..{hi}: {t:?}");
        assert!(t.iter().all(|v| (lo..=hi).contains(v)), "{lo}..{hi}: {t:?}");
        assert!(t.iter().all(|v| tick(v).len() <= 5), "{lo}..{hi}: {t:?}");
    }
}

#[test]
fn axis_labels_name_the_csv_column_and_the_quantity() {
    use super::style::{control_label, state_labels};
    let want = [
        (
            "double-integrator",
            "x0 = position (m)",
            "x1 = velocity (m/s)",
            "u = acceleration (m/s²)",
        ),
        (
            "pendulum",
            "x0 = angle theta (rad)",
            "x1 = angular velocity omega (rad/s)",
            "u = torque (N m)",
        ),
        (
            "dubins",
            "x0 = x (m)",
            "x1 = y (m)",
            "u = turn rate (rad/s)",
        ),
        (
            "quad-integrator",
            "x0 = position (m)",
            "x1 = velocity (m/s)",
            "u = snap (m/s⁴)",
        ),
        ("no-such-system", "x0", "x1", "u"),
    ];
    for (system, x, y, u) in want {
        assert_eq!(state_labels(system), (x.to_string(), y.to_string()));
        assert_eq!(control_label(system), u);
    }
    assert_eq!(axis_label("", "x0"), "x0");
}

#[test]
fn equal_aspect_makes_a_unit_as_long_on_both_axes() {
    let (x, y) = equal_aspect(0.0..2.0, 0.0..1.0, 400.0, 400.0);
    assert_eq!((x.end - x.start, y.end - y.start), (2.0, 2.0));
    assert_eq!(y.start, -0.5);
    let (x, y) = equal_aspect(0.0..1.0, 0.0..3.0, 600.0, 300.0);
    assert!(((x.end - x.start) / 600.0 - (y.end - y.start) / 300.0).abs() < 1e-12);
}
