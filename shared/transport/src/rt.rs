//! Real-time options of the rig processes: CPU pinning, SCHED_FIFO priority, locked memory. A refusal by the system
//! (no privilege, RT throttling) is a warning, not an error; a request that cannot be valid (a
//! CPU that does not exist, a priority out of range) is an error before anything starts.

/// Why a real-time option cannot be valid, or its value cannot be read (a refusal by the
/// system is a warning, not one of these).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RtError {
    /// `--cpu N` names a CPU this machine does not have: give one of `0..=last`.
    #[error("--cpu {cpu}: this machine has CPUs 0..={last}")]
    NoSuchCpu {
        /// The CPU asked for.
        cpu: usize,
        /// The last CPU there is.
        last: usize,
    },
    /// `--rt-priority P` is outside the system's SCHED_FIFO range `min..=max`.
    #[error("--rt-priority {priority}: SCHED_FIFO priorities are {min}..={max}")]
    PriorityOutOfRange {
        /// The priority asked for.
        priority: i32,
        /// The lowest SCHED_FIFO priority.
        min: i32,
        /// The highest SCHED_FIFO priority.
        max: i32,
    },
}

/// Asks the kernel to send SIGTERM to the calling process when its parent dies (Linux
/// `PR_SET_PDEATHSIG`: a launcher killed by SIGKILL takes its children with it; SIGTERM ends
/// their run like any termination request). Returns the parent's pid, to compare with
/// [`parent_gone`] later; the parent may already have died before the call, which
/// [`parent_gone`] then reports too.
#[must_use]
pub fn die_with_parent() -> i32 {
    // SAFETY: getppid and prctl(PR_SET_PDEATHSIG) have no memory preconditions.
    unsafe {
        let parent = libc::getppid();
        libc::prctl(
            libc::PR_SET_PDEATHSIG,
            libc::SIGTERM as libc::c_ulong,
            0,
            0,
            0,
        );
        parent
    }
}

/// Makes the child `cmd` starts die with this process, from its first instruction: between
/// fork and exec the child asks for SIGTERM on its parent's death (`PR_SET_PDEATHSIG`) and, if
/// its parent is already gone (this process died in between), exits at once with status 3
/// before it creates anything. (The child's own [`die_with_parent`] in its `main` comes too
/// late for a parent that dies right after the fork.)
pub fn tie_to_this_process(cmd: &mut std::process::Command) {
    use std::os::unix::process::CommandExt;
    // SAFETY: getpid has no preconditions.
    let parent = unsafe { libc::getpid() };
    // SAFETY: the closure runs in the forked child before exec and calls only
    // async-signal-safe functions (prctl, getppid, _exit); it allocates nothing.
    unsafe {
        cmd.pre_exec(move || {
            libc::prctl(
                libc::PR_SET_PDEATHSIG,
                libc::SIGTERM as libc::c_ulong,
                0,
                0,
                0,
            );
            if libc::getppid() != parent {
                libc::_exit(3);
            }
            Ok(())
        });
    }
}

/// Whether the parent whose pid [`die_with_parent`] returned is gone (the process was
/// re-parented).
#[must_use]
pub fn parent_gone(parent: i32) -> bool {
    // SAFETY: getppid has no preconditions.
    unsafe { libc::getppid() != parent }
}

/// Restores the default action of SIGPIPE (the Rust runtime ignores it, so a write to a closed
/// pipe is an error and `println!` panics): a write to a closed stdout then ends the process
/// quietly, as it ends `yes` or `cat` in `... | head -1`.
pub fn die_on_broken_pipe() {
    // SAFETY: installing the default disposition for SIGPIPE has no preconditions.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// Checks that CPU `cpu` exists.
///
/// # Errors
/// [`RtError::NoSuchCpu`], naming the CPUs there are.
pub fn check_cpu(cpu: usize) -> Result<(), RtError> {
    let n = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
    // SAFETY: sysconf has no preconditions.
    let online = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) };
    let n = usize::try_from(online).unwrap_or(n).max(n);
    if cpu >= n {
        return Err(RtError::NoSuchCpu {
            cpu,
            last: n.saturating_sub(1),
        });
    }
    Ok(())
}

