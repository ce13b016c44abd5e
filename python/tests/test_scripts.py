"""scripts/tile-frame.py: a tiled frame starts a run that is the source's state repeated, so
its stress per volume is the source's. Without Brownian forces the copies stay images of one
another, and the first stress sample of a run from the tiled frame equals that of a run from
the source frame up to the CG tolerance (10⁻⁶ relative on the velocities)."""

from __future__ import annotations

import json
import subprocess
import sys

import pyarrow.parquet as pq

from conftest import REPO, make_run, pairdrag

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


def test_a_tiled_frame_continues_as_its_source(tiny_run, tmp_path):
    tiled = tmp_path / "tiled.parquet"
    script = REPO / "scripts" / "tile-frame.py"
    p = subprocess.run([sys.executable, script, tiny_run, tiled, "2", "2"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    frame = pq.read_table(tiled)
    assert frame.num_rows == 160
    assert sorted(frame["particle"].to_pylist()) == list(range(160))
    # the source's box is the generator's cube; the tiled one is 2 x 1 x 2 of it
    config = json.loads(frame.schema.metadata[b"pairdrag.run_config"])
    assert config["system"]["n"] == 160
    box = config["system"]["box"]
    assert box[0] == box[2] and abs(box[0] - 2 * box[1]) < 1e-12 * box[0]

    runs = {}
    for name, source in (("source", tiny_run), ("tiled", tiled)):
        (tmp_path / name).mkdir()
        runs[name] = make_run(tmp_path / name, CONTINUE_TOML.format(source=source))
    source, tiled_run = first_stress(runs["source"]), first_stress(runs["tiled"])
    assert source["sxy"] != 0.0
    for key, value in source.items():
        assert abs(tiled_run[key] - value) <= 1e-5 * abs(source["sxy"]), (key, tiled_run[key], value)
    started = json.loads((runs["tiled"] / "run.json").read_text())["start"]
    assert started["lees_edwards_offset"] == pq.read_table(tiled)["lees_edwards_offset"][0].as_py()
