#!/usr/bin/env python3
"""Byte-level comparison of what two pairdrag binaries write, for changes that must not move a
number (a restructuring, a dependency bump).

    scripts/compare-outputs.py capture BIN DIR   # run BIN on the fixed inputs into DIR
    scripts/compare-outputs.py diff DIR_A DIR_B  # exit 0 when the two captures agree

`capture` runs, with one thread per run:
  * quick/      the README's main job: campaigns/quick.toml, then `analyze`;
  * short/      the first grid point of every campaign file (one replica) for 0.2 strain
                units (0.002 τ_a for an equilibrium campaign, flow.pe = 0), and
                campaigns/single-point.toml for 0.2 strain units with `run`;
  * report/     the reproduction report regenerated from the committed reduced run folders
                (REPORT_ONLY=1 scripts/reproduce-melrose.sh on a copy of the inputs in
                results/reports/melrose2000, or in $REPORT_SOURCE).

`diff` compares every file of the two folders byte for byte, except what records when, where
and with what a file was made: the capture folder's own path is masked everywhere, and so is
the analysis's wall time in report.md; in JSON (also gzipped) the keys in VOLATILE_KEYS are
dropped, in
Parquet the footer's key-value metadata is compared after the same filter on its JSON values
and the data are compared as decoded tables. A finished run has no checkpoint or segments
left; should one be there, it is skipped. Everything else (Markdown, PNG, SVG, CSV, DONE) must be
identical.
Needs pyarrow.
"""
import gzip
import json
import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SHORT_STRAIN = 0.2
# equilibrium campaigns (flow.pe = 0): τ_a; their steps are ~2e-7 τ_a in a dense packing
SHORT_TIME = 0.002
SHORT_WARMUP = 0.05

# Keys that record the commit built from, the clock, or how long something took and how
# much memory it used (every other key, format versions included, must agree).
VOLATILE_KEYS = {
    "git_commit",
    "start_unix_seconds",
    "wall_seconds",
    "wall_seconds_per_strain",
    "bond_rows_per_second",
    "time_split",
    "peak_rss_mb",
}


def toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(v)


def toml_text(doc, prefix=""):
    """A minimal TOML writer: scalars first, then each sub-table under its dotted header."""
    lines, tables = [], []
    for k, v in doc.items():
        key = k if k.replace("_", "").isalnum() else json.dumps(k)
        if isinstance(v, dict):
            tables.append((f"{prefix}{key}", v))
        else:
            lines.append(f"{key} = {toml_value(v)}")
    for name, sub in tables:
        lines.append(f"\n[{name}]")
        lines.append(toml_text(sub, name + "."))
    return "\n".join(lines)


def run(cmd, **kw):
    print("+", " ".join(str(c) for c in cmd), file=sys.stderr)
    subprocess.run([str(c) for c in cmd], check=True, cwd=ROOT, **kw)


def shorten(r):
    """A [run] table cut to a short strain, or to a short time for an equilibrium run (one
    that gives run.time, flow.pe = 0)."""
    if "time" in r:
        r["time"] = SHORT_TIME
        r["warmup_time"] = SHORT_TIME / 4
        r["sample_every"] = min(r.get("sample_every", 0.01), SHORT_TIME / 4)
    else:
        r["strain"] = SHORT_STRAIN
        r["warmup_strain"] = SHORT_WARMUP


def first_point(campaign):
    """The campaign cut to the first grid point, one replica and a short strain (time)."""
    c = dict(campaign)
    c["grid"] = {k: v[:1] for k, v in campaign["grid"].items()}
    c["replicas"] = 1
    base = c.setdefault("base", {})
    shorten(base.setdefault("run", {}))
    return c


