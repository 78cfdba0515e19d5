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
use std::process::ExitCode;
use std::time::Instant;
use zonoreach_controller::alloc::PoolAlloc;
use zonoreach_controller::experiment;
use zonoreach_controller::harness::{self, Feedback, PolicyChoice};
use zonoreach_controller::sim::{self, Record, Status};
use zonoreach_core::Vector;
use zonoreach_shared::ipc::{
    self, Command, CommandKind, Header, Mode, PlantState, Rejection, SystemId, endpoint,
};
use zonoreach_shared::scenario::{MAX_FRT_STEPS, ScenarioConfig, SystemKind};

/// Counting allocator with a fixed pool of 256 blocks of 64 bytes (16 KiB, static) for the
/// small blocks iceoryx2 allocates per loan; see `zonoreach_controller::alloc`.
#[global_allocator]
static ALLOC: PoolAlloc<64, 4> = PoolAlloc::new();

struct Args {
    scenario: String,
    run_id: String,
    report: String,
    mode: Mode,
    config: Option<String>,
    set: Vec<String>,
    timeout: Duration,
    rt: zonoreach_shared::rt::RtOptions,
    policy: PolicyChoice,
}

const USAGE: &str = "usage: controller <scenario> --run-id ID --report FILE \
                     [--mode lockstep|realtime] [--config FILE] [--set KEY=VALUE]... \
                     [--timeout-ms MS] [--cpu N] [--rt-priority P] [--lock-memory] [--policy NAME]";

fn parse_args() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let mut a = Args {
        scenario: String::new(),
        run_id: String::new(),
        report: String::new(),
        mode: Mode::Lockstep,
        config: None,
        set: Vec::new(),
        timeout: Duration::from_millis(2000),
        rt: zonoreach_shared::rt::RtOptions::default(),
        policy: PolicyChoice::ZonoReach,
    };
    while let Some(arg) = it.next() {
        if a.rt.parse_arg(&arg, &mut || it.next())? {
            continue;
        }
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
            "--policy" => a.policy = PolicyChoice::parse(&val("--policy")?)?,
            "--mode" => a.mode = Mode::parse(&val("--mode")?)?,
            s if s.starts_with("--") => return Err(format!("unknown option {s}; {USAGE}")),
            s => a.scenario = s.to_string(),
        }
    }
    if a.scenario.is_empty() || a.run_id.is_empty() || a.report.is_empty() {
        return Err(USAGE.into());
    }
    Ok(a)
}

/// An FRS at a replan: time, centre and generators on the first two axes, generator count.
type FrsRaw = (f64, [f64; 2], [[f64; 2]; MAX_FRT_STEPS], usize);

