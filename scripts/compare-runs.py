#!/usr/bin/env python3
"""Compare the run scalars of two analyses of the same run (e.g. a legged run against the same
seed run uninterrupted, results/reports/melrose2000/HISTORY.md, "Legs").

    python3 scripts/compare-runs.py A/analysis.json B/analysis.json [RUN_ID] [--rel 1e-12]

Each analysis.json is what `pairdrag analyze` writes; RUN_ID (e.g. phi=0.54/pe=1000/n=500/rep=1)
picks the run when a file holds several (default: the only run, or the first run id the two
share). For every scalar present in both it prints the relative difference |a − b| / max(|a|, |b|)
and, where both carry an error, the difference in combined standard errors
|a − b| / sqrt(e_a² + e_b²). Scalars equal within --rel (default 1e-12) are counted, not listed.
Standard library only.
"""
import json
import math
import sys


def run_scalars(path, run_id):
    with open(path) as f:
        analysis = json.load(f)
    runs = {r["id"]: r["scalars"] for r in analysis["runs"]}
    return runs if run_id is None else {run_id: runs[run_id]}


def main(argv):
    rel_tol = 1e-12
    if "--rel" in argv:
        i = argv.index("--rel")
        rel_tol = float(argv[i + 1])
        argv = argv[:i] + argv[i + 2 :]
    if len(argv) not in (2, 3):
        sys.exit(__doc__)
    run_id = argv[2] if len(argv) == 3 else None
    a_runs = run_scalars(argv[0], run_id)
    b_runs = run_scalars(argv[1], run_id)
    shared = [k for k in a_runs if k in b_runs]
    if not shared:
        sys.exit(f"no run id in both files: {sorted(a_runs)} / {sorted(b_runs)}")
    run_id = shared[0]
    a, b = a_runs[run_id], b_runs[run_id]
    names = sorted(k for k in a if k in b)
    same, differing = 0, []
    for name in names:
        x, y = a[name]["mean"], b[name]["mean"]
        if x is None or y is None or (isinstance(x, float) and math.isnan(x)):
            continue
        scale = max(abs(x), abs(y))
        rel = 0.0 if scale == 0 else abs(x - y) / scale
        if rel <= rel_tol:
            same += 1
            continue
        ea, eb = a[name].get("err"), b[name].get("err")
        sigmas = None
        if ea is not None and eb is not None and (ea > 0 or eb > 0):
            sigmas = abs(x - y) / math.hypot(ea, eb)
        differing.append((name, x, y, rel, sigmas))
    print(f"run {run_id}: {len(names)} shared scalars, {same} within {rel_tol:g} relative, "
          f"{len(differing)} differ")
    print(f"{'scalar':58} {'A':>12} {'B':>12} {'rel diff':>9} {'sigmas':>7}")
    for name, x, y, rel, sigmas in sorted(differing, key=lambda d: -(d[4] or 0)):
        s = "" if sigmas is None else f"{sigmas:7.2f}"
        print(f"{name:58} {x:12.5g} {y:12.5g} {rel:9.2e} {s:>7}")
    only = sorted(set(a) ^ set(b))
    if only:
        print(f"in one file only: {', '.join(only)}")


if __name__ == "__main__":
    main(sys.argv[1:])
