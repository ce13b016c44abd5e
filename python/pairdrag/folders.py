"""Run folders and the typed Hive partition columns of their paths.

A campaign writes its runs to ``ROOT/<campaign>/phi=<φ>/pe=<Pe>/n=<N>/[key=value/]rep=<r>/``
(``shear_stress=<σ>`` in place of ``pe=`` under stress control; docs/outputs.md). A run folder
is a folder holding ``run.json``; it is complete when it also holds ``DONE``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import polars as pl
import pyarrow as pa

DONE_FILE = "DONE"
RUN_FILE = "run.json"
SUMMARY_FILE = "summary.json"
DIGEST_FILE = "digest.json.gz"
ANALYSIS_FILE = "analysis.json"
TABLES = ("stress", "bonds", "frames")

#: Partition keys with a fixed type; any other grid key is typed from its values
#: (booleans, then numbers as Float64, else strings).
FLOAT_KEYS = ("phi", "pe", "shear_stress")
INT_KEYS = ("n", "rep")


def partition_value(key: str, text: str, where: Path) -> Any:
    """The typed value of the path component ``key=text`` of the run folder ``where``."""
    try:
        if key in FLOAT_KEYS:
            return float(text)
        if key in INT_KEYS:
            return int(text)
    except ValueError:
        kind = "a number" if key in FLOAT_KEYS else "an integer"
        raise ValueError(f"{where}: partition {key}={text} is not {kind}") from None
    if text in ("true", "false"):
        return text == "true"
    try:
        return float(text)
    except ValueError:
        return text


def polars_type(key: str, value: Any) -> pl.DataType:
    if key in INT_KEYS:
        return pl.Int64
    if isinstance(value, bool):
        return pl.Boolean
    if isinstance(value, float):
        return pl.Float64
    return pl.String


def arrow_type(key: str, value: Any) -> pa.DataType:
    if key in INT_KEYS:
        return pa.int64()
    if isinstance(value, bool):
        return pa.bool_()
    if isinstance(value, float):
        return pa.float64()
    return pa.string()


@dataclasses.dataclass(frozen=True)
class Run:
    """One run folder.

    ``id`` is the run id of the campaign (``phi=0.54/pe=1000/n=200/rep=0``: the ``key=value``
    components that end the folder's path) and ``partition`` its values, typed: phi, pe,
    shear_stress float; n, rep int.
    """

    folder: Path
    id: str
    partition: dict[str, Any]

    @classmethod
    def at(cls, folder: str | Path) -> "Run":
        folder = Path(folder)
        parts = []
        for component in reversed(folder.resolve().parts):
            key, sep, text = component.partition("=")
            if not sep or not key:
                break
            parts.append((key, text))
        parts.reverse()
        partition = {k: partition_value(k, t, folder) for k, t in parts}
        return cls(folder, "/".join(f"{k}={t}" for k, t in parts), partition)

    @property
    def complete(self) -> bool:
        """The run finished: its folder holds ``DONE`` (written last)."""
        return (self.folder / DONE_FILE).is_file()

    def table_file(self, table: str) -> Path | None:
        """``<table>.parquet`` of this run, or None when absent (a reduced run folder, an
        unfinished run, or a table the run's config turned off). ``*.tmp`` files are never
        returned: they are incomplete."""
        path = self.folder / f"{table_name(table)}.parquet"
        return path if path.is_file() else None

    def run_info(self):
        from .records import read_run_info

        return read_run_info(self.folder / RUN_FILE)

    def summary(self):
        """summary.json, or None when the run has not written it yet."""
        from .records import read_summary

        path = self.folder / SUMMARY_FILE
        return read_summary(path) if path.is_file() else None

    def digest(self):
        """digest.json.gz (written by ``pairdrag analyze --digests``), or None."""
        from .records import read_digest

        path = self.folder / DIGEST_FILE
        return read_digest(path) if path.is_file() else None


def table_name(table: str) -> str:
    """``"stress"`` or ``"stress.parquet"`` → ``"stress"``; anything else is an error."""
    name = table.removesuffix(".parquet")
    if name not in TABLES:
        raise ValueError(f"unknown table {table!r}: one of {', '.join(TABLES)}")
    return name


def _sort_key(run: Run):
    return tuple(
        (k, (1, str(v)) if isinstance(v, str) else (0, float(v))) for k, v in run.partition.items()
    ) + ((str(run.folder),),)


def runs(root: str | Path, complete_only: bool = True) -> list[Run]:
    """The run folders at or under ``root`` (a run, campaign or results folder, or a folder of
    committed reduced run folders), sorted by their partition values. With
    ``complete_only`` (the default) only runs whose folder holds ``DONE``."""
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: no such folder")
    if (root / RUN_FILE).is_file():
        found = [Run.at(root)]
    else:
        found = [Run.at(p.parent) for p in root.rglob(RUN_FILE) if p.is_file()]
    if complete_only:
        found = [r for r in found if r.complete]
    return sorted(found, key=_sort_key)
