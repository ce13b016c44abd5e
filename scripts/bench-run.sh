#!/usr/bin/env bash
# Speed of one state point at phi = 0.54, Pe = 1000 (or $PE): wall seconds per strain unit, time steps per
# strain unit, CG iterations per solve, where the time goes (summary.json `time_split`) and the
# peak RSS, for each case x N x thread count. Each run starts from a fresh random packing, so
# the numbers include the start-up transient (contacts forming over the first strain units).
#
#   scripts/bench-run.sh                                   # N = 500 and 2000, 1 and 2 threads
#   SIZES="500 2000 8000 16000" THREADS="1 2" scripts/bench-run.sh
#   CASES="anchor" STRAIN_500=2 scripts/bench-run.sh
#   PE=100 PRECONDITIONERS="block_jacobi factor" CASES=coated THREADS=1 scripts/bench-run.sh
#
# Cases:
#   coated    the coated model with Brownian forces (the production model)
#   coated-nb the coated model without Brownian forces
#   coated-shear   the coated model with the shear (tangential) modes and rotations
#   coated-stress  the coated model under stress control at σxy = 12000 kT/d³ (≈ Pe 1000)
#   coated-bonds   the coated model with bonds.parquet written every sample (0.01 strain):
#             what the bond writer costs the run (the "output %" column)
#   anchor    an LF_DEM-style reference case in our hard-sphere law set:
#             regularised Reynolds 1/(h + 5e-4 d), range 0.25 d, short stiff repulsion
#             (range 0.01 d, k = 1e8 kT/d^2: the default 1e6 lets pairs collapse at Pe = 1000
#             without Brownian forces), no Brownian forces
# Strain per run: STRAIN_<N> (defaults 1.0 for N <= 500, 0.25 for 2000, 0.05 above).
# Results go to results/bench/<date>/ and a markdown table is printed (and saved as table.md).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
out="results/bench/$(date -u +%Y%m%dT%H%M%SZ)"
mkdir -p "$out"
sizes="${SIZES:-500 2000}"
threads="${THREADS:-1 2}"
cases="${CASES:-coated anchor}"
pe="${PE:-1000.0}"
# run.preconditioner values to compare (auto, block_jacobi, factor)
preconditioners="${PRECONDITIONERS:-auto}"

model() {
  case "$1" in
    coated) printf 'law = "coated"\nbrownian = true\n' ;;
    coated-bonds) printf 'law = "coated"\nbrownian = true\n' ;;
    coated-nb) printf 'law = "coated"\nbrownian = false\n' ;;
    coated-shear) printf 'law = "coated"\nbrownian = true\nshear_modes = true\n' ;;
    coated-stress) printf 'law = "coated"\nbrownian = true\n' ;;
    anchor) printf 'law = "hard_sphere"\nregularisation = 5e-4\ncutoff = 0.25\nhs_spring_range = 0.01\nhs_spring_k = 1e8\nbrownian = false\n' ;;
    *) echo "unknown case $1" >&2; exit 2 ;;
  esac
}

{
  echo "| case | Pe | preconditioner | N | threads | strain | wall s/strain | steps/strain | CG it/solve | solve % | pairs % | neighbours % | brownian % | output % | other % | peak RSS MB |"
  echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
} | tee "$out/table.md"
for c in $cases; do
  for n in $sizes; do
    var="STRAIN_$n"
    default=0.05
    if [ "$n" -le 500 ]; then default=1.0; elif [ "$n" -le 2000 ]; then default=0.25; fi
    strain="${!var:-$default}"
    for t in $threads; do
    for pc in $preconditioners; do
      cfg="$out/$c-n$n-$pc.toml"
      cat > "$cfg" <<TOML
[system]
n = $n
phi = 0.54
seed = 1
[flow]
$(if [ "$c" = coated-stress ]; then echo 'shear_stress = 12000.0'; else echo "pe = $pe"; fi)
[model]
$(model "$c")
[run]
strain = $strain
warmup_strain = 0.0
sample_every = 0.01
frames_every = 0.0
preconditioner = "$pc"
[output]
bonds = $(if [ "$c" = coated-bonds ]; then echo true; else echo false; fi)
frames = false
TOML
      run="$out/$c-n$n-t$t-$pc"
      if ! ./target/release/pairdrag run "$cfg" --out "$run" --threads "$t" >/dev/null 2>"$run.log"; then
        echo "| $c | $pe | $pc | $n | $t | $strain | failed: $(tail -1 "$run.log") |" | tee -a "$out/table.md"
        continue
      fi
      python3 - "$run/summary.json" "$c" "$n" "$t" "$strain" "$pe" "$pc" <<'PY' | tee -a "$out/table.md"
import json, sys
s = json.load(open(sys.argv[1]))
t = s["time_split"]
total = sum(t.values()) or 1.0
pct = lambda k: 100.0 * t[k] / total
other = 100.0 - pct("solve") - pct("pairs") - pct("neighbours") - pct("brownian") - pct("output")
rss = s.get("peak_rss_mb")
rss = f"{rss:.0f}" if rss else "–"
print(f"| {sys.argv[2]} | {sys.argv[6]} | {sys.argv[7]} | {sys.argv[3]} | {sys.argv[4]} | {sys.argv[5]} | {s['wall_seconds_per_strain']:.1f} | "
      f"{s['steps_per_strain']:.0f} | {s['cg_iterations_per_solve']:.0f} | {pct('solve'):.1f} | {pct('pairs'):.1f} | "
      f"{pct('neighbours'):.1f} | {pct('brownian'):.1f} | {pct('output'):.2f} | {other:.1f} | {rss} |")
PY
    done
    done
  done
done
echo "table: $out/table.md"
