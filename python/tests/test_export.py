"""`pairdrag export` read back with an independent reader (ASE): extended XYZ and the LAMMPS
text dump against frames.parquet (positions, box), stress.parquet (time) and bonds.parquet
(contact numbers and particle stresses recomputed here)."""

from __future__ import annotations

import ase.io
import numpy as np
import polars as pl
import pytest
from ase.calculators.lammps import convert

import pairdrag
from conftest import make_run, pairdrag as run_pairdrag

# 0.8 strain units: offsets up to 0.7 Lx, so the later frames' tilt is folded to δ - Lx
EXPORT_TOML = """
[system]
n = 40
phi = 0.5
seed = 11
[flow]
pe = 1000.0
[run]
strain = 0.8
warmup_strain = 0.1
sample_every = 0.02
frames_every = 0.1
"""


@pytest.fixture(scope="module")
def export_run(tmp_path_factory):
    return make_run(tmp_path_factory.mktemp("export"), EXPORT_TOML)


def frames_of(run):
    frames = pl.read_parquet(run / "frames.parquet").sort("sample", "particle")
    return [f for _, f in frames.group_by("sample", maintain_order=True)]


def cell_of(frame, lengths):
    lx, ly, lz = lengths
    offset = frame["lees_edwards_offset"][0]
    tilt = offset - lx * np.floor(offset / lx + 0.5)  # reduced to [-Lx/2, Lx/2)
    return np.array([[lx, 0, 0], [tilt, ly, 0], [0, 0, lz]]), offset


def particle_stress(bonds, radii, n):
    """S_i = -Σ_j r f_total n nᵀ over the sample's bonds, r = gap + a_i + a_j, as
    (xx, yy, zz, xy, xz, yz), and each particle's count of bonds in contact."""
    s = np.zeros((n, 6))
    contacts = np.zeros(n, dtype=int)
    i, j = bonds["i"].to_numpy(), bonds["j"].to_numpy()
    r = bonds["gap"].to_numpy() + radii[i] + radii[j]
    nv = bonds.select("nx", "ny", "nz").to_numpy()
    f = bonds["f_total"].to_numpy()
    pairs = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)]
    per_bond = np.stack([-r * f * nv[:, a] * nv[:, b] for a, b in pairs], axis=1)
    for ends in (i, j):
        np.add.at(s, ends, per_bond)
    inc = bonds["in_contact"].to_numpy()
    np.add.at(contacts, i[inc], 1)
    np.add.at(contacts, j[inc], 1)
    return s, contacts


def test_extended_xyz_reads_back_with_ase(export_run):
    run_pairdrag("export", export_run, "--format", "xyz")
    atoms = ase.io.read(export_run / "trajectory.xyz", index=":", format="extxyz")
    frames = frames_of(export_run)
    info = pairdrag.read_run_info(export_run / "run.json")
    stress = pl.read_parquet(export_run / "stress.parquet")
    bonds = pl.read_parquet(export_run / "bonds.parquet")
    assert len(atoms) == len(frames) == 8
    folded = 0
    for a, f in zip(atoms, frames):
        cell, offset = cell_of(f, info.box_lengths)
        folded += cell[1, 0] < 0
        np.testing.assert_allclose(a.cell[:], cell, atol=1e-9, rtol=0)
        assert list(a.pbc) == [True, True, True]
        np.testing.assert_allclose(a.positions, f.select("x", "y", "z").to_numpy(), atol=1e-9, rtol=0)
        np.testing.assert_allclose(a.arrays["radius"], f["radius"].to_numpy(), atol=1e-9, rtol=0)
        np.testing.assert_allclose(a.arrays["velo"], f.select("ux", "uy", "uz").to_numpy(), rtol=1e-12)
        sample = f["sample"][0]
        assert a.info["Sample"] == sample and a.info["Strain"] == f["strain"][0]
        assert a.info["Time"] == stress.filter(pl.col("sample") == sample)["time"][0]
        # the same lattice: a2 differs from (δ, Ly, 0) by a whole number of a1
        assert (offset - cell[1, 0]) / cell[0, 0] == pytest.approx(round((offset - cell[1, 0]) / cell[0, 0]), abs=1e-12)
        s, contacts = particle_stress(bonds.filter(pl.col("sample") == sample), f["radius"].to_numpy(), info.n)
        assert a.arrays["contacts"].tolist() == contacts.tolist()
        np.testing.assert_allclose(a.arrays["particle_stress"], s, rtol=1e-9, atol=1e-9 * np.abs(s).max())
    assert folded == 3  # offsets 0.5, 0.6 and 0.7 Lx


def test_lammps_dump_reads_back_with_ase(export_run, tmp_path):
    out = tmp_path / "every2.lammpstrj"
    run_pairdrag("export", export_run, "--format", "lammps", "--every", "2", "--out", out)
    atoms = ase.io.read(out, index=":", format="lammps-dump-text")
    frames = frames_of(export_run)[::2]
    info = pairdrag.read_run_info(export_run / "run.json")
    assert len(atoms) == len(frames) == 4
    for a, f in zip(atoms, frames):
        cell, _ = cell_of(f, info.box_lengths)
        np.testing.assert_allclose(a.cell[:], cell, atol=1e-9, rtol=0)
        np.testing.assert_allclose(a.get_celldisp().ravel(), [0, 0, 0], atol=1e-9)
        np.testing.assert_allclose(a.positions, f.select("x", "y", "z").to_numpy(), atol=1e-9, rtol=0)
        velocities = convert(a.get_velocities(), "velocity", "ASE", "metal")  # ASE reads metal units
        np.testing.assert_allclose(velocities, f.select("ux", "uy", "uz").to_numpy(), rtol=1e-9)
        assert a.info["timestep"] == f["sample"][0]
        assert a.arrays["type"].tolist() == [1] * info.n
