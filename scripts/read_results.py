#!/usr/bin/env python3
"""Read a pairdrag campaign (or run) folder with pyarrow/pandas: the flow curve from the Parquet
tables, and the analysis from analysis.json (written by `pairdrag analyze DIR`).

    python3 scripts/read_results.py results/quick            # needs: pip install pyarrow pandas

Hive-style folders (phi=…/pe=…/n=…/rep=…, or phi=…/shear_stress=…/n=…/rep=… for a
stress-controlled campaign) become columns. Each table is read from its own files
(stress.parquet, bonds.parquet, frames.parquet have different schemas). In a notebook,
`points(root)` gives one row per grid point with every analysis scalar (mean and error), and
`force_density(root, pe)` the P(|f|) histogram and fit of one grid point, ready to plot.

stress.parquet's `shear_rate` is the rate of each sample (constant = Pe under rate control,
the realised rate under stress control); frames.parquet's `radius` the particle radii (d).
Viscosities here are time averages per strain, sum(sxy_i dt_i) / sum(dstrain_i) over the
interval ending at each sample, as summary.json and `pairdrag analyze` report them (samples
are spaced in strain, so plain sample means would weight fast stretches by strain; for rate
control this is the mean of the `viscosity` column).
"""
import glob
import json
import math
import os
import sys

import pandas as pd
import pyarrow.dataset as ds


def table(root, name):
    files = sorted(glob.glob(os.path.join(root, "**", name), recursive=True))
    if not files:
        raise SystemExit(f"no {name} under {root}")
    part = ds.partitioning(flavor="hive")
    return ds.dataset(files, format="parquet", partitioning=part, partition_base_dir=root)


def analysis(root):
    path = os.path.join(root, "analysis.json")
    if not os.path.exists(path):
        raise SystemExit(f"no {path}: run `pairdrag analyze {root}` first")
    with open(path) as f:
        return json.load(f)


def points(root):
    """One row per grid point: phi, pe, n, replicas, shear_stress (stress control; pe is then
    the mean realised rate) and <key> / <key>_err for every scalar."""
    rows = []
    for p in analysis(root)["points"]:
        row = {"phi": p["phi"], "pe": p["pe"], "n": p["n"], "replicas": p["replicas"]}
        if "shear_stress" in p:
            row["shear_stress"] = p["shear_stress"]
        for key, e in p["results"]["scalars"].items():
            row[key] = e["mean"]
            row[key + "_err"] = e["err"]
        rows.append(row)
    return pd.DataFrame(rows).sort_values(["phi", "n", "pe"])


def force_density(root, pe=None, cls="compression", shear_stress=None):
    """(data, fit) for one grid point, chosen by its pe (rate control) or its shear_stress
    (stress control): data has columns f, density; fit(f) is the two-exponential density
    (None if the fit failed)."""
    for p in analysis(root)["points"]:
        if (p["pe"] == pe) if shear_stress is None else (p.get("shear_stress") == shear_stress):
            c = next(c for c in p["results"]["forces"]["classes"] if c["class"] == cls)
            data = pd.DataFrame(c["density"], columns=["f", "density"])
            t = c["two_exponentials"]
            if t is None:
                return data, None
            w, f1, f2, f0 = t["weight1"], t["f1"], t["f2"], t["f_min"]
            fit = lambda f: w / f1 * math.exp(-(f - f0) / f1) + (1 - w) / f2 * math.exp(-(f - f0) / f2)
            return data, fit
    raise KeyError(f"no grid point with pe = {pe}, shear_stress = {shear_stress}")


def main(root, warmup=None):
    stress = table(root, "stress.parquet").to_table().to_pandas()
    if warmup is None:
        warmup = stress["strain"].max() / 4
    steady = stress[stress["strain"] >= warmup].copy()
    keys = [k for k in ("phi", "pe", "shear_stress", "n") if k in steady.columns]
    steady["n1"] = steady["sxx"] - steady["syy"]
    run_keys = keys + (["rep"] if "rep" in steady.columns else [])

    def time_average(run):
        run = run.sort_values("strain")
        dt, dg = run["time"].diff().iloc[1:], run["strain"].diff().iloc[1:]
        later = run.iloc[1:]
        return pd.Series({
            "shear_rate": dg.sum() / dt.sum(),
            "viscosity": (later["sxy"] * dt).sum() / dg.sum(),
            "n1_over_pe": (later["n1"] * dt).sum() / dg.sum(),
        })

    per_run = steady.groupby(run_keys).apply(time_average) if run_keys else time_average(steady)
    print(per_run.groupby(keys).agg(["mean", "std", "count"]) if keys else per_run)
    bonds = table(root, "bonds.parquet").to_table(columns=["strain", "in_contact", "f_lub"])
    print(f"{bonds.num_rows} bond rows; contact fraction {bonds['in_contact'].to_numpy().mean():.3f}")
    if os.path.exists(os.path.join(root, "analysis.json")):
        cols = ["phi", "n", "pe", "shear_stress", "viscosity", "viscosity_err", "contact_coordination",
                "pooled.force.compression.f2", "local_phi.peak", "string_order"]
        df = points(root)
        print(df[[c for c in cols if c in df.columns]].to_string(index=False))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "results/quick")
