#!/usr/bin/env python3
"""Isotropy of the equilibrium stress over the replicas of a campaign (docs/model.md §7.2).

    scripts/brownian-isotropy.py CAMPAIGN_DIR     # e.g. results/brownian-isotropy

Reads summary.json of every finished run below CAMPAIGN_DIR (an equilibrium campaign,
flow.pe = 0, such as campaigns/brownian-isotropy.toml) and prints, for σxy, N1 and N2 of the
Brownian and of the total stress (kT/d³), the mean over the runs, its standard error from the
spread of the runs (each run starts from its own packing, so the runs are independent), and
the deviation from 0 in standard errors. Exit code 1 when a Brownian component is more than
2σ from 0.
"""
import json
import math
import sys
from pathlib import Path

FIELDS = [
    "brownian_stress_xy",
    "brownian_stress_n1",
    "brownian_stress_n2",
    "stress_xy",
    "stress_n1",
    "stress_n2",
]


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    runs = []
    for f in sorted(Path(sys.argv[1]).glob("**/summary.json")):
        s = json.loads(f.read_text())
        if s.get("status") == "done":
            runs.append(s)
    if len(runs) < 3:
        sys.exit(f"{len(runs)} finished runs below {sys.argv[1]}; need at least 3")
    worst = 0.0
    print(f"{len(runs)} runs")
    for key in FIELDS:
        # null where a run resumed from a checkpoint that did not keep the series
        xs = [r[key] for r in runs if r.get(key) is not None]
        if len(xs) < 3:
            print(f"{key:>20}: {len(xs)} runs report it; need at least 3")
            continue
        m = sum(xs) / len(xs)
        se = math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1) / len(xs))
        dev = abs(m) / se if se > 0 else math.inf
        if key.startswith("brownian"):
            worst = max(worst, dev)
        print(f"{key:>20}: {m:9.4f} ± {se:.4f} kT/d³  ({dev:.1f}σ from 0)")
    sys.exit(1 if worst > 2.0 else 0)


if __name__ == "__main__":
    main()
