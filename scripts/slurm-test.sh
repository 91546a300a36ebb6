#!/usr/bin/env bash
# End-to-end test of `cargo xtask sweep --emit-slurm` on a real single-node SLURM cluster
# (slurmctld + slurmd + munge from Debian's packages), started and stopped by this script.
# It changes the machine it runs on, so it runs only when asked: FLOC_SLURM_TEST=1 in the
# environment (.ci/run sets it under CI, CI=true). Then, as root, it installs slurmctld,
# slurmd, slurm-client and munge with apt-get if missing, writes /etc/slurm/slurm.conf and a
# munge key (/etc/munge/munge.key, if there is none), creates SLURM's spool and log folders,
# and starts munged, slurmctld and slurmd, stopping any slurmctld or slurmd already running
# and both again at its end. Run it only on a machine or container where that is fine.
#
# What it checks: the emitted script submits a job array (one task per shard) and a merge job
# that waits for it; every task finishes; the merged tables equal those of the same grid run
# unsharded on this machine, and the maps (SVG + PNG) exist.
set -euo pipefail
cd "$(dirname "$0")/.."
REPO=$(pwd)
WORK=${SLURM_TEST_DIR:-$REPO/target/slurm-test}
GRID=(--re 1.5,15 --ad 6e-5,6e-3 --time 0.004)

log() { echo "slurm-test: $*"; }

if [ "${FLOC_SLURM_TEST:-}" != 1 ]; then
    log "not run: it installs SLURM and munge, rewrites /etc/slurm/slurm.conf and starts and stops"
    log "SLURM's daemons on this machine (see the top of $0); FLOC_SLURM_TEST=1 runs it"
    exit 2
fi
if [ "$(id -u)" != 0 ]; then
    log "needs root (it installs packages and runs SLURM's daemons)"
    exit 2
fi

if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null; then
    log "installing slurmctld, slurmd, slurm-client and munge from Debian"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >/dev/null
    apt-get install -y -qq slurmctld slurmd slurm-client munge >/dev/null
fi

host=$(hostname -s)
cpus=$(nproc)
mem=$(awk '/MemTotal/ {print int($2 / 1024 * 0.8)}' /proc/meminfo)
mkdir -p /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm /run/munge /var/lib/munge /var/log/munge
cat > /etc/slurm/slurm.conf <<CONF
ClusterName=floc-test
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
NodeName=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF

# munge: a key, then the daemon as its own user.
if [ ! -s /etc/munge/munge.key ]; then
    if command -v mungekey >/dev/null; then mungekey --create --force >/dev/null; else
        dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none; fi
fi
chown -R munge:munge /etc/munge /run/munge /var/lib/munge /var/log/munge
chmod 0400 /etc/munge/munge.key
pgrep -x munged >/dev/null || runuser -u munge -- /usr/sbin/munged

cleanup() {
    scontrol shutdown >/dev/null 2>&1 || true
    sleep 1
    pkill -x slurmd 2>/dev/null || true
    pkill -x slurmctld 2>/dev/null || true
}
trap cleanup EXIT
pkill -x slurmd 2>/dev/null || true
pkill -x slurmctld 2>/dev/null || true
sleep 1
slurmctld -i
slurmd
for _ in $(seq 60); do
    state=$(sinfo -h -o %t 2>/dev/null || true)
    [ "$state" = idle ] && break
    sleep 1
done
[ "$state" = idle ] || { log "the node never became idle (state '$state')"; tail -20 /var/log/slurm/*.log; exit 1; }
log "single-node cluster up: $(sinfo -h -o '%P %D %c %t')"

rm -rf "$WORK"
mkdir -p "$WORK"
cargo xtask sweep "${GRID[@]}" --shards 2 --out "$WORK/cluster" --emit-slurm "$WORK/sweep.sbatch"
bash "$WORK/sweep.sbatch"
# Wait for the array and the merge to leave the queue.
for _ in $(seq 900); do
    [ -z "$(squeue -h -o %i)" ] && break
    sleep 2
done
[ -z "$(squeue -h -o %i)" ] || { log "jobs still queued after 30 min"; squeue; exit 1; }
for f in "$WORK"/cluster/slurm/*.out; do log "--- $(basename "$f")"; tail -3 "$f"; done
test -s "$WORK/cluster/index.md" || { log "the merge job wrote no index.md"; exit 1; }
ls "$WORK"/cluster/shard-1/cases "$WORK"/cluster/shard-2/cases >/dev/null

# The same grid unsharded, here: the tables must be identical.
cargo xtask sweep "${GRID[@]}" --out "$WORK/local" >/dev/null
for t in "$WORK"/local/tables/*.csv; do
    cmp "$t" "$WORK/cluster/tables/$(basename "$t")" || { log "$(basename "$t") differs"; exit 1; }
done
test -s "$WORK/cluster/tables/jkr-a4.2-map.png"
test -s "$WORK/cluster/tables/jkr-a4.2-map.svg"
log "PASS: job array of 2 shards → merge → tables equal to the unsharded sweep, maps written"
