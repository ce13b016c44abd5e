"""The Parquet tables of fresh runs: row counts against summary.json and run.json, typed
partition columns equal to the folders', .tmp files and unfinished runs left out."""

from __future__ import annotations

import json
import shutil

import polars as pl
import pyarrow as pa
import pyarrow.dataset as ds
import pytest

import pairdrag
from conftest import REPORTS


def expected_rows(run: pairdrag.Run) -> dict[str, int]:
    """Rows of each table as run.json's config and summary.json imply them."""
    info, s = run.run_info(), run.summary()
    cfg = info.config["run"]
    samples = round(s.strain / cfg["sample_every"])
    frames = len(range(0, samples, round(cfg["frames_every"] / cfg["sample_every"])))
    return {"stress": samples, "frames": info.n * frames}


def test_a_run_folder_has_the_rows_its_summary_and_run_json_say(tiny_run):
    [run] = pairdrag.runs(tiny_run)
    assert run.id == "" and run.partition == {}
    info, s = run.run_info(), run.summary()
    assert (info.n, s.strain, s.production_samples) == (40, 0.2, 15)
    rows = expected_rows(run)
    assert rows == {"stress": 20, "frames": 160}
    stress = pairdrag.scan(tiny_run, "stress").collect()
    frames = pairdrag.scan(tiny_run, "frames.parquet").collect()
    bonds = pairdrag.scan(tiny_run, "bonds").collect()
    assert stress.height == rows["stress"]
    assert frames.height == rows["frames"]
    assert stress.filter(pl.col("strain") >= s.warmup_strain).height == s.production_samples
    # bonds_per_particle = 2 pairs / N per production sample; contacts likewise
    window = bonds.filter(pl.col("strain") >= s.warmup_strain)
    per_sample = s.n * s.production_samples
    assert window.height == round(s.bonds_per_particle * per_sample / 2)
    assert 2 * window.filter("in_contact").height / per_sample == pytest.approx(
        s.contact_coordination, rel=1e-12
    )
    # the files are the ones summary.json vouches for
    for name, sums in s.files.items():
        assert (tiny_run / name).stat().st_size == sums.bytes
    assert sorted(s.files) == ["bonds.parquet", "frames.parquet", "stress.parquet"]


def test_campaign_partitions_are_typed_and_equal_to_the_folders(tiny_campaign):
    found = pairdrag.runs(tiny_campaign)
    assert [r.id for r in found] == [
        "phi=0.5/pe=300/n=40/rep=0",
        "phi=0.5/pe=300/n=40/rep=1",
        "phi=0.5/pe=1000/n=40/rep=0",
        "phi=0.5/pe=1000/n=40/rep=1",
    ]
    for r in found:
        info = r.run_info()
        assert r.partition == {
            "phi": info.phi,
            "pe": info.config["flow"]["pe"],
            "n": info.n,
            "rep": int(r.folder.name.removeprefix("rep=")),
        }

    stress = pairdrag.scan(tiny_campaign, "stress")
    schema = stress.collect_schema()
    assert [schema[k] for k in ("phi", "pe", "n", "rep")] == [pl.Float64, pl.Float64, pl.Int64, pl.Int64]
    assert schema.names()[-4:] == ["phi", "pe", "n", "rep"]
    counts = stress.group_by("phi", "pe", "n", "rep").len().sort("pe", "rep").collect()
    assert counts.rows() == [(0.5, 300.0, 40, 0, 20), (0.5, 300.0, 40, 1, 20),
                             (0.5, 1000.0, 40, 0, 20), (0.5, 1000.0, 40, 1, 20)]
    # every run's rows carry its own values: the shear rate column equals the folder's Pe
    assert stress.filter(pl.col("shear_rate") != pl.col("pe")).collect().height == 0

    frames = pairdrag.dataset(tiny_campaign, "frames")
    for k, t in [("phi", pa.float64()), ("pe", pa.float64()), ("n", pa.int64()), ("rep", pa.int64())]:
        assert frames.schema.field(k).type == t
    table = frames.to_table(filter=(ds.field("pe") == 1000.0) & (ds.field("rep") == 1))
    assert table.num_rows == 160
    assert set(table.column("pe").to_pylist()) == {1000.0}
    assert set(table.column("n").to_pylist()) == {40}

    summaries = pairdrag.summaries(tiny_campaign)
    assert summaries.columns[:5] == ["id", "phi", "pe", "n", "rep"]
    assert [summaries.schema[k] for k in ("phi", "pe", "n", "rep", "shear_stress")] == [
        pl.Float64, pl.Float64, pl.Int64, pl.Int64, pl.Float64]
    assert summaries["viscosity"].to_list() == [r.summary().viscosity for r in found]

    bonds = pairdrag.dataset(tiny_campaign, "bonds")
    polars_bonds = pairdrag.scan(tiny_campaign, "bonds").collect()
    assert bonds.count_rows() == polars_bonds.height
    by_run = {r.id: pl.read_parquet(r.table_file("bonds")).height for r in found}
    assert polars_bonds.group_by("pe", "rep").len().sort("pe", "rep")["len"].to_list() == list(by_run.values())


