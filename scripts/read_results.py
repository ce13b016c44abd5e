#!/usr/bin/env python3
"""Read a pairdrag campaign (or run) folder with pyarrow/pandas and print the flow curve.

    python3 scripts/read_results.py results/quick            # needs: pip install pyarrow pandas

Hive-style folders (phi=…/pe=…/n=…/rep=…) become columns. Each table is read from its own
files (stress.parquet, bonds.parquet, frames.parquet have different schemas).
"""
import glob
import os
import sys

import pyarrow.dataset as ds


def table(root, name):
    files = sorted(glob.glob(os.path.join(root, "**", name), recursive=True))
    if not files:
        raise SystemExit(f"no {name} under {root}")
    part = ds.partitioning(flavor="hive")
    return ds.dataset(files, format="parquet", partitioning=part, partition_base_dir=root)


def main(root, warmup=None):
    stress = table(root, "stress.parquet").to_table().to_pandas()
    if warmup is None:
        warmup = stress["strain"].max() / 4
    steady = stress[stress["strain"] >= warmup]
    keys = [k for k in ("phi", "pe", "n") if k in steady.columns]
    per_run = steady.groupby(keys + (["rep"] if "rep" in steady.columns else [])).agg(
        viscosity=("viscosity", "mean"), n1_over_pe=("n1_over_pe", "mean")
    )
    print(per_run.groupby(keys).agg(["mean", "std", "count"]) if keys else per_run)
    bonds = table(root, "bonds.parquet").to_table(columns=["strain", "in_contact", "f_lub"])
    print(f"{bonds.num_rows} bond rows; contact fraction {bonds['in_contact'].to_numpy().mean():.3f}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "results/quick")
