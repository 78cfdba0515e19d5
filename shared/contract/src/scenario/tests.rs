use super::*;
use zonoreach_core::model::PendulumGravity;
use zonoreach_core::policy::BrtBackend;

#[test]
fn the_presets_plan_adaptively_and_fall_back_to_the_paper_where_that_cannot() {
    use zonoreach_core::policy::{Approach, FrtModel, TargetMetric};
    let plan = |name: &str, o: &[&str]| {
        let o: Vec<String> = o.iter().map(|s| (*s).to_owned()).collect();
        let z = ScenarioConfig::load(name, None, &o).unwrap().zonoreach;
        (
            z.plan.frt_model,
            z.plan.frt_stretch,
            z.plan.approach,
            z.plan.target_metric,
        )
    };
    let paper = (FrtModel::Local, 1, Approach::Brt, TargetMetric::Distance);
    let followed = (
        FrtModel::Rollout,
        16,
        Approach::PlanOnly,
        TargetMetric::Distance,
    );
    assert_eq!(plan("double-integrator", &[]), followed);
    assert_eq!(plan("pendulum", &[]), followed);
    assert_eq!(
        plan("dubins", &[]),
        (
            FrtModel::Rollout,
            16,
            Approach::Plan,
            TargetMetric::TimeToGo
        )
    );
    assert_eq!(plan("quad-integrator", &[]), paper);
    // Where the rollout tube does not apply, the unset plan keys are the paper's.
    assert_eq!(plan("dubins", &["zonoreach.model=identified"]), paper);
    assert_eq!(plan("double-integrator-chase", &[]), paper);
    let robust = [
        "zonoreach.robust.enabled=true",
        "zonoreach.robust.disturbance_lo=[0.0,-0.1]",
        "zonoreach.robust.disturbance_hi=[0.0,0.1]",
    ];
    assert_eq!(plan("double-integrator", &robust), paper);
    // ... and an explicit one is judged by the validation.
    let e = ScenarioConfig::load(
        "double-integrator",
        None,
        &[
            "zonoreach.model=identified".to_owned(),
            "zonoreach.plan.frt_model=rollout".to_owned(),
        ],
    )
    .unwrap_err();
    assert!(e.to_string().contains("frt_model"), "{e}");
    // `plan.preset` stands for the four keys; a later key wins.
    assert_eq!(plan("pendulum", &["zonoreach.plan.preset=paper"]), paper);
    assert_eq!(
        plan(
            "dubins",
            &[
                "zonoreach.plan.preset=paper",
                "zonoreach.plan.preset=adaptive"
            ]
        ),
        plan("dubins", &[])
    );
    assert_eq!(
        plan(
            "pendulum",
            &[
                "zonoreach.plan.preset=paper",
                "zonoreach.plan.frt_stretch=4"
            ]
        ),
        (FrtModel::Local, 4, Approach::Brt, TargetMetric::Distance)
    );
    let file = "[zonoreach.plan]\npreset = \"paper\"\napproach = \"plan\"\n";
    let z = ScenarioConfig::load("pendulum", Some(file), &[])
        .unwrap()
        .zonoreach;
    assert_eq!(
        (z.plan.frt_model, z.plan.approach),
        (FrtModel::Local, Approach::Plan)
    );
    let e = ScenarioConfig::load("pendulum", None, &["zonoreach.plan.preset=fast".to_owned()])
        .unwrap_err();
    assert!(
        e.to_string().contains("zonoreach.plan.preset") && e.to_string().contains("\"paper\""),
        "{e}"
    );
}

#[test]
fn only_the_dubins_car_has_a_time_to_go() {
    for (name, has) in [
        ("dubins", true),
        ("pendulum", false),
        ("double-integrator", false),
        ("quad-integrator", false),
    ] {
        let m = ScenarioConfig::load(name, None, &[])
            .unwrap()
            .model()
            .unwrap();
        assert_eq!(m.has_time_to_go(), has, "{name}");
    }
}

