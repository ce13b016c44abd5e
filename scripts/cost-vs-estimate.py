#!/usr/bin/env python3
"""Set the finished runs' measured cost beside the dry run's estimate
(crates/pairdrag-campaign/data/cost-model.toml, results/reports/performance/HISTORY.md
"Cost estimates"), to check or refit the cost model.

    python3 scripts/cost-vs-estimate.py [CAMPAIGN ...] [--out results] [--bin target/release/pairdrag]

CAMPAIGN is a name under campaigns/ (default: melrose2000 size-convergence hard-sphere-control
shear-modes).
For every run of `pairdrag campaign campaigns/CAMPAIGN.toml --dry-run` whose OUT/CAMPAIGN/<run
id>/summary.json says done, it prints the estimate, the summary's `wall_seconds` (summed over
the run's legs), their ratio measured/estimate, steps per strain unit and the preconditioner;
then the median ratio and how many runs lie within 2× of their estimate. Runs not finished, and
runs the dry run prices at 0.000 h, are counted, not listed. The dry run prints core-hours to
0.001 h (3.6 s), so runs of under a minute compare only coarsely. Standard library only.
"""
import json
import os
import re
import statistics
import subprocess
import sys

DEFAULT = ["melrose2000", "size-convergence", "hard-sphere-control", "shear-modes"]
ROW = re.compile(r"\s*\d+\s+(\S+)\s+(\d+)\s+(\S+)\s+(\S+)\s*$")


def main(argv):
    out, binary, names = "results", "target/release/pairdrag", []
    args = iter(argv)
    for a in args:
        if a == "--out":
            out = next(args)
        elif a == "--bin":
            binary = next(args)
        else:
            names.append(a)
    ratios, pending = [], 0
    print(f"{'campaign':20} {'run':34} {'estimate s':>10} {'wall s':>9} {'ratio':>6} "
          f"{'steps/strain':>12}  preconditioner")
    for name in names or DEFAULT:
        dry = subprocess.run([binary, "campaign", f"campaigns/{name}.toml", "--dry-run"],
                             capture_output=True, text=True, check=True).stdout
        for line in dry.splitlines():
            m = ROW.match(line)
            if not m:
                continue
            run_id, core_hours = m.group(1), float(m.group(4))
            path = os.path.join(out, name, run_id, "summary.json")
            if not os.path.exists(path):
                pending += 1
                continue
            with open(path) as f:
                s = json.load(f)
            if s.get("status") != "done":
                pending += 1
                continue
            estimate = core_hours * 3600.0
            if estimate == 0.0:  # printed as 0.000 h: too short to compare
                pending += 1
                continue
            ratio = s["wall_seconds"] / estimate
            ratios.append(ratio)
            print(f"{name:20} {run_id:34} {estimate:10.0f} {s['wall_seconds']:9.0f} "
                  f"{ratio:6.2f} {s['steps_per_strain']:12.0f}  {s['preconditioner']}")
    if ratios:
        within = sum(0.5 <= r <= 2.0 for r in ratios)
        median = statistics.median(ratios)
        print(f"{len(ratios)} finished runs: median measured/estimate {median:.2f}, "
              f"range {min(ratios):.2f}-{max(ratios):.2f}, {within} within 2x; "
              f"{pending} not finished or priced at 0.000 h")
    else:
        print(f"no finished runs; {pending} not finished or priced at 0.000 h")


if __name__ == "__main__":
    main(sys.argv[1:])
