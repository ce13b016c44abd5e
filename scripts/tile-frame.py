#!/usr/bin/env python3
"""Tiles the last frame of a run (or of a frames file) NX times along the flow direction x, NY
times along the gradient direction y and NZ times along the vorticity direction z into a
one-frame frames file for `system.start_from` (docs/config.md): N' = NX NY NZ N particles in a
box (NX Lx, NY Ly, NZ Lz) at the same volume fraction.

    python3 scripts/tile-frame.py SOURCE OUT.parquet [NX NY NZ]   # default 2 1 2; needs pyarrow
    python3 scripts/tile-frame.py RUN_DIR SAMPLE NX NZ OUT_DIR     # a `system.init` CSV instead

The sheared images of the source are the lattice (Lx, 0, 0), (dx, Ly, 0), (0, 0, Lz), dx its
Lees-Edwards offset. The copy (i, j, k) is the source moved by i (Lx, 0, 0) + j (dx, Ly, 0) +
k (0, 0, Lz), with x wrapped into the new box, and the new offset is NY dx mod NX Lx: the tiled
box's own images, (NX Lx, 0, 0), (NY dx, NY Ly, 0) and (0, 0, NZ Lz), are points of the source
lattice, so every particle sees the neighbours it saw in the source. 2 2 2 makes a cube of 8 N
(N = 250 gives the N = 2000 cube at the same phi).

SOURCE is a run folder (its frames.parquet) or a frames file. The box of the source is its run
config's `system.box`, else the generator's cubic box L = (sum pi d^3 / 6 phi)^(1/3) over the
frame's diameters (pairdrag_core::init::cubic_box_length_for). The output keeps the source's
columns, units and metadata; its recorded run config gets n = N' and box = the tiled box, so a
run started from it knows its box. The copies start as images of one another: shear the tiled
state for a few strain units before it stands for an independent N' packing.

The second form writes frame SAMPLE of RUN_DIR tiled NX x 1 x NZ as OUT_DIR/init.csv and prints
the `box = [...]` line for the run's `[system]` table (the solver measurements of
results/reports/performance/REPORT.md, 2026-12-15). A run from `system.init` starts with offset
0, so SAMPLE's Lees-Edwards offset must be a whole number of box lengths (in a cubic box, a
whole strain).
"""
import json
import math
import pathlib
import sys

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

CONFIG_KEY = b"pairdrag.run_config"


def source_box(config, radii):
    box = config["system"].get("box")
    if box is not None:
        return [float(b) for b in box]
    phi = config["system"]["phi"]
    volume = sum(math.pi * (2.0 * r) ** 3 / 6.0 for r in radii)
    length = (volume / phi) ** (1.0 / 3.0)
    return [length, length, length]


def tile_frame(source, out, nx=2, ny=1, nz=2):
    path = pathlib.Path(source)
    frames = path / "frames.parquet" if path.is_dir() else path
    table = pq.read_table(frames)
    last = pc.max(table["sample"]).as_py()
    frame = table.filter(pc.equal(table["sample"], last)).sort_by("particle")
    metadata = dict(table.schema.metadata or {})
    config = json.loads(metadata[CONFIG_KEY])
    radii = frame["radius"].to_pylist()
    lx, ly, lz = source_box(config, radii)
    offset = frame["lees_edwards_offset"][0].as_py()
    n = frame.num_rows
    box = [nx * lx, ny * ly, nz * lz]
    new_offset = (ny * offset) % box[0]
    xs, ys, zs = (frame[c].to_pylist() for c in ("x", "y", "z"))
    copies = []
    for i in range(nx):
        for j in range(ny):
            for k in range(nz):
                copy = len(copies)
                columns = {name: frame[name] for name in frame.column_names}
                columns["particle"] = pc.add(frame["particle"], pa.scalar(copy * n, pa.uint32()))
                columns["x"] = pa.array([(x + i * lx + j * offset) % box[0] for x in xs])
                columns["y"] = pa.array([y + j * ly for y in ys])
                columns["z"] = pa.array([z + k * lz for z in zs])
                columns["lees_edwards_offset"] = pa.array([new_offset] * n)
                copies.append(pa.table(columns))
    tiled = pa.concat_tables(copies)
    config["system"]["n"] = n * nx * ny * nz
    config["system"]["box"] = box
    metadata[CONFIG_KEY] = json.dumps(config).encode()
    # the same columns, types and field units as the run's own file
    tiled = tiled.cast(table.schema.with_metadata(metadata))
    pq.write_table(tiled, out, compression="zstd")
    print(
        f"{frames}: sample {last}, strain {frame['strain'][0].as_py()}, {n} particles in "
        f"({lx:.6g}, {ly:.6g}, {lz:.6g}) d, Lees-Edwards offset {offset} d -> {out}: "
        f"{tiled.num_rows} particles in ({box[0]:.6g}, {box[1]:.6g}, {box[2]:.6g}) d, "
        f"offset {new_offset} d"
    )


def init_csv(run_dir, sample, nx, nz, out_dir):
    run = pathlib.Path(run_dir)
    table = pq.read_table(run / "frames.parquet")
    frame = table.filter(pc.equal(table["sample"], sample)).sort_by("particle")
    if frame.num_rows == 0:
        sys.exit(f"{run}: no frame with sample {sample}")
    config = json.loads((run / "run.json").read_text())["config"]
    lx, ly, lz = source_box(config, frame["radius"].to_pylist())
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
    if len(sys.argv) in (3, 6) and sys.argv[2].endswith(".parquet"):
        tile_frame(sys.argv[1], sys.argv[2], *(int(a) for a in sys.argv[3:]))
    elif len(sys.argv) == 6:
        init_csv(sys.argv[1], *(int(a) for a in sys.argv[2:5]), sys.argv[5])
    else:
        sys.exit(__doc__)
