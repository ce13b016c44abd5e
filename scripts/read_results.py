#!/usr/bin/env python3
"""Print a campaign's (or run's) flow curve and analysis with the pairdrag Python package
(python/, docs/python.md):

    pip install -e python && python3 scripts/read_results.py results/quick

Per grid point the replica mean and spread of summary.json's σxy/Pe and N₁/Pe (the
production-window time averages that `pairdrag analyze` reports too; reduced run folders
have them as well), the bond rows where there are bonds.parquet files, and with analysis.json
(`pairdrag analyze DIR`) a few of its scalars per grid point. In a notebook use the package:
`pairdrag.summaries(root)`, `pairdrag.points(root)`, `pairdrag.scan(root, "bonds")`.
"""

import sys
from pathlib import Path

try:
    import pairdrag
except ImportError:  # run from a checkout without installing the package
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))
    import pairdrag
import polars as pl


def main(root: Path) -> None:
    runs = pairdrag.summaries(root)
    keys = [k for k in ("phi", "pe", "shear_stress", "n") if k in runs.columns]
    flow = runs.group_by(keys).agg(
        pl.len().alias("runs"),
        pl.col("viscosity").mean().alias("viscosity"),
        pl.col("viscosity").std().alias("viscosity_std"),
        pl.col("n1_over_pe").mean().alias("n1_over_pe"),
        pl.col("contact_coordination").mean().alias("contact_coordination"),
    )
    with pl.Config(tbl_rows=-1, tbl_cols=-1, tbl_width_chars=250, tbl_hide_dataframe_shape=True):
        print(flow.sort(keys))
        try:
            bonds = pairdrag.scan(root, "bonds").select("in_contact").collect()
            print(f"{bonds.height} bond rows; contact fraction {bonds['in_contact'].mean():.3f}")
        except FileNotFoundError:
            print("no bonds.parquet (reduced run folders)")
        if (root / "analysis.json").is_file():
            cols = ["phi", "n", "pe", "shear_stress", "viscosity", "viscosity_err",
                    "contact_coordination", "pooled.force.compression.f2", "local_phi.peak",
                    "string_order"]
            points = pairdrag.points(root)
            print(points.select([c for c in cols if c in points.columns]))


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "results/quick"))
