#!/usr/bin/env bash
# A one-node Slurm cluster for arlpipe's tests, from Debian's slurm-wlm and munge, run as root.
#
#   scripts/slurm-test-cluster.sh up   DIR   # install (if missing), configure and start; prints `export SLURM_CONF=…`
#   scripts/slurm-test-cluster.sh down DIR   # stop the daemons (DIR is left for its logs)
#
# Everything lives under DIR: the munge key and socket, slurm.conf, state, spool and logs, so
# nothing outside it is touched and two clusters never share state. The node is described
# with this machine's real CPUs and memory (`slurmd -C`). Accounting: no slurmdbd; finished
# jobs are written by jobcomp/filetxt, which `sacct -c` reads.
set -euo pipefail

cmd=${1:?usage: slurm-test-cluster.sh up|down DIR}
dir=$(realpath -m "${2:?usage: slurm-test-cluster.sh up|down DIR}")
port_base=${SLURM_TEST_PORT:-16817}

install() {
    if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
        export DEBIAN_FRONTEND=noninteractive
        apt-get update -qq
        apt-get install -y -qq slurm-wlm munge >/dev/null
    fi
}

stop_pid() {
    local f=$1
    if [ -f "$f" ]; then
        local pid
        pid=$(cat "$f")
        kill "$pid" 2>/dev/null || true
        for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        kill -9 "$pid" 2>/dev/null || true
        rm -f "$f"
    fi
}

down() {
    stop_pid "$dir/slurmd.pid"
    stop_pid "$dir/slurmctld.pid"
    stop_pid "$dir/munge/munged.pid"
}

up() {
    install
    down
    mkdir -p "$dir"/{munge,state,spool,log}
    chmod 0755 "$dir" "$dir/munge"
    if [ ! -f "$dir/munge/munge.key" ]; then
        dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none
    fi
    chown root:root "$dir/munge/munge.key"
    chmod 0400 "$dir/munge/munge.key"
    munged --force \
        --socket="$dir/munge/munge.socket" \
        --key-file="$dir/munge/munge.key" \
        --pid-file="$dir/munge/munged.pid" \
        --log-file="$dir/munge/munged.log" \
        --seed-file="$dir/munge/munged.seed"

    local host node
    host=$(hostname -s)
    # `slurmd -C` prints "NodeName=… CPUs=… RealMemory=…" for this machine; keep the real
    # numbers but leave 512 MB of memory to the system.
    node=$(slurmd -C | head -n 1)
    local cpus mem
    cpus=$(sed -n 's/.*CPUs=\([0-9]*\).*/\1/p' <<<"$node")
    mem=$(sed -n 's/.*RealMemory=\([0-9]*\).*/\1/p' <<<"$node")
    mem=$((mem > 1024 ? mem - 512 : mem))

    cat >"$dir/slurm.conf" <<CONF
ClusterName=arlpipe-test
SlurmctldHost=$host
SlurmctldPort=$port_base
SlurmdPort=$((port_base + 1))
AuthType=auth/munge
AuthInfo=socket=$dir/munge/munge.socket
CredType=cred/munge
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
DefMemPerCPU=1024
ReturnToService=2
MaxArraySize=1001
JobCompType=jobcomp/filetxt
JobCompLoc=$dir/log/jobcomp.txt
JobAcctGatherType=jobacct_gather/none
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
MinJobAge=300
KillWait=5
NodeName=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
    export SLURM_CONF="$dir/slurm.conf"
    slurmctld -i
    slurmd
    # Wait until the node takes jobs.
    for _ in $(seq 100); do
        if sinfo -h -o '%T' 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then
            echo "export SLURM_CONF=$dir/slurm.conf"
            return 0
        fi
        sleep 0.2
    done
    echo "slurm-test-cluster: the node did not come up; logs in $dir/log" >&2
    sinfo >&2 || true
    tail -n 20 "$dir/log/slurmctld.log" "$dir/log/slurmd.log" >&2 || true
    return 1
}

case "$cmd" in
    up) up ;;
    down) down ;;
    *) echo "usage: slurm-test-cluster.sh up|down DIR" >&2; exit 2 ;;
esac
