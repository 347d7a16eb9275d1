#!/usr/bin/env bash
# Proves the render-farm path on a real one-node Slurm cluster started here:
# tools/slurm_render.sh renders SCENE as 3 shards + merge, a local full
# render of the same scene goes to another folder, and the two folders must
# hold the same files with the same bytes (report.json compared without its
# `timings_ms` objects; timings.html, which shows the timings, skipped; OUT/shards/, OUT/slurm/ and OUT/rig.bin written only by the farm).
#
#   tools/test_slurm.sh            (as root; builds nothing)
#
#   TUBEMORPH   binary to test (default target/release/tubemorph)
#   SCENE       scene to render (default tests/data/scenes/farm.ron)
#   SHARDS      number of shards (default 3)
#   TIMEOUT     seconds to wait for the farm's jobs (default 300)
#   KEEP=1      keep the temporary folder (daemon logs, both renders)
#
# Installs slurm-wlm and munge with apt-get where slurmctld, slurmd or munged
# is missing. Everything else is private to one fresh temporary folder: a
# munge key and socket, slurm.conf (SLURM_CONF points at it), state, spool,
# logs, and free loopback ports, so it runs beside any other Slurm or munge
# and can be run again. The daemons it starts (munged, slurmctld, slurmd) are
# stopped by their pids when it exits, after its jobs are cancelled.
set -euo pipefail
cd "$(dirname "$0")/.."
me=test_slurm
die() { echo "$me: $*" >&2; exit 1; }

