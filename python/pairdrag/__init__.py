"""Readers of pairdrag run and campaign folders (docs/python.md).

Tables: :func:`scan` (polars LazyFrame) and :func:`dataset` (pyarrow dataset) of one table,
``stress``, ``bonds`` or ``frames``, with the typed partition columns of the folder layout;
:func:`metadata`, :func:`run_config` and :func:`units` of a table. Records: :func:`runs` (the
run folders), :func:`read_run_info`, :func:`read_summary`, :func:`read_analysis`,
:func:`read_digest`. Scalars as DataFrames: :func:`summaries`, :func:`digest_scalars`,
:func:`points`.
"""

from .folders import TABLES, Run, runs
from .records import (
    Analysis,
    Digest,
    DigestMeta,
    Estimate,
    FileSum,
    PointEntry,
    Results,
    RunEntry,
    RunInfo,
    Skipped,
    Summary,
    read_analysis,
    read_digest,
    read_run_info,
    read_summary,
)
from .scalars import digest_scalars, points, summaries
from .tables import PARTITION_UNITS, dataset, metadata, run_config, scan, table_files, units

__all__ = [
    "TABLES", "Run", "runs", "Analysis", "Digest", "DigestMeta", "Estimate", "FileSum",
    "PointEntry", "Results", "RunEntry", "RunInfo", "Skipped", "Summary", "read_analysis",
    "read_digest", "read_run_info", "read_summary", "digest_scalars", "points", "summaries",
    "PARTITION_UNITS", "dataset", "metadata", "run_config", "scan", "table_files", "units",
]
