//! Criterion benchmarks of the rig: one full replan and one non-replan step of the ZonoReach
//! policy per scenario, the two-process round trip over iceoryx2 (busy-poll and blocking wait),
//! a Unix datagram socket and UDP on 127.0.0.1 in the same run, the closed-loop cycle through two
//! processes (the plant side publishes, the controller process computes a policy step, the
//! plant receives), the control thread's cycle with the planning thread idle and busy, and BRT
//! solve time against nodes per axis.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use glam::{DVec2, DVec3};
use std::hint::black_box;
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use zonoreach_contract::scenario::ScenarioConfig;
use zonoreach_contract::with_model;
use zonoreach_core::hj::SolverSettings;
use zonoreach_core::{DoubleIntegrator, Vector};
use zonoreach_lab::latency::{self, Iox, Link, Socket, Transport, Wait};
use zonoreach_runtime::harness::{self, Feedback, PolicyChoice};
use zonoreach_runtime::harness::{grid_brt, grid_brt_in};

/// Algorithm 1's plan, then `set` (the figures in the docs are the paper's plan's unless a
/// bench sets the plan's keys).
fn paper_plan(set: &[String]) -> Vec<String> {
    std::iter::once("zonoreach.plan.preset=paper".to_owned())
        .chain(set.iter().cloned())
        .collect()
}

/// Times only the steps that replan (`replan = true`) or only the others, over `iters` of them.
fn policy_steps<V: zonoreach_core::Vector>(
    p: &mut dyn Feedback<V>,
    x: V,
    replan: bool,
    iters: u64,
) -> Duration {
    let mut total = Duration::ZERO;
    let mut n = 0;
    while n < iters {
        let t0 = Instant::now();
        let a = p.act(black_box(x), 0.0).expect("steps");
        let dt = t0.elapsed();
        if a.replanned == replan {
            total += dt;
            n += 1;
        }
    }
    total
}

fn bench_policy(c: &mut Criterion) {
    let mut g = c.benchmark_group("policy_step");
    g.sample_size(10);
    // The default precision (f32) under the plain names, f64 with a suffix.
    for (precision, suffix) in [("f32", ""), ("f64", "-f64")] {
        for scenario in ["double-integrator", "pendulum", "dubins"] {
            let set = [format!("zonoreach.brt.precision={precision}")];
            let cfg = ScenarioConfig::load(scenario, None, &paper_plan(&set)).expect("preset");
            with_model!(cfg.model().expect("preset model"), d => {
                let x = Vector::try_from_slice(&cfg.x0).expect("x0 of the state's dimension");
                let mut p = harness::build(d, &cfg, PolicyChoice::ZonoReach).expect("builds");
                g.bench_function(format!("{scenario}{suffix}/replan"), |b| {
                    b.iter_custom(|n| policy_steps(p.as_mut(), x, true, n))
                });
                g.bench_function(format!("{scenario}{suffix}/step"), |b| {
                    b.iter_custom(|n| policy_steps(p.as_mut(), x, false, n))
                });
            });
        }
    }
    // The grid with the exact backend's smaller intermediate ball (why the two backends have
    // their own radius, the book), in f64 as when the book's figures were measured.
    let set = [
        "zonoreach.brt.intermediate_radius=0.005".to_string(),
        "zonoreach.brt.precision=f64".to_string(),
    ];
    let cfg = ScenarioConfig::load("double-integrator", None, &paper_plan(&set)).expect("valid");
    let x = DVec2::new(cfg.x0[0], cfg.x0[1]);
    let d = DoubleIntegrator::new(cfg.model.u_max).expect("preset");
    let mut p = harness::build(d, &cfg, PolicyChoice::ZonoReach).expect("builds");
    g.bench_function("double-integrator_intermediate-radius-0.005/replan", |b| {
        b.iter_custom(|n| policy_steps(p.as_mut(), x, true, n))
    });
    // The robust variant (the grid's game, the disturbance tube, the robust intermediate
    // target) beside the nominal replans above: a disturbance box on the input's channel
    // (|w| <= 0.1 on the acceleration; the pendulum's torque, the Dubins turn rate), f32.
    for (scenario, lo, hi) in [
        ("double-integrator", "[0.0,-0.1]", "[0.0,0.1]"),
        ("pendulum", "[0.0,-0.2]", "[0.0,0.2]"),
        ("dubins", "[0.0,0.0,-0.1]", "[0.0,0.0,0.1]"),
    ] {
        let set = [
            "zonoreach.robust.enabled=true".to_string(),
            format!("zonoreach.robust.disturbance_lo={lo}"),
            format!("zonoreach.robust.disturbance_hi={hi}"),
        ];
        let cfg = ScenarioConfig::load(scenario, None, &paper_plan(&set)).expect("valid");
        with_model!(cfg.model().expect("preset model"), d => {
            let x = Vector::try_from_slice(&cfg.x0).expect("x0 of the state's dimension");
            let mut p = harness::build(d, &cfg, PolicyChoice::ZonoReach).expect("builds");
            g.bench_function(format!("{scenario}-robust/replan"), |b| {
                b.iter_custom(|n| policy_steps(p.as_mut(), x, true, n))
            });
        });
    }
    g.finish();
}

