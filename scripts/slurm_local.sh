#!/usr/bin/env bash
# A one-node Slurm on this machine, for tests/service/test_slurm.py: Debian's slurm-wlm and
# munge, one partition "demdoe" with this machine's CPUs, accounting through slurmctld's own
# job completion records (sacct works without slurmdbd).
#
# Usage: bash scripts/slurm_local.sh start|stop|status|install
#   install: only the Debian packages (scripts/test.sh, so the suite's time is the tests')
#   DEMDOE_SLURM_DIR=DIR   state, logs and slurm.conf (default /tmp/demdoe-slurm)
# Idempotent: "start" installs what is missing and (re)starts the daemons.
set -euo pipefail

dir="${DEMDOE_SLURM_DIR:-/tmp/demdoe-slurm}"
conf="$dir/slurm.conf"
host="$(hostname -s)"
cpus="$(nproc)"
sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)

install() {
  local missing=()
  for p in slurm-wlm munge; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ "${#missing[@]}" -gt 0 ]; then
    "${sudo_cmd[@]}" apt-get update -qq
    DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends \
      "${missing[@]}" >/dev/null
  fi
}

write_conf() {
  mkdir -p "$dir/state" "$dir/spool" "$dir/log"
  local mem
  mem=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 / 2 ))
  cat > "$conf" <<CONF
ClusterName=demdoe
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SlurmctldPort=6917
SlurmdPort=6918
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
JobCompType=jobcomp/filetxt
JobCompLoc=$dir/log/jobcomp.txt
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
InactiveLimit=0
KillWait=5
MinJobAge=300
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=demdoe Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
}

start_daemons() {
  if ! pgrep -x munged >/dev/null; then
    [ -s /etc/munge/munge.key ] || "${sudo_cmd[@]}" mungekey --create >/dev/null 2>&1 || true
    "${sudo_cmd[@]}" mkdir -p /run/munge && "${sudo_cmd[@]}" chown munge:munge /run/munge
    "${sudo_cmd[@]}" -u munge /usr/sbin/munged 2>/dev/null || "${sudo_cmd[@]}" runuser -u munge -- /usr/sbin/munged
  fi
  stop_daemons
  SLURM_CONF="$conf" /usr/sbin/slurmctld -c -f "$conf"
  SLURM_CONF="$conf" /usr/sbin/slurmd -c -f "$conf"
  for _ in $(seq 1 60); do
    if SLURM_CONF="$conf" sinfo -h -o '%t' 2>/dev/null | grep -qE '^(idle|mix|alloc)'; then
      echo "$conf"
      return 0
    fi
    sleep 0.5
  done
  echo "slurm_local: the node did not come up (logs in $dir/log)" >&2
  tail -n 20 "$dir/log/slurmctld.log" "$dir/log/slurmd.log" >&2 || true
  return 1
}

stop_daemons() {
  for pidfile in "$dir/slurmd.pid" "$dir/slurmctld.pid"; do
    if [ -s "$pidfile" ]; then
      kill "$(cat "$pidfile")" 2>/dev/null || true
      for _ in $(seq 1 20); do kill -0 "$(cat "$pidfile")" 2>/dev/null || break; sleep 0.25; done
      rm -f "$pidfile"
    fi
  done
}

case "${1:-start}" in
  start) install; write_conf; start_daemons ;;
  stop) stop_daemons ;;
  status) SLURM_CONF="$conf" sinfo ;;
  install) install ;;
  *) echo "usage: slurm_local.sh start|stop|status|install" >&2; exit 2 ;;
esac