#[test]
fn presets_are_table_1() {
    let di = ScenarioConfig::load("double-integrator", None, &[]).unwrap();
    assert_eq!(
        (di.zonoreach.k, di.zonoreach.n_c, di.target_radius),
        (50, 5, 0.1)
    );
    let p = ScenarioConfig::load("pendulum", None, &[]).unwrap();
    assert_eq!(
        (p.zonoreach.k, p.model.u_max, p.target_radius),
        (15, 2.0, 0.05)
    );
    assert_eq!(
        p.pendulum().unwrap().gravity_model(),
        PendulumGravity::CentreOfMass
    );
    let pp = ScenarioConfig::load("pendulum-as-printed", None, &[]).unwrap();
    assert_eq!(
        pp.pendulum().unwrap().gravity_model(),
        PendulumGravity::AsPrinted
    );
    assert_eq!(
        di.zonoreach.brt.backend,
        BrtBackend::Grid,
        "grid is the default"
    );
    let e = ScenarioConfig::load(
        "double-integrator",
        None,
        &["zonoreach.brt.backend=exact".into()],
    )
    .unwrap();
    assert_eq!(e.zonoreach.brt.backend, BrtBackend::Exact);
    let q = ScenarioConfig::load("quad-integrator", None, &[]).unwrap();
    assert_eq!(
        (q.x0.len(), q.zonoreach.brt.backend),
        (4, BrtBackend::Exact)
    );
    let d = ScenarioConfig::load("dubins", None, &[]).unwrap();
    assert_eq!(
        (d.zonoreach.k, d.zonoreach.n_c, d.target_radius, d.x0.len()),
        (40, 10, 0.5, 3)
    );
}

#[test]
fn the_chase_presets_load_and_bad_target_paths_name_the_field() {
    for name in SCENARIOS {
        let c = ScenarioConfig::load(name, None, &[]).unwrap();
        assert_eq!(c.target_path.is_some(), name.ends_with("-chase"), "{name}");
    }
    let di = ScenarioConfig::load("double-integrator-chase", None, &[]).unwrap();
    assert_eq!(di.target_at(1.0).unwrap(), vec![0.7, 0.2]);
    let du = ScenarioConfig::load("dubins-chase", None, &[]).unwrap();
    assert_eq!(du.target_at(9.0).unwrap(), vec![2.0, 0.0, 0.0]);
    let field = |scenario: &str, o: &[&str]| {
        let o: Vec<String> = o.iter().map(|s| s.to_string()).collect();
        ScenarioConfig::load(scenario, None, &o).unwrap_err()
    };
    let di = "double-integrator-chase";
    let du = "dubins-chase";
    let e = field(du, &["target_path.times=[0.0,-1.0]"]);
    assert_eq!(e.field, "target_path.times");
    assert!(e.message.contains("strictly increasing"), "{e}");
    for (scenario, set, want) in [
        (di, "target_path.velocity=[nan,0]", "target_path.velocity"),
        (di, "target_path.velocity=[1]", "target_path.velocity"),
        (di, "target_path.velocity=[1e300,0]", "target_path.velocity"),
        (di, "target_path.times=[0.0]", "target_path.times"),
        (du, "target_path.times=[0.0,inf]", "target_path.times"),
        (du, "target_path.times=[1.0,2.0]", "target_path.times"),
        (du, "target_path.times=[0.0,1.0,2.0]", "target_path.points"),
        (
            du,
            "target_path.points=[[0.5,0,0],[nan,0,0]]",
            "target_path.points[1]",
        ),
        (
            du,
            "target_path.points=[[0.5,0,0],[1,0]]",
            "target_path.points[1]",
        ),
    ] {
        assert_eq!(field(scenario, &[set]).field, want, "{set}");
    }
    assert_eq!(field(du, &["target=[0,0,0]"]).field, "target");
    assert_eq!(
        field(du, &["target_path.kind=bogus"]).field,
        "target_path.kind"
    );
    assert_eq!(
        field(di, &["zonoreach.robust.enabled=true"]).field,
        "target_path"
    );
    // A path on a static preset, from the command line.
    let c = ScenarioConfig::load(
        "double-integrator",
        None,
        &[
            "target_path.kind=constant-velocity".into(),
            "target_path.velocity=[0.1,0]".into(),
        ],
    )
    .unwrap();
    assert!(c.target_path.is_some());
    // A file for the chase preset's system is accepted.
    let c = ScenarioConfig::load(di, Some("system = \"double-integrator\"\n"), &[]).unwrap();
    assert_eq!(c.x0, vec![0.0, 0.0]);
}

#[test]
fn the_example_file_is_the_default() {
    let text = include_str!("../../../scenarios/double-integrator.toml");
    let from_file = ScenarioConfig::load("double-integrator", Some(text), &[]).unwrap();
    assert_eq!(
        from_file,
        ScenarioConfig::preset(SystemKind::DoubleIntegrator)
    );
}

