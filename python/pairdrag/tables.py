"""The Parquet tables of run and campaign folders, as polars LazyFrames and pyarrow datasets,
with the partition columns of the folder layout, and their metadata and units.

Each table is read from its own files (``stress.parquet``, ``bonds.parquet`` and
``frames.parquet`` have different schemas, and JSON and TOML files sit beside them, so a bare
``pyarrow.dataset(campaign_dir)`` fails). Files are found by their exact names: ``*.tmp`` files
(incomplete, written under a temporary name until renamed) and segments (``_parts/*.seg``) are
never read.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import polars as pl
import pyarrow as pa
import pyarrow.dataset as ds
import pyarrow.fs as pafs
import pyarrow.parquet as pq

from .folders import Run, arrow_type, polars_type, runs, table_name

#: Units of the partition columns (the grid keys of the folder layout).
PARTITION_UNITS = {"phi": "1", "pe": "1", "shear_stress": "kT/d^3", "n": "1", "rep": "1"}


def table_files(root: str | Path, table: str, complete_only: bool = True) -> list[tuple[Run, Path]]:
    """(run, file) for every run at or under ``root`` that has ``<table>.parquet``.

    An error naming ``root`` when none has: a folder of reduced run folders (digests, no
    Parquet files) has no tables to read; use :func:`pairdrag.digest_scalars` there."""
    name = table_name(table)
    found = [(r, f) for r in runs(root, complete_only) if (f := r.table_file(name)) is not None]
    if not found:
        which = "complete run" if complete_only else "run"
        raise FileNotFoundError(f"{root}: no {which} with {name}.parquet")
    return found


def _partition_keys(found: list[tuple[Run, Path]]) -> dict[str, Any]:
    """Partition keys in order of first appearance, each with a sample value for its type."""
    keys: dict[str, Any] = {}
    for run, _ in found:
        for k, v in run.partition.items():
            keys.setdefault(k, v)
    return keys


def scan(root: str | Path, table: str, complete_only: bool = True) -> pl.LazyFrame:
    """One table of every (complete) run at or under ``root`` as a polars LazyFrame, the
    partition columns (phi, pe or shear_stress, n, rep, other grid keys) after the file's
    columns. phi, pe and shear_stress are Float64, n and rep Int64; a key that a run's path
    lacks is null for its rows."""
    found = table_files(root, table, complete_only)
    keys = _partition_keys(found)
    frames = []
    for run, path in found:
        frames.append(
            pl.scan_parquet(path).with_columns(
                pl.lit(run.partition.get(k), dtype=polars_type(k, v)).alias(k)
                for k, v in keys.items()
            )
        )
    return pl.concat(frames, how="diagonal")


def dataset(root: str | Path, table: str, complete_only: bool = True) -> ds.FileSystemDataset:
    """One table of every (complete) run at or under ``root`` as a pyarrow dataset, with the
    partition columns typed as in :func:`scan` (each file's values come from its folder).
    The schema is the first file's with the partition fields appended, so the field and
    schema metadata of that file are kept (see :func:`units`)."""
    found = table_files(root, table, complete_only)
    keys = _partition_keys(found)
    schema = pq.read_schema(found[0][1])
    for k, v in keys.items():
        if k not in schema.names:
            schema = schema.append(pa.field(k, arrow_type(k, v)))
    partitions = []
    for run, _ in found:
        expr = ds.scalar(True)
        for k, v in run.partition.items():
            expr = expr & (ds.field(k) == pa.scalar(v, arrow_type(k, keys[k])))
        partitions.append(expr)
    return ds.FileSystemDataset.from_paths(
        [str(p) for _, p in found],
        schema=schema,
        format=ds.ParquetFileFormat(),
        filesystem=pafs.LocalFileSystem(),
        partitions=partitions,
    )


def _schema_and_footer(source, table: str | None) -> tuple[pa.Schema, dict | None, str]:
    """The Arrow schema of ``source``, the Parquet footer's key-value list where there is a
    file to read it from, and a name of the source for messages."""
    if isinstance(source, pa.Schema):
        return source, None, "schema"
    if isinstance(source, pa.Table):
        return source.schema, None, "table"
    if isinstance(source, pq.ParquetFile):
        return source.schema_arrow, source.metadata.metadata, "Parquet file"
    if isinstance(source, ds.FileSystemDataset):
        first = source.files[0]
        return source.schema, pq.read_metadata(first).metadata, first
    path = Path(source)
    if path.is_dir():
        if table is None:
            raise ValueError(f"{path}: a folder; name the table (stress, bonds or frames)")
        path = table_files(path, table, complete_only=False)[0][1]
    return pq.read_schema(path), pq.read_metadata(path).metadata, str(path)


def _decode(kv: dict | None) -> dict[str, str]:
    out = {}
    for k, v in (kv or {}).items():
        k = k.decode() if isinstance(k, bytes) else k
        if k != "ARROW:schema":
            out[k] = v.decode() if isinstance(v, bytes) else v
    return out


def metadata(source, table: str | None = None) -> dict[str, str]:
    """The run-level key-value metadata of a table (``pairdrag.schema_version``,
    ``pairdrag.units.length`` …, ``pairdrag.pe_convention``, ``pairdrag.run_config``):
    from the Arrow schema's metadata, falling back to the Parquet footer's key-value list
    (where files written before the units were put on the schema keep them). ``source`` is a
    Parquet file's path, a run or campaign folder with ``table``, a ``pyarrow.parquet.
    ParquetFile``, a dataset from :func:`dataset`, or a pyarrow Table or Schema (these two
    carry no footer, so only the schema's metadata)."""
    schema, footer, _ = _schema_and_footer(source, table)
    merged = _decode(footer)
    merged.update(_decode(schema.metadata))
    return merged


def run_config(source, table: str | None = None) -> dict:
    """The resolved run config recorded in a table's metadata (``pairdrag.run_config``), as
    a dict; an error naming the source when it has none."""
    schema, footer, name = _schema_and_footer(source, table)
    md = _decode(footer)
    md.update(_decode(schema.metadata))
    if "pairdrag.run_config" not in md:
        raise KeyError(f"{name}: no pairdrag.run_config metadata")
    return json.loads(md["pairdrag.run_config"])


def units(source, table: str | None = None) -> dict[str, str | None] | None:
    """{column: unit} of a table, from the ``unit`` key of each Arrow field's metadata
    (``d``, ``kT/d``, ``kT/d^3``, ``tau_a``, ``1`` for dimensionless numbers and counts …).
    The partition columns get :data:`PARTITION_UNITS` (None for other grid keys).

    Returns None when no field carries a unit: files written before the writer put units on
    the fields have none (their units are in docs/outputs.md). ``source`` as for
    :func:`metadata`."""
    schema, _, _ = _schema_and_footer(source, table)
    found = {}
    for f in schema:
        unit = (f.metadata or {}).get(b"unit")
        found[f.name] = unit.decode() if unit is not None else None
    if all(u is None for u in found.values()):
        return None
    return {k: (u if u is not None else PARTITION_UNITS.get(k)) for k, u in found.items()}
