//! `controller`: the controller process. Receives the plant state on `zonoreach/<run-id>/state`,
//! runs the same policy code as `zonoreach simulate`, publishes the command on
//! `zonoreach/<run-id>/command`, and at the end writes a JSON report (trajectory, outcome,
//! allocation count) for the launcher.
//!
//! ```text
//! controller <scenario> --run-id ID --report FILE [--config FILE] [--set KEY=VALUE]...
//!            [--timeout-ms 2000]
//! ```

use core::time::Duration;
use iceoryx2::prelude::*;
use serde_json::{Value, json};
use std::alloc::{GlobalAlloc, Layout, System};
use std::process::ExitCode;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;
use zonoreach_controller::experiment::{self, GRID_DOUBLE_INTEGRATOR, GRID_DUBINS, GRID_PENDULUM};
use zonoreach_controller::policy::ZonoReach;
use zonoreach_controller::sim::{self, Record, Status};
use zonoreach_shared::ipc::{self, Command, CommandKind, Header, PlantState, SystemId};
use zonoreach_shared::scenario::{MAX_FRT_STEPS, ScenarioConfig, SystemKind};
use zonoreach_shared::{DoubleIntegrator, DubinsCar, Dynamics, Vector};

/// Counts every allocation of the process (it is single-threaded in its loop).
struct CountingAlloc;

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

// SAFETY: forwards to the system allocator unchanged; the counter is an atomic.
unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: forwarded contract.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: forwarded contract.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded contract.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: forwarded contract.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

struct Args {
    scenario: String,
    run_id: String,
    report: String,
    config: Option<String>,
    set: Vec<String>,
    timeout: Duration,
}

fn parse_args() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let mut a = Args {
        scenario: String::new(),
        run_id: String::new(),
        report: String::new(),
        config: None,
        set: Vec::new(),
        timeout: Duration::from_millis(2000),
    };
    while let Some(arg) = it.next() {
        let mut val = |name: &str| it.next().ok_or_else(|| format!("{name} needs a value"));
        match arg.as_str() {
            "--run-id" => a.run_id = val("--run-id")?,
            "--report" => a.report = val("--report")?,
            "--config" => a.config = Some(val("--config")?),
            "--set" => a.set.push(val("--set")?),
            "--timeout-ms" => {
                let v = val("--timeout-ms")?;
                let ms: u64 = v
                    .parse()
                    .map_err(|_| format!("--timeout-ms {v} is not a number of milliseconds"))?;
                a.timeout = Duration::from_millis(ms);
            }
            s if s.starts_with("--") => return Err(format!("unknown option {s}")),
            s => a.scenario = s.to_string(),
        }
    }
    if a.scenario.is_empty() || a.run_id.is_empty() || a.report.is_empty() {
        return Err("usage: controller <scenario> --run-id ID --report FILE [--config FILE] [--set KEY=VALUE]...".into());
    }
    Ok(a)
}

fn system_id(k: SystemKind) -> SystemId {
    match k {
        SystemKind::DoubleIntegrator => SystemId::DoubleIntegrator,
        SystemKind::Pendulum => SystemId::Pendulum,
        SystemKind::PendulumAsPrinted => SystemId::PendulumAsPrinted,
        SystemKind::Dubins => SystemId::Dubins,
    }
}

/// An FRS at a replan: time, centre and generators on the first two axes, generator count.
type FrsRaw = (f64, [f64; 2], [[f64; 2]; MAX_FRT_STEPS], usize);

