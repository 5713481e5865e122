#!/usr/bin/env bash
# One task of a lancer job array: renders part $SLURM_ARRAY_TASK_ID of N into a shared directory.
#
#   sbatch --array=0-$((N - 1)) render-array.sbatch SCENE PARTS_DIR N [lancer render flags...]
#
# Every task writes PARTS_DIR/part-I.exr atomically (a temporary file renamed), so a task that
# dies leaves no part behind and the merge job (merge.sbatch, run with --dependency=afterok)
# refuses the set. LANCER names the binary (default: lancer on PATH; use the portable build,
# deploy/build-portable.sh, on a cluster of mixed CPUs).
#SBATCH --job-name=lancer-part
#SBATCH --ntasks=1
#SBATCH --output=lancer-part-%A_%a.log
set -euo pipefail
if [ $# -lt 3 ]; then
  echo "usage: sbatch --array=0-\$((N-1)) $0 SCENE PARTS_DIR N [render flags...]" >&2
  exit 2
fi
scene=$1 parts=$2 count=$3
shift 3
: "${SLURM_ARRAY_TASK_ID:?not a job array task (submit with sbatch --array)}"
lancer=${LANCER:-lancer}
exec "$lancer" render "$scene" --part "$SLURM_ARRAY_TASK_ID/$count" \
  --threads "${SLURM_CPUS_PER_TASK:-0}" -o "$parts/part-$SLURM_ARRAY_TASK_ID.exr" "$@"
