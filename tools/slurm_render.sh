#!/usr/bin/env bash
# Render SCENE on a Slurm cluster as N shards: submits three jobs with
# `sbatch --parsable` and returns at once.
#
#   tools/slurm_render.sh SCENE OUT N [sbatch options...]
#
#   rig     tubemorph rig SCENE --out OUT/rig.bin
#   shards  --array=1-N, after rig succeeded (afterok):
#           tubemorph render SCENE --out OUT --shard env --rig-cache OUT/rig.bin --quiet
#           (tubemorph reads K/N from SLURM_ARRAY_TASK_ID/SLURM_ARRAY_TASK_COUNT)
#   merge   after every shard succeeded (afterok): tubemorph merge OUT
#
# A failed job cancels the jobs waiting on it (--kill-on-invalid-dep=yes).
# Prints `rig ID`, `shards ID`, `merge ID`, one a line, and nothing else on
# stdout. Options after N go to every sbatch, after this script's own (so
# e.g. --partition, --time, --cpus-per-task, --mem, --account; one that this
# script sets, such as --output, is overridden by yours — do not pass
# --dependency or --array). Jobs run in the directory this script is run
# from (--chdir), so SCENE and OUT may be relative to it, and that directory
# must be on a filesystem the compute nodes share, as must OUT. Job logs go
# to OUT/slurm/NAME-JOBID[_TASK].out. The binary is ${TUBEMORPH:-tubemorph};
# a path with a slash is made absolute here, a bare name is looked up on the
# compute node's PATH (sbatch exports the submitting environment).
set -euo pipefail

me=slurm_render.sh
submitted=() # job ids so far, taken back out if a later sbatch fails
die() {
    echo "$me: $*" >&2
    if [ ${#submitted[@]} -gt 0 ]; then
        scancel "${submitted[@]}" >/dev/null 2>&1 || true
        echo "$me: cancelled the jobs already submitted (${submitted[*]})" >&2
    fi
    exit 1
}

[ $# -ge 3 ] || die "usage: tools/slurm_render.sh SCENE OUT N [sbatch options...]"
scene=$1 out=$2 n=$3
shift 3
[[ $n =~ ^[1-9][0-9]*$ ]] || die "N must be a positive integer, got '$n'"
[ -f "$scene" ] || die "no scene file '$scene'"
[ -n "$out" ] || die "OUT must not be empty"
command -v sbatch >/dev/null 2>&1 || die "sbatch not found on PATH (install Slurm's client, or run on a login node)"

tm=${TUBEMORPH:-tubemorph}
if [[ $tm == */* ]]; then
    [ -f "$tm" ] && [ -x "$tm" ] || die "TUBEMORPH '$tm' is not an executable file"
    tm=$(cd "$(dirname "$tm")" && pwd)/$(basename "$tm")
fi

mkdir -p "$out/slurm" || die "cannot create '$out/slurm'"
workdir=$PWD

# submit VAR NAME LOG [sbatch options...] -- COMMAND...  sets VAR to the job id.
# The job is a bash script on sbatch's stdin that execs COMMAND, so every
# argument reaches tubemorph exactly as given here.
submit() {
    local var=$1 name=$2 log=$3
    shift 3
    local opts=()
    while [ "$1" != -- ]; do opts+=("$1"); shift; done
    shift
    local script id
    script="#!/bin/bash
exec $(printf '%q ' "$@")
"
    id=$(printf '%s' "$script" | sbatch --parsable --job-name="$name" \
        --chdir="$workdir" --output="$log" --kill-on-invalid-dep=yes \
        "${opts[@]}" "${extra[@]}") || die "sbatch refused the $name job"
    id=${id%%;*} # --parsable prints ID or ID;CLUSTER
    [[ $id =~ ^[0-9]+$ ]] || die "sbatch printed '$id' for the $name job, not a job id"
    submitted+=("$id")
    printf -v "$var" '%s' "$id"
}

extra=("$@")
rig= shards= merge=
submit rig tubemorph-rig "$out/slurm/%x-%j.out" -- \
    "$tm" rig "$scene" --out "$out/rig.bin"
submit shards tubemorph-render "$out/slurm/%x-%A_%a.out" \
    --array="1-$n" --dependency="afterok:$rig" -- \
    "$tm" render "$scene" --out "$out" --shard env --rig-cache "$out/rig.bin" --quiet
submit merge tubemorph-merge "$out/slurm/%x-%j.out" \
    --dependency="afterok:$shards" -- \
    "$tm" merge "$out"
printf 'rig %s\nshards %s\nmerge %s\n' "$rig" "$shards" "$merge"
