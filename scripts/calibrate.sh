#!/usr/bin/env bash
# The coat calibration of docs/model.md §3.3 in one command (results/reports/calibration/REPORT.md):
#   scripts/calibrate.sh            # ~45 min on 2 cores from scratch; resumes if interrupted
# Round 1 (campaigns/calibration.toml): k_c over the Pe grid at the old default floor; round 2
# (campaigns/calibration-floor.toml): k_c × permeability floor κ₀; round 3
# (campaigns/calibration-spring.toml): k_c × spring exponent p. All three pin the
# parameters they do not vary, so they stay valid after the calibrated defaults change.
set -euo pipefail
cd "$(dirname "$0")/.."
JOBS=${JOBS:-2}
cargo build --release --quiet
BIN=target/release/pairdrag
for c in calibration calibration-floor calibration-spring; do
    "$BIN" campaign "campaigns/$c.toml" --out results --jobs "$JOBS"
    "$BIN" analyze "results/$c"
done
"$BIN" calibrate results/calibration results/calibration-floor results/calibration-spring \
    --out results/reports/calibration --notes results/reports/calibration/notes.md
