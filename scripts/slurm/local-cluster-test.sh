#!/usr/bin/env bash
# End-to-end test of `pairdrag slurm` on a throwaway single-node Slurm cluster on localhost.
#
#   sudo scripts/slurm/local-cluster-test.sh          (must run as root)
#
# 1. installs slurm-wlm + munge with apt-get if `sbatch` is missing;
# 2. starts a private munged (own key and socket in a temp STATE folder, so a system munged
#    is left alone) and slurmctld + slurmd from a config in STATE (node = `hostname -s`,
#    CPUs = 2, every address 127.0.0.1);
# 3. builds the release binary, runs a tiny campaign locally (`campaign --jobs 1`), runs the
#    same campaign as a 2-element job array (`pairdrag slurm ... --tasks 2`, `sbatch --wait`);
# 4. checks that both produced the same Parquet files byte for byte (2 runs x 3 files) and
#    that `pairdrag status` reports 2 done;
# 5. resubmits the same script and checks that both array elements skip their (DONE) run and that no
#    Parquet file changes;
# 6. runs `pairdrag slurm --only rep=1 --tasks 2` on a 4-run variant and checks that each array element
#    ran exactly one selected run, that replica 0 wrote nothing, and that the files equal a local
#    `campaign --only rep=1` byte for byte.
# The cluster is shut down and STATE removed on exit, pass or fail. Safe to run repeatedly.
# Environment: CTLD_PORT (6817), SLURMD_PORT (6818), JOB_TIMEOUT seconds (3600),
# KEEP_STATE=1 to keep STATE for inspection (the daemons are still stopped).
set -euo pipefail

REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
CTLD_PORT=${CTLD_PORT:-6817}
SLURMD_PORT=${SLURMD_PORT:-6818}
JOB_TIMEOUT=${JOB_TIMEOUT:-3600}
T0=$SECONDS

log() { printf '[%4ds] %s\n' "$((SECONDS - T0))" "$*" >&2; }
die() { printf 'slurm local-cluster test: FAIL: %s\n' "$*" >&2; exit 1; }

[[ $EUID -eq 0 ]] || die "must run as root (installs packages, starts slurmctld/slurmd as root)"

# --- 1. packages -------------------------------------------------------------------------
if ! command -v sbatch >/dev/null 2>&1; then
    log "installing slurm-wlm munge"
    export DEBIAN_FRONTEND=noninteractive
    if ! apt-get install -y --no-install-recommends slurm-wlm munge; then
        apt-get update
        apt-get install -y --no-install-recommends slurm-wlm munge
    fi
fi
for tool in sbatch scontrol sinfo slurmctld slurmd /usr/sbin/munged runuser; do
    command -v "$tool" >/dev/null 2>&1 || die "$tool not found after installing slurm-wlm munge"
done

port_busy() { # a TCP socket listening on port $1 (any address)?
    awk -v port=":$(printf '%04X' "$1")" \
        'FNR > 1 && $4 == "0A" && substr($2, length($2) - 4) == port { found = 1 }
         END { exit !found }' /proc/net/tcp /proc/net/tcp6 2>/dev/null
}
for p in "$CTLD_PORT" "$SLURMD_PORT"; do
    if port_busy "$p"; then
        die "TCP port $p is already in use (another slurmctld/slurmd?); stop it or set CTLD_PORT/SLURMD_PORT"
    fi
done

# --- 2. cluster --------------------------------------------------------------------------
STATE=$(mktemp -d /tmp/pairdrag-slurm-test.XXXXXX)
chmod 755 "$STATE"
export SLURM_CONF=$STATE/slurm.conf
MUNGE_DIR=$STATE/munge
MUNGE_SOCKET=$MUNGE_DIR/munge.socket.2
STARTED=0

dump_logs() {
    local f
    for f in "$STATE"/slurmctld.log "$STATE"/slurmd.log "$MUNGE_DIR"/munged.log \
             "$STATE"/slurmout/slurmtest/slurm/shard-*.out; do
        [[ -f $f ]] || continue
        echo "----- last lines of $f" >&2
        tail -n 25 "$f" >&2 || true
    done
}

pid_of() { [[ -s $1 ]] && cat "$1" 2>/dev/null || true; }

