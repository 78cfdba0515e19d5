//! `zonoreach latency`: a two-process ping-pong over iceoryx2, a Unix datagram socket or UDP,
//! busy-polling or blocking, with percentiles from a fixed-bucket histogram (no allocation while
//! measuring: the process's allocator counts, and the figure is reported).

use crate::ALLOC;
use clap::Args;
use serde_json::json;
use std::error::Error;
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::Duration;
use zonoreach_lab::latency::{self, Histogram, Iox, Link, Socket, Transport, Wait};
use zonoreach_runtime::alloc::AllocCounts;
use zonoreach_transport::endpoint;

/// Arguments of `zonoreach latency`.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  zonoreach latency\n  zonoreach latency --transport uds --wait block --iterations 20000 --json"
)]
pub struct LatencyArgs {
    /// iceoryx2, uds or udp.
    #[arg(long, default_value = "iceoryx2")]
    transport: String,
    /// spin (busy-poll) or block (sleep until the message arrives).
    #[arg(long, default_value = "spin")]
    wait: String,
    /// Round trips measured (after the warm-up).
    #[arg(long, default_value_t = 100_000)]
    iterations: u64,
    /// Round trips before measuring.
    #[arg(long, default_value_t = 1_000)]
    warmup: u64,
    /// Print JSON (p50_us, p90_us, p99_us, p999_us, max_us, iterations).
    #[arg(long)]
    json: bool,
    /// Pin both processes: the pinger to this CPU, the echo to the next one.
    #[arg(long)]
    cpu: Option<usize>,
}

/// Arguments of the hidden echo process.
#[derive(Debug, Args)]
pub struct EchoArgs {
    #[arg(long)]
    transport: String,
    #[arg(long)]
    wait: String,
    /// iceoryx2: the run id; sockets: the pinger's address.
    #[arg(long)]
    peer: String,
    /// uds: the path to bind.
    #[arg(long)]
    bind: Option<String>,
    #[arg(long)]
    cpu: Option<usize>,
}

fn open_socket(t: Transport, w: Wait, bind: Option<&str>) -> std::io::Result<Socket> {
    match t {
        Transport::Uds => Socket::uds(bind.unwrap_or("/tmp/zr-lat.sock").into(), w),
        _ => Socket::udp(w),
    }
}

/// The echo process: prints `ready <address>` once it can receive, then answers every ping.
///
/// # Errors
/// Bad arguments or the transport's error.
pub fn echo(args: &EchoArgs) -> Result<(), Box<dyn Error>> {
    iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Error);
    // Dies with `zonoreach latency` (SIGTERM ends the echo loop); then it removes the domain
    // its parent can no longer remove.
    let parent = zonoreach_transport::rt::die_with_parent();
    let _ = endpoint::termination_requested();
    let r = echo_loop(args);
    if zonoreach_transport::rt::parent_gone(parent)
        && Transport::parse(&args.transport).ok() == Some(Transport::Iceoryx2)
        && let Ok(cfg) = endpoint::config(&args.peer)
    {
        endpoint::release_domain(&cfg);
    }
    r
}

fn echo_loop(args: &EchoArgs) -> Result<(), Box<dyn Error>> {
    let t = Transport::parse(&args.transport)?;
    let w = Wait::parse(&args.wait)?;
    if let Some(c) = args.cpu {
        zonoreach_transport::rt::pin(c)?;
    }
    let idle = Duration::from_secs(10);
    match t {
        Transport::Iceoryx2 => {
            let mut link = Iox::open(&args.peer, false, w)?;
            println!("ready {}", args.peer);
            latency::echo(&mut link, idle)?;
        }
        _ => {
            let mut s = open_socket(t, w, args.bind.as_deref())?;
            s.connect(&args.peer)?;
            println!("ready {}", s.address()?);
            latency::echo(&mut s, idle)?;
        }
    }
    Ok(())
}

struct Echo(Child);

impl Drop for Echo {
    fn drop(&mut self) {
        if !matches!(self.0.try_wait(), Ok(Some(_))) {
            let _ = self.0.kill();
        }
        let _ = self.0.wait();
    }
}

/// Checks that `cpu` and the next CPU (the echo's) exist, for --cpu.
fn check_cpus(cpu: Option<usize>) -> Result<(), Box<dyn Error>> {
    if let Some(c) = cpu {
        zonoreach_transport::rt::check_cpu(c)?;
        if zonoreach_transport::rt::check_cpu(c + 1).is_err() {
            return Err(format!(
                "--cpu {c}: the echo process takes the next CPU, {}, which this machine does \
                 not have; give a lower --cpu",
                c + 1
            )
            .into());
        }
    }
    Ok(())
}

/// The echo process's command line, without its peer (this executable's `latency-echo`).
fn echo_command(t: Transport, w: Wait, cpu: Option<usize>) -> Result<Command, Box<dyn Error>> {
    let exe = std::env::current_exe()?;
    let mut cmd = Command::new(exe);
    cmd.args(["latency-echo", "--transport", t.name(), "--wait", w.name()])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit());
    if let Some(c) = cpu {
        cmd.args(["--cpu", &(c + 1).to_string()]);
    }
    Ok(cmd)
}

