#!/usr/bin/env bash
# The paper reproduction of issue 6 in one command: every campaign, then the side-by-side
# report results/reports/melrose2000/REPORT.md (claims of physics.md §9.2, figures).
#   scripts/reproduce-melrose.sh          # ~65 core-hours in all (dry-run estimates); resumes
#   REPORT_ONLY=1 scripts/reproduce-melrose.sh   # only re-analyse what has finished
# Campaigns run in this order (the paper's grid first); each resumes from its checkpoints, so
# the script can be stopped and restarted at any time. For a cluster use `pairdrag slurm`.
set -euo pipefail
cd "$(dirname "$0")/.."
JOBS=${JOBS:-2}
cargo build --release --quiet
BIN=target/release/pairdrag
OUT=results/reports/melrose2000
EXTRA="size-convergence dt-check hard-sphere-control shear-modes"
if [ -z "${REPORT_ONLY:-}" ]; then
    for c in melrose2000 $EXTRA; do
        "$BIN" campaign "campaigns/$c.toml" --out results --jobs "$JOBS"
    done
fi
# Analyses of the other campaigns (their analysis.json is what the claims read). A campaign
# whose run folders are not on this machine (a fresh clone, a lost disk), or whose analysis
# fails, keeps the analysis.json already in the report folder (the committed one), said on
# stderr; a campaign with neither is left out.
WITH=()
for c in $EXTRA; do
    if [ -d "results/$c" ]; then
        "$BIN" analyze "results/$c" --out "$OUT/$c" ||
            echo "reproduce-melrose: the analysis of results/$c failed; keeping $OUT/$c/analysis.json if there is one" >&2
    elif [ -f "$OUT/$c/analysis.json" ]; then
        echo "reproduce-melrose: no results/$c here; using the committed $OUT/$c/analysis.json" >&2
    fi
    if [ -f "$OUT/$c/analysis.json" ]; then
        WITH+=(--with "$OUT/$c")
    fi
done
"$BIN" analyze results/melrose2000 --out "$OUT" --report-name REPORT.md --claims \
    --notes "$OUT/notes.toml" "${WITH[@]}"
