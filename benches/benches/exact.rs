//! Criterion benchmark of one full ZonoReach replan with the exact BRT backend, for
//! every scenario at its x0: linearise, discretise, FRT and intermediate target (Algorithm 1,
//! lines 2–9), the exact backend's prepare (line 10) and the first V / grad V query with the
//! command of eq. (21) (lines 12–13). Target: <= 50 us per replan.
//!
//! `n_c = 1` makes every `step` a replan at the same state.
//!
//! `exact_replan/<scenario>-away-stretch<s>`: the adaptive FRT horizon's replan
//! (`zonoreach.plan.frt_stretch`) against the paper's from a start that moves away from the target;
//! `.../<scenario>-away-rollout-stretch<s>` the same with the rollout tube (`zonoreach.plan.frt_model`),
//! `.../dubins-away-rollout-ttg-stretch16` ranked by the time to go (`zonoreach.plan.target_metric`),
//! `.../pendulum-away-rollout-plan-only-stretch16` followed into the target
//! (`zonoreach.plan.approach = "plan-only"`) beside `.../pendulum-away-stretch1`.
//!
//! `exact_inside/...`: the costly case of a query, when x_int lies inside the selected FRS and
//! the signed distance needs the depth to the nearest facet (`ZonoRef::depth_normal`, C(p, n-1)
//! facets): a point inside FRS_j of the chain of four integrators (dt = 0.04, p = j generators)
//! and of the double integrator (dt = 0.01, j = 50).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use zonoreach_contract::scenario::{MAX_FRT_STEPS, ScenarioConfig, SystemKind};
use zonoreach_core::exact::ExactBrt;
use zonoreach_core::policy::{BrtBackend, ZonoReach};
use zonoreach_core::{ChainOfIntegrators4, DoubleIntegrator, DubinsCar, Dynamics, Vector};

/// Algorithm 1's plan, then `set` (the figures in the docs are the paper's plan's unless a
/// bench sets the plan's keys).
fn paper_plan(set: &[String]) -> Vec<String> {
    std::iter::once("zonoreach.plan.preset=paper".to_owned())
        .chain(set.iter().cloned())
        .collect()
}

fn bench_one<D: Dynamics>(c: &mut Criterion, name: &str, d: D, config: &ScenarioConfig) {
    let mut s = config.zonoreach;
    s.brt.backend = BrtBackend::Exact;
    s.n_c = 1;
    let goal = D::State::from_fn(|i| config.target[i]);
    let x0 = D::State::from_fn(|i| config.x0[i]);
    let mut p = Box::new(
        ZonoReach::<D, MAX_FRT_STEPS, _>::new(
            d,
            s,
            config.dt,
            goal,
            config.target_radius,
            ExactBrt::<D::State, MAX_FRT_STEPS>::new(),
        )
        .expect("valid settings"),
    );
    c.bench_function(&format!("exact_replan/{name}"), |b| {
        b.iter(|| black_box(p.step(black_box(x0)).expect("ok").u))
    });
}

/// The robust variant's exact replan beside the nominal one: a box on the input's channel
/// (matched: the shrunk input box) and one on every component (the Pontryagin difference, the
/// disturbance tube with its reductions).
fn bench_robust(c: &mut Criterion) {
    for (name, lo, hi) in [
        ("double-integrator-robust", "[0.0,-0.1]", "[0.0,0.1]"),
        (
            "double-integrator-robust-unmatched",
            "[-0.01,-0.1]",
            "[0.01,0.1]",
        ),
    ] {
        let set = [
            "zonoreach.robust.enabled=true".to_string(),
            format!("zonoreach.robust.disturbance_lo={lo}"),
            format!("zonoreach.robust.disturbance_hi={hi}"),
        ];
        let config =
            ScenarioConfig::load("double-integrator", None, &paper_plan(&set)).expect("valid");
        let d = DoubleIntegrator::new(config.model.u_max).expect("valid");
        bench_one(c, name, d, &config);
    }
    let set = [
        "zonoreach.robust.enabled=true".to_string(),
        "zonoreach.robust.disturbance_lo=[0.0,0.0,-0.1]".to_string(),
        "zonoreach.robust.disturbance_hi=[0.0,0.0,0.1]".to_string(),
    ];
    let config = ScenarioConfig::load("dubins", None, &paper_plan(&set)).expect("valid");
    bench_one(c, "dubins-robust", DubinsCar::default(), &config);
}

fn bench_exact_replan(c: &mut Criterion) {
    for kind in [
        SystemKind::DoubleIntegrator,
        SystemKind::Pendulum,
        SystemKind::PendulumAsPrinted,
        SystemKind::Dubins,
        SystemKind::QuadIntegrator,
    ] {
        let config = ScenarioConfig::paper_preset(kind);
        let m = &config.model;
        match kind {
            SystemKind::DoubleIntegrator => bench_one(
                c,
                kind.name(),
                DoubleIntegrator::new(m.u_max).expect("valid"),
                &config,
            ),
            SystemKind::Pendulum | SystemKind::PendulumAsPrinted => {
                bench_one(c, kind.name(), config.pendulum().expect("valid"), &config);
            }
            SystemKind::Dubins => bench_one(
                c,
                kind.name(),
                DubinsCar::new(m.speed, m.u_max).expect("valid"),
                &config,
            ),
            SystemKind::QuadIntegrator => bench_one(
                c,
                kind.name(),
                ChainOfIntegrators4::new(m.u_max).expect("valid"),
                &config,
            ),
        }
    }
}