#[test]
fn a_number_too_large_for_an_f64_and_a_negative_damping_say_so() {
    let e = ScenarioConfig::load("pendulum", None, &["time_limit=1e400".into()])
        .expect_err("out of range")
        .to_string();
    assert!(e.contains("out of the range of a 64-bit float"), "{e}");
    let e = ScenarioConfig::load("pendulum", None, &["model.damping=-5".into()])
        .expect_err("negative")
        .to_string();
    assert!(e.contains("must be zero or positive"), "{e}");
    assert!(ScenarioConfig::load("pendulum", None, &["model.damping=0".into()]).is_ok());
}

#[test]
fn sizes_derived_from_settings_are_bounded_and_named() {
    let bad = |set: &[&str], field: &str, says: &str| {
        let set: Vec<String> = set.iter().map(|s| (*s).to_owned()).collect();
        let e = ScenarioConfig::load("double-integrator", None, &set)
            .expect_err("must be refused")
            .to_string();
        assert!(e.contains(field) && e.contains(says), "{set:?}: {e}");
    };
    // ~1e301 steps; 1e6 + 1 steps; a period of 1e300 s; n_c past the FRT horizon.
    bad(&["dt=1e-300"], "time_limit", "at most 1000000");
    bad(
        &["dt=1e-5", "time_limit=10.00001"],
        "time_limit",
        "at most 1000000",
    );
    bad(&["dt=1e300"], "dt", "longest sampling period");
    bad(
        &["zonoreach.n_c=1000000000"],
        "zonoreach.n_c",
        "FRT horizon",
    );
    bad(&["zonoreach.n_c=51"], "zonoreach.n_c", "zonoreach.k = 50");
    // The bounds themselves are allowed.
    let ok = [
        "dt=1e-5".to_owned(),
        "time_limit=10".to_owned(),
        "zonoreach.n_c=50".to_owned(),
    ];
    assert!(ScenarioConfig::load("double-integrator", None, &ok).is_ok());
    assert!(
        ScenarioConfig::load(
            "double-integrator",
            None,
            &["dt=60".into(), "time_limit=60".into()]
        )
        .is_ok()
    );
}

#[test]
fn file_and_overrides_merge_over_the_preset() {
    let file = "[zonoreach]\nk = 30\n[zonoreach.chattering]\nmode = \"low-pass\"\n";
    let c = ScenarioConfig::load(
        "double-integrator",
        Some(file),
        &[
            "x0=[0.4, 0.1]".into(),
            "zonoreach.n_c=3".into(),
            "zonoreach.chattering.mode=hysteresis".into(),
        ],
    )
    .unwrap();
    assert_eq!(c.zonoreach.k, 30);
    assert_eq!(c.zonoreach.n_c, 3);
    assert_eq!(
        c.zonoreach.chattering.mode,
        zonoreach_core::policy::ChatteringMode::Hysteresis
    );
    assert_eq!(c.x0, vec![0.4, 0.1]);
    assert_eq!(c.target_radius, 0.1, "untouched fields keep the preset");
}

#[test]
fn settings_that_would_fail_inside_the_loop_are_refused_with_their_limit() {
    // Each of these passed the validation once and then failed at the first replan (a grid
    // box of 1e308, 1e8 CFL steps, e^(A dt) overflowing) or in the plant (RK4 unstable).
    let e = |scenario: &str, o: &[&str]| {
        let o: Vec<String> = o.iter().map(|s| s.to_string()).collect();
        ScenarioConfig::load(scenario, None, &o)
            .unwrap_err()
            .to_string()
    };
    let di = "double-integrator";
    assert!(e(di, &["zonoreach.brt.box_margin=1e308"]).contains("[0, 100]"));
    assert!(e(di, &["zonoreach.brt.horizon_factor=1e6"]).contains("(0, 10]"));
    assert!(e(di, &["zonoreach.brt.cfl=1e-10"]).contains("[0.05, 1]"));
    assert!(e(di, &["zonoreach.brt.min_box_extent=1e300"]).contains("(0, 1e6]"));
    assert!(e(di, &["zonoreach.brt.intermediate_radius=1e300"]).contains("(0, 1e6]"));
    assert!(e(di, &["zonoreach.chattering.hysteresis_band=1e300"]).contains("[0, 1e6]"));
    assert!(e(di, &["x0=[1.7e308, 1e308]"]).contains("x0: entry 1.7e308"));
    assert!(e(di, &["target=[0, -2e6]"]).contains("target"));
    assert!(e(di, &["target_radius=1e7"]).contains("target_radius"));
    assert!(e(di, &["model.u_max=1e7"]).contains("model.u_max"));
    // The pendulum's fastest rate at Table 1's values: 3.9117 1/s, so dt <= 0.2556 s.
    let p = "pendulum";
    let g = e(p, &["model.gravity=5e5"]);
    assert!(g.starts_with("dt:") && g.contains("fastest rate"), "{g}");
    assert!(e(p, &["model.length=1.7e-5"]).contains("fastest rate"));
    assert!(e(p, &["model.mass=5.7e-11"]).contains("fastest rate"));
    assert!(e(p, &["dt=0.3"]).contains("use dt <= 2.556e-1 s"));
    assert!(ScenarioConfig::load(p, None, &["dt=0.25".into()]).is_ok());
    // The look-ahead: rate k dt <= 20, i.e. k <= 511 at dt = 0.01 (k is capped at 128 by the
    // FRT capacity anyway), k <= 20 at dt = 0.25.
    let k = e(p, &["dt=0.25", "zonoreach.k=21", "zonoreach.n_c=5"]);
    assert!(
        k.starts_with("zonoreach.k:") && k.contains("use k <= 20"),
        "{k}"
    );
    assert!(ScenarioConfig::load(p, None, &["dt=0.25".into(), "zonoreach.k=20".into()]).is_ok());
    let c = ScenarioConfig::preset(SystemKind::Pendulum);
    let rate = c.pendulum().unwrap().fastest_rate();
    assert!((rate - (0.15 + (0.15f64.powi(2) + 4.0 * 14.715).sqrt()) / 2.0).abs() < 1e-12);
}