def capture(binary, out):
    binary = Path(binary).resolve()
    out = Path(out).resolve()
    if out.exists():
        sys.exit(f"{out} exists; capture into a new folder")
    (out / "quick").mkdir(parents=True)
    run([binary, "campaign", "campaigns/quick.toml", "--out", out / "quick", "--jobs", 1])
    run([binary, "analyze", out / "quick" / "quick"])

    short = out / "short"
    short.mkdir()
    for f in sorted((ROOT / "campaigns").glob("*.toml")):
        doc = tomllib.loads(f.read_text())
        if "grid" not in doc:  # a run config, not a campaign
            shorten(doc.setdefault("run", {}))
            cfg = short / f"{f.stem}.run.toml"
            cfg.write_text(toml_text(doc) + "\n")
            run([binary, "run", cfg, "--out", short / f.stem, "--threads", 1])
            continue
        cfg = short / f"{f.stem}.toml"
        cfg.write_text(toml_text(first_point(doc)) + "\n")
        run([binary, "campaign", cfg, "--out", short, "--jobs", 1])

    report = out / "report"
    report.mkdir()
    # the inputs of the report (reduced runs, the other campaigns' analyses, notes.toml); the
    # Markdown there is written anew. REPORT_SOURCE: take them from another checkout, so two
    # captures read the same inputs.
    source = Path(os.environ.get("REPORT_SOURCE", ROOT / "results/reports/melrose2000"))
    shutil.copytree(source, report / "melrose2000", ignore=shutil.ignore_patterns("*.md"))
    env = dict(os.environ, BIN=str(binary), RESULTS=str(report / "results"),
               OUT=str(report / "melrose2000"), REPORT_ONLY="1", JOBS="1")
    run(["scripts/reproduce-melrose.sh"], env=env)


def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if k not in VOLATILE_KEYS}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v


def json_of(text):
    try:
        return strip(json.loads(text))
    except json.JSONDecodeError:
        return text


def same_parquet(a, b):
    import pyarrow.parquet as pq

    ma, mb = pq.read_metadata(a).metadata or {}, pq.read_metadata(b).metadata or {}
    if {k: json_of(v) for k, v in ma.items()} != {k: json_of(v) for k, v in mb.items()}:
        return "key-value metadata differ"
    if not pq.read_table(a).equals(pq.read_table(b)):
        return "data differ"
    return None


# The analysis's own wall time in report.md ("analysed in 7.6 s (1.92e5 rows/s)").
TIMING = re.compile(rb"analysed in [0-9.]+ s \([0-9.e+-]+ rows/s\)")


def text_of(path, root):
    """The file's bytes with the capture folder's path and the analysis's timing masked."""
    raw = path.read_bytes()
    if path.name.endswith(".gz"):
        raw = gzip.decompress(raw)
    raw = raw.replace(str(root).encode(), b"<capture>")
    return TIMING.sub(b"analysed in <time>", raw)


def compare(a, b, ra, rb):
    name = a.name
    if name.endswith(".parquet"):
        return same_parquet(a, b)
    if name == "checkpoint.bin" or name.endswith(".seg"):
        return None  # only in unfinished runs; a finished capture has none
    ta, tb = text_of(a, ra), text_of(b, rb)
    if name.endswith(".json") or name.endswith(".json.gz"):
        return None if json_of(ta) == json_of(tb) else "JSON differs"
    return None if ta == tb else "bytes differ"


def diff(da, db):
    da, db = Path(da), Path(db)
    fa = {p.relative_to(da) for p in da.rglob("*") if p.is_file()}
    fb = {p.relative_to(db) for p in db.rglob("*") if p.is_file()}
    bad = [f"only in {da}: {p}" for p in sorted(fa - fb)]
    bad += [f"only in {db}: {p}" for p in sorted(fb - fa)]
    for p in sorted(fa & fb):
        why = compare(da / p, db / p, da.resolve(), db.resolve())
        if why:
            bad.append(f"{p}: {why}")
    for line in bad:
        print(line)
    print(f"{len(fa & fb)} files compared, {len(bad)} differences")
    return 1 if bad else 0


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "capture":
        capture(sys.argv[2], sys.argv[3])
    elif len(sys.argv) == 4 and sys.argv[1] == "diff":
        sys.exit(diff(sys.argv[2], sys.argv[3]))
    else:
        sys.exit(__doc__)