[ "$(id -u)" = 0 ] || die "run as root (it starts slurmd, which runs jobs as their user)"
tm=${TUBEMORPH:-target/release/tubemorph}
scene=${SCENE:-tests/data/scenes/farm.ron}
nshards=${SHARDS:-3}
timeout=${TIMEOUT:-300}
[[ $nshards =~ ^[1-9][0-9]*$ ]] || die "SHARDS must be a positive integer, got '$nshards'"
if [[ $tm == */* ]]; then
    [ -f "$tm" ] && [ -x "$tm" ] || die "no tubemorph binary at '$tm' (build it first: cargo build --release, or set TUBEMORPH)"
    tm=$(cd "$(dirname "$tm")" && pwd)/$(basename "$tm")
else
    tm=$(command -v "$tm") || die "no tubemorph binary '${TUBEMORPH}' on PATH"
fi
[ -f "$scene" ] || die "no scene '$scene'"
command -v python3 >/dev/null || die "python3 is needed to compare report.json"

# --- Slurm and munge -------------------------------------------------------
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null ||
   ! command -v munged >/dev/null || ! command -v sbatch >/dev/null; then
    echo "$me: installing slurm-wlm and munge with apt-get" >&2
    export DEBIAN_FRONTEND=noninteractive
    { apt-get update -qq && apt-get install -y -qq --no-install-recommends slurm-wlm munge; } \
        >/tmp/test_slurm-apt.log 2>&1 || die "apt-get install slurm-wlm munge failed (see /tmp/test_slurm-apt.log)"
fi

tmp=$(mktemp -d /tmp/test_slurm.XXXXXX)
# munged wants every folder above its socket searchable by all; its key
# readable by its user only.
chmod 755 "$tmp"
mkdir -p "$tmp"/{munge,state,spool,log}
pids=() jobs_submitted=0 cluster_up=0

stop_daemons() {
    local rc=$?
    set +e
    if [ $jobs_submitted = 1 ]; then
        # Jobs first (slurmstepd and the job's processes outlive slurmd).
        scancel --quiet --user=root >/dev/null 2>&1
        for _ in $(seq 30); do
            [ -z "$(squeue -h -o %i 2>/dev/null)" ] && break
            sleep 0.5
        done
    fi
    local i p
    for ((i=${#pids[@]}-1; i>=0; i--)); do # slurmd, slurmctld, then munged
        p=${pids[i]}
        kill -TERM "$p" 2>/dev/null || continue
        for _ in $(seq 40); do kill -0 "$p" 2>/dev/null || break; sleep 0.25; done
        kill -KILL "$p" 2>/dev/null
        wait "$p" 2>/dev/null
    done
    if [ $rc != 0 ] && [ $cluster_up = 0 ]; then # the cluster did not come up, or broke: why
        local d f
        for d in munged slurmctld slurmd; do
            f=$tmp/log/$d.log
            [ -s "$f" ] || f=$tmp/log/$d.stdout # died before opening its log
            [ -s "$f" ] || continue
            echo "--- last lines of $d's log:" >&2
            grep -v -e 'pmix' -e 'MPI: Cannot create context' "$f" | tail -n 12 >&2
        done
    fi
    if [ "${KEEP:-0}" = 1 ]; then echo "$me: kept $tmp" >&2; else rm -rf "$tmp"; fi
    exit $rc
}
trap stop_daemons EXIT
trap 'exit 130' INT TERM

wait_for() { # SECONDS COMMAND... : polls COMMAND every 0.5 s, fails after SECONDS
    local end=$(( $(date +%s) + $1 ))
    shift
    until "$@"; do
        [ "$(date +%s)" -lt "$end" ] || return 1
        sleep 0.5
    done
}

# munge: a fresh key, its own socket (AuthInfo=socket= below tells Slurm).
(umask 077; dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 status=none)
chmod 600 "$tmp/munge/munge.key"
sock=$tmp/munge/munge.socket
munged --foreground --key-file="$tmp/munge/munge.key" --socket="$sock" \
    --pid-file="$tmp/munge/munged.pid" --seed-file="$tmp/munge/munged.seed" \
    >"$tmp/log/munged.log" 2>&1 &
pids+=($!)
wait_for 20 bash -c 'munge -S "$1" -n </dev/null 2>/dev/null | unmunge -S "$1" >/dev/null 2>&1' _ "$sock" ||
    die "munged did not answer within 20 s"

# slurm.conf
host=$(hostname -s)
free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
ctld_port=$(free_port) slurmd_port=$(free_port)
while [ "$slurmd_port" = "$ctld_port" ]; do slurmd_port=$(free_port); done
# This machine as slurmd sees it, RealMemory lowered a little (a node that
# reports less memory than slurm.conf says is drained).
hw=$(slurmd -C | head -1)
field() { sed -n "s/.*\b$1=\([0-9]*\).*/\1/p" <<<"$hw"; }
cpus=$(field CPUs) mem=$(field RealMemory)
[ -n "$cpus" ] || cpus=$(nproc)
[ -n "$mem" ] && [ "$mem" -gt 1024 ] && mem=$(( mem - mem / 20 )) || mem=1000
topo=""
for k in Boards SocketsPerBoard CoresPerSocket ThreadsPerCore; do
    v=$(field $k); [ -n "$v" ] && topo+=" $k=$v"
done
export SLURM_CONF=$tmp/slurm.conf
cat >"$SLURM_CONF" <<EOF
# written by tools/test_slurm.sh
ClusterName=tubemorph-test
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$sock
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
MailProg=/bin/true
# no cgroup controllers to hand in a container: track job processes by
# their parent pids, bind no tasks
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SwitchType=switch/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
# start jobs whose dependency was just met within a second, not 3 s (test only)
SchedulerParameters=batch_sched_delay=0
ReturnToService=2
# finished jobs stay visible to scontrol for 10 minutes (no slurmdbd here)
MinJobAge=600
KillWait=5
SlurmdTimeout=60
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus$topo RealMemory=$mem State=UNKNOWN
PartitionName=farm Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF

slurmctld -D -i >"$tmp/log/slurmctld.stdout" 2>&1 &
pids+=($!)
wait_for 30 bash -c 'scontrol ping 2>/dev/null | grep -q "is UP"' ||
    die "slurmctld did not answer within 30 s"
slurmd -D -N "$host" >"$tmp/log/slurmd.stdout" 2>&1 &
pids+=($!)
node_idle() { [ "$(sinfo -h -N -n "$host" -o %T 2>/dev/null)" = idle ]; }
wait_for 60 node_idle ||
    die "node $host not idle in sinfo within 60 s: $(sinfo -h -N -o '%N %T %E' 2>&1 | head -3 | tr '\n' ' ')"
cluster_up=1

# --- the farm ----------------------------------------------------------------
now() { date +%s.%N; }
farm=$tmp/farm local=$tmp/local
t0=$(now)
jobs_submitted=1
ids=$(TUBEMORPH=$tm tools/slurm_render.sh "$scene" "$farm" "$nshards") ||
    die "tools/slurm_render.sh failed"
rig=$(awk '$1=="rig"{print $2}' <<<"$ids")
shards=$(awk '$1=="shards"{print $2}' <<<"$ids")
merge=$(awk '$1=="merge"{print $2}' <<<"$ids")
[ -n "$rig" ] && [ -n "$shards" ] && [ -n "$merge" ] ||
    die "tools/slurm_render.sh printed '$ids', not rig/shards/merge job ids"
[ "$(wc -l <<<"$ids")" = 3 ] || die "tools/slurm_render.sh printed more than three lines: $ids"

# One line per job (one per array task): "ID STATE EXITCODE REASON".
job_lines() {
    scontrol show job -o "$1" 2>/dev/null | sed -n \
        's/^JobId=\([0-9]*\) .*JobState=\([A-Z_]*\) Reason=\([^ ]*\) .*ExitCode=\([0-9:]*\) .*/\1 \2 \4 \3/p'
}
terminal='^(COMPLETED|FAILED|CANCELLED|TIMEOUT|NODE_FAIL|OUT_OF_MEMORY|PREEMPTED|BOOT_FAIL|DEADLINE)$'
merge_done() {
    local l st node
    node=$(sinfo -h -N -n "$host" -o '%T %E' 2>/dev/null | head -1)
    case $node in
    drain*|down*|fail*) cluster_up=0; die "node $host went ${node%% *} (${node#* })" ;;
    esac
    l=$(job_lines "$merge")
    [ -n "$l" ] || die "scontrol no longer knows the merge job $merge"
    read -r _ st _ _ <<<"$l"
    [[ $st =~ $terminal ]]
}
wait_for "$timeout" merge_done ||
    die "the merge job $merge did not finish within $timeout s (TIMEOUT); queue: $(squeue -h -o '%i %j %T %r' | tr '\n' ';')"
t1=$(now)

bad=""
for j in "$rig" "$shards" "$merge"; do
    while read -r id st ec reason; do
        [ "$st" = COMPLETED ] && [ "$ec" = 0:0 ] || bad+=" job $id $st exit $ec ($reason);"
    done < <(job_lines "$j")
done
ntasks=$(job_lines "$shards" | wc -l)
[ "$ntasks" = "$nshards" ] || bad+=" $ntasks array tasks, not $nshards;"
if [ -n "$bad" ]; then
    for f in "$farm"/slurm/*.out; do
        [ -s "$f" ] && { echo "--- $(basename "$f"):" >&2; tail -n 10 "$f" >&2; }
    done
    die "farm jobs failed:$bad"
fi

# --- the same scene rendered in one process ----------------------------------
t2=$(now)
"$tm" render "$scene" --out "$local" --quiet || die "local render failed (exit $?)"
t3=$(now)

# --- same files, same bytes --------------------------------------------------
nfiles=$(python3 - "$local" "$farm" <<'EOF'
import json, os, sys
local, farm = sys.argv[1], sys.argv[2]
SKIP = {"timings.html"}        # the timings, shown as a page
FARM_ONLY_DIRS = ("shards", "slurm")
FARM_ONLY_FILES = {"rig.bin"}

def files(root):
    out = set()
    for d, _, names in os.walk(root):
        for n in names:
            out.add(os.path.relpath(os.path.join(d, n), root))
    return out

def untimed(v):
    if isinstance(v, dict):
        return {k: untimed(x) for k, x in v.items() if k != "timings_ms"}
    if isinstance(v, list):
        return [untimed(x) for x in v]
    return v

lf, ff = files(local), files(farm)
errors = []
for rel in sorted(lf - ff):
    errors.append(f"missing from the farm's folder: {rel}")
for rel in sorted(ff - lf):
    top = rel.split(os.sep)[0]
    if top in FARM_ONLY_DIRS or rel in FARM_ONLY_FILES:
        continue
    errors.append(f"only in the farm's folder: {rel}")
same = 0
for rel in sorted(lf & ff):
    a, b = os.path.join(local, rel), os.path.join(farm, rel)
    name = os.path.basename(rel)
    if name in SKIP:
        continue
    if name == "report.json":
        try:
            ja, jb = (untimed(json.load(open(p))) for p in (a, b))
        except ValueError as e:
            errors.append(f"{rel}: not JSON ({e})")
            continue
        if ja != jb:
            keys = sorted(k for k in set(ja) | set(jb) if ja.get(k) != jb.get(k)) \
                if isinstance(ja, dict) and isinstance(jb, dict) else []
            errors.append(f"{rel} differs (timings_ms aside){': ' + ', '.join(keys) if keys else ''}")
            continue
    else:
        with open(a, "rb") as fa, open(b, "rb") as fb:
            if fa.read() != fb.read():
                errors.append(f"{rel} differs")
                continue
    same += 1
if not lf:
    errors.append("the local render wrote no files")
if errors:
    for e in errors[:20]:
        print(f"test_slurm: {e}", file=sys.stderr)
    if len(errors) > 20:
        print(f"test_slurm: ... and {len(errors) - 20} more", file=sys.stderr)
    sys.exit(1)
print(same)
EOF
) || die "the farm's folder does not match the local render"

secs() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.1f", b - a }'; }
echo "$me: $nshards shards + merge on Slurm match a local render ($nfiles files, $(secs "$t0" "$t1") s farm, $(secs "$t2" "$t3") s local)"