/// Asks the echo process to stop, waits for it up to 500 ms, then kills it (by drop).
fn stop_echo(link: &mut dyn Link, mut child: Echo) {
    let _ = link.send(u64::MAX);
    let deadline = std::time::Instant::now() + Duration::from_millis(500);
    while !matches!(child.0.try_wait(), Ok(Some(_))) && std::time::Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(5));
    }
    drop(child);
}

/// Prints the measurement: JSON with `json`, a line otherwise.
fn print_report(
    json: bool,
    t: Transport,
    w: Wait,
    h: &Histogram,
    before: AllocCounts,
    after: AllocCounts,
) -> Result<(), Box<dyn Error>> {
    let q = |p: f64| h.quantile_us(p);
    let doc = json!({
        "transport": t.name(),
        "wait": w.name(),
        "iterations": h.len(),
        "p50_us": q(0.5),
        "p90_us": q(0.9),
        "p99_us": q(0.99),
        "p999_us": q(0.999),
        "max_us": h.max_us(),
        "heap_allocations_while_measuring": after.heap - before.heap,
        "pool_allocations_while_measuring": after.pool - before.pool,
    });
    if json {
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        println!(
            "{} {} round trip over {} iterations: p50 {:.2} us, p90 {:.2} us, p99 {:.2} us, \
             p99.9 {:.2} us, max {:.2} us (heap allocations while measuring: {})",
            t.name(),
            w.name(),
            h.len(),
            q(0.5),
            q(0.9),
            q(0.99),
            q(0.999),
            h.max_us(),
            after.heap - before.heap
        );
    }
    Ok(())
}

/// Runs `zonoreach latency`.
///
/// # Errors
/// Bad arguments (before anything starts), or the transport's error.
pub fn run(args: &LatencyArgs) -> Result<(), Box<dyn Error>> {
    iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Error);
    // SIGINT, SIGTERM and SIGHUP stop the measurement; the echo process and the run's files
    // are then removed like at a normal end.
    let _ = endpoint::termination_requested();
    let t = Transport::parse(&args.transport)?;
    let w = Wait::parse(&args.wait)?;
    if args.iterations == 0 {
        return Err("--iterations must be at least 1".into());
    }
    check_cpus(args.cpu)?;
    let id = format!("lat-{}", std::process::id());
    let mut cmd = echo_command(t, w, args.cpu)?;
    let uds_ping = std::env::temp_dir().join(format!("zr-{id}-ping.sock"));
    let uds_echo = std::env::temp_dir().join(format!("zr-{id}-echo.sock"));
    let (mut iox, mut sock) = (None, None);
    match t {
        Transport::Iceoryx2 => {
            cmd.args(["--peer", &id]);
            iox = Some(Iox::open(&id, true, w)?);
        }
        _ => {
            let s = open_socket(t, w, Some(&uds_ping.display().to_string()))?;
            cmd.args(["--peer", &s.address()?]);
            if t == Transport::Uds {
                cmd.args(["--bind", &uds_echo.display().to_string()]);
            }
            sock = Some(s);
        }
    }
    let mut child = Echo(cmd.spawn()?);
    let stdout = child.0.stdout.take().ok_or("echo process has no stdout")?;
    let mut line = String::new();
    BufReader::new(stdout).read_line(&mut line)?;
    let addr = line
        .trim()
        .strip_prefix("ready ")
        .ok_or("the echo process did not start")?
        .to_string();
    let link: &mut dyn Link = match (&mut iox, &mut sock) {
        (Some(i), _) => i,
        (None, Some(s)) => {
            s.connect(&addr)?;
            s
        }
        (None, None) => return Err("no link".into()),
    };
    if let Some(c) = args.cpu {
        zonoreach_transport::rt::pin(c)?;
    }
    let mut h = Histogram::new();
    let timeout = Duration::from_secs(2);
    let mut before = ALLOC.counts();
    let measured = latency::handshake(link, Duration::from_secs(10))
        .and_then(|()| latency::ping_pong(link, args.warmup.min(1000), 0, timeout, &mut h))
        .and_then(|()| {
            ALLOC.activate();
            before = ALLOC.counts();
            latency::ping_pong(link, args.warmup, args.iterations, timeout, &mut h)
        });
    let after = ALLOC.counts();
    // Stop the echo process (politely, then by drop), and remove the run's files, however
    // the measurement ended.
    stop_echo(link, child);
    drop(iox);
    drop(sock);
    if t == Transport::Iceoryx2 {
        endpoint::release_domain(&endpoint::config(&id)?);
    }
    let _ = std::fs::remove_file(&uds_ping);
    let _ = std::fs::remove_file(&uds_echo);
    // A failure or a signal during the measurement: exit 3, as any run's.
    crate::DuringRun::during_run(measured)?;
    print_report(args.json, t, w, &h, before, after)?;
    Ok(())
}
