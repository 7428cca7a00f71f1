#!/usr/bin/env bash
# Runs an emitted sweep (grainlab sweep PLAN --emit slurm) on a throw-away single-node Slurm (Debian 12
# slurmctld + slurmd, auth/none, test-local ports, state and spool under a temp dir), then stops the daemons.
# Needs root (slurmd) and: apt-get install --no-install-recommends slurmctld slurmd slurm-client.
# Usage: scripts/slurm-local-test.sh SWEEP_DIR   (a directory with submit.sh written by --emit slurm)
set -euo pipefail
sweep=$(realpath "$1")
work=$(mktemp -d /tmp/grainlab-slurm.XXXXXX)
host=$(hostname -s)
mkdir -p "$work"/{state,spool,log}
cat > "$work/slurm.conf" <<CONF
ClusterName=grainlab-local
SlurmctldHost=$host
SlurmctldPort=16817
SlurmdPort=16818
AuthType=auth/none
CredType=cred/none
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
ProctrackType=proctrack/pgid
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
NodeName=$host CPUs=$(nproc) State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$work/slurm.conf"
slurmctld -D -f "$SLURM_CONF" > "$work/log/ctld.out" 2>&1 &
ctld=$!
slurmd -D -f "$SLURM_CONF" > "$work/log/d.out" 2>&1 &
d=$!
trap 'kill $d $ctld 2>/dev/null; wait $d $ctld 2>/dev/null || true' EXIT
for _ in $(seq 30); do sinfo -h -o %t 2>/dev/null | grep -q idle && break; sleep 1; done
bash "$sweep/submit.sh"
for _ in $(seq 600); do [ -z "$(squeue -h)" ] && break; sleep 2; done
sacct_state=$(squeue -h | wc -l)
echo "slurm-local-test: queue empty ($sacct_state left); collect.tsv:"
cat "$sweep/collect.tsv"