fn num(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

/// What the receive step found.
enum Incoming {
    /// A valid state to answer.
    State(PlantState),
    /// The plant's last state (realtime: time limit or terminated).
    End(PlantState),
    /// SIGINT or SIGTERM.
    Interrupted,
}

#[allow(clippy::too_many_lines)]
fn run<V: Vector>(
    policy: &mut dyn Feedback<V>,
    cfg: &ScenarioConfig,
    args: &Args,
    node: &Node<ipc::Transport>,
    icfg: &Config,
) -> Result<Value, String> {
    let system = SystemId::of(cfg.system);
    let n = V::DIM;
    let (state_svc, command_svc) = endpoint::services(node, &args.run_id)?;
    let subscriber = state_svc
        .subscriber_builder()
        .create()
        .map_err(|e| format!("state subscriber: {e:?}"))?;
    let publisher = command_svc
        .publisher_builder()
        .create()
        .map_err(|e| format!("command publisher: {e:?}"))?;
    let plant_name = format!("plant-{}", args.run_id);

    let max_steps = (cfg.time_limit / cfg.dt).ceil() as usize + 2;
    let mut log: Vec<Record<V>> = Vec::with_capacity(max_steps);
    let mut seqs: Vec<u64> = Vec::with_capacity(max_steps);
    let mut replan_us: Vec<f64> = Vec::with_capacity(max_steps);
    // Wall time of the steps that did not replan (gradient query and control).
    let mut step_us: Vec<f64> = Vec::with_capacity(max_steps);
    // FRS snapshots (centre and generators on the first two axes) at every replan.
    let mut frs_raw: Vec<FrsRaw> = Vec::with_capacity(max_steps / cfg.zonoreach.n_c + 2);

    let send = |seq: u64, kind: CommandKind, u: f64| -> Result<(), String> {
        // Never publish a non-finite command (the policy's output is finite by construction;
        // this is the last line of defence).
        if !u.is_finite() {
            return Err(format!(
                "refusing to publish a non-finite command u = {u} for state {seq}"
            ));
        }
        let t_ns = (seq as f64 * cfg.dt * 1e9).round() as u64;
        let msg = Command {
            header: Header::new(system, seq, t_ns),
            kind: kind as u32,
            reserved: 0,
            u,
        };
        endpoint::publish(&publisher, msg)
    };

    let mut status = Status::TimeLimit;
    let mut interrupted = false;
    let mut message = None;
    let mut time_to_reach = None;
    let mut last_seq: Option<u64> = None;
    let mut last_state: Option<PlantState> = None;
    let mut last_x_int = None;
    let mut rejected = [0u64; 5];
    let mut cycles = 0u64;
    let mut at_init = ALLOC.counts();
    // Counters after the last steady-state cycle (one that ended by publishing an Apply): the
    // final cycle formats the outcome and is not part of the steady state.
    let mut at_last_apply = at_init;
    let mut steady_cycles = 0u64;
    // Liveness checks after init: (count, heap allocations, pool allocations).
    let mut liveness = (0u64, 0u64, 0u64);
    let mut liveness_at_last_apply = liveness;
    let mut steps = 0;
    loop {
        // Receive the next valid state (realtime: the newest one), bounded by the timeout, and
        // watching the plant's liveness once it has been silent for 50 ms.
        let t_wait = Instant::now();
        let deadline = t_wait + args.timeout;
        let mut next_check = t_wait + Duration::from_millis(50);
        let incoming = loop {
            let mut newest = None;
            while let Some(s) = subscriber
                .receive()
                .map_err(|e| format!("receive: {e:?}"))?
            {
                let st = *s;
                if last_state == Some(st) {
                    // The plant's retransmission of the state already answered (connection
                    // handshake, IPC-CONTRACT.md): not a fault.
                    continue;
                }
                match ipc::check_state(&st, system, n, last_seq) {
                    Ok(()) => {
                        last_seq = Some(st.header.seq);
                        last_state = Some(st);
                        newest = Some(st);
                        if args.mode == Mode::Lockstep {
                            break;
                        }
                    }
                    Err(r) => {
                        rejected[r.index()] += 1;
                        // Tell the sender which state was refused; u = 0 is not applied.
                        send(st.header.seq, CommandKind::Hold, 0.0)?;
                    }
                }
            }
            if let Some(st) = newest {
                if st.flags & PlantState::FLAG_END != 0 {
                    break Incoming::End(st);
                }
                break Incoming::State(st);
            }
            let now = Instant::now();
            if now > next_check {
                next_check = now + Duration::from_millis(50);
                // The node list allocates; it runs only while the plant is silent, so its
                // allocations are counted apart from the steady-state cycle's.
                let before = ALLOC.counts();
                let peer = endpoint::peer(icfg, &plant_name);
                let after = ALLOC.counts();
                liveness.0 += 1;
                liveness.1 += after.heap - before.heap;
                liveness.2 += after.pool - before.pool;
                match peer {
                    endpoint::Peer::Dead => {
                        endpoint::cleanup_dead_nodes(icfg);
                        return Err(format!(
                            "the plant-sim process died (its iceoryx2 node is dead; killed?) \
                             after state {last_seq:?}"
                        ));
                    }
                    endpoint::Peer::Absent if last_seq.is_some() => {
                        return Err(format!(
                            "plant-sim left the run without ending it (after state {last_seq:?})"
                        ));
                    }
                    _ => {}
                }
            }
            if now > deadline {
                let total: u64 = rejected.iter().sum();
                let why = if total > 0 {
                    let parts: Vec<String> = Rejection::ALL
                        .iter()
                        .filter(|r| rejected[r.index()] > 0)
                        .map(|r| format!("{} x {}", rejected[r.index()], r.name()))
                        .collect();
                    format!(
                        "; {total} states were rejected ({}): is the plant running scenario {} \
                         with contract v{}?",
                        parts.join(", "),
                        args.scenario,
                        ipc::CONTRACT_VERSION
                    )
                } else {
                    String::new()
                };
                return Err(format!(
                    "no valid state from the plant for {} ms (last state {:?}); is plant-sim \
                     running with run id {}?{why}",
                    args.timeout.as_millis(),
                    last_seq,
                    args.run_id
                ));
            }
            if node.wait(Duration::from_micros(10)).is_err() {
                break Incoming::Interrupted;
            }
        };
        let state = match incoming {
            Incoming::State(st) => st,
            Incoming::End(st) => {
                steps = st.header.seq;
                let x = V::from_fn(|i| st.x[i]);
                let t = steps as f64 * cfg.dt;
                if policy.reached(x) {
                    status = Status::Reached;
                    time_to_reach = Some(t);
                }
                seqs.push(steps);
                log.push(Record::final_row(t, x, last_x_int.unwrap_or(x)));
                break;
            }
            Incoming::Interrupted => {
                interrupted = true;
                break;
            }
        };
        if cycles == 1 {
            // The steady state begins: from here on small blocks come from the fixed pool.
            ALLOC.activate();
            at_init = ALLOC.counts();
            liveness = (0, 0, 0);
        }
        cycles += 1;
        let k = state.header.seq;
        steps = k;
        let x = V::from_fn(|i| state.x[i]);
        let t = k as f64 * cfg.dt;
        if policy.reached(x) || t > cfg.time_limit + 1e-9 {
            let reached = policy.reached(x);
            seqs.push(k);
            log.push(Record::final_row(t, x, last_x_int.unwrap_or(x)));
            if reached {
                status = Status::Reached;
                time_to_reach = Some(t);
            }
            send(k, CommandKind::Finish, 0.0)?;
            break;
        }
        let t0 = Instant::now();
        let info = match policy.act(x, t) {
            Ok(i) => i,
            Err(m) => {
                status = Status::Error;
                message = Some(m);
                send(k, CommandKind::Finish, 0.0)?;
                break;
            }
        };
        let took = t0.elapsed().as_secs_f64() * 1e6;
        if !info.replanned {
            step_us.push(took);
        } else {
            replan_us.push(took);
            let mut g = [[0.0; 2]; MAX_FRT_STEPS];
            if let Some((c, len)) = policy.frs_2d(&mut g) {
                frs_raw.push((t, c, g, len));
            }
        }
        last_x_int = Some(info.x_int);
        seqs.push(k);
        log.push(Record {
            t,
            x,
            u: info.u,
            x_int: info.x_int,
            value: info.value,
            replan: info.replanned,
            source: Some(info.source),
        });
        if info.unreachable {
            status = Status::Unreachable;
            message = Some(policy.unreachable_message(x, t));
            send(k, CommandKind::Finish, 0.0)?;
            break;
        }
        send(k, CommandKind::Apply, info.u)?;
        if cycles > 1 {
            at_last_apply = ALLOC.counts();
            liveness_at_last_apply = liveness;
            steady_cycles = cycles - 1;
        }
    }
    let now = at_last_apply;
    let cycles_after_init = steady_cycles;
    let mut by_reason = serde_json::Map::new();
    for r in Rejection::ALL {
        by_reason.insert(r.key().into(), rejected[r.index()].into());
    }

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
        .zip(&seqs)
        .map(|(r, seq)| {
            json!({
                "seq": seq,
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
        "mode": args.mode.name(),
        "status": if interrupted { "interrupted" } else { status.name() },
        "message": message,
        "time_to_reach_s": time_to_reach,
        "steps": steps,
        "replans": policy.replans(),
        "policy": policy.name(),
        "step_allocates": policy.step_allocates(),
        "solver": harness::solver_json(policy.solver_stats(), policy.solves()),
        "replan_us": replan_us,
        "step_us": step_us,
        "trajectory_sha256": sha,
        "allocations_after_init": now.heap - at_init.heap - liveness_at_last_apply.1,
        "pool_allocations_after_init": now.pool - at_init.pool - liveness_at_last_apply.2,
        "liveness_checks_after_init": liveness_at_last_apply.0,
        "liveness_check_allocations": liveness_at_last_apply.1 + liveness_at_last_apply.2,
        "pool_fallbacks_after_init": now.pool_fallbacks - at_init.pool_fallbacks,
        "pool_high_water": now.pool_high_water,
        "pool_capacity": ALLOC.capacity(),
        "cycles_after_init": cycles_after_init,
        "rejected_messages": rejected.iter().sum::<u64>(),
        "rejected_by_reason": by_reason,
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
        args.rt.check()?;
        let (icfg, node) = endpoint::open("controller", &args.run_id)?;
        // Pinning, SCHED_FIFO, mlockall: warnings, not errors, where the system refuses.
        args.rt.apply()?;
        // The policy is built (all its buffers allocated) before the node exists.
        let report = if cfg.system == SystemKind::Dubins {
            let mut p = harness::build_3d(&cfg, args.policy)?;
            run(p.as_mut(), &cfg, &args, &node, &icfg)
        } else if cfg.system == SystemKind::QuadIntegrator {
            let mut p = harness::build_4d(&cfg, args.policy)?;
            run(p.as_mut(), &cfg, &args, &node, &icfg)
        } else {
            let mut p = harness::build_2d(&cfg, args.policy)?;
            run(p.as_mut(), &cfg, &args, &node, &icfg)
        };
        // Drop the ports (inside run) and the node, then leave nothing of the run behind if
        // this was its last process.
        drop(node);
        endpoint::release_domain(&icfg);
        let report = report?;
        let text = serde_json::to_string(&report).map_err(|e| e.to_string())?;
        let tmp = format!("{}.tmp", args.report);
        std::fs::write(&tmp, text)
            .map_err(|e| format!("cannot write --report {}: {e}", args.report))?;
        std::fs::rename(&tmp, &args.report)
            .map_err(|e| format!("cannot write --report {}: {e}", args.report))?;
        if report["status"] == "interrupted" {
            return Err("terminated by a signal; report written".into());
        }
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
