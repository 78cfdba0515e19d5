//! The smallest plant in Rust against the contract (shared/IPC-CONTRACT.md): the double
//! integrator of the `double-integrator` preset, in lockstep, stepped by the core's RK4, over
//! the iceoryx2 endpoint of run `<run-id>`. It uses the contract, the transport and the core's
//! model and integrator only (not `plant-sim`'s library): open the plant's node, answer the
//! controller's run description (the handshake), then publish state k, wait for the command
//! answering it and integrate one dt, until the controller sends `finish`.
//!
//! Start it next to the `controller` binary, in either order, with the same run id:
//!
//! ```text
//! cargo build --release -p zonoreach-runtime --bin controller -p zonoreach-plant-sim --example plant
//! target/release/controller double-integrator --run-id demo --report /tmp/demo.json &
//! target/release/examples/plant demo
//! ```
//!
//! The controller's report then says `"status": "reached"`, with the trajectory of
//! `zonoreach simulate double-integrator`, bit for bit.

use core::time::Duration;
use glam::DVec2;
use iceoryx2::prelude::*;
use std::error::Error;
use std::time::Instant;
use zonoreach_contract::ipc::{self, CommandKind, Header, Mode, PlantState, Role, RunDescription};
use zonoreach_contract::scenario::{Model, ScenarioConfig};
use zonoreach_core::rk4_step;
use zonoreach_transport::endpoint;

fn main() -> Result<(), Box<dyn Error>> {
    set_log_level(LogLevel::Error);
    let run_id = std::env::args().nth(1).ok_or("usage: plant <run-id>")?;
    let (icfg, node) = endpoint::open("plant", &run_id)?;
    let result = run(&node, &run_id);
    // Ports first (in `run`), then the node; then the run's last files if we were its last.
    drop(node);
    endpoint::release_domain(&icfg);
    let steps = result?;
    eprintln!("plant: finished after {steps} steps");
    Ok(())
}

/// The run: the handshake, then the lockstep loop; the steps taken.
fn run(node: &Node<ipc::Transport>, run_id: &str) -> Result<u64, Box<dyn Error>> {
    let cfg = ScenarioConfig::load("double-integrator", None, &[])?;
    let mine = RunDescription::of(&cfg, Mode::Lockstep, Role::Plant)?;
    let descriptions = endpoint::Descriptions::open(node, run_id, mine)?;
    let (states, commands) = endpoint::services(node, run_id)?;
    let publisher = states.publisher_builder().create()?;
    let subscriber = commands
        .subscriber_builder()
        .buffer_size(endpoint::RECORDER_QUEUE)
        .create()?;
    let pause = |d| endpoint::wait(node, d).map_err(|_| "terminated by a signal");
    // The handshake: answer the controller's description (and judge it: a mismatch ends here).
    let deadline = Instant::now() + Duration::from_millis(ipc::STARTUP_TIMEOUT_MS);
    while descriptions.answer()? == 0 {
        if Instant::now() > deadline {
            return Err("no controller description within the start-up wait".into());
        }
        pause(Duration::from_millis(1))?;
    }
    // The plant's model, and dt, x0 and the input box as the description carries them.
    let Model::DoubleIntegrator(plant) = cfg.model()? else {
        return Err("the preset is not the double integrator".into());
    };
    let (system, dt_ns) = (ipc::SystemId::of(cfg.system), mine.dt_ns);
    let mut x = DVec2::new(mine.x0[0], mine.x0[1]);
    let mut k = 0;
    loop {
        let t_ns = ipc::sim_time_ns(k, dt_ns).ok_or("sim_time_ns past u64")?;
        let state = PlantState {
            header: Header::new(system, k, t_ns),
            dim: 2,
            flags: 0,
            x: [x.x, x.y, 0.0, 0.0],
        };
        endpoint::publish(&publisher, state)?;
        // State 0 waits the start-up wait and is published again every 50 ms until answered
        // (the controller may subscribe after it); later states wait the silence timeout.
        let wait = Duration::from_millis(if k == 0 {
            ipc::STARTUP_TIMEOUT_MS
        } else {
            2000
        });
        let (start, mut resent) = (Instant::now(), Instant::now());
        let u = 'answer: loop {
            descriptions.answer()?; // the controller's resends of its description
            while let Some(c) = subscriber.receive()? {
                // A command that fails the checks or answers another state is not ours.
                if ipc::check_command(&c, system, dt_ns).is_err() || c.header.seq != k {
                    continue;
                }
                match c.kind {
                    kind if kind == CommandKind::Apply as u32 => break 'answer c.u,
                    kind if kind == CommandKind::Finish as u32 => return Ok(k),
                    _ => {} // hold: the controller refused the state; keep waiting
                }
            }
            if start.elapsed() > wait {
                return Err(format!("no answer to state {k} within {wait:?}").into());
            }
            if k == 0 && resent.elapsed() > Duration::from_millis(50) {
                endpoint::publish(&publisher, state)?;
                resent = Instant::now();
            }
            pause(Duration::from_micros(10))?;
        };
        x = rk4_step(&plant, x, u.clamp(mine.u_min, mine.u_max), mine.dt);
        k += 1;
    }
}
