#!/usr/bin/env python3
"""Pair-gap distributions of two equilibrium runs, bin by bin (docs/model.md §5.2).

    scripts/brownian-pair-gaps.py RUN_DIR REFERENCE_DIR

Both are run folders of an equilibrium run (flow.pe = 0), for example the two runs of
campaigns/brownian-pairs.toml: the default time step and a quarter of it (the reference).
For each run the production samples (time ≥ run.warmup_time, from stress.parquet) are cut
into BLOCKS contiguous blocks; in each block the mean number of pairs per sample whose gap
falls in each bin (from bonds.parquet, which holds every pair inside the cutoff) is a block
value. Samples are equally spaced in time, so their plain mean is the time average. The
printed ratio run/reference carries the error of both block means, and a bin is marked when
it is more than 2σ from 1. Exit code 1 when a bin between 10⁻³ d and the cutoff is more than
3σ off. Needs pyarrow.
"""
import json
import math
import sys
from pathlib import Path

import pyarrow.compute as pc
import pyarrow.parquet as pq

BLOCKS = 10


def edges():
    """Logarithmic through the coat (1e-3 to 0.02 d), linear to the cutoff 0.25 d."""
    e = [1e-3 * 20 ** (k / 6) for k in range(7)]
    return e + [0.04, 0.08, 0.12, 0.16, 0.2, 0.25]


def block_counts(run: Path):
    """Per block, the mean number of pairs per sample in each gap bin."""
    cfg = json.loads((run / "run.json").read_text())["config"]
    warmup = cfg["run"].get("warmup_time", 0.0)
    stress = pq.read_table(run / "stress.parquet", columns=["sample", "time"])
    samples = [
        s
        for s, t in zip(stress["sample"].to_pylist(), stress["time"].to_pylist())
        if t >= warmup - 1e-12
    ]
    if len(samples) < 2 * BLOCKS:
        sys.exit(f"{run}: {len(samples)} production samples, need at least {2 * BLOCKS}")
    block_of = {s: min(k * BLOCKS // len(samples), BLOCKS - 1) for k, s in enumerate(samples)}
    per_block = [0] * BLOCKS
    for b in block_of.values():
        per_block[b] += 1
    e = edges()
    counts = [[0] * (len(e) - 1) for _ in range(BLOCKS)]
    bonds = pq.ParquetFile(run / "bonds.parquet")
    for batch in bonds.iter_batches(columns=["sample", "gap"]):
        for s, h in zip(batch["sample"].to_pylist(), batch["gap"].to_pylist()):
            b = block_of.get(s)
            if b is None or h < e[0] or h >= e[-1]:
                continue
            k = max(i for i in range(len(e) - 1) if e[i] <= h)
            counts[b][k] += 1
    return [[c / per_block[b] for c in row] for b, row in enumerate(counts)]


def mean_err(rows, k):
    xs = [r[k] for r in rows]
    m = sum(xs) / len(xs)
    var = sum((x - m) ** 2 for x in xs) / (len(xs) - 1)
    return m, math.sqrt(var / len(xs))


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    run, ref = Path(sys.argv[1]), Path(sys.argv[2])
    a, b = block_counts(run), block_counts(ref)
    e = edges()
    worst = 0.0
    print(f"{'h from':>9} {'to':>9} {'pairs/sample':>13} {'reference':>11} {'ratio':>14}")
    for k in range(len(e) - 1):
        (ma, ea), (mb, eb) = mean_err(a, k), mean_err(b, k)
        if mb == 0.0:
            print(f"{e[k]:9.4f} {e[k + 1]:9.4f} {ma:13.4f} {mb:11.4f}   (no reference visits)")
            continue
        ratio = ma / mb
        # error of a ratio; a bin the run never visits keeps the reference's error
        err = math.sqrt(ea**2 + ratio**2 * eb**2) / mb
        off = abs(ratio - 1.0) / err if err > 0 else 0.0
        worst = max(worst, off)
        mark = "  *" if off > 2.0 else ""
        print(f"{e[k]:9.4f} {e[k + 1]:9.4f} {ma:13.4f} {mb:11.4f} {ratio:7.3f} ± {err:.3f}{mark}")
    print(f"largest deviation: {worst:.1f}σ")
    sys.exit(1 if worst > 3.0 else 0)


if __name__ == "__main__":
    main()