#[test]
fn bad_configurations_name_the_field() {
    let e = |file: Option<&str>, o: &[&str]| {
        let o: Vec<String> = o.iter().map(|s| s.to_string()).collect();
        ScenarioConfig::load("double-integrator", file, &o)
            .unwrap_err()
            .to_string()
    };
    assert!(e(None, &["target_radius=-1"]).contains("target_radius"));
    assert!(e(None, &["zonoreach.k=500"]).contains("zonoreach.k"));
    assert!(e(None, &["x0=[1.0]"]).contains("x0"));
    assert!(e(None, &["x0=[nan, 0.0]"]).contains("x0"));
    assert!(e(None, &["dt=0"]).contains("dt"));
    assert!(e(None, &["zonoreach.brt.cfl=1.5"]).contains("zonoreach.brt.cfl"));
    assert!(
        e(None, &["zonoreach.brt.exact_intermediate_radius=0.0"])
            .contains("zonoreach.brt.exact_intermediate_radius")
    );
    assert!(e(Some("bogus = 1\n"), &[]).contains("bogus"));
    assert!(e(Some("[zonoreach]\ngrid = 3\n"), &[]).contains("grid"));
    assert!(e(Some("system = \"dubins\"\n"), &[]).contains("system"));
    assert!(
        e(None, &["zonoreach.k=abc"]).contains("zonoreach.k")
            || e(None, &["zonoreach.k=abc"]).contains("invalid type")
    );
    assert!(e(Some("this is not toml"), &[]).contains("config file"));
    assert!(
        ScenarioConfig::load("cartpole", None, &[])
            .unwrap_err()
            .to_string()
            .contains("unknown scenario")
    );
    assert!(e(None, &["model.u_max=0"]).contains("model.u_max"));
    assert!(
        e(None, &["zonoreach.brt.backend=hj"]).contains("brt")
            || e(None, &["zonoreach.brt.backend=hj"]).contains("unknown variant")
    );
    assert!(
        e(
            None,
            &[
                "zonoreach.brt.backend=exact",
                "zonoreach.brt.horizon_factor=3"
            ]
        )
        .contains("zonoreach.brt.horizon_factor")
    );
    let q = ScenarioConfig::load(
        "quad-integrator",
        None,
        &["zonoreach.brt.backend=grid".into()],
    )
    .unwrap_err();
    assert_eq!(q.field, "zonoreach.brt.backend");
    assert!(q.to_string().contains("exact"), "{q}");
}

