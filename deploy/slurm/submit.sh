#!/usr/bin/env bash
# Submits a sweep as a Slurm job array of N shards plus a merge job that runs when all succeeded.
#
#   deploy/slurm/submit.sh SWEEP.yaml DIR N [--tasks LIST] [SBATCH_OPTION...]
#
#   N            number of shards = array tasks (0..N-1); docs/cluster.md says how to size it
#   --tasks LIST resubmit only these tasks (Slurm array syntax: 3 or 1,3 or 0-2) of the same N;
#                finished points are kept, so only the unfinished ones run again
#   SBATCH_OPTION passed to both sbatch calls (e.g. --partition=short --time=01:00:00)
# Logs: DIR/logs/sweep-JOB_TASK.log and DIR/logs/merge-JOB.log. Prints "array JOB merge JOB".
# TELEOP: the teleop executable the nodes run (default: build/bin/teleop of this checkout, else
# `teleop` on PATH); it and DIR must be visible on every node.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
if [[ $# -lt 3 ]]; then sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; fi
sweep=$(realpath "$1") out=$(realpath -m "$2") n=$3
shift 3
[[ -f $sweep ]] || { echo "submit.sh: sweep file '$1' not found" >&2; exit 2; }
[[ $n =~ ^[1-9][0-9]*$ ]] || { echo "submit.sh: N '$n' must be a whole number >= 1" >&2; exit 2; }
tasks="0-$((n - 1))"
if [[ ${1:-} == --tasks ]]; then
  [[ $# -ge 2 ]] || { echo "submit.sh: --tasks needs a list (e.g. 3 or 1,3)" >&2; exit 2; }
  tasks=$2
  shift 2
fi
if [[ -z ${TELEOP:-} ]]; then
  if [[ -x $here/../../build/bin/teleop ]]; then TELEOP=$(realpath "$here/../../build/bin/teleop"); else TELEOP=teleop; fi
fi
mkdir -p "$out/logs"
export TELEOP TELEOP_SHARDS=$n
array=$(sbatch --parsable --array="$tasks" --output="$out/logs/sweep-%A_%a.log" --export=ALL "$@" \
        "$here/sweep.sbatch" "$sweep" "$out")
array=${array%%;*}  # --parsable prints JOB or JOB;CLUSTER
merge=$(sbatch --parsable --dependency="afterok:$array" --kill-on-invalid-dep=yes --output="$out/logs/merge-%j.log" \
        --export=ALL "$@" "$here/merge.sbatch" "$sweep" "$out")
merge=${merge%%;*}
echo "array $array merge $merge"
