"""The JSON records of a run and an analysis as typed objects: run.json (:class:`RunInfo`),
summary.json (:class:`Summary`), analysis.json (:class:`Analysis`) and the run digests
digest.json.gz (:class:`Digest`). Field meanings: docs/outputs.md.

Every object keeps the fields it does not know in ``extra`` (the JSON as read), so a file
written by a newer pairdrag still loads. A documented field absent from the file is None.
A JSON null mean of an estimate reads as NaN, as pairdrag itself reads it.
"""

from __future__ import annotations

import dataclasses
import gzip
import json
import math
from pathlib import Path
from typing import Any

from .folders import ANALYSIS_FILE


def _load(cls, data: Any, where: str, required: tuple[str, ...] = ()):
    """``cls`` from a JSON object: its documented fields by name, the rest in ``extra``."""
    if not isinstance(data, dict):
        raise ValueError(f"{where}: expected a JSON object, got {type(data).__name__}")
    missing = [k for k in required if k not in data]
    if missing:
        raise ValueError(f"{where}: not a {cls.__name__} record: no {', '.join(missing)}")
    names = [f.name for f in dataclasses.fields(cls) if f.name != "extra"]
    known = {k: data[k] for k in names if k in data}
    return cls(**known, extra={k: v for k, v in data.items() if k not in names})