#[test]
fn bad_identification_settings_name_the_field() {
    let e = |o: &str| {
        let o = vec!["zonoreach.model=identified".to_string(), o.to_string()];
        ScenarioConfig::load("dubins", None, &o)
            .unwrap_err()
            .to_string()
    };
    // The Dubins car has n = 3: the regression has 5 unknowns per component.
    let forgetting = "zonoreach.identify.forgetting: ";
    let noise_count = "zonoreach.identify.noise: must be one standard deviation per state";
    let noise_sd = "zonoreach.identify.noise: must be finite standard deviations";
    let noise_weight = "zonoreach.identify.noise_weight: ";
    let oe_ridge = "zonoreach.identify.output_error_ridge: ";
    let mut cases = vec![
        (
            "zonoreach.identify.output_error=21".to_string(),
            "zonoreach.identify.output_error: 21 is outside its limit: use an integer in 0..=20",
        ),
        (
            "zonoreach.identify.window=4".to_string(),
            "zonoreach.identify.window: must be at least n + 2",
        ),
        (
            "zonoreach.identify.window=65".into(),
            "zonoreach.identify.window",
        ),
        (
            "zonoreach.identify.prior_weight=-1".into(),
            "zonoreach.identify.prior_weight",
        ),
        (
            "zonoreach.identify.prior_weight=inf".into(),
            "zonoreach.identify.prior_weight",
        ),
        (
            "zonoreach.identify.min_excitation=2".into(),
            "zonoreach.identify.min_excitation",
        ),
        (
            "zonoreach.identify.startup_steps=4".into(),
            "zonoreach.identify.startup_steps: must be at least n + 2",
        ),
        (
            "zonoreach.schedule.replan=planner".into(),
            "zonoreach.model: must be \"jacobian\" with schedule.replan = \"planner\"",
        ),
        (
            "zonoreach.identify.state_after=65".into(),
            "zonoreach.identify.state_after: 65 is outside its limit: use an integer in 0..=64",
        ),
        ("zonoreach.identify.noise=[0.01,0.01]".into(), noise_count),
        (
            "zonoreach.identify.noise=[0.01,-0.01,0.02]".into(),
            noise_sd,
        ),
    ];
    for bad in ["0", "1.5", "nan", "-0.5"] {
        cases.push((format!("zonoreach.identify.forgetting={bad}"), forgetting));
    }
    for bad in ["-1", "nan", "inf"] {
        cases.push((
            format!("zonoreach.identify.noise_weight={bad}"),
            noise_weight,
        ));
        cases.push((
            format!("zonoreach.identify.noise=[0.01,0.01,{bad}]"),
            noise_sd,
        ));
        cases.push((
            format!("zonoreach.identify.output_error_ridge={bad}"),
            oe_ridge,
        ));
    }
    for (set, want) in &cases {
        let got = e(set);
        assert!(got.starts_with(want), "{set}: {got}");
    }
    // The limits come from the settings' table, in its words.
    assert!(e("zonoreach.identify.forgetting=1.5").ends_with("use a number in (0, 1]"));
    assert!(e("zonoreach.identify.noise_weight=-1").ends_with("use a number in [0, 1e6]"));
    assert!(e("zonoreach.identify.prior=bogus").contains("zonoreach.identify.prior"));
    assert!(e("zonoreach.model=bogus").contains("zonoreach.model"));
    // The Jacobian model ignores the identification settings; the same window is fine there.
    let ok = vec!["zonoreach.identify.window=4".to_string()];
    assert!(ScenarioConfig::load("dubins", None, &ok).is_ok());
}

