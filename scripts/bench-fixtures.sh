#!/usr/bin/env bash
# Speed of the thickened states where the production runs spend their time: continues each
# committed fixture of tests/fixtures/thickened/ (n<N>-pe<Pe>.parquet: the frame at strain 20 of
# a run of campaigns/thickened-fixtures.toml, coated model with Brownian forces, phi = 0.54) for
# a fixed strain window with `system.start_from`, one run per fixture, and prints steps per strain
# unit, CG iterations per solve, seconds per step, the time split, the Δt limits that bound and
# σxy/Pe, N1/Pe, Z_c over the window (batch-means errors, summary.json).
#
#   scripts/bench-fixtures.sh                                  # every fixture, 1 thread
#   FIXTURES="n500-pe10000" WINDOW=0.5 scripts/bench-fixtures.sh
#   RUN_EXTRA='dt_scale = 0.5' LABEL=halved scripts/bench-fixtures.sh    # the Δt reference
#
# FIXTURE_DIR: another folder of n<N>-pe<Pe>.parquet frames (default tests/fixtures/thickened).
# WINDOW: strain window (default 0.2 at N <= 500, 0.05 above); THREADS (default 1); SEED
# (default 1); SAMPLE_EVERY: strain between samples (default 0.01, the spacing of
# campaigns/melrose2000.toml and size-convergence.toml, whose step counts the bench compares
# with: a step is shortened to land on each sample); RUN_EXTRA: more `[run]` lines;
# MODEL_EXTRA: more `[model]` lines; PAIRDRAG_BIN: a binary to run instead of building
# target/release/pairdrag (a copy keeps a long bench apart from edits). The first 0.02 strain
# units are warm-up (the solver starts cold: no warm start, no factor).
# Results go to results/bench/fixtures-<date>[-LABEL]/ with a markdown table (table.md).
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${PAIRDRAG_BIN:-}"
if [ -z "$bin" ]; then
  cargo build --release --quiet
  bin=./target/release/pairdrag
fi
out="results/bench/fixtures-$(date -u +%Y%m%dT%H%M%SZ)${LABEL:+-$LABEL}"
mkdir -p "$out"
dir="${FIXTURE_DIR:-$PWD/tests/fixtures/thickened}"
fixtures="${FIXTURES:-$(ls "$dir"/*.parquet | xargs -n1 basename | sed 's/\.parquet$//')}"
threads="${THREADS:-1}"
{
  echo "| fixture | N | Pe | threads | strain | steps/strain | CG it/solve | ms/step | s/strain | solve % | pairs % | brownian % | neighbours % | other % | Δt limits (share of steps) | σxy/Pe | N1/Pe | Z_c |"
  echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
} | tee "$out/table.md"
for f in $fixtures; do
  n="${f#n}"; n="${n%%-*}"
  pe="${f##*-pe}"
  window="${WINDOW:-$(if [ "$n" -le 500 ]; then echo 0.2; else echo 0.05; fi)}"
  cfg="$out/$f.toml"
  cat > "$cfg" <<TOML
[system]
start_from = "$dir/$f.parquet"
seed = ${SEED:-1}
[flow]
pe = $pe
[model]
law = "coated"
brownian = true
${MODEL_EXTRA:-}
[run]
strain = $window
warmup_strain = 0.02
sample_every = ${SAMPLE_EVERY:-0.01}
frames_every = 0.0
${RUN_EXTRA:-}
[output]
bonds = false
frames = false
TOML
  run="$out/$f"
  if ! "$bin" run "$cfg" --out "$run" --threads "$threads" >/dev/null 2>"$run.log"; then
    echo "| $f | $n | $pe | $threads | $window | failed: $(tail -1 "$run.log") |" | tee -a "$out/table.md"
    continue
  fi
  python3 - "$run/summary.json" "$f" "$n" "$pe" "$threads" "$window" <<'PY' | tee -a "$out/table.md"
import json, sys
s = json.load(open(sys.argv[1]))
t = s["time_split"]
total = sum(t.values()) or 1.0
pct = lambda k: 100.0 * t[k] / total
other = 100.0 - sum(pct(k) for k in ("solve", "pairs", "brownian", "neighbours"))
limits = s["dt_limits"]
steps = sum(v for k, v in limits.items() if k != "rate_floor") or 1
bound = ", ".join(f"{k} {100.0 * v / steps:.0f} %" for k, v in sorted(limits.items(), key=lambda kv: -kv[1]) if v and k != "rate_floor")
ms = 1000.0 * s["wall_seconds"] / max(s["steps"], 1)
# a window of a few samples has no batch-means error (null in summary.json)
pm = lambda k: f"{s[k]:.3g}" + (f" ± {s[k + '_err']:.2g}" if s.get(k + "_err") is not None else "")
print(f"| {sys.argv[2]} | {sys.argv[3]} | {sys.argv[4]} | {sys.argv[5]} | {sys.argv[6]} | {s['steps_per_strain']:.0f} | "
      f"{s['cg_iterations_per_solve']:.1f} | {ms:.2f} | {s['wall_seconds_per_strain']:.0f} | {pct('solve'):.0f} | {pct('pairs'):.0f} | "
      f"{pct('brownian'):.0f} | {pct('neighbours'):.0f} | {other:.0f} | {bound} | {pm('viscosity')} | {pm('n1_over_pe')} | "
      f"{pm('contact_coordination')} |")
PY
done
echo "table: $out/table.md"
