"""run.json, summary.json, analysis.json and the digests as typed objects: the committed reduced
run folders against their analysis.json, a fresh analysis against its digests, unknown fields
kept, errors naming the file."""

from __future__ import annotations

import gzip
import json
import math
import shutil

import polars as pl
import pytest

import pairdrag
from conftest import REPORTS

# the committed campaigns with reduced run folders, and their runs
COMMITTED = {"": 21, "hard-sphere-control": 6, "shear-modes": 5, "size-convergence": 24}


def same(a: float | None, b: float | None) -> bool:
    return a == b or (a is not None and b is not None and math.isnan(a) and math.isnan(b))


@pytest.mark.parametrize("campaign", COMMITTED)
def test_committed_reduced_folders_load_with_the_scalars_of_their_analysis(campaign):
    folder = REPORTS / campaign
    analysis = pairdrag.read_analysis(folder)
    found = pairdrag.runs(folder / "runs")
    assert len(found) == len(analysis.runs) == COMMITTED[campaign]
    assert all(r.table_file(t) is None for r in found for t in pairdrag.TABLES)
    entries = {e.id: e for e in analysis.runs}
    assert sorted(r.id for r in found) == sorted(entries)

    df = pairdrag.digest_scalars(folder / "runs")
    assert df.columns == ["id", "phi", "pe", "n", "rep", "scalar", "mean", "err"]
    assert [df.schema[k] for k in ("phi", "pe", "n", "rep")] == [pl.Float64, pl.Float64, pl.Int64, pl.Int64]
    assert df["id"].n_unique() == len(found)
    compared = 0
    for row in df.iter_rows(named=True):
        e = entries[row["id"]]
        assert (row["phi"], row["n"], row["rep"]) == (0.54, int(row["id"].split("n=")[1].split("/")[0]), e.replica)
        want = e.scalars[row["scalar"]]
        assert same(row["mean"], want.mean) and same(row["err"], want.err), (row, want)
        compared += 1
    assert compared == df.height > 100 * len(found)

    # each run's Pe is its grid point's, and its summary says done
    pe_of = {rid: p.pe for p in analysis.points for rid in p.runs}
    for r in found:
        assert r.partition["pe"] == pe_of[r.id]
        d = r.digest()
        assert (d.meta.n, d.meta.phi, d.meta.pe) == (r.partition["n"], 0.54, r.partition["pe"])
        assert (d.bond_rows, d.samples, d.frames) == (
            entries[r.id].bond_rows, entries[r.id].samples, entries[r.id].frames)
    s = pairdrag.summaries(folder / "runs")
    assert s.height == len(found) and set(s["status"]) == {"done"}


def test_a_fresh_analysis_and_its_digests(tiny_campaign):
    a = pairdrag.read_analysis(tiny_campaign / "analysis.json")
    assert a.campaign == "tiny" and a.skipped == [] and a.failed == []
    assert [(p.phi, p.pe, p.n, p.replicas, p.shear_stress) for p in a.points] == [
        (0.5, 300.0, 40, 2, None), (0.5, 1000.0, 40, 2, None)]
    assert a.point(pe=1000.0).runs == ["phi=0.5/pe=1000/n=40/rep=0", "phi=0.5/pe=1000/n=40/rep=1"]
    assert a.bond_rows == sum(e.bond_rows for e in a.runs)
    for r in pairdrag.runs(tiny_campaign):
        e = next(e for e in a.runs if e.id == r.id)
        s = r.summary()
        bonds = pl.read_parquet(r.table_file("bonds"))
        assert e.samples == s.production_samples == 15
        assert e.bond_rows == bonds.height
        d = r.digest()
        assert d.version == 1 and d.options == a.options
        assert d.meta.lengths == r.run_info().box_lengths and d.meta.radii == [0.5] * 40
        assert set(d.scalars) < set(e.scalars)
        assert all(same(v.mean, e.scalars[k].mean) and same(v.err, e.scalars[k].err)
                   for k, v in d.scalars.items())
        assert e.scalars["contact_coordination"].mean == pytest.approx(s.contact_coordination, rel=1e-12)
    pts = pairdrag.points(a)
    assert pts["pe"].to_list() == [300.0, 1000.0]
    assert pts["viscosity"].to_list() == [p.results.scalars["viscosity"].mean for p in a.points]
    assert pts["viscosity_err"].to_list() == [p.results.scalars["viscosity"].err for p in a.points]


def test_run_info_and_summary_fields(tiny_run):
    info = pairdrag.read_run_info(tiny_run / "run.json")
    assert (info.n, info.phi, info.shear_rate, info.pe_convention) == (40, 0.5, 1000.0, "6pi_eta_a3")
    assert info.units == {"length": "d", "force": "kT/d", "time": "6 pi eta a^3 / kT", "stress": "kT/d^3"}
    assert info.extra == {} and info.program == "pairdrag"
    s = pairdrag.read_summary(tiny_run / "summary.json")
    assert s.status == "done" and s.error is None and s.extra == {}
    assert s.pe == 1000.0 and s.n == 40 and s.phi == 0.5
    assert s.relative_viscosity == pytest.approx(1 + 0.75 * math.pi * s.viscosity, rel=1e-12)
    assert s.steps == sum(v for k, v in s.dt_limits.items() if k != "rate_floor")


def test_unknown_fields_are_kept_in_extra(tiny_campaign, tmp_path):
    summary = json.loads((pairdrag.runs(tiny_campaign)[0].folder / "summary.json").read_text())
    summary["a_later_field"] = {"x": 1}
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    s = pairdrag.read_summary(tmp_path / "summary.json")
    assert s.extra == {"a_later_field": {"x": 1}} and s.viscosity == summary["viscosity"]

    analysis = json.loads((tiny_campaign / "analysis.json").read_text())
    analysis["points"][0]["later"] = 2
    analysis["runs"][1]["results"]["later_result"] = [3]
    (tmp_path / "analysis.json").write_text(json.dumps(analysis))
    a = pairdrag.read_analysis(tmp_path)
    assert a.points[0].extra == {"later": 2} and a.points[1].extra == {}
    assert a.runs[1].results.extra == {"later_result": [3]}

    run = pairdrag.runs(tiny_campaign)[0].folder
    with gzip.open(run / "digest.json.gz", "rt") as f:
        digest = json.load(f)
    digest["meta"]["later_meta"] = True
    with gzip.open(tmp_path / "digest.json.gz", "wt") as f:
        json.dump(digest, f)
    d = pairdrag.read_digest(tmp_path)
    assert d.meta.extra == {"later_meta": True} and d.extra == {}


def test_errors_name_the_file(tiny_run, tmp_path):
    shutil.copy(tiny_run / "summary.json", tmp_path / "run.json")
    with pytest.raises(ValueError, match=f"{tmp_path / 'run.json'}: not a RunInfo record: no config"):
        pairdrag.read_run_info(tmp_path / "run.json")
    (tmp_path / "digest.json.gz").write_bytes(b"not gzip")
    with pytest.raises(ValueError, match=f"{tmp_path / 'digest.json.gz'}: not readable as gzip JSON"):
        pairdrag.read_digest(tmp_path / "digest.json.gz")
    with pytest.raises(FileNotFoundError, match=f"{tmp_path / 'analysis.json'}: no such file"):
        pairdrag.read_analysis(tmp_path)
