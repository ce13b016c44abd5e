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
# Analyses of the other campaigns (their analysis.json is what the claims read); a campaign
# with no finished run yet is left out.
WITH=()
for c in $EXTRA; do
    if [ -d "results/$c" ] && "$BIN" analyze "results/$c" --out "$OUT/$c"; then
        WITH+=(--with "$OUT/$c")
    fi
done
"$BIN" analyze results/melrose2000 --out "$OUT" --report-name REPORT.md --claims \
    --notes "$OUT/notes.toml" "${WITH[@]}"
