#!/usr/bin/env bash
# Runs the Slurm recipe for real on this machine: installs Slurm and MUNGE from the
# distribution's packages if they are missing (Debian/Ubuntu: slurm-wlm, munge; needs root),
# starts a private one-node cluster (its own slurm.conf, MUNGE key and socket, ports and spool
# under a temporary directory; /etc is not touched), submits the real array job and its
# afterok merge job (submit.sh) for the seed room and a glossy scene, waits, and checks each
# merged image against a single render with `lancer compare` (0 differing pixels). It stops
# the daemons and removes the directory on exit, whatever happens.
#
#   deploy/slurm/test-local.sh [N]       (run from anywhere; N parts, default 4)
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
here="$root/deploy/slurm"
count=${1:-4}

need=()
for tool in slurmctld slurmd sbatch munged; do
  command -v "$tool" >/dev/null || need=(slurm-wlm munge)
done
if [ ${#need[@]} -gt 0 ]; then
  if [ "$(id -u)" -ne 0 ]; then
    echo "test-local.sh: Slurm is not installed and installing it needs root" >&2
    exit 1
  fi
  echo "== installing ${need[*]} (distribution packages)"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
fi

echo "== building lancer (the portable build the recipes use, deploy/build-portable.sh)"
"$root/deploy/build-portable.sh" -q
lancer="$root/target/portable/release/lancer"

work=$(mktemp -d /tmp/lancer-slurm.XXXXXX)
pids=()
cleanup() {
  set +e
  if [ -n "${SLURM_CONF:-}" ]; then
    scancel --quiet --full -u "$(id -un)" 2>/dev/null
  fi
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null; done
  for pid in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$pid" 2>/dev/null
  done
  rm -rf "$work"
}
trap cleanup EXIT

host=$(hostname -s)
user=$(id -un)
cpus=$(nproc)
mem=$(awk '/MemTotal/ { print int($2 / 1024 * 0.9) }' /proc/meminfo)
mkdir -p "$work"/{state,spool,munge,logs,out}

# MUNGE: a key of our own and a private socket.
dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
chmod 600 "$work/munge/munge.key"
munged --force --key-file="$work/munge/munge.key" --socket="$work/munge/munge.sock" \
  --pid-file="$work/munge/munged.pid" --log-file="$work/munge/munged.log" \
  --seed-file="$work/munge/munge.seed"
for _ in $(seq 50); do [ -s "$work/munge/munged.pid" ] && break; sleep 0.1; done
pids+=("$(cat "$work/munge/munged.pid")")

export SLURM_CONF="$work/slurm.conf"
cat > "$SLURM_CONF" <<CONF
ClusterName=lancer-test
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=16817
SlurmdPort=16818
SlurmUser=$user
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$work/munge/munge.sock
CredType=cred/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/logs/slurmctld.log
SlurmdLogFile=$work/logs/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MpiDefault=none
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF

echo "== starting a one-node cluster ($host, $cpus CPUs) in $work"
slurmctld -D -f "$SLURM_CONF" >"$work/logs/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" >"$work/logs/slurmd.out" 2>&1 &
pids+=($!)
ready=0
for _ in $(seq 100); do
  if sinfo -h -o %t 2>/dev/null | grep -qE '^(idle|mix|alloc)'; then ready=1; break; fi
  sleep 0.2
done
if [ $ready -ne 1 ]; then
  echo "test-local.sh: the node did not come up" >&2
  tail -n 20 "$work"/logs/* >&2
  exit 1
fi
sinfo

# Waits for job $1 to leave the queue; fails unless it COMPLETED.
wait_job() {
  local job=$1 state=""
  for _ in $(seq 1500); do
    state=$(scontrol show job "$job" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' | head -n 1)
    case "$state" in
      COMPLETED) return 0 ;;
      FAILED|CANCELLED|TIMEOUT|NODE_FAIL|OUT_OF_MEMORY|BOOT_FAIL|DEADLINE|PREEMPTED)
        echo "job $job ended $state" >&2; return 1 ;;
    esac
    sleep 0.2
  done
  echo "job $job still $state after 5 minutes" >&2
  return 1
}

status=0
run_case() {
  local name=$1 scene=$2
  shift 2
  local parts="$work/out/$name-parts" merged="$work/out/$name-merged.png"
  local single="$work/out/$name-single.png"
  echo "== $name: $count parts on Slurm"
  local line array merge
  line=$(LANCER="$lancer" "$here/submit.sh" "$scene" "$count" "$parts" "$merged" "$@")
  echo "$line"
  array=$(echo "$line" | sed -n 's/^array job \([0-9]*\).*/\1/p')
  merge=$(echo "$line" | sed -n 's/.*merge job \([0-9]*\).*/\1/p')
  local i
  for i in $(seq 0 $((count - 1))); do wait_job "${array}_$i" || { status=1; cat "$parts"/*.log >&2; return; }; done
  wait_job "$merge" || { status=1; cat "$parts"/*.log >&2; return; }
  "$lancer" render "$scene" -o "$single" "$@" 2>/dev/null
  local report
  report=$("$lancer" compare "$single" "$merged" --json)
  echo "$report" | tr -d '\n' | sed 's/  */ /g'; echo
  if ! echo "$report" | grep -q '"pixels_over_0": 0,'; then
    echo "test-local.sh: $name: the merged image differs from the single render" >&2
    status=1
  fi
  # Bit for bit: the PNG files themselves.
  if ! cmp -s "$single" "$merged"; then
    echo "test-local.sh: $name: merged PNG is not byte-identical" >&2
    status=1
  fi
}

run_case seed-room "$root/scenes/seed-room.toml" --width 320 --height 320
run_case glossy "$root/scenes/seed-room-glossy.toml" --width 160 --height 120 --spp 4

if [ $status -eq 0 ]; then
  echo "== Slurm recipe: every merged image equals its single render"
fi
exit $status
