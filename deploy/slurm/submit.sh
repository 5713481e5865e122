#!/usr/bin/env bash
# Submits a split render: an array job of N parts, then a merge job that runs only if every
# part succeeded (--dependency=afterok). Prints the two job ids.
#
#   deploy/slurm/submit.sh SCENE N PARTS_DIR OUT [lancer render flags...]
#
# PARTS_DIR must be on a file system every node sees. Extra sbatch options (partition, time,
# CPUs per task...) go in SBATCH_ARGS, e.g. SBATCH_ARGS="--cpus-per-task=8 --time=1:00:00".
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
if [ $# -lt 4 ]; then
  echo "usage: $0 SCENE N PARTS_DIR OUT [render flags...]" >&2
  exit 2
fi
count=$2
mkdir -p "$3"
# Absolute paths: the jobs run in PARTS_DIR.
scene=$(realpath "$1") parts=$(realpath "$3") out=$(realpath -m "$4")
shift 4
# shellcheck disable=SC2086
array=$(sbatch --parsable ${SBATCH_ARGS:-} --chdir="$parts" --array="0-$((count - 1))" \
  "$here/render-array.sbatch" "$scene" "$parts" "$count" "$@")
array=${array%%;*}
# shellcheck disable=SC2086
merge=$(sbatch --parsable ${SBATCH_ARGS:-} --chdir="$parts" --dependency="afterok:$array" \
  "$here/merge.sbatch" "$parts" "$out")
echo "array job $array ($count parts), merge job ${merge%%;*}"