#[test]
fn bad_uncertainty_and_robust_settings_name_the_field() {
    let e = |o: &[&str]| {
        let o: Vec<String> = o.iter().map(|s| s.to_string()).collect();
        ScenarioConfig::load("double-integrator", None, &o)
            .unwrap_err()
            .to_string()
    };
    let state = "plant.disturbance.on=state";
    assert!(
        e(&[
            state,
            "plant.disturbance.lo=[0,1]",
            "plant.disturbance.hi=[0,-1]"
        ])
        .starts_with("plant.disturbance: is not a box")
    );
    assert!(
        e(&[
            state,
            "plant.disturbance.lo=[0]",
            "plant.disturbance.hi=[0]"
        ])
        .starts_with("plant.disturbance.lo: has 1 entries")
    );
    assert!(e(&["plant.disturbance.lo=[0,1]"]).starts_with("plant.disturbance.on"));
    assert!(
        e(&["plant.noise.kind=gaussian", "plant.noise.level=[-1,0]"])
            .starts_with("plant.noise.level: entry -1")
    );
    assert!(
        e(&["plant.noise.kind=uniform", "plant.noise.level=[inf,0]"])
            .starts_with("plant.noise.level")
    );
    assert!(e(&["plant.seed=-3"]).starts_with("plant.seed: -3 is not an unsigned integer"));
    assert!(e(&["plant.seed=1.5"]).starts_with("plant.seed"));
    assert!(e(&["plant.mismatch.gain=0"]).starts_with("plant.mismatch.gain"));
    assert!(e(&["plant.mismatch.mass=-1"]).starts_with("plant.mismatch.mass"));
    assert!(e(&["plant.bogus=1"]).contains("bogus"));
    assert!(
        e(&["plant.mismatch.speed=1.1"])
            .starts_with("plant.mismatch.speed: the double-integrator has no speed")
    );
    assert!(
        e(&["plant.disturbance.pattern=against-command"]).starts_with("plant.disturbance.pattern")
    );
    assert!(
        e(&[
            "zonoreach.robust.enabled=true",
            "zonoreach.robust.disturbance_lo=[0,0]",
            "zonoreach.robust.disturbance_hi=[0,inf]"
        ])
        .starts_with("zonoreach.robust.disturbance_hi")
    );
    assert!(e(&["zonoreach.robust.enabled=true"]).starts_with("zonoreach.robust.disturbance_lo"));
    assert!(
        e(&[
            "zonoreach.robust.enabled=true",
            "zonoreach.robust.disturbance_lo=[0,0.1]",
            "zonoreach.robust.disturbance_hi=[0,-0.1]"
        ])
        .contains("not a valid box")
    );
    assert!(
        e(&["zonoreach.robust.disturbance_hi=[0,0.1]"]).starts_with("zonoreach.robust.enabled")
    );
    // A pendulum mismatch that makes the plant's RK4 step unstable is refused up front.
    let p =
        ScenarioConfig::load("pendulum", None, &["plant.mismatch.length=1e-6".into()]).unwrap_err();
    assert_eq!(p.field, "plant.mismatch");
    let ok = ScenarioConfig::load(
        "double-integrator",
        None,
        &[
            state.into(),
            "plant.disturbance.lo=[0,-0.1]".into(),
            "plant.disturbance.hi=[0,0.1]".into(),
            "plant.seed=9223372036854775807".into(),
        ],
    )
    .unwrap();
    assert_eq!(ok.plant.seed, i64::MAX as u64);
}

#[test]
fn the_settings_reference_is_current() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../book/src/settings-reference.md"
    );
    let generated = super::settings_reference();
    if std::env::var_os("ZONOREACH_BLESS").is_some() {
        std::fs::write(path, &generated).unwrap();
    }
    let committed = std::fs::read_to_string(path).unwrap_or_default();
    assert!(
        committed == generated,
        "book/src/settings-reference.md is not the settings' table; rewrite it with \
         `ZONOREACH_BLESS=1 cargo test -p zonoreach-contract settings_reference`"
    );
    // Every key of the table is in it, with its limit.
    for section in zonoreach_core::policy::ZonoReachSettings::SECTIONS {
        for s in section.settings {
            assert!(
                generated.contains(&format!("| `zonoreach.{}` |", s.key)),
                "{}",
                s.key
            );
        }
    }
    assert!(generated.contains("| `zonoreach.plan.frt_stretch` | `1` | an integer in 1..=64;"));
}

#[test]
fn the_old_flat_keys_are_refused_naming_the_new_key() {
    for (old, new) in super::MOVED {
        let set = format!("zonoreach.{old}=1");
        let e = ScenarioConfig::load("double-integrator", None, &[set]).unwrap_err();
        assert_eq!(e.field, format!("zonoreach.{old}"));
        assert!(e.message.contains(&format!("zonoreach.{new}")), "{e}");
        // The new key exists: a file with it in its section loads (or fails on its value only).
        let (section, leaf) = new.split_once('.').unwrap();
        let file = format!("[zonoreach.{section}]\n{leaf} = 1\n");
        if let Err(e) = ScenarioConfig::load("double-integrator", Some(&file), &[]) {
            assert!(!e.message.contains("unknown field"), "{new}: {e}");
        }
    }
    let file = "[zonoreach]\nfrt_stretch = 4\n";
    let e = ScenarioConfig::load("double-integrator", Some(file), &[]).unwrap_err();
    assert!(e.to_string().contains("zonoreach.plan.frt_stretch"), "{e}");
    let e = ScenarioConfig::load("pendulum", None, &["zonoreach.plan=paper".into()]).unwrap_err();
    assert!(e.to_string().contains("zonoreach.plan.preset"), "{e}");
    // A section given as a table is not an old key.
    let ok = ScenarioConfig::load(
        "pendulum",
        Some("[zonoreach.brt]\nbackend = \"exact\"\n"),
        &[],
    );
    assert_eq!(
        ok.unwrap().zonoreach.brt.backend,
        zonoreach_core::policy::BrtBackend::Exact
    );
}

