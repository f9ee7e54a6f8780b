#!/usr/bin/env bash
# Starts a single-node Slurm cluster on this machine (slurmctld and slurmd,
# 2 CPUs, one partition `debug`) for the Slurm test, as root.
# Needs Debian's `slurm-wlm` and `munge`. Does nothing when a controller
# already answers and the node is up. Logs go to /var/log/slurm/.
set -euo pipefail

if [ "$(id -u)" != 0 ]; then
  echo "tests/slurm/start.sh: must run as root (it starts munged, slurmctld and slurmd)" >&2
  exit 1
fi
for p in munged slurmctld slurmd sbatch sinfo; do
  command -v "$p" >/dev/null || { echo "tests/slurm/start.sh: $p not found: apt-get install slurm-wlm munge" >&2; exit 1; }
done

node_up() { sinfo -h -N -o '%T' 2>/dev/null | grep -Eq '^(idle|mixed|allocated)'; }
if scontrol ping >/dev/null 2>&1 && node_up; then
  exit 0
fi

# munge: a key (the package makes one; a bare machine may lack it) and the daemon.
mkdir -p /etc/munge /var/lib/munge /var/log/munge /run/munge
if [ ! -s /etc/munge/munge.key ]; then
  dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
fi
chown -R munge:munge /etc/munge /var/lib/munge /var/log/munge /run/munge
chmod 0700 /etc/munge /var/lib/munge /var/log/munge
chmod 0755 /run/munge
chmod 0400 /etc/munge/munge.key
if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
  runuser -u munge -- munged
  for _ in $(seq 50); do munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && break; sleep 0.1; done
fi

# slurm.conf: this host as controller and as the one node, with 2 CPUs (or
# the one there is), reached at 127.0.0.1; processes tracked without cgroups
# (containers and CI machines often have none to delegate).
host=$(hostname -s)
cpus=$(nproc)
[ "$cpus" -gt 2 ] && cpus=2
mkdir -p /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm /run/slurm
cat > /etc/slurm/slurm.conf <<CONF
ClusterName=sootpath-test
SlurmctldHost=${host}(127.0.0.1)
SlurmUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
ReturnToService=2
MpiDefault=none
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurm/slurmctld.pid
SlurmdPidFile=/run/slurm/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
MinJobAge=300
NodeName=${host} NodeAddr=127.0.0.1 CPUs=${cpus} State=UNKNOWN
PartitionName=debug Nodes=${host} Default=YES MaxTime=INFINITE State=UP
CONF

# A cold start (-c): no jobs or node states of an earlier controller.
pgrep -x slurmctld >/dev/null || slurmctld -c
pgrep -x slurmd >/dev/null || slurmd
for _ in $(seq 100); do
  if scontrol ping >/dev/null 2>&1 && node_up; then
    exit 0
  fi
  # A node left down by an earlier start is brought back.
  scontrol update nodename="$host" state=resume >/dev/null 2>&1 || true
  sleep 0.2
done
echo "tests/slurm/start.sh: Slurm did not come up in 20 s; see /var/log/slurm/slurmctld.log and slurmd.log:" >&2
tail -n 20 /var/log/slurm/slurmctld.log /var/log/slurm/slurmd.log >&2 || true
exit 1