def test_a_stress_controlled_campaign_has_a_shear_stress_column(stress_campaign):
    [run] = pairdrag.runs(stress_campaign)
    assert run.id == "phi=0.5/shear_stress=2000/n=40/rep=0"
    stress = pairdrag.scan(stress_campaign, "stress").collect()
    assert stress.schema["shear_stress"] == pl.Float64 and "pe" not in stress.columns
    assert stress["shear_stress"].unique().to_list() == [2000.0]
    assert stress.height == expected_rows(run)["stress"] == 10
    assert pairdrag.dataset(stress_campaign, "stress").schema.field("shear_stress").type == pa.float64()
    s = run.summary()
    assert s.shear_stress == 2000.0 and s.pe > 0
    df = pairdrag.summaries(stress_campaign)
    assert df["shear_stress"].to_list() == [2000.0] and df["pe"].to_list() == [s.pe]


def test_tmp_files_and_unfinished_runs_are_left_out(campaign_copy):
    base = campaign_copy / "phi=0.5" / "pe=300" / "n=40"
    # an unfinished copy of replica 0 (no DONE), and a run that only got a .tmp file so far
    shutil.copytree(base / "rep=0", base / "rep=7")
    (base / "rep=7" / "DONE").unlink()
    (base / "rep=8").mkdir()
    shutil.copy(base / "rep=0" / "run.json", base / "rep=8" / "run.json")
    # .tmp files are half-written: garbage that would fail any Parquet reader
    for folder in (base / "rep=0", base / "rep=8"):
        for t in pairdrag.TABLES:
            (folder / f"{t}.parquet.tmp").write_bytes(b"PAR1 half a file")

    assert len(pairdrag.runs(campaign_copy)) == 4
    assert len(pairdrag.runs(campaign_copy, complete_only=False)) == 6
    complete = pairdrag.scan(campaign_copy, "stress").collect()
    assert complete.height == 80 and sorted(complete["rep"].unique()) == [0, 1]
    everything = pairdrag.scan(campaign_copy, "stress", complete_only=False).collect()
    assert everything.height == 100
    assert everything.filter(pl.col("rep") == 7).height == 20
    assert everything.filter(pl.col("rep") == 8).height == 0
    assert pairdrag.dataset(campaign_copy, "bonds", complete_only=False).count_rows() == (
        pairdrag.dataset(campaign_copy, "bonds").count_rows()
        + pl.read_parquet(base / "rep=7" / "bonds.parquet").height
    )
    files = pairdrag.table_files(campaign_copy, "frames", complete_only=False)
    assert all(p.name == "frames.parquet" for _, p in files) and len(files) == 5


def test_errors_name_the_folder(tmp_path):
    reduced = pairdrag.runs(REPORTS / "runs")[0].folder
    with pytest.raises(FileNotFoundError, match=f"{reduced}: no complete run with bonds.parquet"):
        pairdrag.scan(reduced, "bonds")
    with pytest.raises(FileNotFoundError, match=f"{tmp_path / 'absent'}: no such folder"):
        pairdrag.runs(tmp_path / "absent")
    with pytest.raises(ValueError, match="unknown table 'bond'"):
        pairdrag.scan(reduced, "bond")
    bad = tmp_path / "phi=high" / "rep=0"
    bad.mkdir(parents=True)
    (bad / "run.json").write_text(json.dumps({"config": {}}))
    with pytest.raises(ValueError, match="partition phi=high is not a number"):
        pairdrag.runs(tmp_path, complete_only=False)
