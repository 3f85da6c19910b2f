#!/usr/bin/env bash
# A single-node Slurm on this machine, for tests: munged (if none answers), slurmctld and slurmd on
# localhost with a minimal config (proctrack/linuxproc, task/none: no cgroups), one node of 2 CPUs,
# one partition `debug`. Everything lives in DIR (config, state, spool, logs, pid files).
#
#   scripts/local-slurm.sh start DIR [CTLD_PORT SLURMD_PORT]   # prints `export SLURM_CONF=DIR/slurm.conf`
#   scripts/local-slurm.sh stop DIR
#
# Needs root and Debian's slurm-wlm and munge (scripts/setup.sh installs them). On failure it exits
# non-zero with the reason on stderr (the tests skip with that reason).
set -euo pipefail

die() { echo "local-slurm: $*" >&2; exit 1; }

stop() {
    local dir=$1
    for daemon in slurmd slurmctld munged; do
        local pidfile="$dir/$daemon.pid"
        if [ -f "$pidfile" ]; then
            local pid
            pid=$(cat "$pidfile")
            kill "$pid" 2>/dev/null || true
            for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
            rm -f "$pidfile"
        fi
    done
}

start_munge() {
    local dir=$1
    if munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
        return 0 # a munged already answers on the default socket
    fi
    [ -r /etc/munge/munge.key ] || die "no /etc/munge/munge.key (install munge)"
    mkdir -p /run/munge /var/log/munge /var/lib/munge
    chown munge:munge /run/munge /var/log/munge /var/lib/munge 2>/dev/null || true
    # munged refuses to run as root; Debian's package runs it as the user munge
    runuser -u munge -- munged >"$dir/munged.out" 2>&1 ||
        die "munged did not start: $(cat "$dir/munged.out")"
    cp /run/munge/munged.pid "$dir/munged.pid" # ours: `stop` ends it
    for _ in $(seq 50); do
        munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && return 0
        sleep 0.1
    done
    die "munged started but does not answer: $(cat "$dir/munged.out")"
}

write_config() {
    local dir=$1 ctld_port=$2 slurmd_port=$3
    cat >"$dir/slurm.conf" <<EOF
# minimal single-node Slurm for trainer's tests (scripts/local-slurm.sh)
ClusterName=trainer-test
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
# how long a requeued job waits before it starts again (default 120 s): short for tests. Lifting the
# wait by hand (scontrol update StartTime=now) races slurmd, which refuses the job's revoked credential.
AuthInfo=cred_expire=10
CredType=cred/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SwitchType=switch/none
MpiDefault=none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
KillWait=30
MinJobAge=3600
NodeName=localnode NodeHostname=$(hostname) NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=debug Nodes=localnode Default=YES MaxTime=INFINITE State=UP
EOF
}

start() {
    local dir=$1 ctld_port=${2:-6817} slurmd_port=${3:-6818}
    [ "$(id -u)" = 0 ] || die "needs root (slurmd runs jobs as their user)"
    for tool in munged munge unmunge slurmctld slurmd sbatch squeue scontrol; do
        command -v "$tool" >/dev/null || die "$tool not found (apt-get install slurm-wlm munge)"
    done
    mkdir -p "$dir/state" "$dir/spool"
    dir=$(cd "$dir" && pwd)
    stop "$dir"
    start_munge "$dir"
    write_config "$dir" "$ctld_port" "$slurmd_port"
    export SLURM_CONF="$dir/slurm.conf"
    slurmctld -c -f "$SLURM_CONF" >"$dir/slurmctld.out" 2>&1 ||
        die "slurmctld did not start: $(cat "$dir/slurmctld.out") $(tail -5 "$dir/slurmctld.log" 2>/dev/null)"
    slurmd -N localnode -f "$SLURM_CONF" >"$dir/slurmd.out" 2>&1 ||
        die "slurmd did not start: $(cat "$dir/slurmd.out") $(tail -5 "$dir/slurmd.log" 2>/dev/null)"
    for _ in $(seq 100); do
        if sinfo -h -N -o '%t' 2>/dev/null | grep -qx 'idle'; then
            echo "export SLURM_CONF=$SLURM_CONF"
            return 0
        fi
        sleep 0.2
    done
    die "the node did not become idle: $(sinfo -N 2>&1) $(tail -5 "$dir/slurmd.log" 2>/dev/null) $(tail -5 "$dir/slurmctld.log" 2>/dev/null)"
}

case "${1:-}" in
start) start "${2:?usage: $0 start DIR [CTLD_PORT SLURMD_PORT]}" "${3:-}" "${4:-}" ;;
stop) stop "${2:?usage: $0 stop DIR}" ;;
*) die "usage: $0 start DIR [CTLD_PORT SLURMD_PORT] | stop DIR" ;;
esac
