#!/usr/bin/env bash
# Runs the Kubernetes recipe on the cluster kubectl points at: the shared volume, the Indexed
# Job of N parts (N set in both `completions` and `--part`), a wait for its completion, then
# the merge Job.
#
#   deploy/kubernetes/run.sh [N]     (default 8; the image lancer:latest must be pullable)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
count=${1:-8}
kubectl apply -f "$here/pvc.yaml"
sed -e "s/^  completions: 8$/  completions: $count/" -e "s/^  parallelism: 8$/  parallelism: $count/" \
  -e "s/^              value: \"8\"$/              value: \"$count\"/" "$here/render-job.yaml" | kubectl apply -f -
kubectl wait --for=condition=complete --timeout=24h job/lancer-render
kubectl apply -f "$here/merge-job.yaml"
kubectl wait --for=condition=complete --timeout=1h job/lancer-merge
echo "merged: /work/out/seed-room.png on the lancer-work volume"