/// Pins the calling thread (the process's main thread, or a planning thread) to CPU `cpu`; warns
/// if refused.
///
/// # Errors
/// The CPU does not exist.
pub fn pin(cpu: usize) -> Result<(), RtError> {
    check_cpu(cpu)?;
    if let Some(m) = current_mask() {
        let _ = ORIGINAL_MASK.set(m);
    }
    // SAFETY: a zeroed cpu_set_t is the empty set; CPU_SET writes inside it for cpu < 1024.
    let ok = unsafe {
        let mut set: libc::cpu_set_t = core::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &set) == 0
    };
    if !ok {
        eprintln!(
            "warning: cannot pin to CPU {cpu}: {}; continuing unpinned",
            std::io::Error::last_os_error()
        );
    }
    Ok(())
}

/// The CPU mask of the thread that first called [`pin`], from before it pinned itself: what
/// [`unpin`] restores (the process's mask, e.g. a `taskset` of the whole process).
static ORIGINAL_MASK: std::sync::OnceLock<libc::cpu_set_t> = std::sync::OnceLock::new();

fn current_mask() -> Option<libc::cpu_set_t> {
    // SAFETY: a zeroed cpu_set_t is a valid empty set; sched_getaffinity writes at most its size.
    unsafe {
        let mut set: libc::cpu_set_t = core::mem::zeroed();
        (libc::sched_getaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &mut set) == 0)
            .then_some(set)
    }
}

/// Undoes an inherited pin: the calling thread gets the CPU mask the process had before any
/// thread of it was pinned ([`pin`]); nothing to do if none was. Warns if refused.
pub fn unpin() {
    let Some(set) = ORIGINAL_MASK.get() else {
        return;
    };
    // SAFETY: a valid cpu_set_t read by sched_getaffinity.
    let ok =
        unsafe { libc::sched_setaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), set) == 0 };
    if !ok {
        eprintln!(
            "warning: cannot restore the CPU mask: {}; continuing with the inherited affinity",
            std::io::Error::last_os_error()
        );
    }
}

/// Runs the calling thread under SCHED_BATCH (a normal, CPU-bound thread that is mildly
/// disfavoured at wake-ups; also undoes an inherited SCHED_FIFO); warns if refused.
pub fn set_batch() {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: a valid sched_param for the calling thread (pid 0).
    let ok = unsafe { libc::sched_setscheduler(0, libc::SCHED_BATCH, &param) == 0 };
    if !ok {
        eprintln!(
            "warning: cannot set SCHED_BATCH: {}; continuing with the inherited policy",
            std::io::Error::last_os_error()
        );
    }
}

/// Checks a SCHED_FIFO priority against the system's range (1..=99 on Linux).
///
/// # Errors
/// [`RtError::PriorityOutOfRange`], with the range.
pub fn check_priority(p: i32) -> Result<(), RtError> {
    // SAFETY: no preconditions.
    let (lo, hi) = unsafe {
        (
            libc::sched_get_priority_min(libc::SCHED_FIFO),
            libc::sched_get_priority_max(libc::SCHED_FIFO),
        )
    };
    if p < lo || p > hi {
        return Err(RtError::PriorityOutOfRange {
            priority: p,
            min: lo,
            max: hi,
        });
    }
    Ok(())
}

/// Runs the calling thread under SCHED_FIFO at priority `p`; warns if refused (no privilege:
/// CAP_SYS_NICE or an RLIMIT_RTPRIO is needed).
///
/// # Errors
/// The priority is out of range.
pub fn set_fifo(p: i32) -> Result<(), RtError> {
    check_priority(p)?;
    let param = libc::sched_param { sched_priority: p };
    // SAFETY: a valid sched_param for the calling thread (pid 0).
    let ok = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) == 0 };
    if !ok {
        eprintln!(
            "warning: cannot set SCHED_FIFO priority {p}: {}; continuing at normal priority",
            std::io::Error::last_os_error()
        );
    } else if let Ok(rt) = std::fs::read_to_string("/proc/sys/kernel/sched_rt_runtime_us")
        && rt.trim() != "-1"
    {
        eprintln!(
            "note: RT throttling is on (sched_rt_runtime_us = {}): a busy-polling SCHED_FIFO \
             process is stopped for the rest of every second once it used that budget, which \
             shows as ~50 ms stalls; on a 2-core machine do not busy-poll both processes at RT \
             priority",
            rt.trim()
        );
    }
    Ok(())
}