#[test]
fn every_system_is_declared_once_in_order() {
    use super::{SYSTEMS, SystemKind};
    for (i, kind) in SystemKind::ALL.into_iter().enumerate() {
        let spec = kind.spec();
        assert_eq!(spec.kind, kind);
        assert_eq!(SYSTEMS[i].kind, kind);
        assert_eq!(SystemKind::from_name(spec.name), Some(kind));
        // Names, wire ids: one system each.
        for other in &SYSTEMS[i + 1..] {
            assert_ne!(other.name, spec.name);
            assert_ne!(other.wire as u16, spec.wire as u16);
        }
        // The declaration agrees with the model it names.
        let c = ScenarioConfig::preset(kind);
        assert_eq!(c.x0.len(), spec.dim, "{}", spec.name);
        let dim = zonoreach_contract_dim(&c);
        assert_eq!(dim, spec.dim, "{}", spec.name);
        assert_eq!(
            spec.grid_nodes == 0,
            spec.preset.exact_only,
            "{}",
            spec.name
        );
        assert!(super::SCENARIOS.contains(&spec.name));
    }
}

fn zonoreach_contract_dim(c: &ScenarioConfig) -> usize {
    use zonoreach_core::Vector;
    fn dim<D: zonoreach_core::Dynamics>(_: &D) -> usize {
        D::State::DIM
    }
    crate::with_model!(c.model().unwrap(), d => dim(&d))
}

#[test]
fn a_scenario_written_as_toml_reads_back_the_same() {
    for name in super::SCENARIOS {
        let c = ScenarioConfig::preset_named(name).unwrap();
        let text = c.to_toml().unwrap();
        let back = ScenarioConfig::load(name, Some(&text), &[]).unwrap();
        assert_eq!(back, c, "{name}");
        assert!(text.contains("[zonoreach.plan]"), "{name}");
    }
}

#[test]
fn a_mistyped_set_key_is_refused_with_the_closest_key() {
    let e = |set: &str| {
        ScenarioConfig::load("double-integrator", None, &[set.to_owned()])
            .unwrap_err()
            .to_string()
    };
    let kk = e("zonoreach.kk=60");
    assert!(
        kk.starts_with("zonoreach.kk: --set names no setting"),
        "{kk}"
    );
    assert!(kk.contains("did you mean zonoreach.k?"), "{kk}");
    let stretch = e("zonoreach.plan.frt_strech=4");
    assert!(
        stretch.contains("did you mean zonoreach.plan.frt_stretch?"),
        "{stretch}"
    );
    let far = e("zonoreach.brt.zzzzzz=1");
    assert!(!far.contains("did you mean"), "{far}");
    assert!(e("tagret_radius=0.2").contains("did you mean target_radius?"));
}

#[test]
fn type_errors_name_the_field_and_the_types_in_words() {
    let e = |set: &str| ScenarioConfig::load("pendulum", None, &[set.to_owned()]).unwrap_err();
    let k = e("zonoreach.k=abc");
    assert_eq!(k.field, "zonoreach.k");
    assert_eq!(
        k.message,
        "got the text \"abc\", expected a whole number (0 or more)"
    );
    let x0 = e("x0=1");
    assert_eq!(x0.field, "x0");
    assert!(x0.message.contains("expected a list"), "{x0}");
    for set in [
        "zonoreach.brt.cfl=[1]",
        "zonoreach.brt.early_stop=3",
        "zonoreach.k=-3",
    ] {
        let m = e(set).to_string();
        assert!(
            !m.contains("usize") && !m.contains("f64") && !m.contains("sequence"),
            "{m}"
        );
    }
    let file = "system = \"dubins\"\n";
    let wrong = ScenarioConfig::load("pendulum", Some(file), &[]).unwrap_err();
    assert!(wrong.message.contains("runs 'pendulum'"), "{wrong}");
}

#[test]
fn a_huge_value_is_not_echoed_whole() {
    let text = format!("dt = \"{}\"\n", "x".repeat(100_000));
    let e = ScenarioConfig::load("double-integrator", Some(&text), &[])
        .unwrap_err()
        .to_string();
    assert!(e.len() < 600, "{} characters", e.len());
    assert!(e.contains("characters left out") && e.contains("dt"), "{e}");
}

/// The longest run of consecutive ASCII digits in `s`.
fn longest_digit_run(s: &str) -> usize {
    s.split(|c: char| !c.is_ascii_digit())
        .map(str::len)
        .max()
        .unwrap_or(0)
}

