//! Criterion benchmark of one full ZonoReach replan with the exact BRT backend (issue 8), for
//! every scenario at its x0: linearise, discretise, FRT and intermediate target (Algorithm 1,
//! lines 2–9), the exact backend's prepare (line 10) and the first V / grad V query with the
//! command of eq. (21) (lines 12–13). Target: <= 50 us per replan.
//!
//! `n_c = 1` makes every `step` a replan at the same state.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use zonoreach_controller::experiment::policy_settings;
use zonoreach_controller::policy::{BrtBackend, ZonoReach};
use zonoreach_shared::scenario::{MAX_FRT_STEPS, ScenarioConfig, SystemKind};
use zonoreach_shared::{ChainOfIntegrators4, DoubleIntegrator, DubinsCar, Dynamics, Vector};

fn bench_one<D: Dynamics>(c: &mut Criterion, name: &str, d: D, config: &ScenarioConfig) {
    let mut s = policy_settings(config);
    s.brt = BrtBackend::Exact;
    s.n_c = 1;
    let goal = D::State::from_fn(|i| config.target[i]);
    let x0 = D::State::from_fn(|i| config.x0[i]);
    let mut p = Box::new(
        ZonoReach::<D, MAX_FRT_STEPS, 1, 1, 1>::new(d, s, goal, config.target_radius)
            .expect("valid settings"),
    );
    c.bench_function(&format!("exact_replan/{name}"), |b| {
        b.iter(|| black_box(p.step(black_box(x0)).expect("ok").u))
    });
}

fn bench_exact_replan(c: &mut Criterion) {
    for kind in [
        SystemKind::DoubleIntegrator,
        SystemKind::Pendulum,
        SystemKind::PendulumAsPrinted,
        SystemKind::Dubins,
        SystemKind::QuadIntegrator,
    ] {
        let config = ScenarioConfig::preset(kind);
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

criterion_group!(benches, bench_exact_replan);
criterion_main!(benches);
