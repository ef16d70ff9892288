#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for the tests labelled `slurm` (docs/study.md).
#   scripts/slurm-local.sh start    install slurm-wlm + munge if missing, write the config,
#                                   start munged, slurmctld and slurmd; prints SLURM_CONF=...
#   scripts/slurm-local.sh stop     stop the three daemons by their pid files
#   scripts/slurm-local.sh status   sinfo of the local cluster
# Everything lives under $HEADWARP_SLURM_DIR (default /tmp/headwarp-slurm): slurm.conf, the
# munge key, state, spool, logs and pid files. Commands find the cluster through
# SLURM_CONF=$HEADWARP_SLURM_DIR/slurm.conf. No accounting; the daemons and the jobs run as
# the calling user (root in CI), which is what SlurmUser=root means for a test cluster.
# $HEADWARP_SLURM_MAX_ARRAY_SIZE sets MaxArraySize (default 1001, Slurm's own default).
# Idempotent: `start` on a running cluster leaves it running.
set -euo pipefail

dir="${HEADWARP_SLURM_DIR:-/tmp/headwarp-slurm}"
conf="$dir/slurm.conf"
user="$(id -un)"

install_packages() {
  local missing=()
  for p in slurm-wlm munge; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep >/dev/null "install ok installed"; then
      missing+=("$p")
    fi
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  local sudo=""
  if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
  echo "slurm-local: installing ${missing[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  # The packages' own services are not wanted: this script runs the daemons itself.
  $sudo apt-get update -qq
  $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
}

running() {  # running PIDFILE: the process named in the pid file is alive
  [ -s "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null
}

write_config() {
  mkdir -p "$dir/state" "$dir/spool" "$dir/munge/run" "$dir/munge/lib" "$dir/munge/log"
  chmod 700 "$dir/munge" "$dir/munge/lib" "$dir/munge/log"
  chmod 755 "$dir/munge/run"
  if [ ! -s "$dir/munge/munge.key" ]; then
    head -c 1024 /dev/urandom >"$dir/munge/munge.key"
    chmod 400 "$dir/munge/munge.key"
  fi
  # The node as slurmd sees it (CPUs, sockets, cores, threads, memory).
  local node
  node="$(slurmd -C | head -n 1 | sed -e 's/^NodeName=[^ ]*/NodeName=localhost/' \
    -e 's/RealMemory=\([0-9]*\)/RealMemory=\1/')"
  cat >"$conf.part" <<EOF
# Written by scripts/slurm-local.sh: a one-node test cluster on localhost.
ClusterName=headwarp-local
SlurmctldHost=localhost
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/munge
AuthInfo=socket=$dir/munge/run/munge.socket.2
CredType=cred/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
SlurmctldPort=6817
SlurmdPort=6818
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MaxArraySize=${HEADWARP_SLURM_MAX_ARRAY_SIZE:-1001}
$node
PartitionName=local Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
  mv "$conf.part" "$conf"
}

start() {
  install_packages
  export SLURM_CONF="$conf"
  if ! running "$dir/munged.pid"; then
    write_config
    munged --key-file="$dir/munge/munge.key" --socket="$dir/munge/run/munge.socket.2" \
      --pid-file="$dir/munged.pid" --log-file="$dir/munge/log/munged.log" \
      --seed-file="$dir/munge/lib/munged.seed" --force
  fi
  [ -s "$conf" ] || write_config
  running "$dir/slurmctld.pid" || slurmctld -f "$conf"
  running "$dir/slurmd.pid" || slurmd -f "$conf"
  # Wait until the node takes jobs.
  local i
  for i in $(seq 1 60); do
    if sinfo -h -o %T 2>/dev/null | grep -E >/dev/null '^(idle|mixed|allocated)'; then
      echo "SLURM_CONF=$conf"
      return 0
    fi
    sleep 1
  done
  echo "slurm-local: the node did not come up; see $dir/slurmctld.log and $dir/slurmd.log" >&2
  sinfo >&2 || true
  return 1
}

stop() {
  local name pidfile pid i
  for name in slurmd slurmctld munged; do
    pidfile="$dir/$name.pid"
    running "$pidfile" || continue
    pid="$(cat "$pidfile")"
    kill "$pid"
    for i in $(seq 1 30); do
      kill -0 "$pid" 2>/dev/null || break
      sleep 0.5
    done
    rm -f "$pidfile"
  done
}

case "${1:-}" in
  start) start ;;
  stop) stop ;;
  status) SLURM_CONF="$conf" sinfo ;;
  *)
    echo "usage: $0 start|stop|status" >&2
    exit 1
    ;;
esac
