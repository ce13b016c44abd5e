"""pairdrag's Voronoi tessellation of the sheared periodic box against freud's (voro++).

The points are a sheared N = 500 random packing from a pairdrag run (frames.parquet at strain
0, 0.1 and 0.2 with their own Lees–Edwards offsets), and the last of them again with offsets
set by hand: Lx/2, 0.93 Lx and 3.7 Lx. pairdrag's images sit at r + n1 a1 + n2 a2 + n3 a3 with
a1 = (Lx,0,0), a2 = (δ,Ly,0), a3 = (0,0,Lz): the freud Box of tilt xy = δ'/Ly, δ' the offset
reduced to [-Lx/2, Lx/2) (a2 and a2 - k a1 span the same lattice; pairdrag gets the raw δ).

freud keeps positions and box in single precision, so the check feeds both sides the same
float32-exact input: the packing scaled to a cube of side 7.875 d, the tilt on a 2^-12 grid
(so xy and xy·Ly are exact floats), the points wrapped into freud's centred box in double and
rounded to float32. Then cell volumes agree to 1e-12 relative (measured: a few 1e-15).

Faces: pairdrag leaves faces of area ≤ min_face_area (10^-6 d², `pairdrag analyze`'s) out of
the neighbours; on freud's side the same rule is applied to its neighbour list weights (the
face areas). voro++ gives a face a zero normal when no two of its edges have a cross product
above its tolerance (a face of a few 10^-6 d², or one with two nearly coincident vertices),
and freud then leaves that face out of that cell's neighbour list, so a face can be missing
from one side only (here a face of 0.0018 d² with two vertices 3·10^-5 d apart). Neighbour
pairs are therefore compared unordered, as pairdrag's analysis uses them
(`Tessellation::neighbour_pairs`): at 10^-6 d² freud's pairs are pairdrag's less a few whose
face is below 10^-5 d², and with 10^-5 d² on both sides the two sets are identical. Every
face freud lists is one of pairdrag's, with the same image vector and area (to freud's
float32 storage).

Not checked: the radical (power) tessellation of unequal radii. freud's
`freud.locality.Voronoi.compute(system)` takes points only, with no radii (freud 3.4).
"""

from __future__ import annotations

import json
import subprocess

import freud
import numpy as np
import polars as pl
import pytest

from conftest import EXAMPLES

SIDE = 7.875  # d, exact in float32 with few mantissa bits
TILT_GRID = 2.0**-12
FREUD_LOST = 1e-5  # d², faces freud may leave out (zero voro++ normal)


def cases(packing_500):
    """(name, positions, raw offset δ, reduced offset δ') in the SIDE cube, float32-exact."""
    frames = pl.read_parquet(packing_500 / "frames.parquet")
    lx = json.loads((packing_500 / "run.json").read_text())["box_lengths"][0]
    scale = SIDE / lx
    out = []
    samples = sorted(frames["sample"].unique())
    assert len(samples) == 3
    for sample in samples:
        f = frames.filter(pl.col("sample") == sample).sort("particle")
        positions = f.select("x", "y", "z").to_numpy() * scale
        offsets = [("frame", f["lees_edwards_offset"][0] * scale)]
        if sample == samples[-1]:
            offsets += [("Lx/2", SIDE / 2), ("0.93 Lx", 0.93 * SIDE), ("3.7 Lx", 3.7 * SIDE)]
        for what, raw in offsets:
            turns = np.floor(raw / SIDE + 0.5)
            tilt = np.round((raw - turns * SIDE) / SIDE / TILT_GRID) * TILT_GRID
            if tilt >= 0.5:
                tilt, turns = tilt - 1.0, turns + 1
            reduced = tilt * SIDE
            out.append((f"sample {sample}, offset {what}", positions, reduced + turns * SIDE, reduced))
    return out