cleanup() {
    local rc=$? pid f i
    trap - EXIT INT TERM
    set +e
    if [[ $rc -ne 0 ]]; then dump_logs; fi
    if [[ $STARTED -eq 1 ]]; then
        scontrol shutdown >/dev/null 2>&1
        for f in "$STATE/slurmctld.pid" "$STATE/slurmd.pid"; do
            pid=$(pid_of "$f")
            [[ -n $pid ]] || continue
            for i in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
            kill -0 "$pid" 2>/dev/null && kill -TERM "$pid" 2>/dev/null
        done
    fi
    pid=$(pid_of "$MUNGE_DIR/munged.pid")
    if [[ -n $pid ]]; then
        kill -TERM "$pid" 2>/dev/null
        for i in $(seq 25); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
    fi
    if [[ ${KEEP_STATE:-0} == 1 ]]; then
        echo "kept $STATE" >&2
    else
        rm -rf "$STATE"
    fi
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# munged: own key, socket, pid, log, seed — nothing shared with a system munged.
install -d -m 755 -o munge -g munge "$MUNGE_DIR"   # socket dir: 755 required
head -c 1024 /dev/urandom >"$MUNGE_DIR/munge.key"
chown munge:munge "$MUNGE_DIR/munge.key"
chmod 400 "$MUNGE_DIR/munge.key"
log "starting munged"
runuser -u munge -- /usr/sbin/munged \
    --socket="$MUNGE_SOCKET" --key-file="$MUNGE_DIR/munge.key" \
    --pid-file="$MUNGE_DIR/munged.pid" --log-file="$MUNGE_DIR/munged.log" \
    --seed-file="$MUNGE_DIR/munged.seed" --origin=127.0.0.1
for i in $(seq 50); do [[ -S $MUNGE_SOCKET ]] && break; sleep 0.1; done
[[ -S $MUNGE_SOCKET ]] || die "munged did not create $MUNGE_SOCKET"
if ! munge -S "$MUNGE_SOCKET" -n | unmunge -S "$MUNGE_SOCKET" >/dev/null; then
    die "munge round trip failed (munge -n | unmunge)"
fi

NODE=$(hostname -s)
mkdir -p "$STATE/state" "$STATE/spool"
cat >"$SLURM_CONF" <<EOF
ClusterName=pairdragtest
SlurmctldHost=$NODE(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$MUNGE_SOCKET
CommunicationParameters=NoCtldInAddrAny,NoInAddrAny
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
StateSaveLocation=$STATE/state
SlurmdSpoolDir=$STATE/spool
SlurmctldPidFile=$STATE/slurmctld.pid
SlurmdPidFile=$STATE/slurmd.pid
SlurmctldLogFile=$STATE/slurmctld.log
SlurmdLogFile=$STATE/slurmd.log
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
NodeName=$NODE NodeAddr=127.0.0.1 NodeHostname=$NODE CPUs=2 State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
log "starting slurmctld and slurmd (node $NODE, 127.0.0.1:$CTLD_PORT/$SLURMD_PORT)"
STARTED=1
slurmctld
slurmd
state=""
for i in $(seq 60); do
    state=$(sinfo -h -n "$NODE" -o %T 2>/dev/null || true)
    [[ $state == idle ]] && break
    sleep 0.5
done
[[ $state == idle ]] || die "node $NODE not idle after 30 s (state: '${state:-no answer}')"
log "cluster up: node $NODE idle"
# Only loopback: every listener on the two ports must be bound to 127.0.0.1.
for p in "$CTLD_PORT" "$SLURMD_PORT"; do
    bad=$(awk -v port=":$(printf '%04X' "$p")" \
        'FNR > 1 && $4 == "0A" && substr($2, length($2) - 4) == port && $2 != "0100007F" port { print $2 }' \
        /proc/net/tcp /proc/net/tcp6 2>/dev/null || true)
    [[ -z $bad ]] || die "port $p is listening on a non-loopback address ($bad)"
done

# --- 3. build, campaign locally, campaign on Slurm ----------------------------------------
log "cargo build --release (waits if another build holds the lock)"
(cd "$REPO" && cargo build --release)
BIN=$REPO/target/release/pairdrag
[[ -x $BIN ]] || die "$BIN missing after cargo build --release"

WORK=$STATE/work
LOCAL=$STATE/local
SLURMOUT=$STATE/slurmout
mkdir -p "$WORK"
CFILE=$WORK/slurmtest.toml
cat >"$CFILE" <<'EOF'
# Tiny campaign for scripts/slurm/local-cluster-test.sh: 2 runs.
name = "slurmtest"
replicas = 1
seed = 1

[grid]
pe = [300.0, 1000.0]
n = [64]

[base.run]
strain = 0.2
warmup_strain = 0.05
sample_every = 0.01
frames_every = 0.1
EOF

log "local run: pairdrag campaign --jobs 1"
"$BIN" campaign "$CFILE" --out "$LOCAL" --jobs 1

# Slurm opens the #SBATCH --output file before the script runs, so its folder must exist at
# submission (the script's own `mkdir -p` comes too late: the tasks die with signal 53,
# "Could not open stdout file"). Prints the folder of job script $1 and creates it, as a
# user must (README).
task_log_dir() {
    local dir
    dir=$(sed -n 's|^#SBATCH --output=\(.*\)/[^/]*$|\1|p' "$1")
    [[ -n $dir ]] || die "no '#SBATCH --output=DIR/FILE' line in $1"
    if [[ ! -d $dir ]]; then
        log "note: creating the --output folder $dir before sbatch (pairdrag slurm does not)"
        mkdir -p "$dir"
    fi
    echo "$dir"
}
submit_and_wait() { # sbatch --wait job script $1, from $WORK
    log "sbatch --wait $1"
    if ! (cd "$WORK" && timeout "$JOB_TIMEOUT" sbatch --wait "$1"); then
        scontrol show job >&2 || true
        die "sbatch --wait $1 failed (see the logs above)"
    fi
}
list_parquet() { (cd "$1" && find . -name '*.parquet' -type f | LC_ALL=C sort); }
# The local and Slurm folders of campaign $1 hold the same $2 Parquet files, byte for byte.
same_parquet() {
    local local_files slurm_files n f
    [[ -d $LOCAL/$1 ]] || die "no $LOCAL/$1"
    [[ -d $SLURMOUT/$1 ]] || die "no $SLURMOUT/$1"
    local_files=$(list_parquet "$LOCAL/$1")
    slurm_files=$(list_parquet "$SLURMOUT/$1")
    if [[ $local_files != "$slurm_files" ]]; then
        diff <(echo "$local_files") <(echo "$slurm_files") >&2 || true
        die "local and Slurm folders of $1 hold different sets of parquet files"
    fi
    n=$(grep -c . <<<"$local_files" || true)
    [[ $n -eq $2 ]] || die "expected $2 parquet files in $1, found $n"
    while IFS= read -r f; do
        cmp "$LOCAL/$1/$f" "$SLURMOUT/$1/$f" || die "$1/$f differs between local and Slurm runs"
    done <<<"$local_files"
    log "$2 parquet files of $1 identical (local vs Slurm)"
}

JOB=$WORK/job.sbatch
"$BIN" slurm "$CFILE" --tasks 2 --out "$JOB" --results "$SLURMOUT"
logdir=$(task_log_dir "$JOB")
submit_and_wait "$JOB"

# --- 4. compare ---------------------------------------------------------------------------
same_parquet slurmtest 6
local_files=$(list_parquet "$LOCAL/slurmtest")

# --- 5. resume: resubmitting the same script skips the DONE runs, rewrites nothing ---------
log "resubmitting $JOB (every run is DONE: nothing to do)"
submit_and_wait "$JOB"
for k in 0 1; do
    grep -q '0 runs finished, 1 already done, 0 failed' "$logdir/shard-$k.out" ||
        die "array element $k of the resubmitted job did not report its run as already done"
done
while IFS= read -r f; do
    cmp "$LOCAL/slurmtest/$f" "$SLURMOUT/slurmtest/$f" || die "$f changed on resubmission"
done <<<"$local_files"

status=$("$BIN" status "$SLURMOUT/slurmtest") || { echo "$status" >&2; die "pairdrag status exited non-zero"; }
echo "$status"
grep -q '^slurmtest: 2 runs: 2 done' <<<"$status" || die "pairdrag status does not report 2 done"

# --- 6. part of a campaign: --only rep=1 on a 4-run campaign, split between 2 array elements ------
# Each array element must run exactly one selected run (they split the selection by position);
# replica 0 is never started; the files equal a local `campaign --only rep=1`.
CFILE2=$WORK/slurmonly.toml
sed -e 's/^name = "slurmtest"/name = "slurmonly"/' -e 's/^replicas = 1/replicas = 2/' \
    "$CFILE" >"$CFILE2"
grep -q '^replicas = 2' "$CFILE2" && grep -q '^name = "slurmonly"' "$CFILE2" ||
    die "could not derive the 4-run campaign $CFILE2 from $CFILE"
log "local run: pairdrag campaign --only rep=1 (2 of 4 runs)"
"$BIN" campaign "$CFILE2" --out "$LOCAL" --jobs 1 --only rep=1
JOB2=$WORK/only.sbatch
"$BIN" slurm "$CFILE2" --tasks 2 --only rep=1 --out "$JOB2" --results "$SLURMOUT"
grep -q "\-\-only 'rep=1'" "$JOB2" || die "$JOB2 does not pass --only 'rep=1' to its tasks"
logdir2=$(task_log_dir "$JOB2")
submit_and_wait "$JOB2"
for k in 0 1; do
    grep -q '1 runs finished, 0 already done, 0 failed' "$logdir2/shard-$k.out" ||
        die "array element $k of the --only job did not run exactly one run"
done
same_parquet slurmonly 6
if list_parquet "$SLURMOUT/slurmonly" | grep -q 'rep=0'; then
    die "a replica-0 run wrote files under --only rep=1"
fi
status2=$("$BIN" status "$SLURMOUT/slurmonly") || { echo "$status2" >&2; die "pairdrag status exited non-zero"; }
echo "$status2"
grep -q '^slurmonly: 4 runs: 2 done, 0 running, 0 interrupted, 0 failed, 2 pending' <<<"$status2" ||
    die "pairdrag status does not report 2 done and 2 pending under --only"
log "--only rep=1: one selected run per array element, replica 0 untouched"

log "total $((SECONDS - T0)) s"
echo "slurm local-cluster test: PASS"
