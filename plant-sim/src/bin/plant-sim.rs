//! `plant-sim`: the plant process. Publishes the plant state on `zonoreach/<run-id>/state`,
//! receives commands on `zonoreach/<run-id>/command`, integrates with the same library code as
//! `zonoreach simulate` (RK4 under zero-order hold).
//!
//! ```text
//! plant-sim <scenario> --run-id ID [--config FILE] [--set KEY=VALUE]... [--timeout-ms 2000]
//! ```
//!
//! Lockstep pacing: after publishing state k it waits (bounded by --timeout-ms) for the command
//! that answers k, then steps. It ends when the controller sends `Finish`, and exits non-zero if
//! the controller stays silent past the timeout or the process is asked to terminate.

use core::time::Duration;
use iceoryx2::prelude::*;
use std::process::ExitCode;
use std::time::Instant;
use zonoreach_plant_sim::Plant;
use zonoreach_shared::ipc::{self, Command, CommandKind, Header, PlantState, SystemId};
use zonoreach_shared::scenario::{ScenarioConfig, SystemKind};
use zonoreach_shared::{DoubleIntegrator, DubinsCar, Dynamics, Vector};

struct Args {
    scenario: String,
    run_id: String,
    config: Option<String>,
    set: Vec<String>,
    timeout: Duration,
}

fn parse_args() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let mut a = Args {
        scenario: String::new(),
        run_id: String::new(),
        config: None,
        set: Vec::new(),
        timeout: Duration::from_millis(2000),
    };
    while let Some(arg) = it.next() {
        let mut val = |name: &str| it.next().ok_or_else(|| format!("{name} needs a value"));
        match arg.as_str() {
            "--run-id" => a.run_id = val("--run-id")?,
            "--config" => a.config = Some(val("--config")?),
            "--set" => a.set.push(val("--set")?),
            "--timeout-ms" => {
                let v = val("--timeout-ms")?;
                let ms: u64 = v
                    .parse()
                    .map_err(|_| format!("--timeout-ms {v} is not a number of milliseconds"))?;
                a.timeout = Duration::from_millis(ms);
            }
            "--mode" => {
                let v = val("--mode")?;
                if v != "lockstep" {
                    return Err(format!("--mode {v}: this build supports lockstep only"));
                }
            }
            s if s.starts_with("--") => return Err(format!("unknown option {s}")),
            s => a.scenario = s.to_string(),
        }
    }
    if a.scenario.is_empty() || a.run_id.is_empty() {
        return Err(
            "usage: plant-sim <scenario> --run-id ID [--config FILE] [--set KEY=VALUE]...".into(),
        );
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

fn run<D: Dynamics>(d: D, cfg: &ScenarioConfig, args: &Args) -> Result<(), String> {
    let system = system_id(cfg.system);
    let n = D::State::DIM;
    let (state_name, command_name) = ipc::service_names(&args.run_id)?;
    ipc::endpoint::cleanup_dead_nodes();
    let node = ipc::endpoint::node(&format!("plant-{}", args.run_id))?;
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
    let publisher = state_svc
        .publisher_builder()
        .create()
        .map_err(|e| format!("state publisher: {e:?}"))?;
    let subscriber = command_svc
        .subscriber_builder()
        .create()
        .map_err(|e| format!("command subscriber: {e:?}"))?;
    let x0 = D::State::from_fn(|i| cfg.x0[i]);
    let mut plant = Plant::new(d, x0, cfg.dt).map_err(|e| e.to_string())?;
    let dt_ns = (cfg.dt * 1e9).round() as u64;

    // Wait for the controller to connect (a subscriber on the state service).
    let deadline = Instant::now() + args.timeout;
    while state_svc.dynamic_config().number_of_subscribers() == 0 {
        if Instant::now() > deadline {
            return Err(format!(
                "no controller connected to {state_name} within {} ms",
                args.timeout.as_millis()
            ));
        }
        node.wait(Duration::from_millis(1))
            .map_err(|e| format!("terminated while waiting for the controller: {e:?}"))?;
    }
    let mut rejected = 0u64;
    loop {
        let k = plant.steps();
        let x = plant.state();
        let mut msg = PlantState {
            header: Header::new(system, k, k * dt_ns),
            dim: n as u32,
            flags: 0,
            x: [0.0; ipc::MAX_STATE_DIM],
        };
        for i in 0..n {
            msg.x[i] = x[i];
        }
        let sample = publisher
            .loan_uninit()
            .map_err(|e| format!("loan: {e:?}"))?;
        sample
            .write_payload(msg)
            .send()
            .map_err(|e| format!("send: {e:?}"))?;
        // The command that answers k.
        let deadline = Instant::now() + args.timeout;
        let cmd = loop {
            match subscriber
                .receive()
                .map_err(|e| format!("receive: {e:?}"))?
            {
                Some(s) => {
                    let c = *s;
                    if ipc::check_header(&c.header, system).is_ok()
                        && c.header.seq == k
                        && c.u.is_finite()
                    {
                        break c;
                    }
                    rejected += 1;
                }
                None => {
                    if Instant::now() > deadline {
                        return Err(format!(
                            "controller did not answer state {k} within {} ms",
                            args.timeout.as_millis()
                        ));
                    }
                    if let Err(e) = node.wait(Duration::from_micros(10)) {
                        return Err(format!("terminated at step {k}: {e:?}"));
                    }
                }
            }
        };
        match cmd.kind {
            k if k == CommandKind::Finish as u32 => break,
            k if k == CommandKind::Apply as u32 => {
                plant.step(cmd.u).map_err(|e| e.to_string())?;
            }
            _ => {
                plant.step(0.0).map_err(|e| e.to_string())?;
            }
        }
    }
    if rejected > 0 {
        eprintln!("plant-sim: rejected {rejected} malformed or stale commands");
    }
    Ok(())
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
        match cfg.system {
            SystemKind::DoubleIntegrator => run(
                DoubleIntegrator::new(m.u_max).map_err(|e| e.to_string())?,
                &cfg,
                &args,
            ),
            SystemKind::Pendulum | SystemKind::PendulumAsPrinted => {
                run(cfg.pendulum().map_err(|e| e.to_string())?, &cfg, &args)
            }
            SystemKind::Dubins => run(
                DubinsCar::new(m.speed, m.u_max).map_err(|e| e.to_string())?,
                &cfg,
                &args,
            ),
        }
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("plant-sim: error: {e}");
            ExitCode::from(2)
        }
    }
}
