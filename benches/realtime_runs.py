"""Repeated realtime two-process runs with the planner schedule, against one lockstep run.

Prints, per scenario, the book's table row ("Real time with the grid"): runs with 0 missed
periods, with 0 late commands, with no late plan, how many of the runs with no late plan and no
missed period (and no late command or safe command) have the lockstep trajectory hash, the runs
with 0 heap allocations after init on the process, the control thread and the planning thread,
and the control cycle (receive -> publish): the median over the runs of each run's p99, the
largest maximum, and the runs within the control path's budget (p99 <= 20 µs, max <= 200 µs); and the runs
in which the plant itself overran a deadline (the machine stalled the plant). Standard library only; uses the release binaries:

    cargo build --release --workspace
    python3 benches/realtime_runs.py --runs 20 double-integrator pendulum dubins

Extra scenario settings go through --set (repeatable), e.g. --set zonoreach.schedule.plan_delay=2;
--rt-priority P runs the plant and the control thread under SCHED_FIFO (the planning thread
stays SCHED_BATCH).
Realtime runs depend on the machine's load: the counts are measurements, not assertions.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ZONOREACH = os.path.join(ROOT, "target", "release", "zonoreach")


def run(scenario, mode, sets, out, rt_priority=None):
    args = [ZONOREACH, "run", scenario, "--mode", mode, "--replan", "planner",
            "--out", out, "--json"]
    if rt_priority is not None:
        args += ["--rt-priority", str(rt_priority)]
    for s in sets:
        args += ["--set", s]
    done = subprocess.run(args, capture_output=True, text=True, check=False)
    # Exit status 1: the run completed without reaching the target (its summary still counts).
    if done.returncode not in (0, 1):
        sys.exit(f"{scenario} {mode}: zonoreach run failed: {done.stderr.strip()}")
    return json.loads(done.stdout)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    p.add_argument("--runs", type=int, default=20)
    p.add_argument("--set", action="append", default=[], dest="sets")
    p.add_argument("--rt-priority", type=int, default=None)
    p.add_argument("scenarios", nargs="+")
    a = p.parse_args()
    if not os.path.exists(ZONOREACH):
        sys.exit(f"{ZONOREACH} is missing: run cargo build --release --workspace first")
    print("| scenario | runs with 0 missed periods | 0 late commands | no late plan | "
          "realtime hash = lockstep hash, of the runs with no late plan and no missed period | "
          "heap allocations after init (process, control thread, planning thread) | "
          "control cycle p99 (median of the runs) / max (of all runs) | "
          "runs with cycle p99 <= 20 µs and max <= 200 µs | "
          "runs with a plant deadline overrun |")
    print("|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as out:
        for sc in a.scenarios:
            lock = run(sc, "lockstep", a.sets, out)
            missed0 = late0 = plans0 = clean = same = alloc0 = 0
            p99s, maxes = [], []
            within = overran = 0
            for _ in range(a.runs):
                r = run(sc, "realtime", a.sets, out, a.rt_priority)
                rig = r["run"]
                ipc = rig["ipc"]
                m0 = ipc["periods_missed"] == 0
                l0 = ipc["commands_late"] == 0
                p0 = r["planner"]["plans_late"] == 0
                missed0 += m0
                late0 += l0
                plans0 += p0
                alloc0 += (rig["allocations_after_init"] == 0
                           and rig["control_thread_allocations_after_init"] == 0
                           and r["planner"]["planner_thread_allocations"] == 0)
                cyc = rig["latency_us"]["cycle"]
                p99s.append(cyc["p99"])
                maxes.append(cyc["max"])
                within += cyc["p99"] <= 20.0 and cyc["max"] <= 200.0
                overran += ipc["deadline_overruns"] > 0
                if m0 and l0 and p0 and ipc["safe_steps"] == 0:
                    clean += 1
                    same += r["trajectory_sha256"] == lock["trajectory_sha256"]
            n = a.runs
            p99s.sort()
            print(f"| {sc} | {missed0} / {n} | {late0} / {n} | {plans0} / {n} | "
                  f"{same} / {clean} | 0, 0, 0 in {alloc0} of {n} | "
                  f"{p99s[len(p99s) // 2]:.1f} / {max(maxes):.0f} µs | {within} / {n} | {overran} / {n} |",
                  flush=True)


if __name__ == "__main__":
    main()
