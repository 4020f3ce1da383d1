#!/usr/bin/env bash
# A single-node SLURM cluster on this machine, for the SLURM test (scripts/test_slurm.sh).
#   bash scripts/slurm_cluster.sh start    install Debian's slurm + munge if missing, write
#                                          /etc/slurm/slurm.conf, start munged, slurmctld, slurmd
#   bash scripts/slurm_cluster.sh stop     stop each daemon by its recorded PID (TERM, then KILL)
# Needs root and no systemd. State (PIDs, logs) in $SLURM_TEST_STATE (default /tmp/sixdof-slurm).
set -euo pipefail
STATE=${SLURM_TEST_STATE:-/tmp/sixdof-slurm}
PKGS="slurmctld slurmd slurm-client munge"

stop_pid() {  # name pidfile
  local name=$1 file=$2 pid
  [ -f "$file" ] || return 0
  pid=$(cat "$file")
  if kill -0 "$pid" 2>/dev/null; then
    kill -TERM "$pid" 2>/dev/null || true
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
    if kill -0 "$pid" 2>/dev/null; then
      echo "slurm_cluster: $name ($pid) ignored TERM; KILL" >&2
      kill -KILL "$pid" 2>/dev/null || true
    fi
  fi
  rm -f "$file"
  echo "slurm_cluster: stopped $name ($pid)"
}

stop() {
  stop_pid slurmd "$STATE/slurmd.pid"
  stop_pid slurmctld "$STATE/slurmctld.pid"
  stop_pid munged "$STATE/munged.pid"
}

start() {
  [ "$(id -u)" = 0 ] || { echo "slurm_cluster: needs root (it installs packages and starts daemons)" >&2; exit 1; }
  missing=""
  for p in $PKGS; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
  done
  if [ -n "$missing" ]; then
    echo "slurm_cluster: installing$missing"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $missing >/dev/null
  fi
  mkdir -p "$STATE" /etc/slurm /var/spool/slurmctld /var/spool/slurmd /run/munge /var/log/munge /var/lib/munge
  [ -s /etc/munge/munge.key ] || { dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none; }
  chown munge:munge /etc/munge/munge.key /run/munge /var/log/munge /var/lib/munge
  chmod 0400 /etc/munge/munge.key
  host=$(hostname -s)
  mem_mb=$(awk '/MemTotal/ {print int($2 / 1024 * 0.8)}' /proc/meminfo)
  cpus=$(nproc)
  cat > /etc/slurm/slurm.conf <<CONF
ClusterName=sixdof
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
AuthType=auth/munge
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=$STATE/slurmctld.daemon.pid
SlurmdPidFile=$STATE/slurmd.daemon.pid
SlurmctldLogFile=$STATE/slurmctld.log
SlurmdLogFile=$STATE/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=main Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
  runuser -u munge -- /usr/sbin/munged --pid-file=/run/munge/munged.pid
  for _ in $(seq 50); do [ -s /run/munge/munged.pid ] && break; sleep 0.1; done
  cp /run/munge/munged.pid "$STATE/munged.pid"
  /usr/sbin/slurmctld -D >"$STATE/slurmctld.out" 2>&1 &
  echo $! > "$STATE/slurmctld.pid"
  sleep 1
  /usr/sbin/slurmd -D >"$STATE/slurmd.out" 2>&1 &
  echo $! > "$STATE/slurmd.pid"
  for _ in $(seq 120); do
    if sinfo -h -o %T 2>/dev/null | grep -q idle; then
      echo "slurm_cluster: node $host idle ($cpus CPUs, ${mem_mb} MB)"
      return 0
    fi
    sleep 0.5
  done
  echo "slurm_cluster: the node did not come up; logs in $STATE" >&2
  tail -20 "$STATE"/slurmctld.out "$STATE"/slurmd.out >&2 || true
  stop
  exit 1
}

case "${1:-}" in
  start) start ;;
  stop) stop ;;
  *) echo "usage: $0 start|stop" >&2; exit 2 ;;
esac
