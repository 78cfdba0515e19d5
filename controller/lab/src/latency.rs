//! Two-process ping-pong latency over iceoryx2, a Unix domain datagram socket or UDP on
//! 127.0.0.1, with a busy-polling or a blocking receive, and a fixed-bucket histogram that does
//! not allocate while it records (`zonoreach latency`, and the criterion round-trip benches).
//!
//! The message is 64 bytes (a [`PlantState`]-sized payload whose `seq` is the ping number); the
//! echo process sends every ping straight back. iceoryx2 uses publish-subscribe services
//! `zonoreach/<id>/ping` and `zonoreach/<id>/pong` in the run's own domain (see
//! [`zonoreach_transport::endpoint`]); the blocking wait adds an event service per direction
//! (notifier after send, listener `timed_wait` before receive), the iceoryx2 way to sleep until
//! a sample arrives.

use core::time::Duration;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::io::{self, ErrorKind};
use std::net::UdpSocket;
use std::os::unix::net::UnixDatagram;
use std::path::PathBuf;
use std::time::Instant;
use zonoreach_contract::ipc::{Header, PlantState, SystemId, Transport as Ipc};
use zonoreach_transport::endpoint;

/// A `--transport` or `--wait` name that names no choice ([`Transport::parse`],
/// [`Wait::parse`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ParseError {
    /// No transport has this name; choose iceoryx2, uds or udp.
    #[error("unknown transport '{name}'; choose iceoryx2, uds or udp")]
    UnknownTransport {
        /// The name given.
        name: String,
    },
    /// No wait mode has this name; choose spin or block.
    #[error("unknown wait mode '{name}'; choose spin or block")]
    UnknownWait {
        /// The name given.
        name: String,
    },
}

/// The transport of the ping-pong.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transport {
    /// iceoryx2 zero-copy shared memory.
    Iceoryx2,
    /// A Unix domain datagram socket pair.
    Uds,
    /// UDP on 127.0.0.1.
    Udp,
}

impl Transport {
    /// From `iceoryx2`, `uds` or `udp`.
    ///
    /// # Errors
    /// [`ParseError::UnknownTransport`] (its message names the choices).
    pub fn parse(s: &str) -> Result<Self, ParseError> {
        match s {
            "iceoryx2" => Ok(Self::Iceoryx2),
            "uds" => Ok(Self::Uds),
            "udp" => Ok(Self::Udp),
            _ => Err(ParseError::UnknownTransport { name: s.into() }),
        }
    }
    /// The name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Iceoryx2 => "iceoryx2",
            Self::Uds => "uds",
            Self::Udp => "udp",
        }
    }
}

/// How a receiver waits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wait {
    /// Busy-poll a non-blocking receive.
    Spin,
    /// Sleep in the kernel until the message arrives (socket read with timeout; iceoryx2 event
    /// listener).
    Block,
}

impl Wait {
    /// From `spin` or `block`.
    ///
    /// # Errors
    /// [`ParseError::UnknownWait`] (its message names the choices).
    pub fn parse(s: &str) -> Result<Self, ParseError> {
        match s {
            "spin" => Ok(Self::Spin),
            "block" => Ok(Self::Block),
            _ => Err(ParseError::UnknownWait { name: s.into() }),
        }
    }
    /// The name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Spin => "spin",
            Self::Block => "block",
        }
    }
}

/// A fixed-bucket latency histogram: 10 ns buckets below 20 µs, 1 µs buckets to 2 ms, 100 µs
/// buckets to 200 ms, one overflow bucket; the maximum is exact. Recording never allocates.
#[derive(Debug, Clone)]
pub struct Histogram {
    counts: Box<[u64; Self::BUCKETS]>,
    n: u64,
    max_ns: u64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self::new()
    }
}

impl Histogram {
    const TIER: usize = 1980;
    const BUCKETS: usize = 2000 + 2 * Self::TIER + 1;

    /// An empty histogram (allocated once here).
    #[must_use]
    pub fn new() -> Self {
        Self {
            counts: Box::new([0; Self::BUCKETS]),
            n: 0,
            max_ns: 0,
        }
    }

    fn index(ns: u64) -> usize {
        if ns < 20_000 {
            (ns / 10) as usize
        } else if ns < 2_000_000 {
            2000 + ((ns - 20_000) / 1000) as usize
        } else if ns < 200_000_000 {
            2000 + Self::TIER + ((ns - 2_000_000) / 100_000) as usize
        } else {
            Self::BUCKETS - 1
        }
    }

    /// The upper edge of bucket `i` (ns).
    fn upper(i: usize) -> u64 {
        if i < 2000 {
            (i as u64 + 1) * 10
        } else if i < 2000 + Self::TIER {
            20_000 + (i as u64 - 2000 + 1) * 1000
        } else if i < Self::BUCKETS - 1 {
            2_000_000 + (i as u64 - 2000 - Self::TIER as u64 + 1) * 100_000
        } else {
            u64::MAX
        }
    }

