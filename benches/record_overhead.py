"""What recording costs the controller: realtime two-process runs without a recording, with the
plant recording (`plant-sim --record`, what `zonoreach run --record` does) and with the
controller's recorder child (`controller --record`), interleaved in one invocation so that all
three arms see the same machine load.

Prints, per arm: the runs, the median over the runs of each run's control-cycle p99 and p50
(receive -> publish, from the controller's report), the largest cycle maximum, and the largest
number of heap allocations after init in the controller process (0 is the claim), and the ratio
of each arm's median p99 to the no-recording arm's. Standard library only; uses the release
binaries:

    cargo build --release --workspace
    python3 benches/record_overhead.py --runs 10 double-integrator

Realtime runs depend on the machine's load: the figures are measurements, not assertions.
"""

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.path.join(ROOT, "target", "release")


def pct(xs, q):
    """Nearest-rank percentile, as the project's reports compute it."""
    if not xs:
        return 0.0
    s = sorted(xs)
    k = max(0, min(len(s) - 1, int(-(-q * len(s) // 1)) - 1))
    return s[k]


def one_run(scenario, arm, sets, tmp, i):
    run_id = f"rec-overhead-{os.getpid()}-{arm.split()[0]}-{i}"
    report = os.path.join(tmp, f"{run_id}.json")
    rec = os.path.join(tmp, f"{run_id}-rec")
    common = [scenario, "--run-id", run_id, "--mode", "realtime"]
    for s in sets:
        common += ["--set", s]
    plant_args = [os.path.join(BIN, "plant-sim")] + common
    controller_args = [os.path.join(BIN, "controller")] + common + ["--report", report]
    if arm == "plant records":
        plant_args += ["--record", rec]
    elif arm == "controller records":
        controller_args += ["--record", rec]
    plant = subprocess.Popen(plant_args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        done = subprocess.run(controller_args, capture_output=True, text=True, timeout=120,
                              check=False)
        plant.wait(timeout=60)
    finally:
        if plant.poll() is None:
            plant.kill()
            plant.wait()
    if done.returncode != 0:
        sys.exit(f"{arm}: controller failed: {done.stderr.strip()}")
    with open(report, encoding="utf-8") as f:
        r = json.load(f)
    shutil.rmtree(rec, ignore_errors=True)
    os.remove(report)
    c = r["cycle_us"]
    return pct(c, 0.99), pct(c, 0.5), max(c), r["alloc"]["allocations_after_init"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default="double-integrator")
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--set", action="append", default=[], dest="sets")
    a = ap.parse_args()
    arms = ["no recording", "plant records", "controller records"]
    got = {arm: [] for arm in arms}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(a.runs):
            for arm in arms:
                got[arm].append(one_run(a.scenario, arm, a.sets, tmp, i))
    base = statistics.median(r[0] for r in got[arms[0]])
    print(f"{a.scenario}, realtime, {a.runs} runs per arm, interleaved "
          "(control cycle receive -> publish, us):")
    print("| arm | median p50 | median p99 | p99 / no recording | largest max | "
          "heap allocations after init (largest) |")
    print("|---|---|---|---|---|---|")
    for arm in arms:
        rs = got[arm]
        p99 = statistics.median(r[0] for r in rs)
        p50 = statistics.median(r[1] for r in rs)
        print(f"| {arm} | {p50:.2f} | {p99:.2f} | {p99 / base:.2f} | "
              f"{max(r[2] for r in rs):.1f} | {max(r[3] for r in rs)} |")


if __name__ == "__main__":
    main()
