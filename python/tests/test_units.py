"""Run-level metadata and column units: from the Arrow schema, with the Parquet footer's
key-value list as the fallback, on fresh files and on files of both layouts made here."""

from __future__ import annotations

import json
import re

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import pairdrag
from conftest import REPO


def schema_version() -> str:
    """SCHEMA_VERSION as the Rust writer defines it."""
    text = (REPO / "crates" / "pairdrag-io" / "src" / "schema.rs").read_text()
    return re.search(r'pub const SCHEMA_VERSION: &str = "(\w+)";', text).group(1)


def test_run_level_metadata_of_a_fresh_run(tiny_run):
    info = pairdrag.read_run_info(tiny_run / "run.json")
    for table in pairdrag.TABLES:
        path = tiny_run / f"{table}.parquet"
        md = pairdrag.metadata(path)
        assert md["pairdrag.schema_version"] == schema_version()
        assert {k.removeprefix("pairdrag.units."): v for k, v in md.items()
                if k.startswith("pairdrag.units.")} == info.units
        assert md["pairdrag.pe_convention"] == info.pe_convention == "6pi_eta_a3"
        assert pairdrag.run_config(path) == info.config
        assert pairdrag.run_config(tiny_run, table) == info.config
        assert pairdrag.run_config(pq.ParquetFile(path)) == info.config
        assert pairdrag.metadata(pairdrag.dataset(tiny_run, table)) == md


def test_units_and_metadata_from_either_place(tmp_path):
    config = {"system": {"n": 2}}
    kv = {"pairdrag.schema_version": "9", "pairdrag.run_config": json.dumps(config)}
    table = pa.table({"x": [0.25, 0.5], "sample": pa.array([0, 1], pa.uint64())})

    # files written before the units: key-value pairs in the footer only, no field units
    old = tmp_path / "old.parquet"
    with pq.ParquetWriter(old, table.schema) as w:
        w.write_table(table)
        w.add_key_value_metadata(kv)
    assert pq.read_schema(old).metadata is None  # really footer-only
    assert pairdrag.metadata(old) == kv
    assert pairdrag.run_config(old) == config
    assert pairdrag.units(old) is None
    with pytest.raises(KeyError, match="table: no pairdrag.run_config metadata"):
        pairdrag.run_config(pq.read_table(old))

    # the layout with units: field metadata, and the run-level pairs on the schema
    schema = pa.schema([pa.field("x", pa.float64(), metadata={"unit": "d"}),
                        pa.field("sample", pa.uint64(), metadata={"unit": "1"})], metadata=kv)
    new = tmp_path / "phi=0.5" / "pe=100" / "n=2" / "rep=0"
    new.mkdir(parents=True)
    (new / "run.json").write_text("{}")
    (new / "DONE").write_text("")
    pq.write_table(table.cast(schema), new / "frames.parquet")
    assert pairdrag.units(new / "frames.parquet") == {"x": "d", "sample": "1"}
    assert pairdrag.units(pq.read_table(new / "frames.parquet")) == {"x": "d", "sample": "1"}
    assert pairdrag.run_config(pq.read_table(new / "frames.parquet")) == config
    ds = pairdrag.dataset(tmp_path, "frames")
    assert ds.schema.names == ["x", "sample", "phi", "pe", "n", "rep"]
    assert pairdrag.units(ds) == {"x": "d", "sample": "1", "phi": "1", "pe": "1", "n": "1", "rep": "1"}
    assert pairdrag.metadata(ds) == kv


def documented_units() -> dict[str, dict[str, str]]:
    """The unit column of docs/outputs.md's three tables."""
    tensor = [f"s{c}" for c in ("xx", "yy", "zz", "xy", "xz", "yz")]
    stress = {"sample": "1", "strain": "1", "time": "tau_a", "dt": "tau_a", "step": "1"}
    for prefix in ("", "coat_lub_", "outer_lub_", "spring_", "brownian_"):
        stress |= {prefix + c: "kT/d^3" for c in tensor}
    stress |= {"viscosity": "kT/d^3", "n1_over_pe": "kT/d^3", "n2_over_pe": "kT/d^3",
               "solver_iterations": "1", "rejected_steps": "1", "shear_rate": "1/tau_a"}
    bonds = {"sample": "1", "strain": "1", "i": "1", "j": "1", "gap": "d", "nx": "1", "ny": "1",
             "nz": "1", "f_lub": "kT/d", "f_spring": "kT/d", "f_total": "kT/d", "in_contact": "1",
             "class": "1", "sxy": "kT", "n1": "kT"}
    frames = {"sample": "1", "strain": "1", "lees_edwards_offset": "d", "particle": "1", "x": "d",
              "y": "d", "z": "d", "ux": "d/tau_a", "uy": "d/tau_a", "uz": "d/tau_a", "radius": "d"}
    return {"stress": stress, "bonds": bonds, "frames": frames}


def test_a_fresh_run_carries_a_unit_on_every_column_and_the_metadata_on_the_schema(tiny_run, tiny_campaign):
    for table, want in documented_units().items():
        path = tiny_run / f"{table}.parquet"
        assert pairdrag.units(path) == want
        assert list(want) == pq.read_schema(path).names  # every column, in file order
        schema_md = pq.read_table(path).schema.metadata
        assert json.loads(schema_md[b"pairdrag.run_config"]) == pairdrag.read_run_info(tiny_run / "run.json").config
        assert pairdrag.metadata(pq.read_table(path)) == pairdrag.metadata(path)
        assert pairdrag.units(pairdrag.dataset(tiny_campaign, table)) == want | {
            "phi": "1", "pe": "1", "n": "1", "rep": "1"}
