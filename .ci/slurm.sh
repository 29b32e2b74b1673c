#!/usr/bin/env bash
# CI: a real single-node Slurm cluster on loopback; a sweep run on it as a job array, and
# a model fit run on it as a chain of job arrays (one per generation) and driver jobs.
#
#   .ci/slurm.sh [path/to/brids]
#
# As root, without systemd: installs Debian's slurm-wlm and munge if absent, writes a
# slurm.conf under $BRIDS_SLURM_DIR (default: a new temporary directory; /etc/slurm is not
# touched, every client finds the config through SLURM_CONF), starts munged, slurmctld and
# slurmd in the background, and stops them by their process ids on exit. Then: plans a
# small sweep in 4 shards, makes shard 2 fail (a directory stands where its file goes),
# submits the array, finds shard 2 failed from the sweep's own files, resubmits only it,
# merges, and checks the merged files are byte-identical to a local run of the same sweep
# in 1 shard (docs/SWEEPS.md). Then submits a small `brids model fit --slurm`, checks
# that a second submission is refused while its jobs are queued, waits for the chain of
# arrays and drivers to write the fit's files, and checks them byte-identical to the same
# fit run here (docs/MODEL.md, "A fit on Slurm"). The recipe followed is ../shared/slurm
# (single-node Slurm).
set -euo pipefail
cd "$(dirname "$0")/.."
BRIDS=$(realpath "${1:-target/release/brids}")
D=${BRIDS_SLURM_DIR:-$(mktemp -d /tmp/brids-slurm.XXXXXX)}
D=$(realpath "$D")
chmod 755 "$D"  # munged (the munge user) must reach its directory inside
export SLURM_CONF=$D/etc/slurm.conf
export BRIDS_ROOT=$PWD
# Ports of our own (not Slurm's 6817/6818), so another cluster on the machine is left alone.
CTLD_PORT=${BRIDS_SLURMCTLD_PORT:-6917}
SLURMD_PORT=${BRIDS_SLURMD_PORT:-6918}
HOST=$(hostname -s)

command -v slurmctld >/dev/null && command -v munged >/dev/null || {
  apt-get update
  DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends slurm-wlm munge
}

