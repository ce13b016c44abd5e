#!/usr/bin/env bash
# The paper reproduction in one command: every campaign, then the side-by-side
# report results/reports/melrose2000/REPORT.md (claims of docs/model.md §9.2, figures).
#   scripts/reproduce-melrose.sh          # ~65 core-hours in all (dry-run estimates); resumes
#   REPORT_ONLY=1 scripts/reproduce-melrose.sh   # only re-analyse what has finished
# Campaigns run in this order (the paper's grid first); each resumes from its checkpoints, so
# the script can be stopped and restarted at any time. For a cluster use `pairdrag slurm`.
#
# Finished runs are kept in the report folder as reduced run folders (run.json, summary.json,
# DONE and the run's digest.json.gz, about a MB; no Parquet files): $OUT/runs/ for the main
# campaign, $OUT/<campaign>/runs/ for the others. They are committed, and on a machine that
# lacks a finished run (a fresh clone) its reduced folder is put into results/<campaign>/
# first, so the runner skips it and the analysis merges its digest (docs/outputs.md, "Digests
# and legs").
#   PARK=1 scripts/reproduce-melrose.sh   # after stopping the campaigns: park every unfinished
#                                         # run (pairdrag park) and keep it in the report folder
# An unfinished run is kept as run.json, checkpoint.bin and legs/ (the digests of what it has
# written so far); it is put back the same way and resumes from its checkpoint.
set -euo pipefail
cd "$(dirname "$0")/.."
JOBS=${JOBS:-2}
# BIN, RESULTS and OUT may be set to run another binary on copies (scripts/compare-outputs.py)
if [ -z "${BIN:-}" ]; then
    cargo build --release --quiet
    BIN=target/release/pairdrag
fi
RESULTS=${RESULTS:-results}
OUT=${OUT:-results/reports/melrose2000}
EXTRA="size-convergence dt-check hard-sphere-control shear-modes"
REDUCED="run.json summary.json DONE digest.json.gz"

saved_of() { # the reduced run folders of campaign $1
    if [ "$1" = melrose2000 ]; then echo "$OUT/runs"; else echo "$OUT/$1/runs"; fi
}

restore() { # saved runs that results/$1 has no folder for go there (a local one wins)
    local camp=$RESULTS/$1 saved
    saved=$(saved_of "$1")
    [ -f "$saved/manifest.json" ] || return 0
    mkdir -p "$camp"
    [ -f "$camp/manifest.json" ] || cp "$saved/manifest.json" "$camp/"
    local run f n=0 m=0
    while read -r run; do
        [ -e "$camp/$run" ] && continue
        mkdir -p "$camp/$run"
        if [ -f "$saved/$run/DONE" ]; then # finished: a reduced run folder
            for f in $REDUCED; do cp "$saved/$run/$f" "$camp/$run/"; done
            n=$((n + 1))
        else # parked: resumes from its checkpoint
            cp "$saved/$run/run.json" "$saved/$run/checkpoint.bin" "$camp/$run/"
            if [ -d "$saved/$run/legs" ]; then
                mkdir -p "$camp/$run/legs"
                cp "$saved/$run"/legs/*.json.gz "$camp/$run/legs/"
            fi
            m=$((m + 1))
        fi
    done < <(cd "$saved" && find . -name run.json -printf '%h\n' | sort)
    if [ "$n" != 0 ]; then echo "reproduce-melrose: $n finished runs of $1 restored from $saved" >&2; fi
    if [ "$m" != 0 ]; then echo "reproduce-melrose: $m parked runs of $1 restored from $saved" >&2; fi
}

save() { # the reduced form of every finished, digested run of results/$1
    local camp=$RESULTS/$1 saved run f
    saved=$(saved_of "$1")
    [ -f "$camp/manifest.json" ] || return 0
    mkdir -p "$saved"
    cp "$camp/manifest.json" "$saved/"
    while read -r run; do
        [ -f "$camp/$run/DONE" ] || continue
        mkdir -p "$saved/$run"
        for f in $REDUCED; do
            cmp -s "$camp/$run/$f" "$saved/$run/$f" || cp "$camp/$run/$f" "$saved/$run/"
        done
        rm -rf "$saved/$run/checkpoint.bin" "$saved/$run/legs" # its parked state, now done
    done < <(cd "$camp" && find . -name digest.json.gz -printf '%h\n' | sort)
}

save_parked() { # run.json, checkpoint.bin and legs/ of every unfinished run of results/$1
    local camp=$RESULTS/$1 saved run
    saved=$(saved_of "$1")
    [ -f "$camp/manifest.json" ] || return 0
    mkdir -p "$saved"
    cp "$camp/manifest.json" "$saved/"
    while read -r run; do
        if [ -f "$camp/$run/DONE" ]; then continue; fi
        rm -rf "${saved:?}/$run"
        mkdir -p "$saved/$run"
        cp "$camp/$run/run.json" "$camp/$run/checkpoint.bin" "$saved/$run/"
        if [ -d "$camp/$run/legs" ]; then
            mkdir -p "$saved/$run/legs"
            cp "$camp/$run"/legs/*.json.gz "$saved/$run/legs/"
        fi
    done < <(cd "$camp" && find . -name checkpoint.bin -printf '%h\n' | sort)
}

if [ -n "${PARK:-}" ]; then # a run that cannot be parked is named; the others are kept
    status=0
    for c in melrose2000 $EXTRA; do
        if [ -f "$RESULTS/$c/manifest.json" ]; then
            "$BIN" park "$RESULTS/$c" || status=1
            save_parked "$c"
        fi
    done
    exit "$status"
fi
for c in melrose2000 $EXTRA; do
    restore "$c"
done
if [ -z "${REPORT_ONLY:-}" ]; then
    for c in melrose2000 $EXTRA; do
        "$BIN" campaign "campaigns/$c.toml" --out "$RESULTS" --jobs "$JOBS"
    done
fi
# Analyses of the other campaigns (their analysis.json is what the claims read). A campaign
# with neither run folders nor reduced ones here, or whose analysis fails, keeps the
# analysis.json already in the report folder (the committed one), said on stderr; a campaign
# with none of these is left out.
WITH=()
for c in $EXTRA; do
    if [ -d "$RESULTS/$c" ]; then
        "$BIN" analyze "$RESULTS/$c" --out "$OUT/$c" --digests ||
            echo "reproduce-melrose: the analysis of $RESULTS/$c failed; keeping $OUT/$c/analysis.json if there is one" >&2
        save "$c"
    elif [ -f "$OUT/$c/analysis.json" ]; then
        echo "reproduce-melrose: no $RESULTS/$c here; using the committed $OUT/$c/analysis.json" >&2
    fi
    if [ -f "$OUT/$c/analysis.json" ]; then
        WITH+=(--with "$OUT/$c")
    fi
done
# The main campaign: its failed runs are listed in the report (exit 1), the others saved.
status=0
"$BIN" analyze "$RESULTS/melrose2000" --out "$OUT" --report-name REPORT.md --claims --digests \
    --notes "$OUT/notes.toml" "${WITH[@]}" || status=$?
save melrose2000
exit "$status"
