#!/usr/bin/env bash
# The merge job: joins PARTS_DIR/part-*.exr into OUT (.png or .exr), the image one render would
# have written. Submit it with --dependency=afterok:<array job id> (submit.sh does).
#
#   sbatch --dependency=afterok:JOB merge.sbatch PARTS_DIR OUT
#
# lancer merge refuses a missing, duplicate or foreign part and writes nothing then.
#SBATCH --job-name=lancer-merge
#SBATCH --ntasks=1
#SBATCH --output=lancer-merge-%j.log
set -euo pipefail
if [ $# -ne 2 ]; then
  echo "usage: sbatch --dependency=afterok:JOB $0 PARTS_DIR OUT" >&2
  exit 2
fi
parts=$1 out=$2
lancer=${LANCER:-lancer}
shopt -s nullglob
files=("$parts"/part-*.exr)
if [ ${#files[@]} -eq 0 ]; then
  echo "no part files in $parts" >&2
  exit 1
fi
exec "$lancer" merge "${files[@]}" -o "$out"
