#!/usr/bin/env bash
# A real one-node Slurm cluster on localhost runs a sharded bifurcation
# sweep as a job array with its merge as a dependent job; the merged table
# must equal the single-process run byte for byte.
#
#   tests/slurm/check_sweep.sh [FRICTIONLAB_BINARY]
#
# Installs Debian's slurm-wlm and munge when missing (fails, saying so, if
# it cannot), starts munged, slurmctld and slurmd with a private
# configuration, and stops them again on exit.
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=$(realpath "${1:-target/debug/frictionlab}")
[ -x "$bin" ] || { echo "check_sweep: no binary at $bin" >&2; exit 1; }

sudo=""
[ "$(id -u)" = 0 ] || sudo="sudo"
if ! command -v slurmctld >/dev/null 2>&1 || ! command -v munged >/dev/null 2>&1; then
  echo "check_sweep: installing Debian's slurm-wlm and munge" >&2
  if ! { $sudo apt-get update -qq && DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq slurm-wlm munge >/dev/null; }; then
    echo "check_sweep: cannot install slurm-wlm and munge (apt-get failed); the Slurm check cannot run" >&2
    exit 1
  fi
fi

work=$(mktemp -d)
chmod 755 "$work"
host=$(hostname -s)
conf="$work/slurm.conf"
export SLURM_CONF="$conf"
munge_pid=""
cleanup() {
  scontrol shutdown >/dev/null 2>&1 || true
  sleep 1
  for f in "$work/slurmctld.pid" "$work/slurmd.pid"; do
    [ -f "$f" ] && $sudo kill "$(cat "$f")" 2>/dev/null || true
  done
  [ -n "$munge_pid" ] && $sudo kill "$munge_pid" 2>/dev/null || true
  if [ "${keep:-}" != 1 ]; then rm -rf "$work"; fi
}
trap cleanup EXIT

# munge: a key and a daemon of our own (socket in the work directory).
$sudo mkdir -p "$work/munge"
$sudo dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
$sudo chown -R munge:munge "$work/munge" 2>/dev/null || true
$sudo chmod 755 "$work/munge"
$sudo chmod 400 "$work/munge/munge.key"
socket="$work/munge/munge.socket"
$sudo runuser -u munge -- /usr/sbin/munged --key-file="$work/munge/munge.key" --socket="$socket" \
  --pid-file="$work/munge/munged.pid" --log-file="$work/munge/munged.log" --seed-file="$work/munge/munge.seed" \
  || $sudo /usr/sbin/munged --force --key-file="$work/munge/munge.key" --socket="$socket" \
       --pid-file="$work/munge/munged.pid" --log-file="$work/munge/munged.log" --seed-file="$work/munge/munge.seed"
for _ in $(seq 50); do [ -S "$socket" ] && break; sleep 0.1; done
munge_pid=$($sudo cat "$work/munge/munged.pid")

mkdir -p "$work/state" "$work/spool"
cpus=$(nproc)
cat >"$conf" <<CONF
ClusterName=frictionlab-ci
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$socket
CryptoType=crypto/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
SlurmctldPort=16817
SlurmdPort=16818
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
MpiDefault=none
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
ReturnToService=2
NodeName=$host CPUs=$cpus State=UNKNOWN
PartitionName=ci Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF

$sudo env SLURM_CONF="$conf" /usr/sbin/slurmctld -f "$conf"
$sudo env SLURM_CONF="$conf" /usr/sbin/slurmd -f "$conf"
ready=""
for _ in $(seq 120); do
  if sinfo -h -o '%t' 2>/dev/null | grep -qE '^(idle|mix|alloc)'; then ready=1; break; fi
  sleep 0.5
done
if [ -z "$ready" ]; then
  echo "check_sweep: the node never came up" >&2
  tail -20 "$work/slurmctld.log" "$work/slurmd.log" >&2 || true
  exit 1
fi
echo "check_sweep: one-node cluster up ($host, $cpus CPUs)"

sweep=(bifurcation --param alpha2=1.159 --param beta2=0.577 --param beta3=1.825 --param gamma1=0.203
  --param vb=0.6 --param mu0=0.7 --law mu1 --x0=0,0.6,0,0 --sweep alpha1 --from 3.8 --to 4.2 --steps 15
  --mode restart --transient 300 --record 200)
"$bin" sweep slurm --shards 4 --cpus-per-task 1 --out-dir "$work/job" -- "${sweep[@]}"
(cd "$work/job" && ./submit.sh)

deadline=$((SECONDS + 300))
while [ ! -s "$work/job/sweep.csv" ]; do
  if [ $SECONDS -gt $deadline ]; then
    echo "check_sweep: the sweep did not finish within 300 s" >&2
    squeue >&2 || true
    cat "$work"/job/slurm-*.out >&2 2>/dev/null || true
    exit 1
  fi
  if ls "$work"/job/slurm-*.out >/dev/null 2>&1 && grep -l "error" "$work"/job/slurm-*.out >/dev/null 2>&1; then
    echo "check_sweep: a job failed:" >&2
    cat "$work"/job/slurm-*.out >&2
    exit 1
  fi
  sleep 1
done
# The merge job writes atomically; wait for it to leave the queue.
for _ in $(seq 60); do [ -z "$(squeue -h 2>/dev/null)" ] && break; sleep 0.5; done

"$bin" "${sweep[@]}" --out "$work/single.csv"
if cmp -s "$work/single.csv" "$work/job/sweep.csv"; then
  echo "check_sweep: the merged table of 4 Slurm array tasks equals the single run byte for byte ($(wc -l <"$work/single.csv") lines)"
else
  echo "check_sweep: the merged table differs from the single run" >&2
  diff <(head -5 "$work/single.csv") <(head -5 "$work/job/sweep.csv") >&2 || true
  exit 1
fi
