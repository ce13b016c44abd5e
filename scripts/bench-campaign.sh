#!/usr/bin/env bash
# Campaign throughput on this machine: 4 equal runs (N = 200, phi = 0.54, Pe = 1000, 2 strain
# units each) with `--jobs 2 --threads-per-run 1` against the same 4 runs one after another
# (`--jobs 1 --threads-per-run 1`). Prints both wall times and their ratio.
#   scripts/bench-campaign.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
out="results/bench-campaign/$(date -u +%Y%m%dT%H%M%SZ)"
mkdir -p "$out"
for jobs in 1 2; do
  cat > "$out/four-j$jobs.toml" <<TOML
name = "four-j$jobs"
replicas = 4
seed = 4
[grid]
pe = [1000.0]
n = [200]
[base.run]
strain = 2.0
warmup_strain = 0.5
frames_every = 0.0
TOML
  start=$(date +%s.%N)
  ./target/release/pairdrag campaign "$out/four-j$jobs.toml" --out "$out" --jobs "$jobs" --threads-per-run 1 >/dev/null 2>&1
  end=$(date +%s.%N)
  eval "t$jobs=$(echo "$end - $start" | bc -l)"
done
printf 'jobs 1: %.1f s\njobs 2: %.1f s\nratio jobs2/jobs1: %.3f\n' "$t1" "$t2" "$(echo "$t2 / $t1" | bc -l)"
