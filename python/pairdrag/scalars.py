"""Per-run and per-point scalars as polars DataFrames: from summary.json, from the digests, and
from analysis.json. They work on reduced run folders (run.json, summary.json, DONE and the
digest, no Parquet files) as on full ones."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import polars as pl

from .folders import Run, polars_type, runs
from .records import Analysis, Summary, read_analysis

#: The numbers of summary.json, as Float64 columns of :func:`summaries`.
SUMMARY_NUMBERS = [
    f.name
    for f in dataclasses.fields(Summary)
    if f.name not in ("status", "error", "files", "recovered", "time_split", "dt_limits",
                      "preconditioner", "extra")
]


def _frame(rows: list[dict], found: list[Run], first: dict[str, pl.DataType]) -> pl.DataFrame:
    """Rows as a DataFrame: ``id``, the typed partition columns, then the ``first`` columns."""
    keys: dict[str, pl.DataType] = {}
    for r in found:
        for k, v in r.partition.items():
            keys.setdefault(k, polars_type(k, v))
    types = {"id": pl.String, **first, **keys}  # a partition column keeps its type
    order = ["id", *keys, *(c for c in first if c not in keys)]
    if not rows:
        return pl.DataFrame(schema={c: types[c] for c in order})
    return pl.DataFrame(rows, schema_overrides=types, infer_schema_length=None).select(order)


def summaries(root: str | Path, complete_only: bool = True) -> pl.DataFrame:
    """One row per run with a summary.json: ``id``, the partition columns, ``status``,
    ``preconditioner`` and every number of summary.json as Float64 (null where the run has
    none, e.g. σ/Pe at Pe = 0; a partition column keeps its name, so under stress control
    ``shear_stress`` is the folder's)."""
    found, rows = [], []
    for r in runs(root, complete_only):
        s = r.summary()
        if s is None:
            continue
        found.append(r)
        row = {"id": r.id, **r.partition, "status": s.status, "preconditioner": s.preconditioner}
        for name in SUMMARY_NUMBERS:
            value = getattr(s, name)
            row.setdefault(name, None if value is None else float(value))
        rows.append(row)
    return _frame(rows, found, {"status": pl.String, "preconditioner": pl.String,
                               **{k: pl.Float64 for k in SUMMARY_NUMBERS}})


def digest_scalars(root: str | Path, complete_only: bool = True) -> pl.DataFrame:
    """The digests' per-run scalars in long form: one row per run and scalar, columns
    ``id``, the partition columns, ``scalar``, ``mean`` (NaN for a JSON null) and ``err``
    (null when it cannot be estimated). Runs without digest.json.gz are left out.

    ``df.pivot("scalar", index="id", values="mean")`` gives one column per scalar."""
    rows = []
    found = []
    for r in runs(root, complete_only):
        d = r.digest()
        if d is None:
            continue
        found.append(r)
        for name, e in d.scalars.items():
            rows.append({"id": r.id, **r.partition, "scalar": name, "mean": e.mean, "err": e.err})
    return _frame(rows, found, {"scalar": pl.String, "mean": pl.Float64, "err": pl.Float64})


def points(analysis: Analysis | str | Path) -> pl.DataFrame:
    """One row per grid point of an analysis (an :class:`Analysis`, analysis.json or its
    folder): phi, pe, shear_stress (null under rate control), n, replicas, shear_modes, then
    ``<scalar>`` and ``<scalar>_err`` for every scalar, sorted by phi, n, shear_stress, pe."""
    a = analysis if isinstance(analysis, Analysis) else read_analysis(analysis)
    rows = []
    for p in a.points:
        row = {
            "phi": p.phi,
            "pe": p.pe,
            "shear_stress": p.shear_stress,
            "n": p.n,
            "replicas": p.replicas,
            "shear_modes": p.shear_modes,
        }
        for name, e in p.results.scalars.items():
            row[name] = e.mean
            row[name + "_err"] = e.err
        rows.append(row)
    fixed = {"phi": pl.Float64, "pe": pl.Float64, "shear_stress": pl.Float64, "n": pl.Int64,
             "replicas": pl.Int64, "shear_modes": pl.Boolean}
    df = pl.DataFrame(rows, schema_overrides=fixed, infer_schema_length=None)
    rest = [c for c in df.columns if c not in fixed]
    return df.select(list(fixed) + rest).with_columns(pl.col(rest).cast(pl.Float64)).sort(
        "phi", "n", "shear_stress", "pe", nulls_last=False
    )
