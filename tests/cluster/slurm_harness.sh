#!/bin/bash
# A real single-node Slurm cluster on this machine, for the cluster tests:
#
#   tests/cluster/slurm_harness.sh COMMAND [ARG...]
#
# installs slurm-wlm and munge when missing (scripts/deps_cluster.sh), makes a
# temporary folder with a fresh munge key, starts munged with its socket, pid
# and log there, writes a slurm.conf naming this host as the only node (its
# CPUs and memory as `slurmd -C` reports them, one partition, no cgroups, no
# accounting, free ports), starts slurmctld and slurmd as root, waits until
# `sinfo` shows the node idle, runs COMMAND with SLURM_CONF pointing at the
# cluster (sbatch, squeue, scancel, sinfo then talk to it), and stops every
# daemon it started when COMMAND ends or the harness is interrupted or fails.
#
# Exit codes: COMMAND's; 77 (ctest's SKIP_RETURN_CODE) when Slurm cannot be
# started here (not root, the packages cannot be installed, a daemon does
# not come up), with the reason on stderr; 124 when COMMAND outlives
# SHEARLAB_CLUSTER_TIMEOUT seconds (default 240).
# SHEARLAB_CLUSTER_KEEP=1 keeps the temporary folder (logs) afterwards.
set -uo pipefail

here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
skip=77
export SHEARLAB_CLUSTER_T0=$(date +%s.%N)

say() { echo "slurm_harness: $*" >&2; }
skip_because() {
  say "SKIPPED: $*"
  exit $skip
}

[ $# -ge 1 ] || { say "usage: $0 COMMAND [ARG...]"; exit 2; }
[ "$(id -u)" = 0 ] || skip_because "needs root to start slurmctld, slurmd and munged (running as $(id -un))"
"$root/scripts/deps_cluster.sh" || skip_because "the Debian packages slurm-wlm and munge are missing and could not be installed (scripts/deps_cluster.sh)"
for b in munged slurmctld slurmd sbatch sinfo squeue scancel; do
  command -v "$b" >/dev/null || skip_because "$b not found after installing slurm-wlm and munge"
done

tmp=$(mktemp -d /tmp/shearlab-slurm.XXXXXX) || skip_because "cannot make a temporary folder"
chmod 700 "$tmp"
pids=()
stop_all() {
  local rc=$?
  trap - EXIT INT TERM
  # the cluster's jobs first (their processes are children of slurmd), then
  # the daemons, newest first
  if [ -n "${SLURM_CONF:-}" ] && [ -f "$SLURM_CONF" ]; then
    timeout 5 scancel --full --quiet --user=root >/dev/null 2>&1 || true
    # let slurmd end the jobs' steps while it still runs: a slurmstepd whose
    # slurmd is gone stays behind
    for _ in $(seq 100); do
      [ -z "$(timeout 5 squeue --noheader --format=%i 2>/dev/null)" ] && break
      sleep 0.1
    done
  fi
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do kill -TERM "${pids[i]}" 2>/dev/null || true; done
  for _ in $(seq 50); do
    local alive=0
    for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null && alive=1; done
    [ $alive = 0 ] && break
    sleep 0.1
  done
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
  if [ "${SHEARLAB_CLUSTER_KEEP:-0}" = 1 ]; then say "kept $tmp"; else rm -rf "$tmp"; fi
  exit $rc
}
trap stop_all EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# a TCP port nobody listens on (another harness may run beside this one)
free_port() {
  local p
  for _ in $(seq 200); do
    p=$((20000 + RANDOM % 20000))
    if ! (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null; then
      echo "$p"
      return 0
    fi
  done
  return 1
}

# --- munge: its own key, socket, pid, seed and log in the temporary folder
mkdir -p "$tmp/munge" && chmod 700 "$tmp/munge"
dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$tmp/munge/munge.key"
socket="$tmp/munge/munge.socket"
munged --foreground --force --socket="$socket" --key-file="$tmp/munge/munge.key" \
  --pid-file="$tmp/munge/munged.pid" --seed-file="$tmp/munge/munged.seed" \
  --log-file="$tmp/munge/munged.log" >"$tmp/munge/stdout.log" 2>&1 &
pids+=($!)
for _ in $(seq 50); do [ -S "$socket" ] && break; sleep 0.1; done
[ -S "$socket" ] || { cat "$tmp/munge/"*.log >&2; skip_because "munged did not start"; }

# --- slurm.conf: this host as the only node, with what slurmd -C reports
host=$(hostname -s)
node_line=$(slurmd -C 2>/dev/null | grep '^NodeName=') || skip_because "slurmd -C did not report this node"
node_line=$(echo "$node_line" | sed 's/ UpTime=.*//')
ctld_port=$(free_port) && slurmd_port=$(free_port) || skip_because "no free TCP port"
[ "$ctld_port" != "$slurmd_port" ] || slurmd_port=$((slurmd_port + 1))
mkdir -p "$tmp/state" "$tmp/spool" "$tmp/log"
export SLURM_CONF="$tmp/slurm.conf"
cat >"$SLURM_CONF" <<EOF
ClusterName=shearlabtest
SlurmctldHost=$host
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$socket
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
DefMemPerCPU=512
SchedulerType=sched/backfill
SchedulerParameters=sched_interval=1
MpiDefault=none
ReturnToService=2
SlurmdTimeout=30
InactiveLimit=0
KillWait=2
MinJobAge=300
$node_line State=UNKNOWN
PartitionName=test Nodes=$(echo "$node_line" | sed 's/^NodeName=\([^ ]*\).*/\1/') Default=YES MaxTime=INFINITE State=UP
EOF

slurmctld -D -f "$SLURM_CONF" >"$tmp/log/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" >"$tmp/log/slurmd.out" 2>&1 &
pids+=($!)

state=""
for _ in $(seq 150); do
  state=$(sinfo -h -N -o %t 2>/dev/null | head -1)
  [ "$state" = idle ] && break
  sleep 0.2
done
if [ "$state" != idle ]; then
  tail -n 20 "$tmp/log/"*.log "$tmp/log/"*.out >&2 2>/dev/null
  skip_because "the node did not become idle within 30 s (sinfo: '${state:-no answer}'); logs above"
fi
say "Slurm $(sinfo -V | cut -d' ' -f2) up on $host ($node_line), ports $ctld_port/$slurmd_port, in $tmp"

export SHEARLAB_CLUSTER_TMP="$tmp"
# in the background so that a signal to the harness runs its trap at once
# (bash runs traps only between foreground commands)
timeout "${SHEARLAB_CLUSTER_TIMEOUT:-240}" "$@" &
pids+=($!)
wait $!
