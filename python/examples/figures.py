#!/usr/bin/env python3
"""The paper's Fig. 1 and Fig. 2 redrawn from a campaign folder with the pairdrag package.

    python python/examples/figures.py results/quick [OUT_DIR]

needs ``pip install -e python[test]`` (matplotlib) and an analysed campaign
(``pairdrag analyze DIR`` writes DIR/analysis.json). Writes OUT_DIR/fig1_flow_curve.png and
OUT_DIR/fig2_force_distribution.png (OUT_DIR defaults to DIR/figures-python). Each step is a
cell to paste into a notebook.

* Fig. 1: σxy/Pe (the ``viscosity`` scalar) against Pe, one curve per (φ, N), error bars the
  standard error over replicas from analysis.json's grid points.
* Fig. 2: P(f) of the lubrication force of bonds.parquet's pairs (|f_lub|, kT/d), compression
  and extension, production window only (strain ≥ each run's ``run.warmup_strain``), one pair
  of curves per Pe, log–log. A folder of reduced run folders (no bonds.parquet, e.g.
  results/reports/melrose2000) falls back to analysis.json's force densities of each grid
  point (``results.forces``), which the analysis bins on a coarse grid.
"""

import sys
from pathlib import Path

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import polars as pl

import pairdrag

# %% The campaign and its analysis
root = Path(sys.argv[1] if len(sys.argv) > 1 else "results/quick")
out = Path(sys.argv[2]) if len(sys.argv) > 2 else root / "figures-python"
out.mkdir(parents=True, exist_ok=True)
points = pairdrag.points(root)  # one row per grid point, <scalar> and <scalar>_err columns
print(points.select("phi", "n", "pe", "replicas", "viscosity", "viscosity_err"))

# %% Fig. 1: the flow curve
fig, ax = plt.subplots(figsize=(5, 4), layout="constrained")
for (phi, n), curve in points.group_by("phi", "n", maintain_order=True):
    curve = curve.sort("pe")
    ax.errorbar(curve["pe"], curve["viscosity"], yerr=curve["viscosity_err"].fill_null(0.0),
                marker="o", capsize=3, label=f"φ = {phi}, N = {n}")
ax.set(xscale="log", yscale="log", xlabel="Pe", ylabel="σxy / Pe  (kT/d³)",
       title=f"{root.name}: flow curve")
pes = sorted(points["pe"].unique())
ax.set_xticks(pes, [f"{pe:g}" for pe in pes])  # the grid's Pe values
ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
ax.legend()
fig.savefig(out / "fig1_flow_curve.png", dpi=120)
print("wrote", out / "fig1_flow_curve.png")

# %% Fig. 2: P(f) of the bond forces
fig, ax = plt.subplots(figsize=(5, 4), layout="constrained")
colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
try:
    bonds = pairdrag.scan(root, "bonds")
except FileNotFoundError:
    bonds = None
if bonds is not None:
    keys = [k for k in ("phi", "pe", "shear_stress", "n", "rep") if k in bonds.collect_schema()]
    warmup = pl.DataFrame(
        [{**r.partition, "warmup": r.run_info().config["run"]["warmup_strain"]}
         for r in pairdrag.runs(root)]
    ).select(*keys, "warmup")
    forces = (
        bonds.select(*keys, "strain", "class", f=pl.col("f_lub").abs())
        .join(warmup.lazy(), on=keys)
        .filter(pl.col("strain") >= pl.col("warmup"))
        .collect()
    )
    edges = np.logspace(np.log10(max(forces["f"].min(), 1e-3)), np.log10(forces["f"].max()), 40)
    by = "pe" if "pe" in keys else "shear_stress"  # stress control: one curve per σ
    for k, ((value,), at_pe) in enumerate(forces.sort(by).group_by(by, maintain_order=True)):
        for cls, style in (("compression", "-"), ("extension", "--")):
            f = at_pe.filter(pl.col("class") == cls)["f"].to_numpy()
            density, _ = np.histogram(f, bins=edges, density=True)
            centres = np.sqrt(edges[1:] * edges[:-1])
            keep = density > 0
            ax.plot(centres[keep], density[keep], style, color=colours[k % len(colours)],
                    label=f"{'Pe' if by == 'pe' else 'σ'} = {value:g}, {cls}")
    source = "bonds.parquet, production window"
else:
    analysis = pairdrag.read_analysis(root)
    for k, p in enumerate(sorted(analysis.points, key=lambda p: p.pe)):
        for c in p.results.forces["classes"]:
            f, density = np.array(c["density"]).T
            keep = (f > 0) & (density > 0)
            ax.plot(f[keep], density[keep], "-" if c["class"] == "compression" else "--",
                    color=colours[k % len(colours)], label=f"Pe = {p.pe:g}, {c['class']}")
    source = "analysis.json densities, no bonds.parquet"
ax.set(xscale="log", yscale="log", xlabel="|f_lub|  (kT/d)", ylabel="P(f)  (d/kT)",
       title=f"{root.name}: force distribution\n({source})")
ax.legend(fontsize="x-small", ncol=2)
fig.savefig(out / "fig2_force_distribution.png", dpi=120)
print("wrote", out / "fig2_force_distribution.png")