def _read_json(path: str | Path, gz: bool = False) -> Any:
    path = Path(path)
    try:
        with (gzip.open(path, "rt") if gz else open(path)) as f:
            return json.load(f)
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no such file") from None
    except (OSError, json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: not readable as {'gzip ' if gz else ''}JSON: {e}") from None


@dataclasses.dataclass
class Estimate:
    """A mean with its standard error (None when it cannot be estimated)."""

    mean: float
    err: float | None

    @classmethod
    def of(cls, e: dict) -> "Estimate":
        mean = e.get("mean")
        return cls(math.nan if mean is None else float(mean), e.get("err"))


def _estimates(d: dict | None) -> dict[str, Estimate]:
    return {k: Estimate.of(v) for k, v in (d or {}).items()}


@dataclasses.dataclass
class RunInfo:
    """run.json: what was run, by what, when."""

    config: dict = None
    seed: int = None
    shear_rate: float | None = None
    pe_convention: str = None
    pe_definition: str = None
    n: int = None
    phi: float = None
    box_lengths: list[float] = None
    program: str = None
    version: str = None
    git_commit: str = None
    threads: int = None
    start_unix_seconds: int = None
    units: dict[str, str] = None
    # a run from system.start_from: file, sample, strain and lees_edwards_offset of its frame
    start: dict | None = None
    extra: dict = dataclasses.field(default_factory=dict)


@dataclasses.dataclass
class FileSum:
    """A final Parquet file's size and FNV-1a-64 sum (16 hex digits), from summary.json."""

    bytes: int = None
    fnv1a64: str = None
    extra: dict = dataclasses.field(default_factory=dict)


@dataclasses.dataclass
class Summary:
    """summary.json: production-window means and batch-means errors, cost, status. Fields
    that divide by Pe are None in an equilibrium run (Pe = 0)."""

    status: str = None
    error: str | None = None
    files: dict[str, FileSum] = None
    recovered: str | None = None
    viscosity: float | None = None
    viscosity_err: float | None = None
    relative_viscosity: float | None = None
    relative_viscosity_err: float | None = None
    viscosity_kt_per_a3: float | None = None
    n1_over_pe: float | None = None
    n1_over_pe_err: float | None = None
    n2_over_pe: float | None = None
    n2_over_pe_err: float | None = None
    brownian_viscosity: float | None = None
    stress_xy: float | None = None
    stress_xy_err: float | None = None
    stress_n1: float | None = None
    stress_n1_err: float | None = None
    stress_n2: float | None = None
    stress_n2_err: float | None = None
    brownian_stress_xy: float | None = None
    brownian_stress_xy_err: float | None = None
    brownian_stress_n1: float | None = None
    brownian_stress_n1_err: float | None = None
    brownian_stress_n2: float | None = None
    brownian_stress_n2_err: float | None = None
    contact_fraction: float | None = None
    contact_fraction_err: float | None = None
    contact_coordination: float | None = None
    contact_coordination_err: float | None = None
    bonds_per_particle: float | None = None
    background_drag_power_fraction: float | None = None
    production_samples: int = None
    warmup_strain: float = None
    strain: float = None
    warmup_time: float | None = None
    time: float = None
    steps: int = None
    rejected_steps: int = None
    solves: int = None
    cg_iterations_per_solve: float = None
    steps_per_strain: float | None = None
    wall_seconds: float = None
    wall_seconds_per_strain: float | None = None
    time_split: dict[str, float] = None
    dt_limits: dict[str, int] = None
    time_split_from_strain: float = None
    peak_rss_mb: float = None
    threads: int = None
    preconditioner: str = None
    pe: float | None = None
    pe_err: float | None = None
    shear_stress: float | None = None
    n: int = None
    phi: float = None
    extra: dict = dataclasses.field(default_factory=dict)


@dataclasses.dataclass
class Results:
    """A run's or a grid point's results: ``scalars`` typed, the full objects (force fits and
    densities, local φ, S(q), gyration, deformation, stress history) as their JSON."""

    scalars: dict[str, Estimate] = None
    forces: dict = None
    voronoi_forces: dict = None
    local_phi: dict = None
    structure: dict = None
    gyration: dict = None
    deformation: dict = None
    stress_history: dict = None
    extra: dict = dataclasses.field(default_factory=dict)


def _results(d: dict, where: str) -> Results:
    r = _load(Results, d, where)
    r.scalars = _estimates(r.scalars)
    return r


@dataclasses.dataclass
class PointEntry:
    """A grid point of analysis.json, its replicas merged. ``pe`` is the imposed Pe, or under
    stress control the replica mean of the realised rate."""

    grid_point: list[tuple[str, str]] = None
    phi: float = None
    pe: float = None
    shear_stress: float | None = None
    shear_modes: bool = False
    n: int = None
    replicas: int = None
    runs: list[str] = None
    results: Results = None
    extra: dict = dataclasses.field(default_factory=dict)


@dataclasses.dataclass
class RunEntry:
    """A run of analysis.json."""

    id: str = None
    folder: str = None
    replica: int = None
    bond_rows: int = None
    samples: int = None
    frames: int = None
    scalars: dict[str, Estimate] = None
    results: Results = None
    from_digest: bool = False
    extra: dict = dataclasses.field(default_factory=dict)


@dataclasses.dataclass
class Skipped:
    id: str = None
    reason: str = None
    extra: dict = dataclasses.field(default_factory=dict)


@dataclasses.dataclass
class Analysis:
    """analysis.json (``pairdrag analyze DIR``)."""

    source: str = None
    campaign: str | None = None
    options: dict = None
    bond_rows: int = None
    wall_seconds: float = None
    bond_rows_per_second: float = None
    points: list[PointEntry] = None
    runs: list[RunEntry] = None
    skipped: list[Skipped] = None
    failed: list[Skipped] = None
    extra: dict = dataclasses.field(default_factory=dict)

    def point(self, **where) -> PointEntry:
        """The one grid point whose fields equal ``where`` (``pe=1000.0``, ``phi=0.54`` …)."""
        found = [p for p in self.points if all(getattr(p, k) == v for k, v in where.items())]
        if len(found) != 1:
            raise KeyError(f"{len(found)} grid points with {where}")
        return found[0]


@dataclasses.dataclass
class DigestMeta:
    """What the digest's run folder said about the run (``folder`` as it was when analysed)."""

    folder: str = None
    config: dict = None
    n: int = None
    phi: float = None
    pe: float = None
    shear_stress: float | None = None
    lengths: list[float] = None
    radii: list[float] = None
    # the Lees-Edwards offset at strain 0 of a run from system.start_from (absent: 0)
    initial_offset: float = 0.0
    extra: dict = dataclasses.field(default_factory=dict)


@dataclasses.dataclass
class Digest:
    """digest.json.gz (``pairdrag analyze --digests``; ``crates/pairdrag-report/src/digest.rs``):
    a finished run's scalars before the fits of its histograms, its mergeable accumulators
    (``mergeable``, as JSON) and its metadata. ``version`` is pairdrag's ``DIGEST_VERSION``."""

    version: int = None
    options: dict = None
    meta: DigestMeta = None
    bond_rows: int = None
    samples: int = None
    frames: int = None
    scalars: dict[str, Estimate] = None
    mergeable: dict = None
    partial: list | None = None
    extra: dict = dataclasses.field(default_factory=dict)


def read_run_info(path: str | Path) -> RunInfo:
    return _load(RunInfo, _read_json(path), str(path), required=("config",))


def read_summary(path: str | Path) -> Summary:
    s = _load(Summary, _read_json(path), str(path), required=("status",))
    s.files = {k: _load(FileSum, v, f"{path}: files.{k}") for k, v in (s.files or {}).items()}
    return s


def read_analysis(path: str | Path) -> Analysis:
    """analysis.json, given its path or the folder holding it."""
    path = Path(path)
    if path.is_dir():
        path = path / ANALYSIS_FILE
    where = str(path)
    a = _load(Analysis, _read_json(path), where, required=("points", "runs"))
    points = []
    for i, p in enumerate(a.points):
        e = _load(PointEntry, p, f"{where}: points[{i}]")
        e.grid_point = [tuple(kv) for kv in e.grid_point or []]
        e.results = _results(e.results or {}, f"{where}: points[{i}].results")
        points.append(e)
    runs = []
    for i, r in enumerate(a.runs):
        e = _load(RunEntry, r, f"{where}: runs[{i}]")
        e.scalars = _estimates(e.scalars)
        e.results = _results(e.results or {}, f"{where}: runs[{i}].results")
        runs.append(e)
    a.points, a.runs = points, runs
    a.skipped = [_load(Skipped, s, f"{where}: skipped") for s in a.skipped or []]
    a.failed = [_load(Skipped, s, f"{where}: failed") for s in a.failed or []]
    return a


def read_digest(path: str | Path) -> Digest:
    """digest.json.gz, given its path or the run folder holding it."""
    path = Path(path)
    if path.is_dir():
        path = path / "digest.json.gz"
    d = _load(Digest, _read_json(path, gz=True), str(path), required=("version", "meta", "scalars"))
    d.meta = _load(DigestMeta, d.meta, f"{path}: meta")
    d.scalars = _estimates(d.scalars)
    return d
