#!/usr/bin/env python3
"""The horizon study's figures from `zonoreach sweep` results (standard library only).

    python3 benches/studies/summarise.py out/horizon-study/*/sweep.csv

For each sweep.csv and policy: how many of the starts that have a minimum-time reference
reached (the success criterion: every such start is reachable within the time limit), the
mean and worst excess of the time to reach over the minimum time, in percent, over the reached
starts whose minimum time is at least 0.2 s, and how the runs ended.
"""
import csv
import sys
from pathlib import Path

FLOOR_S = 0.2


def summarise(path: Path) -> None:
    rows = list(csv.DictReader(path.open()))
    name = path.parent.name
    for policy in dict.fromkeys(r["policy"] for r in rows):
        runs = [r for r in rows if r["policy"] == policy]
        with_ref = [r for r in runs if r["reference_min_time_s"]]
        reached = [r for r in with_ref if r["status"] == "reached"]
        pct = [
            100.0 * (float(r["time_to_reach_s"]) - float(r["reference_min_time_s"])) / float(r["reference_min_time_s"])
            for r in reached
            if float(r["reference_min_time_s"]) >= FLOOR_S
        ]
        ended = {}
        for r in runs:
            ended[r["status"]] = ended.get(r["status"], 0) + 1
        mean = f"{sum(pct) / len(pct):6.2f} %" if pct else "     --"
        worst = f"{max(pct):6.1f} %" if pct else "     --"
        how = ", ".join(f"{k} {v}" for k, v in sorted(ended.items()))
        print(
            f"{name:<24} {policy:<20} {len(reached):>4} / {len(with_ref):<4} reach   "
            f"mean excess {mean}   worst {worst}   ({how})"
        )


def main() -> int:
    if len(sys.argv) < 2:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    for arg in sys.argv[1:]:
        summarise(Path(arg))
    return 0


if __name__ == "__main__":
    sys.exit(main())