/// The echo process, stopped by pid when dropped; then the run's iceoryx2 domain is removed.
struct Echo(Child, String);

impl Drop for Echo {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
        if let Ok(cfg) = zonoreach_transport::endpoint::config(&self.1) {
            zonoreach_transport::endpoint::release_domain(&cfg);
        }
    }
}

/// The pinger's end and the echo process for transport `t`, waiting mode `w`.
fn rig(t: Transport, w: Wait, scenario: Option<&str>) -> (Box<dyn Link>, Echo) {
    // One name per rig: a later rig with the same transport and wait (the closed-loop group
    // after the round trips) must not open the service an earlier, killed echo left behind
    // (iceoryx2 then reports `HangsInCreation`).
    static RIGS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = RIGS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let id = format!("bench-{}-{n}-{}-{}", std::process::id(), t.name(), w.name());
    let dir = std::env::temp_dir();
    let ping = dir.join(format!("zr-{id}-ping.sock"));
    let echo = dir.join(format!("zr-{id}-echo.sock"));
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_ipc-echo"));
    cmd.args([t.name(), w.name()]).stdout(Stdio::piped());
    let (mut iox, mut sock) = (None, None);
    if t == Transport::Iceoryx2 {
        iox = Some(Iox::open(&id, true, w).expect("iceoryx2"));
        cmd.arg(&id);
    } else {
        let s = if t == Transport::Uds {
            Socket::uds(ping, w)
        } else {
            Socket::udp(w)
        }
        .expect("socket");
        cmd.arg(s.address().expect("address"));
        if t == Transport::Uds {
            cmd.arg(&echo);
        }
        sock = Some(s);
    }
    if let Some(s) = scenario {
        cmd.args(["--scenario", s]);
    }
    let mut child = Echo(cmd.spawn().expect("ipc-echo starts"), id.clone());
    let mut line = String::new();
    BufReader::new(child.0.stdout.take().expect("stdout"))
        .read_line(&mut line)
        .expect("ready line");
    let addr = line
        .trim()
        .strip_prefix("ready ")
        .expect("ready")
        .to_string();
    let mut link: Box<dyn Link> = match (iox, sock) {
        (Some(i), _) => Box::new(i),
        (None, Some(s)) => {
            s.connect(&addr).expect("connect");
            Box::new(s)
        }
        _ => unreachable!("one transport"),
    };
    latency::handshake(link.as_mut(), Duration::from_secs(10)).expect("echo answers");
    (link, child)
}

fn round_trips(link: &mut dyn Link, seq: &mut u64, iters: u64) -> Duration {
    let t0 = Instant::now();
    for _ in 0..iters {
        *seq += 1;
        link.send(*seq).expect("send");
        while link
            .recv(Duration::from_secs(2))
            .expect("recv")
            .expect("answered")
            != *seq
        {}
    }
    t0.elapsed()
}

fn bench_ipc(c: &mut Criterion) {
    iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Error);
    let mut g = c.benchmark_group("ipc_round_trip");
    for t in [Transport::Iceoryx2, Transport::Uds, Transport::Udp] {
        for w in [Wait::Spin, Wait::Block] {
            let (mut link, _echo) = rig(t, w, None);
            let mut seq = 0;
            g.bench_function(format!("{}/{}", t.name(), w.name()), |b| {
                b.iter_custom(|n| round_trips(link.as_mut(), &mut seq, n))
            });
            let _ = link.send(u64::MAX);
            drop(link);
        }
    }
    g.finish();

    // Plant publishes, controller computes one policy step, plant receives.
    let mut g = c.benchmark_group("closed_loop_cycle");
    g.sample_size(10);
    for scenario in ["pendulum", "dubins"] {
        let (mut link, _echo) = rig(Transport::Iceoryx2, Wait::Spin, Some(scenario));
        let mut seq = 0;
        g.bench_function(format!("iceoryx2-spin/{scenario}"), |b| {
            b.iter_custom(|n| round_trips(link.as_mut(), &mut seq, n))
        });
        let _ = link.send(u64::MAX);
        drop(link);
    }
    g.finish();
}

