"""Data for the tests, made with the project's own binary (``target/debug/pairdrag``, or under
``CARGO_TARGET_DIR``, built by
``cargo test --workspace`` or ``python/test.sh``): a tiny run, a tiny campaign of two grid
points analysed with digests, a stress-controlled run and an N = 500 packing for the Voronoi
check. Each takes seconds."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
#: cargo's target folder: CARGO_TARGET_DIR when set (relative to the repository, where cargo runs)
TARGET = REPO / os.environ.get("CARGO_TARGET_DIR", "target")
BIN = Path(os.environ.get("PAIRDRAG_BIN", TARGET / "debug" / "pairdrag"))
EXAMPLES = BIN.parent / "examples"
#: The committed reports, with reduced run folders (run.json, summary.json, DONE, digest).
REPORTS = REPO / "results" / "reports" / "melrose2000"

# N = 40 at phi = 0.5: the smallest box the Verlet range allows; frames every 0.05.
RUN_TOML = """
[system]
n = 40
phi = 0.5
seed = 3
[flow]
pe = 1000.0
[run]
strain = 0.2
warmup_strain = 0.05
sample_every = 0.01
frames_every = 0.05
"""

CAMPAIGN_TOML = """
name = "tiny"
replicas = 2
seed = 5
[grid]
pe = [300.0, 1000.0]
n = [40]
[base.system]
phi = 0.5
[base.run]
strain = 0.2
warmup_strain = 0.05
sample_every = 0.01
frames_every = 0.05
"""

STRESS_TOML = """
name = "tiny-stress"
replicas = 1
seed = 9
[grid]
shear_stress = [2000.0]
n = [40]
[base.system]
phi = 0.5
[base.model]
brownian = false
[base.run]
strain = 0.1
warmup_strain = 0.02
sample_every = 0.01
frames_every = 0.05
"""

# N = 500 random packing, sheared without Brownian forces, frames at strain 0, 0.1 and 0.2.
PACKING_TOML = """
[system]
n = 500
phi = 0.54
seed = 7
[flow]
pe = 1000.0
[model]
brownian = false
[run]
strain = 0.25
warmup_strain = 0.0
sample_every = 0.05
frames_every = 0.1
[output]
bonds = false
"""


def pairdrag(*args: str | Path) -> subprocess.CompletedProcess:
    """Runs the binary; fails the test with its output when it exits non-zero."""
    if not BIN.is_file():
        pytest.fail(f"{BIN}: no pairdrag binary; run cargo build (python/test.sh does)")
    p = subprocess.run([BIN, *map(str, args)], capture_output=True, text=True)
    if p.returncode != 0:
        pytest.fail(f"pairdrag {' '.join(map(str, args))}: exit {p.returncode}\n{p.stdout}\n{p.stderr}")
    return p


def make_run(tmp: Path, toml: str) -> Path:
    config = tmp / "run.toml"
    config.write_text(toml)
    out = tmp / "run"
    pairdrag("run", config, "--out", out)
    return out


def make_campaign(tmp: Path, toml: str, name: str) -> Path:
    file = tmp / f"{name}.toml"
    file.write_text(toml)
    pairdrag("campaign", file, "--out", tmp, "--jobs", "2")
    return tmp / name


@pytest.fixture(scope="package")
def tiny_run(tmp_path_factory) -> Path:
    """One finished run folder: N = 40, 0.2 strain units, 20 samples, 4 frames."""
    return make_run(tmp_path_factory.mktemp("tiny_run"), RUN_TOML)


@pytest.fixture(scope="package")
def tiny_campaign(tmp_path_factory) -> Path:
    """Campaign ``tiny``: Pe 300 and 1000 × 2 replicas, analysed with ``--digests``."""
    root = make_campaign(tmp_path_factory.mktemp("campaign"), CAMPAIGN_TOML, "tiny")
    pairdrag("analyze", root, "--digests")
    return root


@pytest.fixture(scope="package")
def stress_campaign(tmp_path_factory) -> Path:
    """Campaign ``tiny-stress``: one stress-controlled run, folder ``shear_stress=2000``."""
    return make_campaign(tmp_path_factory.mktemp("stress"), STRESS_TOML, "tiny-stress")


@pytest.fixture(scope="package")
def packing_500(tmp_path_factory) -> Path:
    """A run folder whose frames.parquet holds an N = 500 packing at three strains."""
    return make_run(tmp_path_factory.mktemp("packing"), PACKING_TOML)


@pytest.fixture
def campaign_copy(tiny_campaign, tmp_path) -> Path:
    """A copy of the tiny campaign that a test may change."""
    return Path(shutil.copytree(tiny_campaign, tmp_path / "tiny"))
