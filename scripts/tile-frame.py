#!/usr/bin/env python3
"""Tile one frame of a finished run NX x 1 x NZ times along the flow (x) and vorticity (z) axes
into a `system.init` CSV, for solver measurements on thickened states of sizes whose own runs
do not exist yet (results/reports/performance/REPORT.md, entry of 2026-12-15, commit ae259df).

    python3 scripts/tile-frame.py RUN_DIR SAMPLE NX NZ OUT_DIR     # needs: pip install pyarrow

Writes OUT_DIR/init.csv and prints the `box = [...]` line for the run's `[system]` table.
Choose a SAMPLE whose Lees-Edwards offset is a whole number of box lengths (in a cubic box, a
whole strain): the new run starts at strain 0 with offset 0, and the images across y must be
the frame's own. Tiling along x and z needs no shift of the copies.
"""
import json
import math
import pathlib
import sys

import pyarrow.compute as pc
import pyarrow.parquet as pq


def main(run_dir, sample, nx, nz, out_dir):
    run = pathlib.Path(run_dir)
    table = pq.read_table(run / "frames.parquet")
    frame = table.filter(pc.equal(table["sample"], sample)).sort_by("particle")
    if frame.num_rows == 0:
        sys.exit(f"{run}: no frame with sample {sample}")
    config = json.loads((run / "run.json").read_text())["config"]
    system = config["system"]
    if system.get("box"):
        lx, ly, lz = system["box"]
    else:
        # the generator's cubic box: V = sum of pi d^3 / 6 over phi
        radii = frame["radius"].to_pylist()
        volume = sum(4.0 / 3.0 * math.pi * a**3 for a in radii) / system["phi"]
        lx = ly = lz = volume ** (1.0 / 3.0)
    offset = frame["lees_edwards_offset"][0].as_py()
    whole = offset / lx
    if abs(whole - round(whole)) > 1e-9:
        sys.exit(f"sample {sample}: Lees-Edwards offset {offset} is not a multiple of {lx}")
    xs, ys, zs = (frame[c].to_pylist() for c in ("x", "y", "z"))
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "init.csv", "w") as f:
        f.write("x,y,z\n")
        for kx in range(nx):
            for kz in range(nz):
                for x, y, z in zip(xs, ys, zs):
                    f.write(f"{x + kx * lx!r},{y!r},{z + kz * lz!r}\n")
    print(f"box = [{nx * lx!r}, {ly!r}, {nz * lz!r}]   # {nx * nz * len(xs)} particles")


if __name__ == "__main__":
    if len(sys.argv) != 6:
        sys.exit(__doc__)
    main(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), sys.argv[5])
