#!/usr/bin/env bash
# Speed of one state point: wall time per strain unit, time steps per strain unit and CG
# iterations per solve at phi = 0.54, Pe = 1000 (coated model, Brownian on), for N = 500 and
# N = 2000 with 1 and 2 threads. Each run starts from a fresh random packing, so the numbers
# include the start-up transient (contacts forming over the first strain units).
#   scripts/bench-run.sh                 # default strains: 1.0 (N = 500), 0.25 (N = 2000)
#   STRAIN_500=2 STRAIN_2000=0.5 scripts/bench-run.sh
# Results go to results/bench/<date>/ and a table is printed.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
out="results/bench/$(date -u +%Y%m%dT%H%M%SZ)"
mkdir -p "$out"
printf '%-6s %-8s %-7s %14s %16s %14s %10s\n' N threads strain "wall s/strain" "steps/strain" "CG iter/solve" "rejected"
for n in 500 2000; do
  if [ "$n" = 500 ]; then strain="${STRAIN_500:-1.0}"; else strain="${STRAIN_2000:-0.25}"; fi
  for t in 1 2; do
    cfg="$out/n$n.toml"
    cat > "$cfg" <<TOML
[system]
n = $n
phi = 0.54
seed = 1
[flow]
pe = 1000.0
[run]
strain = $strain
warmup_strain = 0.0
sample_every = 0.01
frames_every = 0.0
[output]
bonds = false
frames = false
TOML
    ./target/release/pairdrag run "$cfg" --out "$out/n$n-t$t" --threads "$t" >/dev/null 2>"$out/n$n-t$t.log"
    python3 - "$out/n$n-t$t/summary.json" "$n" "$t" "$strain" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
print(f"{sys.argv[2]:<6} {sys.argv[3]:<8} {sys.argv[4]:<7} {s['wall_seconds_per_strain']:14.1f} "
      f"{s['steps_per_strain']:16.0f} {s['cg_iterations_per_solve']:14.0f} {s['rejected_steps']:10d}")
PY
  done
done
