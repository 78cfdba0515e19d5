#!/usr/bin/env python3
"""Compares two builds of `zonoreach` on every row of tests/tests/golden_hashes.rs.

For each row (scenario, policy, overrides) it runs `zonoreach simulate` with both binaries and
reports whether the trajectories agree in every column but the value V (t, state, control,
intermediate target, replan flag) and the largest |V_old - V_new|. Use it when a change is meant
to move V by rounding only (e.g. a reordered kernel), before re-recording the golden hashes.

    python3 benches/compare_builds.py OLD/zonoreach NEW/zonoreach [--grid-only]

Exit status 1 if any trajectory differs outside V, or V is NaN in one build only.
"""
import csv
import math
import pathlib
import re
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parent.parent


def rows():
    src = (ROOT / "tests/tests/golden_hashes.rs").read_text()
    pattern = r'\(\s*"([^"]+)",\s*"([^"]+)",\s*&\[(.*?)\],\s*"[0-9a-f]{64}",?\s*\)'
    for scenario, policy, overrides in re.findall(pattern, src, re.S):
        yield scenario, policy, re.findall(r'"([^"]+)"', overrides)


def simulate(binary, scenario, policy, sets, out):
    args = [binary, "simulate", scenario, "--out", out]
    if policy != "zonoreach":
        args += ["--policy", policy]
    for s in sets:
        args += ["--set", s]
    # Exit status 1: the run completed without reaching the target (its rows are compared too).
    done = subprocess.run(args, check=False, stdout=subprocess.DEVNULL)
    if done.returncode not in (0, 1):
        raise subprocess.CalledProcessError(done.returncode, args)
    with open(pathlib.Path(out) / "trajectory.csv", newline="") as f:
        return list(csv.DictReader(f))


def value_gap(a, b):
    """|a - b|, 0 where both are NaN (policies without a value function), inf where one is."""
    a, b = float(a), float(b)
    if math.isnan(a) and math.isnan(b):
        return 0.0
    if math.isnan(a) or math.isnan(b):
        return math.inf
    return abs(a - b)


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    old, new = sys.argv[1], sys.argv[2]
    grid_only = "--grid-only" in sys.argv[3:]
    bad = 0
    with tempfile.TemporaryDirectory() as tmp:
        for i, (scenario, policy, sets) in enumerate(rows()):
            if grid_only and not any(s == "zonoreach.brt.backend=grid" for s in sets):
                continue
            a = simulate(old, scenario, policy, sets, f"{tmp}/old{i}")
            b = simulate(new, scenario, policy, sets, f"{tmp}/new{i}")
            same = len(a) == len(b) and all(
                all(ra[k] == rb[k] for k in ra if k != "value") for ra, rb in zip(a, b)
            )
            dv = max((value_gap(ra["value"], rb["value"]) for ra, rb in zip(a, b)), default=0.0)
            bad += not same or math.isinf(dv)
            label = " ".join([scenario, policy] + sets)
            print(f"{label}: {len(a)}/{len(b)} rows, same outside V: {same}, max |dV| {dv:.2e}")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