#[test]
fn extreme_values_are_spelled_in_messages_as_debug_does() {
    for scenario in ["double-integrator", "pendulum", "dubins"] {
        let n = ScenarioConfig::load(scenario, None, &[])
            .unwrap()
            .system
            .dim();
        // A state vector of the scenario's dimension with `first` as its first entry.
        let vector = |first: &str| {
            let mut v = vec![first.to_owned()];
            v.resize(n, "0.0".to_owned());
            format!("[{}]", v.join(","))
        };
        let x0 = format!("x0={}", vector("1e300"));
        let target = format!("target={}", vector("1.5e300"));
        let tiny_x0 = format!("x0={}", vector("-1e-300"));
        // Each is refused, and the message names the value as `{:?}` spells it.
        let refused: Vec<(Vec<&str>, &str)> = vec![
            (vec!["dt=1e-300"], "1e-300"),
            (vec!["dt=1e300"], "1e300"),
            (vec!["dt=-1e-300"], "-1e-300"),
            (vec!["dt=-2"], "-2.0"),
            (vec!["time_limit=1e300"], "1e300"),
            (vec!["time_limit=-1e-300"], "-1e-300"),
            (
                vec!["dt=0.30000000000000004", "time_limit=1e300"],
                "0.30000000000000004",
            ),
            (vec!["target_radius=1e300"], "1e300"),
            (vec!["target_radius=-1e-300"], "-1e-300"),
            (vec!["model.u_max=1e300"], "1e300"),
            (vec!["model.u_max=-1e-300"], "-1e-300"),
            (vec![x0.as_str()], "1e300"),
            (vec![target.as_str()], "1.5e300"),
            (vec!["plant.mismatch.gain=1e300"], "1e300"),
            (vec!["plant.mismatch.gain=-1e-300"], "-1e-300"),
            (vec!["zonoreach.brt.cfl=1e-300"], "1e-300"),
            (vec!["zonoreach.brt.box_margin=1e300"], "1e300"),
            (vec!["zonoreach.k=1e300"], "1e300"),
            (vec!["plant.seed=1e300"], "1e300"),
            (vec!["plant.seed=[1e300]"], "[1e300]"),
            (
                vec!["target_path.kind=waypoints", "target_path.times=[1e300]"],
                "1e300",
            ),
            (
                vec![
                    "target_path.kind=waypoints",
                    "target_path.times=[-1e300,-1e300]",
                ],
                "-1e300",
            ),
        ];
        for (set, value) in &refused {
            let set: Vec<String> = set.iter().map(|s| (*s).to_owned()).collect();
            let e = ScenarioConfig::load(scenario, None, &set)
                .expect_err("must be refused")
                .to_string();
            assert!(longest_digit_run(&e) <= 20, "{scenario} {set:?}: {e}");
            assert!(e.contains(value), "{scenario} {set:?}: no {value} in: {e}");
        }
        // These may load; where one is refused, its message has no long run of digits.
        for set in [
            vec!["model.u_max=1e-300".to_owned()],
            vec!["target_radius=1e-300".to_owned()],
            vec![tiny_x0.clone()],
            vec!["dt=1e-300".to_owned(), "time_limit=1e-300".to_owned()],
        ] {
            if let Err(e) = ScenarioConfig::load(scenario, None, &set) {
                let e = e.to_string();
                assert!(longest_digit_run(&e) <= 20, "{scenario} {set:?}: {e}");
            }
        }
    }
    // The models' own checks name the parameter's value the same way.
    for (scenario, set, value) in [
        ("pendulum", "model.damping=-1e-300", "damping = -1e-300"),
        ("pendulum", "model.mass=-2", "mass = -2.0"),
        ("dubins", "model.speed=-1e-300", "speed = -1e-300"),
    ] {
        let e = ScenarioConfig::load(scenario, None, &[set.to_owned()])
            .expect_err("must be refused")
            .to_string();
        assert!(e.contains(value), "{scenario} {set}: no {value} in: {e}");
    }
    // The realtime pacing check names dt as `{:?}` spells it.
    let c = ScenarioConfig::load(
        "double-integrator",
        None,
        &["dt=0.30000000000000004".into()],
    )
    .unwrap();
    let e = c.check_realtime_timeout(100).unwrap_err().to_string();
    assert!(
        e.starts_with("dt = 0.30000000000000004 s is not shorter"),
        "{e}"
    );
}
