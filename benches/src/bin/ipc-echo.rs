//! The echo process of the round-trip benchmarks (`benches/benches/rig.rs`): answers every
//! ping of `zonoreach_lab::latency`. With `--scenario NAME` it runs one ZonoReach policy
//! step per ping before answering (the controller side of a closed-loop cycle).
//!
//! ```text
//! ipc-echo <iceoryx2|uds|udp> <spin|block> <peer> [<bind path>] [--scenario NAME]
//! ```

use std::process::ExitCode;
use std::time::Duration;
use zonoreach_contract::scenario::ScenarioConfig;
use zonoreach_contract::with_model;
use zonoreach_core::Vector;
use zonoreach_lab::latency::{self, Iox, Link, Socket, Transport, Wait};
use zonoreach_runtime::harness::{self, PolicyChoice};

/// A link that runs a policy step on every received ping.
struct Computing<'a> {
    inner: &'a mut dyn Link,
    step: Box<dyn FnMut()>,
}

impl Link for Computing<'_> {
    fn send(&mut self, seq: u64) -> std::io::Result<()> {
        self.inner.send(seq)
    }
    fn recv(&mut self, timeout: Duration) -> std::io::Result<Option<u64>> {
        let r = self.inner.recv(timeout)?;
        if matches!(r, Some(s) if s < latency::HELLO) {
            (self.step)();
        }
        Ok(r)
    }
}

fn policy_step(scenario: &str) -> Result<Box<dyn FnMut()>, String> {
    let cfg = ScenarioConfig::load(scenario, None, &[]).map_err(|e| e.to_string())?;
    let model = cfg.model().map_err(|e| e.to_string())?;
    with_model!(model, d => {
        let mut p = harness::build(d, &cfg, PolicyChoice::ZonoReach).map_err(|e| e.to_string())?;
        let x = Vector::try_from_slice(&cfg.x0).ok_or("x0 of the scenario's dimension")?;
        Ok(Box::new(move || {
            let _ = std::hint::black_box(p.act(x, 0.0));
        }))
    })
}

fn main() -> ExitCode {
    iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Error);
    let args: Vec<String> = std::env::args().skip(1).collect();
    let run = || -> Result<(), String> {
        let mut pos = Vec::new();
        let mut scenario = None;
        let mut it = args.iter();
        while let Some(a) = it.next() {
            if a == "--scenario" {
                scenario = it.next().cloned();
            } else {
                pos.push(a.clone());
            }
        }
        let [t, w, peer, rest @ ..] = pos.as_slice() else {
            return Err("usage: ipc-echo <transport> <wait> <peer> [<bind>] [--scenario S]".into());
        };
        let parse = |e: latency::ParseError| e.to_string();
        let (t, w) = (
            Transport::parse(t).map_err(parse)?,
            Wait::parse(w).map_err(parse)?,
        );
        let step = scenario.as_deref().map(policy_step).transpose()?;
        let io = |e: std::io::Error| e.to_string();
        let mut iox;
        let mut sock;
        let link: &mut dyn Link = if t == Transport::Iceoryx2 {
            iox = Iox::open(peer, false, w).map_err(io)?;
            println!("ready {peer}");
            &mut iox
        } else {
            sock = if t == Transport::Uds {
                Socket::uds(rest.first().ok_or("uds needs a bind path")?.into(), w)
            } else {
                Socket::udp(w)
            }
            .map_err(io)?;
            sock.connect(peer).map_err(io)?;
            println!("ready {}", sock.address().map_err(io)?);
            &mut sock
        };
        let idle = Duration::from_secs(30);
        match step {
            Some(step) => {
                let mut c = Computing { inner: link, step };
                latency::echo(&mut c, idle).map_err(io)?
            }
            None => latency::echo(link, idle).map_err(io)?,
        };
        Ok(())
    };
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("ipc-echo: {e}");
            ExitCode::from(2)
        }
    }
}