write_conf() {
  mkdir -p "$D"/{etc,state,spool,log,run,munge}
  local ncpu mem_mb
  ncpu=$(nproc)
  mem_mb=$(( $(awk '/MemTotal/{print int($2/1024)}' /proc/meminfo) - 1024 ))
  cat > "$SLURM_CONF" <<CONF
ClusterName=brids-ci
SlurmctldHost=$HOST(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$D/munge/munge.socket
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
StateSaveLocation=$D/state
SlurmdSpoolDir=$D/spool
SlurmctldPidFile=$D/run/slurmctld.pid
SlurmdPidFile=$D/run/slurmd.pid
SlurmctldLogFile=$D/log/slurmctld.log
SlurmdLogFile=$D/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
MpiDefault=none
SwitchType=switch/none
ReturnToService=2
MailProg=/bin/true
MinJobAge=10
SchedulerParameters=batch_sched_delay=0,sched_min_interval=0
NodeName=$HOST NodeAddr=127.0.0.1 CPUs=$ncpu RealMemory=$mem_mb State=UNKNOWN
PartitionName=ci Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
}

start() {
  write_conf
  if [ ! -s /etc/munge/munge.key ]; then
    mungekey --create --keyfile=/etc/munge/munge.key
    chown munge:munge /etc/munge/munge.key
    chmod 600 /etc/munge/munge.key
  fi
  # munged runs as the munge user and must own the directory it logs into.
  chown munge:munge "$D/munge"
  chmod 755 "$D/munge"
  install -d -o munge -g munge /var/lib/munge /var/log/munge
  runuser -u munge -- /usr/sbin/munged --socket="$D/munge/munge.socket" \
    --pid-file="$D/munge/munged.pid" --log-file="$D/munge/munged.log" \
    --seed-file="$D/munge/munged.seed"
  for _ in $(seq 50); do [ -S "$D/munge/munge.socket" ] && break; sleep 0.1; done
  # Foreground daemons, backgrounded here so that we hold their process ids; -c: an
  # empty queue.
  slurmctld -D -c -f "$SLURM_CONF" > "$D/log/slurmctld.stdout" 2>&1 &
  echo $! > "$D/run/slurmctld.bgpid"
  slurmd -D -f "$SLURM_CONF" > "$D/log/slurmd.stdout" 2>&1 &
  echo $! > "$D/run/slurmd.bgpid"
  local st=""
  for _ in $(seq 300); do
    st=$(sinfo -h -N -o '%T' 2>/dev/null | head -1 || true)
    [ "$st" = idle ] && break
    sleep 0.1
  done
  [ "$st" = idle ] || { echo "slurm node not idle: $st"; tail -n 30 "$D"/log/*; exit 1; }
  echo "slurm up: node $HOST idle, config $SLURM_CONF"
}

stop() {
  for f in slurmd slurmctld; do
    [ -f "$D/run/$f.bgpid" ] && kill "$(cat "$D/run/$f.bgpid")" 2>/dev/null || true
  done
  for f in slurmd slurmctld; do
    if [ -f "$D/run/$f.bgpid" ]; then
      for _ in $(seq 50); do kill -0 "$(cat "$D/run/$f.bgpid")" 2>/dev/null || break; sleep 0.1; done
      rm -f "$D/run/$f.bgpid"
    fi
  done
  if [ -f "$D/munge/munged.pid" ]; then
    kill "$(cat "$D/munge/munged.pid")" 2>/dev/null || true
    rm -f "$D/munge/munged.pid"
  fi
  echo "slurm stopped (logs in $D/log)"
}

# Block until job $1 has no pending or running task (squeue polling is faster than
# sbatch --wait).
wait_job() {
  local end=$(( $(date +%s) + 300 ))
  while squeue -h -j "$1" 2>/dev/null | grep -q .; do
    [ "$(date +%s)" -lt "$end" ] || { echo "timeout waiting for job $1"; scancel "$1"; return 1; }
    sleep 0.5
  done
}

submit() {  # submit the sweep's missing shards; wait for the job
  local out jid
  out=$("$BRIDS" sweep submit "$1" --slurm --cpus-per-task 1)
  echo "$out"
  jid=$(echo "$out" | sed -n 's/^submitted job \([0-9]*\).*/\1/p' | head -1)
  [ -n "$jid" ] || { echo "FAIL: no job id"; exit 1; }
  wait_job "$jid"
}

start
trap stop EXIT

cat > "$D/sweep.toml" <<'SWEEP'
[sweep]
presets = ["A", "B"]
seeds = 3
seed = 11
set = ["experiment.episodes=4"]

[grid]
"learner.epsilon.start" = [0.1, 0.3]
"learner.alpha.floor" = [0.4, 0.6]

[[compare]]
a = "A"
b = "B"
SWEEP

S=$D/on-slurm
"$BRIDS" sweep plan "$D/sweep.toml" --out "$S" --shards 4
# Shard 2 fails: a directory stands where its file must go, so its rename fails.
mkdir -p "$S/shards/00002.json"
submit "$S"
"$BRIDS" sweep status "$S"
missing=$("$BRIDS" sweep missing "$S")
[ "$missing" = 2 ] || { echo "FAIL: expected shard 2 to be missing, got '$missing'"; exit 1; }
rmdir "$S/shards/00002.json"
submit "$S"
"$BRIDS" sweep status "$S"
[ -z "$("$BRIDS" sweep missing "$S")" ] || { echo "FAIL: shards still missing"; exit 1; }
"$BRIDS" sweep merge "$S" > /dev/null

L=$D/local
"$BRIDS" sweep plan "$D/sweep.toml" --out "$L" --shards 1
"$BRIDS" sweep run "$L"
"$BRIDS" sweep merge "$L" > /dev/null
for f in sweep.csv sweep.json report.md sweep.svg sweep-heatmap.svg; do
  cmp "$S/$f" "$L/$f" || { echo "FAIL: $f differs between Slurm and local"; exit 1; }
done
echo "PASS: Slurm job array (shard 2 failed, resubmitted alone) merges byte-identical to a local run"

# A fit on Slurm: each generation's batches a job array, a driver job after each.
FIT=(model fit --data data/paper --experiment A --fit sim.beetle.follow_gain_per_s
     --fit sim.beetle.motivated_prob --population 12 --budget 120 --generations 4 --seed 5 --quiet)
F=$D/fit-on-slurm
"$BRIDS" "${FIT[@]}" --out "$F" --slurm --cpus-per-task 1
if "$BRIDS" "${FIT[@]}" --out "$F" --slurm --cpus-per-task 1 2> "$D/again.err"; then
  echo "FAIL: a second submission of a running fit was not refused"; exit 1
fi
grep -q "running on Slurm already" "$D/again.err" || { cat "$D/again.err"; exit 1; }
end=$(( $(date +%s) + 600 )); idle=0
until [ -f "$F/summary.json" ]; do
  [ "$(date +%s)" -lt "$end" ] || { echo "FAIL: the fit on Slurm did not finish"; exit 1; }
  # Nothing queued three polls running and no summary: the chain broke.
  if squeue -h | grep -q .; then idle=0; else idle=$((idle + 1)); fi
  [ "$idle" -lt 3 ] || { echo "FAIL: the fit's jobs ended without its files"; tail -n 20 "$F"/slurm/*.log; exit 1; }
  sleep 1
done
ls "$F/slurm"
"$BRIDS" "${FIT[@]}" --out "$D/fit-local" > /dev/null
for f in posterior.csv summary.json beetle.toml pairplot.svg; do
  cmp "$F/$f" "$D/fit-local/$f" || { echo "FAIL: $f differs between Slurm and local"; exit 1; }
done
echo "PASS: a fit on Slurm ($(ls "$F"/slurm/driver-*.log | wc -l) driver jobs) writes byte-identical files to a local fit"