def pairdrag_cells(tmp_path, positions, offset, min_face_area):
    src = tmp_path / "points.json"
    src.write_text(json.dumps({"box": [SIDE] * 3, "offset": offset, "positions": positions.tolist(),
                               "radical": False, "min_face_area": min_face_area}))
    exe = EXAMPLES / "voronoi_cells"
    if not exe.is_file():
        pytest.fail(f"{exe}: not built; run cargo build --example voronoi_cells (python/test.sh does)")
    p = subprocess.run([exe, src], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def faces_of(cells, positions, offset):
    """{(i, j): (vector from i to the image of j, area)} of pairdrag's reported faces."""
    lattice = np.array([[SIDE, 0, 0], [offset, SIDE, 0], [0, 0, SIDE]])
    out = {}
    for i, c in enumerate(cells):
        for f in c["faces"]:
            j = f["neighbour"]
            assert (i, j) not in out  # no pair meets through two images at N = 500
            out[(i, j)] = (positions[j] + np.array(f["shift"]) @ lattice - positions[i], f["area"])
    return out


def pairs(directed):
    return {(min(i, j), max(i, j)) for i, j in directed}


def test_voronoi_cells_equal_freuds(packing_500, tmp_path):
    default_area = None
    for name, positions, offset, reduced in cases(packing_500):
        box = freud.box.Box(SIDE, SIDE, SIDE, xy=reduced / SIDE)
        assert box.xy * box.Ly == reduced, name  # the float32 box is the exact one
        lattice = np.array([[SIDE, 0, 0], [reduced, SIDE, 0], [0, 0, SIDE]])
        frac = positions @ np.linalg.inv(lattice)
        points = ((frac - np.floor(frac + 0.5)) @ lattice).astype(np.float32)
        voronoi = freud.locality.Voronoi().compute((box, points))
        nl = voronoi.nlist
        qi, pj = np.asarray(nl.query_point_indices), np.asarray(nl.point_indices)
        weights = np.asarray(nl.weights, dtype=float)
        vectors = np.asarray(nl.vectors, dtype=float)

        out = pairdrag_cells(tmp_path, points.astype(float), offset, None)
        default_area = out["min_face_area"]
        assert default_area == 1e-6
        mine = faces_of(out["cells"], np.array(out["positions"]), offset)

        volumes = np.array([c["volume"] for c in out["cells"]])
        np.testing.assert_allclose(volumes, voronoi.volumes, rtol=1e-12, atol=0, err_msg=name)
        assert volumes.sum() == pytest.approx(SIDE**3, rel=1e-12)

        kept = weights > default_area
        theirs = set(zip(qi[kept].tolist(), pj[kept].tolist()))
        assert theirs <= set(mine), name
        lost_faces = set(mine) - theirs
        lost = pairs(mine) - pairs(theirs)
        assert all(mine[(i, j)][1] < FREUD_LOST for i, j in lost), name
        # the same faces: image vectors and areas to freud's float32 storage
        for k in np.nonzero(kept)[0]:
            v, area = mine[(qi[k], pj[k])]
            np.testing.assert_allclose(vectors[k], v, rtol=2**-23, atol=1e-12, err_msg=name)
            assert weights[k] == pytest.approx(area, rel=2**-23), name

        coarse = pairdrag_cells(tmp_path, points.astype(float), offset, FREUD_LOST)
        kept = weights > FREUD_LOST
        assert pairs(zip(qi[kept].tolist(), pj[kept].tolist())) == pairs(
            faces_of(coarse["cells"], np.array(coarse["positions"]), offset)), name
        print(f"{name}: {len(pairs(mine))} neighbour pairs at {default_area} d² "
              f"({len(pairs(faces_of(coarse['cells'], np.array(coarse['positions']), offset)))} at "
              f"{FREUD_LOST} d²); freud leaves out {len(lost_faces)} faces and {len(lost)} pairs, of "
              f"{sorted(round(mine[k][1], 8) for k in lost)} d²; largest volume difference "
              f"{np.max(np.abs(volumes / voronoi.volumes - 1)):.1e}")
