#!/usr/bin/env python3
"""Writes the last frame of a finished run's frames.parquet as a one-frame frames file, with
the source file's schema and metadata (units, the run config that fixes the box), for
`system.start_from` (docs/config.md). The thickened fixtures of tests/fixtures/thickened/ were
made with it from the runs of campaigns/thickened-fixtures.toml.

    python3 scripts/last-frame.py RUN_DIR OUT.parquet      # needs: pip install pyarrow

Prints the frame's sample, strain and Lees-Edwards offset.
"""
import pathlib
import sys

import pyarrow.compute as pc
import pyarrow.parquet as pq


def main(run_dir, out):
    source = pathlib.Path(run_dir) / "frames.parquet"
    table = pq.read_table(source)
    last = pc.max(table["sample"]).as_py()
    frame = table.filter(pc.equal(table["sample"], last)).sort_by("particle")
    # the same columns, types, field units and file metadata as the run's own file
    frame = frame.cast(table.schema)
    pq.write_table(frame, out, compression="zstd")
    print(
        f"{source}: sample {last}, strain {frame['strain'][0].as_py()}, "
        f"Lees-Edwards offset {frame['lees_edwards_offset'][0].as_py()} d, "
        f"{frame.num_rows} particles -> {out}"
    )


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(*sys.argv[1:])