    /// Records one sample.
    pub fn record(&mut self, d: Duration) {
        let ns = u64::try_from(d.as_nanos()).unwrap_or(u64::MAX);
        self.counts[Self::index(ns)] += 1;
        self.n += 1;
        self.max_ns = self.max_ns.max(ns);
    }

    /// Samples recorded.
    #[must_use]
    pub fn len(&self) -> u64 {
        self.n
    }

    /// Whether nothing was recorded.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The `q`-quantile (0 < q <= 1) in µs: the upper edge of the bucket holding the
    /// ceil(q n)-th sample, capped by the exact maximum; 0 when empty.
    #[must_use]
    pub fn quantile_us(&self, q: f64) -> f64 {
        if self.n == 0 {
            return 0.0;
        }
        let rank = ((q * self.n as f64).ceil() as u64).clamp(1, self.n);
        let mut seen = 0;
        for (i, &c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                return Self::upper(i).min(self.max_ns) as f64 / 1000.0;
            }
        }
        self.max_ns as f64 / 1000.0
    }

    /// The exact maximum in µs.
    #[must_use]
    pub fn max_us(&self) -> f64 {
        self.max_ns as f64 / 1000.0
    }
}

/// One end of a ping-pong link.
pub trait Link {
    /// Sends message `seq`.
    ///
    /// # Errors
    /// The transport's error.
    fn send(&mut self, seq: u64) -> io::Result<()>;
    /// Receives the next message, waiting at most `timeout`; `None` on timeout.
    ///
    /// # Errors
    /// The transport's error.
    fn recv(&mut self, timeout: Duration) -> io::Result<Option<u64>>;
}

fn msg(seq: u64) -> PlantState {
    PlantState {
        header: Header::new(SystemId::DoubleIntegrator, seq, 0),
        dim: 2,
        flags: 0,
        x: [0.0; 4],
    }
}

fn to_bytes(seq: u64) -> [u8; 64] {
    let mut b = [0u8; 64];
    b[..4].copy_from_slice(&zonoreach_contract::ipc::MAGIC.to_le_bytes());
    b[8..16].copy_from_slice(&seq.to_le_bytes());
    b
}

fn other<E: core::fmt::Debug>(what: &str) -> impl Fn(E) -> io::Error + '_ {
    move |e| io::Error::other(format!("{what}: {e:?}"))
}

/// The iceoryx2 end.
pub struct Iox {
    /// Kept alive as long as its ports (the node owns the process's iceoryx2 registration).
    _node: Node<Ipc>,
    publisher: Publisher<Ipc, PlantState, ()>,
    subscriber: Subscriber<Ipc, PlantState, ()>,
    notifier: Option<Notifier<Ipc>>,
    listener: Option<Listener<Ipc>>,
    wait: Wait,
}

impl Iox {
    /// Opens the pinger's (`pinger = true`) or the echo's end of run `id`.
    ///
    /// # Errors
    /// The iceoryx2 error, as text.
    pub fn open(id: &str, pinger: bool, wait: Wait) -> io::Result<Self> {
        let cfg = endpoint::config(id).map_err(io::Error::other)?;
        endpoint::cleanup_dead_nodes(&cfg);
        let role = if pinger { "ping" } else { "echo" };
        let node = endpoint::node(&format!("{role}-{id}"), &cfg).map_err(io::Error::other)?;
        let (out, inn) = if pinger {
            ("ping", "pong")
        } else {
            ("pong", "ping")
        };
        let svc = |dir: &str| -> io::Result<_> {
            let name: ServiceName = format!("zonoreach/{id}/{dir}")
                .as_str()
                .try_into()
                .map_err(other("service name"))?;
            node.service_builder(&name)
                .publish_subscribe::<PlantState>()
                .open_or_create()
                .map_err(other("service"))
        };
        let ev = |dir: &str| -> io::Result<_> {
            let name: ServiceName = format!("zonoreach/{id}/{dir}-event")
                .as_str()
                .try_into()
                .map_err(other("service name"))?;
            node.service_builder(&name)
                .event()
                .open_or_create()
                .map_err(other("event service"))
        };
        let publisher = svc(out)?
            .publisher_builder()
            .create()
            .map_err(other("publisher"))?;
        let subscriber = svc(inn)?
            .subscriber_builder()
            .create()
            .map_err(other("subscriber"))?;
        let (notifier, listener) = if wait == Wait::Block {
            (
                Some(
                    ev(out)?
                        .notifier_builder()
                        .create()
                        .map_err(other("notifier"))?,
                ),
                Some(
                    ev(inn)?
                        .listener_builder()
                        .create()
                        .map_err(other("listener"))?,
                ),
            )
        } else {
            (None, None)
        };
        Ok(Self {
            _node: node,
            publisher,
            subscriber,
            notifier,
            listener,
            wait,
        })
    }
}