macro_rules! scale2 {
    ($g:expr, $p:expr, $s:expr, $($n:literal),*) => {$(
        let mut solver = grid_brt::<DVec2>($n).expect("2-D");
        $g.bench_with_input(BenchmarkId::new("double-integrator-2d", $n), &$n, |b, _| {
            b.iter(|| solver.solve(black_box($p), $s).expect("solves"))
        });
    )*};
}

macro_rules! scale3 {
    ($g:expr, $p:expr, $s:expr, $($n:literal),*) => {$(
        let mut solver = grid_brt::<DVec3>($n).expect("3-D");
        $g.bench_with_input(BenchmarkId::new("dubins-3d", $n), &$n, |b, _| {
            b.iter(|| solver.solve(black_box($p), $s).expect("solves"))
        });
    )*};
}

fn bench_brt_scaling(c: &mut Criterion) {
    let settings = SolverSettings::default();
    let mut g = c.benchmark_group("brt_scaling_nodes");
    g.sample_size(10);
    let di = zonoreach_benches::di_brt_problem();
    scale2!(g, &di, &settings, 21, 31, 41, 61, 81, 101);
    let du = zonoreach_benches::dubins_brt_problem();
    scale3!(g, &du, &settings, 11, 21, 31, 41);
    g.finish();
}

/// The control thread's cycle under the planner schedule (`schedule.replan = "planner"`): the
/// command of eq. (21) from the plan in force at the state (`ZonoReach::control`, what the control
/// thread does between receive and publish), with the planning thread idle and with it busy making
/// plans back to back (the paper's grid, on the other core), per paper scenario. The ratio of the
/// two is the planner's interference (caches, memory bandwidth, scheduling).
fn bench_control_cycle(c: &mut Criterion) {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};
    use zonoreach_core::policy::{Plan, ZonoReach};
    let mut g = c.benchmark_group("control_cycle");
    g.sample_size(20);
    for scenario in ["double-integrator", "pendulum", "dubins"] {
        let set = ["zonoreach.schedule.replan=planner".to_string()];
        let cfg = ScenarioConfig::load(scenario, None, &paper_plan(&set)).expect("preset");
        with_model!(cfg.model().expect("preset model"), d => {
            let x0 = Vector::try_from_slice(&cfg.x0).expect("x0 of the state's dimension");
            let goal = Vector::try_from_slice(&cfg.target).expect("target of the state's dimension");
            let nodes = cfg.system.grid_nodes();
            let mut policy = ZonoReach::<_, { zonoreach_contract::scenario::MAX_FRT_STEPS }, _>::new(
                d,
                cfg.zonoreach,
                cfg.dt,
                goal,
                cfg.target_radius,
                grid_brt_in::<_, f32>(nodes).expect("grid"),
            )
            .expect("policy");
            policy.plan_now(x0).expect("first plan");
            for busy in [false, true] {
                let stop = Arc::new(AtomicBool::new(false));
                let planner_thread = busy.then(|| {
                    let planner = policy.planner();
                    let mut plan =
                        Box::new(Plan::new(grid_brt_in::<_, f32>(nodes).expect("grid")));
                    let stop = Arc::clone(&stop);
                    std::thread::spawn(move || {
                        let mut id = 1;
                        while !stop.load(Ordering::Relaxed) {
                            id += 1;
                            let _ = planner.plan(&mut plan, x0, 0.0, 0, id);
                        }
                    })
                });
                let name = if busy { "planner-busy" } else { "planner-idle" };
                g.bench_function(format!("{scenario}/{name}"), |b| {
                    b.iter(|| policy.control(black_box(x0)).expect("control"))
                });
                stop.store(true, Ordering::Relaxed);
                if let Some(t) = planner_thread {
                    t.join().expect("the planning thread");
                }
            }
        });
    }
    g.finish();
}

criterion_group!(
    benches,
    bench_policy,
    bench_control_cycle,
    bench_ipc,
    bench_brt_scaling
);
criterion_main!(benches);