/// The adaptive FRT horizon's replan (`plan.frt_stretch = 16`) beside the paper's, from a start the
/// paper's tube cannot hold the target from: x0 = [-1, -1] on the double integrator (the stretched
/// tubes of 1, 2, 4 and 8 periods per step are made before the one of 16 holds it) and the Dubins
/// car facing away (no stretch holds it: all five tubes, then the kept one again). The same with
/// the rollout tube (`plan.frt_model = "rollout"`: four nominals at each stretch, the plan before's
/// warm start among them, as every replan at the same state has one), and on the Dubins car ranked
/// by the time to go (`plan.target_metric = "time-to-go"`); the pendulum falling away with the plan
/// followed into the target.
fn bench_stretch(c: &mut Criterion) {
    for (scenario, x0) in [
        ("double-integrator", "[-1.0,-1.0]"),
        ("dubins", "[2.0,0.0,0.0]"),
    ] {
        for (stretch, model, ttg) in [
            (1, "local", false),
            (16, "local", false),
            (1, "rollout", false),
            (16, "rollout", false),
            (16, "rollout", true),
        ] {
            // The time to go: the Dubins car's.
            if ttg && scenario != "dubins" {
                continue;
            }
            let mut set = vec![
                format!("x0={x0}"),
                format!("zonoreach.plan.frt_stretch={stretch}"),
                format!("zonoreach.plan.frt_model={model}"),
            ];
            if ttg {
                set.push("zonoreach.plan.target_metric=time-to-go".to_owned());
                set.push("zonoreach.plan.approach=plan".to_owned());
            }
            let config = ScenarioConfig::load(scenario, None, &paper_plan(&set)).expect("valid");
            let name = match (model, ttg) {
                ("local", _) => format!("{scenario}-away-stretch{stretch}"),
                (_, false) => format!("{scenario}-away-rollout-stretch{stretch}"),
                (_, true) => format!("{scenario}-away-rollout-ttg-stretch{stretch}"),
            };
            if scenario == "dubins" {
                bench_one(c, &name, DubinsCar::default(), &config);
            } else {
                bench_one(c, &name, DoubleIntegrator::default(), &config);
            }
        }
    }
    // The pendulum falling away (the swing round): the paper's replan beside the rollout
    // tube's followed into the target (`plan.approach = "plan-only"`, no BRT).
    for (name, set) in [
        ("pendulum-away-stretch1", &[][..]),
        (
            "pendulum-away-rollout-plan-only-stretch16",
            &[
                "zonoreach.plan.frt_model=rollout",
                "zonoreach.plan.frt_stretch=16",
                "zonoreach.plan.approach=plan-only",
            ][..],
        ),
    ] {
        let mut set: Vec<String> = set.iter().map(|s| (*s).to_owned()).collect();
        set.push("x0=[-0.35,-0.6]".to_owned());
        let config = ScenarioConfig::load("pendulum", None, &paper_plan(&set)).expect("valid");
        bench_one(c, name, config.pendulum().expect("valid"), &config);
    }
}

fn bench_inside(c: &mut Criterion) {
    use zonoreach_core::discretize::discretize;
    use zonoreach_core::frt::ForwardTube;
    fn one<D: Dynamics>(c: &mut Criterion, name: &str, d: D, dt: f64, j: usize) {
        let x = D::State::ZERO;
        let m = discretize(&d.linearize(x, 0.0).expect("valid"), dt).expect("valid");
        let mut tube = Box::new(ForwardTube::<D::State, MAX_FRT_STEPS>::new());
        tube.compute(&m, x, d.input_box(), j).expect("valid");
        let z = tube.frs(j).expect("computed");
        // Inside, near the last generator's facets: a typical depth query.
        let y = z.center + z.generators[j - 1] * 0.3;
        c.bench_function(&format!("exact_inside/{name}_depth_p={j}"), |b| {
            b.iter(|| black_box(z.depth_normal(black_box(y))))
        });
    }
    one(
        c,
        "quad-integrator",
        ChainOfIntegrators4::new(1.0).expect("valid"),
        0.04,
        20,
    );
    one(
        c,
        "quad-integrator",
        ChainOfIntegrators4::new(1.0).expect("valid"),
        0.04,
        30,
    );
    one(
        c,
        "double-integrator",
        DoubleIntegrator::new(1.0).expect("valid"),
        0.01,
        50,
    );
}

criterion_group!(
    benches,
    bench_exact_replan,
    bench_robust,
    bench_stretch,
    bench_inside
);
criterion_main!(benches);