fn num(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

fn run<D: Dynamics + Clone, const N0: usize, const N1: usize, const N2: usize>(
    d: D,
    cfg: &ScenarioConfig,
    args: &Args,
) -> Result<Value, String> {
    let system = system_id(cfg.system);
    let n = D::State::DIM;
    let (state_name, command_name) = ipc::service_names(&args.run_id)?;
    ipc::endpoint::cleanup_dead_nodes();
    let node = ipc::endpoint::node(&format!("controller-{}", args.run_id))?;
    let name = |s: &str| -> Result<ServiceName, String> {
        s.try_into().map_err(|e| format!("service name {s}: {e:?}"))
    };
    let state_svc = node
        .service_builder(&name(&state_name)?)
        .publish_subscribe::<PlantState>()
        .open_or_create()
        .map_err(|e| format!("cannot open service {state_name}: {e:?}"))?;
    let command_svc = node
        .service_builder(&name(&command_name)?)
        .publish_subscribe::<Command>()
        .open_or_create()
        .map_err(|e| format!("cannot open service {command_name}: {e:?}"))?;
    let subscriber = state_svc
        .subscriber_builder()
        .create()
        .map_err(|e| format!("state subscriber: {e:?}"))?;
    let publisher = command_svc
        .publisher_builder()
        .create()
        .map_err(|e| format!("command publisher: {e:?}"))?;

    let goal = D::State::from_fn(|i| cfg.target[i]);
    let mut policy = ZonoReach::<D, MAX_FRT_STEPS, N0, N1, N2>::new(
        d.clone(),
        experiment::policy_settings(cfg),
        goal,
        cfg.target_radius,
    )
    .map_err(|e| e.to_string())?;
    let max_steps = (cfg.time_limit / cfg.dt).ceil() as usize + 2;
    let mut log: Vec<Record<D::State>> = Vec::with_capacity(max_steps);
    let mut replan_us: Vec<f64> = Vec::with_capacity(max_steps);
    // FRS snapshots (centre and generators on the first two axes) at every replan.
    let mut frs_raw: Vec<FrsRaw> = Vec::with_capacity(max_steps / cfg.zonoreach.n_c + 2);

    let send = |seq: u64, kind: CommandKind, u: f64| -> Result<(), String> {
        let t_ns = (seq as f64 * cfg.dt * 1e9).round() as u64;
        let msg = Command {
            header: Header::new(system, seq, t_ns),
            kind: kind as u32,
            reserved: 0,
            u,
        };
        let sample = publisher
            .loan_uninit()
            .map_err(|e| format!("loan: {e:?}"))?;
        sample
            .write_payload(msg)
            .send()
            .map_err(|e| format!("send: {e:?}"))?;
        Ok(())
    };

    let mut status = Status::TimeLimit;
    let mut message = None;
    let mut time_to_reach = None;
    let mut last_seq: Option<u64> = None;
    let mut last_x_int = None;
    let mut rejected = 0u64;
    let mut cycles = 0u64;
    let mut allocs_at_init = 0u64;
    let mut steps;
    loop {
        // Receive the next valid state, bounded by the timeout.
        let deadline = Instant::now() + args.timeout;
        let state = loop {
            match subscriber
                .receive()
                .map_err(|e| format!("receive: {e:?}"))?
            {
                Some(s) => {
                    let st = *s;
                    match ipc::check_state(&st, system, n, last_seq) {
                        Ok(()) => break st,
                        Err(_) => rejected += 1,
                    }
                }
                None => {
                    if Instant::now() > deadline {
                        return Err(format!(
                            "plant silent for {} ms (last state {:?}); is plant-sim running with run id {}?",
                            args.timeout.as_millis(),
                            last_seq,
                            args.run_id
                        ));
                    }
                    if let Err(e) = node.wait(Duration::from_micros(10)) {
                        return Err(format!("terminated: {e:?}"));
                    }
                }
            }
        };
        if cycles == 1 {
            allocs_at_init = ALLOCATIONS.load(Ordering::Relaxed);
        }
        cycles += 1;
        let k = state.header.seq;
        last_seq = Some(k);
        steps = k;
        let x = D::State::from_fn(|i| state.x[i]);
        let t = k as f64 * cfg.dt;
        if policy.reached(x) || t > cfg.time_limit + 1e-9 {
            let reached = policy.reached(x);
            log.push(Record {
                t,
                x,
                u: 0.0,
                x_int: last_x_int.unwrap_or(x),
                value: f64::NAN,
                replan: false,
                source: None,
            });
            if reached {
                status = Status::Reached;
                time_to_reach = Some(t);
            }
            send(k, CommandKind::Finish, 0.0)?;
            break;
        }
        let t0 = Instant::now();
        let info = match policy.step(x) {
            Ok(i) => i,
            Err(e) => {
                status = Status::Error;
                message = Some(sim::policy_error_message(&e, t));
                send(k, CommandKind::Finish, 0.0)?;
                break;
            }
        };
        if info.replanned {
            replan_us.push(t0.elapsed().as_secs_f64() * 1e6);
            if let Some(z) = policy.tube().frs(info.frs_step) {
                let mut g = [[0.0; 2]; MAX_FRT_STEPS];
                for (slot, v) in g.iter_mut().zip(z.generators) {
                    *slot = [v[0], v[1]];
                }
                frs_raw.push((t, [z.center[0], z.center[1]], g, z.generators.len()));
            }
        }
        last_x_int = Some(info.x_int);
        log.push(Record {
            t,
            x,
            u: info.u,
            x_int: info.x_int,
            value: info.value,
            replan: info.replanned,
            source: Some(info.source),
        });
        if let Some(un) = info.unreachable {
            status = Status::Unreachable;
            message = Some(sim::unreachable_message(
                policy.settings().unreachable_patience,
                &un,
                t,
                d.why_unreachable(x),
            ));
            send(k, CommandKind::Finish, 0.0)?;
            break;
        }
        send(k, CommandKind::Apply, info.u)?;
    }
    let allocations_after_init = ALLOCATIONS.load(Ordering::Relaxed) - allocs_at_init;
    let cycles_after_init = cycles.saturating_sub(1);

    use sha2::{Digest, Sha256};
    let mut hasher = Sha256::new();
    hasher.update(sim::trajectory_bytes(&log));
    let sha: String = hasher
        .finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    let rows: Vec<Value> = log
        .iter()
        .map(|r| {
            json!({
                "t": r.t,
                "x": (0..n).map(|i| r.x[i]).collect::<Vec<_>>(),
                "u": r.u,
                "x_int": (0..n).map(|i| r.x_int[i]).collect::<Vec<_>>(),
                "value": num(r.value),
                "replan": r.replan,
                "commanded": r.source.is_some(),
            })
        })
        .collect();
    let frs: Vec<Value> = frs_raw
        .iter()
        .map(|(t, c, g, len)| json!({ "t": t, "polygon": experiment::polygon_2d(*c, &g[..*len]) }))
        .collect();
    Ok(json!({
        "status": status.name(),
        "message": message,
        "time_to_reach_s": time_to_reach,
        "steps": steps,
        "replans": policy.replans(),
        "replan_us": replan_us,
        "trajectory_sha256": sha,
        "allocations_after_init": allocations_after_init,
        "cycles_after_init": cycles_after_init,
        "rejected_messages": rejected,
        "rows": rows,
        "frs": frs,
    }))
}

fn main() -> ExitCode {
    // iceoryx2 warns when no config file exists; the defaults are what we want.
    set_log_level(LogLevel::Error);
    let result = parse_args().and_then(|args| {
        let text = match &args.config {
            Some(p) => Some(
                std::fs::read_to_string(p).map_err(|e| format!("cannot read --config {p}: {e}"))?,
            ),
            None => None,
        };
        let cfg = ScenarioConfig::load(&args.scenario, text.as_deref(), &args.set)
            .map_err(|e| e.to_string())?;
        let m = &cfg.model;
        let report = match cfg.system {
            SystemKind::DoubleIntegrator => {
                const N: usize = GRID_DOUBLE_INTEGRATOR;
                run::<_, N, N, 1>(
                    DoubleIntegrator::new(m.u_max).map_err(|e| e.to_string())?,
                    &cfg,
                    &args,
                )
            }
            SystemKind::Pendulum | SystemKind::PendulumAsPrinted => {
                const N: usize = GRID_PENDULUM;
                run::<_, N, N, 1>(cfg.pendulum().map_err(|e| e.to_string())?, &cfg, &args)
            }
            SystemKind::Dubins => {
                const N: usize = GRID_DUBINS;
                run::<_, N, N, N>(
                    DubinsCar::new(m.speed, m.u_max).map_err(|e| e.to_string())?,
                    &cfg,
                    &args,
                )
            }
        }?;
        let text = serde_json::to_string(&report).map_err(|e| e.to_string())?;
        let tmp = format!("{}.tmp", args.report);
        std::fs::write(&tmp, text)
            .map_err(|e| format!("cannot write --report {}: {e}", args.report))?;
        std::fs::rename(&tmp, &args.report)
            .map_err(|e| format!("cannot write --report {}: {e}", args.report))?;
        Ok(())
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("controller: error: {e}");
            ExitCode::from(2)
        }
    }
}
