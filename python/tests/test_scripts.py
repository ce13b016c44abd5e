"""scripts/tile-frame.py: a tiled frame starts a run that is the source's state repeated, so
its stress per volume is the source's, along x and z and across the sheared boundary in y. Without Brownian forces the copies stay images of one
another, and the first stress sample of a run from the tiled frame equals that of a run from
the source frame up to the CG tolerance (10⁻⁶ relative on the velocities)."""

from __future__ import annotations

import json
import subprocess
import sys

import pyarrow.parquet as pq
import pytest

from conftest import REPO, make_run

CONTINUE_TOML = """
[system]
start_from = "{source}"
seed = 11
[flow]
pe = 1000.0
[model]
brownian = false
[run]
strain = 0.01
warmup_strain = 0.0
sample_every = 0.01
frames_every = 0.0
[output]
frames = false
"""


def first_stress(run):
    stress = pq.read_table(run / "stress.parquet").to_pylist()[0]
    return {k: stress[k] for k in ("sxx", "sxy", "syy", "szz")}


@pytest.mark.parametrize("copies", [(2, 1, 2), (1, 2, 1)])
def test_a_tiled_frame_continues_as_its_source(tiny_run, tmp_path, copies):
    tiled = tmp_path / "tiled.parquet"
    script = REPO / "scripts" / "tile-frame.py"
    p = subprocess.run([sys.executable, script, tiny_run, tiled, *map(str, copies)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    n = 40 * copies[0] * copies[1] * copies[2]
    frame = pq.read_table(tiled)
    assert frame.num_rows == n
    assert sorted(frame["particle"].to_pylist()) == list(range(n))
    # the source's box is the generator's cube; the tiled one is copies times it
    config = json.loads(frame.schema.metadata[b"pairdrag.run_config"])
    assert config["system"]["n"] == n
    box = config["system"]["box"]
    side = box[0] / copies[0]
    assert all(abs(b - c * side) < 1e-12 * side for b, c in zip(box, copies))
    source_offset = pq.read_table(tiny_run / "frames.parquet")["lees_edwards_offset"][-1].as_py()
    assert source_offset % side != 0.0  # the y copies test the shift across the sheared boundary
    offset = frame["lees_edwards_offset"][0].as_py()
    assert abs(offset - (copies[1] * source_offset) % box[0]) < 1e-12 * side
    assert all(0.0 <= x < box[0] for x in frame["x"].to_pylist())

    runs = {}
    for name, start in (("source", tiny_run), ("tiled", tiled)):
        (tmp_path / name).mkdir()
        runs[name] = make_run(tmp_path / name, CONTINUE_TOML.format(source=start))
    original, copied = first_stress(runs["source"]), first_stress(runs["tiled"])
    assert original["sxy"] != 0.0
    for key, value in original.items():
        assert abs(copied[key] - value) <= 1e-5 * abs(original["sxy"]), (key, copied[key], value)
    started = json.loads((runs["tiled"] / "run.json").read_text())["start"]
    assert started["lees_edwards_offset"] == pq.read_table(tiled)["lees_edwards_offset"][0].as_py()
