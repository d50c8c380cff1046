#!/usr/bin/env bash
# Starts a private single-node Slurm cluster (munge, slurmctld, slurmd as
# root, 2 CPUs, state and spool under a temporary directory, its own ports
# and munge socket, so nothing on the machine is touched), runs the command
# given with SLURM_CONF pointing at it, and stops it all on exit (trap).
# Exits 77 (ctest's skip code for these tests) with the reason printed when
# Slurm cannot start here; otherwise with the command's status.
# Usage: cluster.sh COMMAND [ARGS...]
set -u
skip() { echo "SKIP: $*" >&2; exit 77; }

for c in munged slurmctld slurmd sbatch squeue scontrol scancel; do
  command -v "$c" >/dev/null 2>&1 || skip "$c not installed (Debian: slurm-wlm munge; deploy/lib.sh installs them)"
done
[ "$(id -u)" -eq 0 ] || skip "slurmd must run as root (SlurmUser=root) and this is uid $(id -u)"

tmp=$(mktemp -d /tmp/tumbler-slurm.XXXXXX)
pids=()
cleanup() {
  # The test's jobs first, so no slurmstepd outlives the cluster.
  [ -f "$tmp/slurm.conf" ] && SLURM_CONF=$tmp/slurm.conf timeout 5 scancel --me >/dev/null 2>&1
  # slurmd, slurmctld, then munged (they talk through it to the end).
  local i p
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do
    p=${pids[i]}
    kill -TERM "$p" 2>/dev/null
    for _ in $(seq 1 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$p" 2>/dev/null
  done
  if [ -n "${KEEP_SLURM_TMP:-}" ]; then echo "cluster left in $tmp" >&2; else rm -rf "$tmp"; fi
}
trap cleanup EXIT
trap 'exit 143' TERM INT

mkdir -p "$tmp/munge" "$tmp/state" "$tmp/spool" "$tmp/log"
chmod 700 "$tmp/munge"
# A fresh key for this cluster only.
dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$tmp/munge/munge.key"
# In the foreground (as a child of this script), so that a ctest timeout's
# kill of the process group takes it down too.
munged -F --key-file="$tmp/munge/munge.key" --socket="$tmp/munge/sock" \
  --pid-file="$tmp/munge/pid" --log-file="$tmp/munge/log" --seed-file="$tmp/munge/seed" \
  --force 2>"$tmp/log/munged.err" &
pids+=($!)
for _ in $(seq 1 50); do [ -S "$tmp/munge/sock" ] && break; sleep 0.1; done
[ -S "$tmp/munge/sock" ] || skip "munged does not start: $(tail -3 "$tmp/log/munged.err")"

# A port below the ephemeral range (32768 up, where outgoing connections
# take theirs) that no socket of any state holds.
free_port() {
  local p hex
  for _ in $(seq 1 100); do
    p=$((10000 + RANDOM % 22000))
    hex=$(printf ':%04X ' "$p")
    grep -qi -- "$hex" /proc/net/tcp /proc/net/tcp6 2>/dev/null && continue
    (exec 3<>/dev/tcp/127.0.0.1/$p) 2>/dev/null && continue
    echo "$p"
    return
  done
  echo 0
}
ctld_port=$(free_port)
slurmd_port=$(free_port)
[ "$slurmd_port" = "$ctld_port" ] && slurmd_port=$((ctld_port + 1))
host=$(uname -n); host=${host%%.*}
cat >"$tmp/slurm.conf" <<CONF
ClusterName=tumblertest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$tmp/munge/sock
CredType=cred/munge
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
ReturnToService=2
SchedulerType=sched/backfill
SchedulerParameters=sched_interval=1
# Finished jobs stay visible to squeue for the whole test (no slurmdbd:
# the daemon tracks with squeue and the files the jobs leave).
MinJobAge=600
KillWait=2
NodeName=$host NodeAddr=127.0.0.1 CPUs=2 RealMemory=2000 State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$tmp/slurm.conf
slurmctld -D -f "$SLURM_CONF" >"$tmp/log/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" -N "$host" >"$tmp/log/slurmd.out" 2>&1 &
pids+=($!)
up=0
deadline=$((SECONDS + 30))
while [ $SECONDS -lt $deadline ]; do
  kill -0 "${pids[1]}" 2>/dev/null || break # slurmctld died (its log says why)
  kill -0 "${pids[2]}" 2>/dev/null || break
  state=$(timeout 5 sinfo -h -N -o %t 2>/dev/null | head -1)
  [ "$state" = idle ] && { up=1; break; }
  sleep 0.2
done
if [ $up -ne 1 ]; then
  echo "--- slurmctld log" >&2; tail -15 "$tmp/log/slurmctld.log" "$tmp/log/slurmctld.out" >&2 2>/dev/null
  echo "--- slurmd log" >&2; tail -15 "$tmp/log/slurmd.log" "$tmp/log/slurmd.out" >&2 2>/dev/null
  skip "the single-node cluster did not come up (node state '${state:-none}')"
fi
# One job through it, or it is not a cluster.
probe=$(timeout 60 sbatch --parsable --wait -o "$tmp/probe.out" --mem=10M --time=1 \
  --job-name=probe --wrap 'echo ok' 2>&1)
grep -q ok "$tmp/probe.out" 2>/dev/null ||
  skip "sbatch --wrap 'echo ok' did not run on the cluster: $probe $(tail -5 "$tmp/log/slurmd.log")"
echo "cluster: slurmctld :$ctld_port, slurmd :$slurmd_port, node $host, 2 CPUs ($tmp)" >&2
export TUMBLER_SLURM_TMP=$tmp
"$@"
