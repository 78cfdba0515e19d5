//! A timeout that counts only the time this process was running.
//!
//! A rig process waits for its peer in a poll loop (short waits, a drain of the queue, again).
//! When a wait returns much later than it asked, this process was not running meanwhile: it
//! was stopped (SIGSTOP, a debugger, Ctrl-Z on the whole rig) or the machine was suspended. The
//! peer may have answered long ago, or been stopped too; either way the time lost is not the
//! peer's silence. [`AwakeDeadline`] moves its deadline by every such gap, so a peer is blamed
//! only for silence this process was awake to hear.
//!
//! ```
//! use std::time::{Duration, Instant};
//! use zonoreach_transport::awake::AwakeDeadline;
//!
//! let start = Instant::now();
//! let mut d = AwakeDeadline::new(start, Duration::from_millis(100));
//! // A wait of 10 µs that came back 0.5 s later: the process was stopped for about 0.5 s.
//! let lost = d.after_wait(start + Duration::from_millis(500), Duration::from_micros(10));
//! assert!(lost > Duration::from_millis(499));
//! assert!(!d.passed(start + Duration::from_millis(550)));
//! assert!(d.passed(start + Duration::from_millis(601)));
//! ```

use std::time::{Duration, Instant};

/// A wait that came back later than asked by more than this was a stop of this process (or
/// the machine's), not the scheduler's ordinary latency: the gap does not count.
pub const STALL: Duration = Duration::from_millis(20);

/// A deadline `limit` after a start, counting only time this process ran ([module](self)).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AwakeDeadline {
    deadline: Instant,
    /// When the last wait returned (or the start).
    mark: Instant,
    /// Time not counted so far.
    lost: Duration,
}

impl AwakeDeadline {
    /// The deadline `limit` after `start`.
    #[must_use]
    pub fn new(start: Instant, limit: Duration) -> Self {
        Self {
            deadline: start + limit,
            mark: start,
            lost: Duration::ZERO,
        }
    }

    /// After a wait that asked for `asked` and returned at `now`: if it came back later than
    /// asked by more than [`STALL`], the deadline moves by the excess. Returns the time moved
    /// (zero for an ordinary wait).
    pub fn after_wait(&mut self, now: Instant, asked: Duration) -> Duration {
        let excess = now
            .saturating_duration_since(self.mark)
            .saturating_sub(asked);
        self.mark = now;
        if excess <= STALL {
            return Duration::ZERO;
        }
        self.deadline += excess;
        self.lost += excess;
        excess
    }

    /// Whether the deadline has passed at `now`.
    #[must_use]
    pub fn passed(&self, now: Instant) -> bool {
        now > self.deadline
    }

    /// The deadline, with every gap so far added.
    #[must_use]
    pub fn at(&self) -> Instant {
        self.deadline
    }

    /// Moves the deadline to `at` if that is earlier (e.g. the start-up wait ending once the
    /// peer is heard from).
    pub fn shorten_to(&mut self, at: Instant) {
        self.deadline = self.deadline.min(at);
    }

    /// Time not counted: the sum of the gaps so far.
    #[must_use]
    pub fn lost(&self) -> Duration {
        self.lost
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ordinary_waits_count_and_only_stalls_move_the_deadline() {
        let t0 = Instant::now();
        let ms = Duration::from_millis;
        let mut d = AwakeDeadline::new(t0, ms(100));
        // Waits that return on time, or up to STALL late, all count.
        let mut now = t0;
        for _ in 0..9 {
            now += ms(10) + STALL / 2;
            assert_eq!(d.after_wait(now, ms(10)), Duration::ZERO);
        }
        assert_eq!(d.at(), t0 + ms(100));
        assert!(d.passed(t0 + ms(101)));
        // A wait of 1 ms that returned 301 ms later: 300 ms lost.
        now += ms(301);
        assert_eq!(d.after_wait(now, ms(1)), ms(300));
        assert_eq!((d.at(), d.lost()), (t0 + ms(400), ms(300)));
        assert!(!d.passed(t0 + ms(399)));
        // Work between the waits counts as waiting time asked for nothing: a gap past STALL
        // moves the deadline as well.
        now += STALL + ms(5);
        assert_eq!(d.after_wait(now, Duration::ZERO), STALL + ms(5));
        d.shorten_to(t0);
        assert!(d.passed(t0 + ms(1)));
    }
}
