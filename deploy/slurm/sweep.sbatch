#!/usr/bin/env bash
# One shard of a `teleop sweep` per task of a Slurm job array (docs/cluster.md).
#
#   sbatch --array=0-3 --output=DIR/logs/sweep-%A_%a.log deploy/slurm/sweep.sbatch SWEEP.yaml DIR
#
# Task I of an array of N runs `teleop sweep SWEEP.yaml --out DIR --shard I/N`: the points whose
# number % N == I. DIR must be on a file system every node sees (NFS, Lustre, ...). Requeue-safe: a
# requeued or resubmitted task skips the points it already finished and redoes only the others.
# N is SLURM_ARRAY_TASK_COUNT, or TELEOP_SHARDS when set (needed when resubmitting a subset of the
# tasks, e.g. --array=3: that array has one task but the sweep still has N shards).
# TELEOP: the teleop executable (default: `teleop` on PATH). Threads per task: --cpus-per-task.
#SBATCH --job-name=teleop-sweep
#SBATCH --cpus-per-task=1
#SBATCH --requeue
#SBATCH --open-mode=append
set -euo pipefail
if [[ $# -ne 2 ]]; then echo "usage: sbatch --array=0-(N-1) $0 SWEEP.yaml DIR" >&2; exit 2; fi
: "${SLURM_ARRAY_TASK_ID:?sweep.sbatch must run as a job array task (sbatch --array=0-(N-1))}"
shards=${TELEOP_SHARDS:-${SLURM_ARRAY_TASK_COUNT:?no SLURM_ARRAY_TASK_COUNT}}
teleop=${TELEOP:-teleop}
echo "teleop-sweep: task $SLURM_ARRAY_TASK_ID of $shards on $(hostname), job ${SLURM_ARRAY_JOB_ID}_$SLURM_ARRAY_TASK_ID," \
     "restart ${SLURM_RESTART_COUNT:-0}, $(date -u +%FT%TZ)"
exec "$teleop" sweep "$1" --out "$2" --shard "$SLURM_ARRAY_TASK_ID/$shards" --jobs "${SLURM_CPUS_PER_TASK:-1}"