impl Link for Iox {
    fn send(&mut self, seq: u64) -> io::Result<()> {
        let s = self.publisher.loan_uninit().map_err(other("loan"))?;
        s.write_payload(msg(seq)).send().map_err(other("send"))?;
        if let Some(n) = &self.notifier {
            n.notify().map_err(other("notify"))?;
        }
        Ok(())
    }
    fn recv(&mut self, timeout: Duration) -> io::Result<Option<u64>> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(s) = self.subscriber.receive().map_err(other("receive"))? {
                return Ok(Some(s.header.seq));
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            match (self.wait, &self.listener) {
                (Wait::Block, Some(l)) => {
                    l.timed_wait(|_| {}, (deadline - now).min(Duration::from_millis(100)))
                        .map_err(other("listener wait"))?;
                }
                _ => core::hint::spin_loop(),
            }
        }
    }
}

/// A socket end (Unix datagram or UDP).
pub enum Socket {
    /// Unix domain datagram socket.
    Uds(UnixDatagram, PathBuf),
    /// UDP on 127.0.0.1.
    Udp(UdpSocket),
}

impl Socket {
    /// Spin: non-blocking; block: a blocking read that wakes at least every 100 ms (so a
    /// receive's own deadline is honoured).
    fn set_mode(&self, wait: Wait) -> io::Result<()> {
        let nb = wait == Wait::Spin;
        let t = Some(Duration::from_millis(100));
        match self {
            Self::Uds(s, _) => {
                s.set_nonblocking(nb)?;
                s.set_read_timeout(t)
            }
            Self::Udp(s) => {
                s.set_nonblocking(nb)?;
                s.set_read_timeout(t)
            }
        }
    }

    /// A Unix datagram socket bound at `path`, connected to `peer` once it exists.
    ///
    /// # Errors
    /// The socket error.
    pub fn uds(path: PathBuf, wait: Wait) -> io::Result<Self> {
        let _ = std::fs::remove_file(&path);
        let s = UnixDatagram::bind(&path)?;
        let me = Self::Uds(s, path);
        me.set_mode(wait)?;
        Ok(me)
    }

    /// A UDP socket on 127.0.0.1 (port 0: the system's choice).
    ///
    /// # Errors
    /// The socket error.
    pub fn udp(wait: Wait) -> io::Result<Self> {
        let s = UdpSocket::bind("127.0.0.1:0")?;
        let me = Self::Udp(s);
        me.set_mode(wait)?;
        Ok(me)
    }

    /// Where the peer can reach this end: the socket path or `127.0.0.1:port`.
    ///
    /// # Errors
    /// The socket error.
    pub fn address(&self) -> io::Result<String> {
        Ok(match self {
            Self::Uds(_, p) => p.display().to_string(),
            Self::Udp(s) => s.local_addr()?.to_string(),
        })
    }

    /// Connects to the peer's address.
    ///
    /// # Errors
    /// The socket error.
    pub fn connect(&self, peer: &str) -> io::Result<()> {
        match self {
            Self::Uds(s, _) => s.connect(peer),
            Self::Udp(s) => s.connect(peer),
        }
    }
}

impl Drop for Socket {
    fn drop(&mut self) {
        if let Self::Uds(_, p) = self {
            let _ = std::fs::remove_file(p);
        }
    }
}

impl Link for Socket {
    fn send(&mut self, seq: u64) -> io::Result<()> {
        let b = to_bytes(seq);
        match self {
            Self::Uds(s, _) => s.send(&b).map(|_| ()),
            Self::Udp(s) => s.send(&b).map(|_| ()),
        }
    }
    fn recv(&mut self, timeout: Duration) -> io::Result<Option<u64>> {
        let mut b = [0u8; 64];
        let deadline = Instant::now() + timeout;
        loop {
            let r = match self {
                Self::Uds(s, _) => s.recv(&mut b),
                Self::Udp(s) => s.recv(&mut b),
            };
            match r {
                Ok(n) if n >= 16 => {
                    let mut seq = [0u8; 8];
                    seq.copy_from_slice(&b[8..16]);
                    return Ok(Some(u64::from_le_bytes(seq)));
                }
                Ok(_) => {}
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                    if Instant::now() >= deadline {
                        return Ok(None);
                    }
                    core::hint::spin_loop();
                }
                Err(e) if e.kind() == ErrorKind::ConnectionRefused => {
                    // The peer is not bound yet (UDP): a lost datagram.
                    if Instant::now() >= deadline {
                        return Ok(None);
                    }
                }
                Err(e) => return Err(e),
            }
        }
    }
}

