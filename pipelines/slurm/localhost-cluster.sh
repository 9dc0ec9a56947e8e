#!/usr/bin/env bash
# localhost-cluster.sh start|stop DIR — a one-node Slurm cluster on this machine, entirely
# inside DIR (config, munge key and socket, state, spool, logs), for the test suite and for
# trying the array scripts without a cluster (docs/cluster.md). Needs Debian's slurm-wlm and
# munge (scripts/setup.sh); no systemd, nothing under /etc or /run is used.
#
#   eval "$(localhost-cluster.sh start /tmp/c)"   # prints export SLURM_CONF=/tmp/c/slurm.conf
#   sbatch ...; squeue ...
#   localhost-cluster.sh stop /tmp/c              # cancels the jobs, stops the daemons it started
#
# The ports are chosen at random among free ones (several clusters can run side by side); the
# node is this host with all its cores, one partition "local". Exit: 0, 2 usage or not
# installed, 5 a daemon did not start (its log is printed).
set -euo pipefail
PROG=${0##*/}
die() { local code=$1; shift; echo "$PROG: error: $*" >&2; exit "$code"; }

need_programs() {
  local p
  for p in munged slurmctld slurmd sbatch squeue scontrol scancel sinfo; do
    command -v "$p" >/dev/null || PATH=$PATH:/usr/sbin command -v "$p" >/dev/null ||
      die 2 "$p not found: install slurm-wlm and munge (scripts/setup.sh)"
  done
}

start_munge() {
  mkdir -p "$DIR/munge"
  chmod 700 "$DIR/munge"
  dd if=/dev/urandom of="$DIR/munge/munge.key" bs=1024 count=1 status=none
  chmod 400 "$DIR/munge/munge.key"
  munged --force --socket="$DIR/munge/socket" --key-file="$DIR/munge/munge.key" \
    --log-file="$DIR/munge/munged.log" --pid-file="$DIR/munge/munged.pid" --seed-file="$DIR/munge/munged.seed" ||
    { cat "$DIR/munge/munged.log" >&2; die 5 "munged did not start"; }
}

free_port() {
  local p
  while :; do
    p=$((20000 + RANDOM % 40000))
    ss -Htln "sport = :$p" 2>/dev/null | grep -q . || { echo "$p"; return; }
  done
}

write_conf() {
  local host user
  host=$(hostname -s) user=$(id -un)
  mkdir -p "$DIR/state" "$DIR/spool" "$DIR/log"
  cat > "$DIR/slurm.conf" <<EOF
# A one-node cluster for tests, written by $PROG.
ClusterName=wmlocal
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/munge
AuthInfo=socket=$DIR/munge/socket
CredType=cred/munge
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/slurmctld.pid
SlurmdPidFile=$DIR/slurmd.pid
SlurmctldLogFile=$DIR/log/slurmctld.log
SlurmdLogFile=$DIR/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/builtin
SchedulerParameters=sched_interval=1
MpiDefault=none
ReturnToService=2
KillWait=5
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
}

# Waits up to $1 seconds for the node to be idle.
wait_idle() {
  local i
  for ((i = 0; i < $1 * 5; i++)); do
    [[ $(sinfo -h -o %t 2>/dev/null) == idle ]] && return 0
    sleep 0.2
  done
  return 1
}

start() {
  need_programs
  mkdir -p "$DIR"
  DIR=$(cd "$DIR" && pwd)
  [[ ! -e $DIR/slurm.conf ]] || die 2 "$DIR already holds a cluster (stop it first)"
  start_munge
  export SLURM_CONF=$DIR/slurm.conf
  local attempt
  for attempt in 1 2 3; do
    write_conf
    slurmctld -f "$DIR/slurm.conf" -i && slurmd -f "$DIR/slurm.conf" && wait_idle 30 && {
      echo "export SLURM_CONF=$DIR/slurm.conf"
      return 0
    }
    echo "$PROG: attempt $attempt: the cluster did not come up" >&2
    stop_daemons
    rm -f "$DIR/slurm.conf"
  done
  tail -n 20 "$DIR"/log/*.log >&2 || true
  die 5 "slurmctld/slurmd did not start (logs in $DIR/log)"
}

# The pid in pid file $1 when that process is one of this cluster's (its command line names DIR).
our_pid() {
  local pid
  [[ -f $1 ]] && read -r pid < "$1" && [[ $pid =~ ^[0-9]+$ ]] || return 1
  tr '\0' ' ' < "/proc/$pid/cmdline" 2>/dev/null | grep -qF -- "$DIR/" || return 1
  echo "$pid"
}

# Waits for process $1 to end: 5 s, then TERM, 5 s more, then KILL. Only that pid is signalled.
end_pid() {
  local pid=$1 i
  [[ -n $pid ]] || return 0
  for ((i = 0; i < 100; i++)); do
    kill -0 "$pid" 2>/dev/null || return 0
    ((i != 50)) || kill -TERM "$pid" 2>/dev/null || true
    sleep 0.1
  done
  kill -KILL "$pid" 2>/dev/null || true
}

stop_daemons() {
  local ctld slurmd
  ctld=$(our_pid "$DIR/slurmctld.pid") || ctld=""
  slurmd=$(our_pid "$DIR/slurmd.pid") || slurmd=""
  [[ -z $ctld ]] || scontrol shutdown >/dev/null 2>&1 || true
  end_pid "$slurmd"
  end_pid "$ctld"
}

stop() {
  DIR=$(cd "$DIR" 2>/dev/null && pwd) || return 0
  export SLURM_CONF=$DIR/slurm.conf
  # Only while its controller runs: client commands wait for a controller that is gone.
  if [[ -f $SLURM_CONF ]] && our_pid "$DIR/slurmctld.pid" > /dev/null; then
    # Cancel every job, and wait (10 s at most) for them to be gone before the daemons stop.
    local ids i
    ids=$(squeue -h -o %A 2>/dev/null || true)
    [[ -z $ids ]] || scancel $ids 2>/dev/null || true
    for ((i = 0; i < 50; i++)); do [[ -z $(squeue -h -o %A -t running,completing 2>/dev/null) ]] && break; sleep 0.2; done
  fi
  stop_daemons
  local munge
  munge=$(our_pid "$DIR/munge/munged.pid") || return 0
  munged -s --socket="$DIR/munge/socket" >/dev/null 2>&1 || true
  end_pid "$munge"
}

[[ $# -eq 2 ]] || die 2 "usage: $PROG start|stop DIR"
DIR=$2
case $1 in
  start) start ;;
  stop) stop ;;
  *) die 2 "usage: $PROG start|stop DIR" ;;
esac
