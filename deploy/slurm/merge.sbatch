#!/usr/bin/env bash
# The merge after a sweep's job array (deploy/slurm/submit.sh submits it with
# --dependency=afterok:ARRAY_JOB): checks every point and writes DIR/summary.csv. Exit 1 names the
# missing and failed points (docs/cluster.md says how to resubmit their shards).
#SBATCH --job-name=teleop-merge
#SBATCH --cpus-per-task=1
#SBATCH --open-mode=append
set -euo pipefail
if [[ $# -ne 2 ]]; then echo "usage: sbatch --dependency=afterok:JOB $0 SWEEP.yaml DIR" >&2; exit 2; fi
exec "${TELEOP:-teleop}" sweep "$1" --out "$2" --merge