/// The result of a ping-pong run.
#[derive(Debug, Clone)]
pub struct Report {
    /// Round trips measured (after the warm-up).
    pub histogram: Histogram,
    /// Pings that got no answer within the timeout (the run stops at the first).
    pub lost: u64,
}

/// The hello message of [`handshake`].
pub const HELLO: u64 = u64::MAX - 1;

/// Sends hellos every 10 ms until the echo answers one (a subscriber only sees what is sent
/// after it connected, so the first pings could be lost), then drains stray replies.
///
/// # Errors
/// No answer within `timeout`, or the transport's error.
pub fn handshake(link: &mut dyn Link, timeout: Duration) -> io::Result<()> {
    let deadline = Instant::now() + timeout;
    loop {
        link.send(HELLO)?;
        if link.recv(Duration::from_millis(10))? == Some(HELLO) {
            while link.recv(Duration::from_millis(20))?.is_some() {}
            return Ok(());
        }
        if Instant::now() > deadline {
            return Err(io::Error::new(
                ErrorKind::TimedOut,
                format!("the echo process did not answer within {timeout:?}"),
            ));
        }
    }
}

/// Runs `warmup + iterations` round trips on `link` (the pinger's end) and records the last
/// `iterations`. Waits at most `timeout` for each answer.
///
/// # Errors
/// The transport's error, or a lost reply (a message naming the ping).
pub fn ping_pong(
    link: &mut dyn Link,
    warmup: u64,
    iterations: u64,
    timeout: Duration,
    histogram: &mut Histogram,
) -> io::Result<()> {
    for i in 0..warmup + iterations {
        if zonoreach_transport::endpoint::termination_requested() {
            return Err(io::Error::new(
                ErrorKind::Interrupted,
                "a termination request (SIGINT, SIGTERM, SIGHUP) stopped the measurement",
            ));
        }
        let t0 = Instant::now();
        link.send(i)?;
        loop {
            match link.recv(timeout)? {
                Some(seq) if seq == i => break,
                Some(_) => {}
                None => {
                    return Err(io::Error::new(
                        ErrorKind::TimedOut,
                        format!(
                            "no reply to ping {i} within {timeout:?}; is the echo process alive?"
                        ),
                    ));
                }
            }
        }
        if i >= warmup {
            histogram.record(t0.elapsed());
        }
    }
    Ok(())
}

/// The echo loop: sends every message back until `stop` (a ping of `u64::MAX`) or a silence of
/// `idle`.
///
/// # Errors
/// The transport's error.
pub fn echo(link: &mut dyn Link, idle: Duration) -> io::Result<u64> {
    let mut n = 0;
    let mut quiet_since = Instant::now();
    loop {
        if zonoreach_transport::endpoint::termination_requested() {
            return Err(io::Error::new(
                ErrorKind::Interrupted,
                "a termination request stopped the echo",
            ));
        }
        // Short receives, so a termination request (or the parent's death) is seen within
        // 50 ms even while the link is silent.
        match link.recv(idle.min(Duration::from_millis(50)))? {
            Some(u64::MAX) => return Ok(n),
            Some(seq) => {
                link.send(seq)?;
                n += 1;
                quiet_since = Instant::now();
            }
            None if quiet_since.elapsed() >= idle => return Ok(n),
            None => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_quantiles_follow_the_samples_within_a_bucket() {
        let mut h = Histogram::new();
        // 1..=1000 µs, one sample each.
        for us in 1..=1000u64 {
            h.record(Duration::from_micros(us));
        }
        assert_eq!(h.len(), 1000);
        // Below 20 µs buckets are 10 ns; above, 1 µs: the quantile is within one bucket above.
        let p50 = h.quantile_us(0.5);
        assert!((500.0..=501.0).contains(&p50), "{p50}");
        let p99 = h.quantile_us(0.99);
        assert!((990.0..=991.0).contains(&p99), "{p99}");
        assert_eq!(h.max_us(), 1000.0);
        assert_eq!(h.quantile_us(1.0), 1000.0);
        let mut small = Histogram::new();
        small.record(Duration::from_nanos(1234));
        // The bucket edge (1.24 µs) is capped by the exact maximum.
        assert!((small.quantile_us(0.5) - 1.234).abs() < 1e-9);
        let mut big = Histogram::new();
        big.record(Duration::from_secs(2));
        assert_eq!(big.quantile_us(0.5), 2e6);
        assert_eq!(Histogram::new().quantile_us(0.5), 0.0);
    }

    #[test]
    fn names_parse_and_bad_ones_are_refused() {
        assert_eq!(Transport::parse("uds"), Ok(Transport::Uds));
        assert!(
            Transport::parse("tcp")
                .unwrap_err()
                .to_string()
                .contains("iceoryx2, uds or udp")
        );
        assert_eq!(Wait::parse("block"), Ok(Wait::Block));
        assert!(Wait::parse("sleep").is_err());
    }
}