/// Locks the process's current and future memory (mlockall); warns if refused.
pub fn lock_memory() {
    // SAFETY: no preconditions.
    let ok = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) == 0 };
    if !ok {
        eprintln!(
            "warning: cannot lock memory: {}; continuing (page faults may add latency)",
            std::io::Error::last_os_error()
        );
    }
}

/// The real-time options of a process.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RtOptions {
    /// `--cpu N`.
    pub cpu: Option<usize>,
    /// `--rt-priority P`.
    pub priority: Option<i32>,
    /// `--lock-memory`.
    pub lock_memory: bool,
}

impl RtOptions {
    /// Checks the options (before anything starts).
    ///
    /// # Errors
    /// A CPU that does not exist or a priority out of range.
    pub fn check(&self) -> Result<(), RtError> {
        if let Some(c) = self.cpu {
            check_cpu(c)?;
        }
        if let Some(p) = self.priority {
            check_priority(p)?;
        }
        Ok(())
    }

    /// Applies the options to the calling thread and process, warning where refused.
    ///
    /// # Errors
    /// As [`RtOptions::check`].
    pub fn apply(&self) -> Result<(), RtError> {
        self.check()?;
        if let Some(c) = self.cpu {
            pin(c)?;
        }
        if let Some(p) = self.priority {
            set_fifo(p)?;
        }
        if self.lock_memory {
            lock_memory();
        }
        Ok(())
    }

    /// The options as `--planner-cpu N --planner-rt-priority P` (memory locking is the
    /// process's, not a thread's).
    #[must_use]
    pub fn to_planner_args(&self) -> Vec<String> {
        let mut v = Vec::new();
        if let Some(c) = self.cpu {
            v.extend(["--planner-cpu".to_string(), c.to_string()]);
        }
        if let Some(p) = self.priority {
            v.extend(["--planner-rt-priority".to_string(), p.to_string()]);
        }
        v
    }

    /// Applies the options to the calling thread only, a planning thread made by a thread that
    /// may be pinned and under SCHED_FIFO (a new thread inherits both). What is not given is
    /// reset rather than inherited: no `cpu` restores the process's CPU mask from before the
    /// pin ([`unpin`]), no `priority` is
    /// SCHED_BATCH (the thread is CPU-bound: it never preempts the control thread on a wake-up,
    /// and the control thread's wake-ups preempt it).
    ///
    /// # Errors
    /// As [`RtOptions::check`].
    pub fn apply_to_thread(&self) -> Result<(), RtError> {
        self.check()?;
        match self.cpu {
            Some(c) => pin(c)?,
            None => unpin(),
        }
        match self.priority {
            Some(p) => set_fifo(p)?,
            None => set_batch(),
        }
        Ok(())
    }

    /// The options as command-line arguments (to pass to a child).
    #[must_use]
    pub fn to_args(&self) -> Vec<String> {
        let mut v = Vec::new();
        if let Some(c) = self.cpu {
            v.extend(["--cpu".to_string(), c.to_string()]);
        }
        if let Some(p) = self.priority {
            v.extend(["--rt-priority".to_string(), p.to_string()]);
        }
        if self.lock_memory {
            v.push("--lock-memory".into());
        }
        v
    }
}

/// Sends signal `sig` to process `pid` (kill(2)); whether it was delivered. The caller names a
/// process it started (a child it has not reaped, or a process of its own run), so the pid
/// cannot have been reused by a stranger.
pub fn signal(pid: u32, sig: i32) -> bool {
    let Ok(pid) = libc::pid_t::try_from(pid) else {
        return false;
    };
    // SAFETY: kill(2) has no memory-safety preconditions; which process receives the signal is
    // the caller's contract above.
    unsafe { libc::kill(pid, sig) == 0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn impossible_requests_are_errors_and_refusals_are_not() {
        assert!(check_cpu(0).is_ok());
        assert!(
            check_cpu(100_000)
                .unwrap_err()
                .to_string()
                .contains("this machine has CPUs")
        );
        assert!(check_priority(0).is_err());
        assert!(
            check_priority(100)
                .unwrap_err()
                .to_string()
                .contains("1..=99")
        );
        let o = RtOptions {
            cpu: Some(0),
            priority: None,
            lock_memory: false,
        };
        assert!(o.apply().is_ok());
        let p = RtOptions {
            cpu: Some(3),
            priority: None,
            lock_memory: false,
        };
        assert_eq!(p.to_args(), ["--cpu", "3"]);
    }
}
