"""A single-node SLURM cluster on localhost for the cluster test, all state in one folder.

munged, slurmctld and slurmd run as root in the foreground, each its own child process,
with their sockets, spool and logs under ``root`` (nothing in /etc or /run is touched).
Without usable cgroups (this sandbox mounts no freezer) process tracking is linuxproc and
task binding is off; without an accounting database, job status comes from ``squeue``,
which sees a finished job for ``MinJobAge`` seconds (an hour here, so the test can list
every job of the run afterwards).

snakemake-executor-plugin-slurm-jobstep (0.6.1) strips every ``SLURM_*`` variable but the
job's identity before its nested ``srun``, ``SLURM_CONF`` included: a real cluster's
clients find /etc/slurm/slurm.conf, ours would find nothing. An ``srun`` first on the PATH
puts the variable back, so the test touches no system file.
"""

import os
import shutil
import socket
import subprocess
from pathlib import Path

from services import Daemons, free_port, wait_for

DAEMONS = ("munged", "slurmctld", "slurmd", "sbatch", "squeue", "srun", "scontrol")
PACKAGES = ("slurm-wlm", "munge")
NODE = "localhost"
PARTITION = "debug"


def _memory_mb() -> int:
    for line in Path("/proc/meminfo").read_text().splitlines():
        if line.startswith("MemTotal:"):
            return int(line.split()[1]) // 1024
    return 4000


def slurm_conf(root: Path, munge_socket: Path) -> str:
    """slurm.conf for one node of all this machine's CPUs and half its memory (max 8 GB)."""
    host = socket.gethostname()
    memory = min(8000, _memory_mb() // 2)
    return f"""\
ClusterName=synergytest
SlurmctldHost={host}(127.0.0.1)
SlurmctldPort={free_port()}
SlurmdPort={free_port()}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket={munge_socket}
CredType=cred/munge
StateSaveLocation={root}/state
SlurmdSpoolDir={root}/spool
SlurmctldPidFile={root}/slurmctld.pid
SlurmdPidFile={root}/slurmd.pid
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
SwitchType=switch/none
ReturnToService=2
MinJobAge=3600
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName={NODE} NodeAddr=127.0.0.1 CPUs={os.cpu_count()} RealMemory={memory} State=UNKNOWN
PartitionName={PARTITION} Nodes={NODE} Default=YES MaxTime=INFINITE State=UP
"""


def _srun_shim(root: Path, conf: Path) -> Path:
    """A folder holding an ``srun`` that runs the real one with ``SLURM_CONF`` set."""
    folder = root / "bin"
    folder.mkdir(exist_ok=True)
    real = shutil.which("srun")
    shim = folder / "srun"
    shim.write_text(f'#!/bin/sh\nSLURM_CONF={conf} exec {real} "$@"\n')
    shim.chmod(0o755)
    return folder


def start_cluster(root: Path, daemons: Daemons) -> dict[str, str]:
    """Start munged, slurmctld and slurmd under ``root``; return the clients' environment."""
    for folder in ("munge", "state", "spool"):
        (root / folder).mkdir(parents=True, exist_ok=True)
    munge = root / "munge"
    munge.chmod(0o700)
    key, munge_socket = munge / "munge.key", munge / "munge.socket"
    key.write_bytes(os.urandom(128))
    key.chmod(0o600)
    daemons.start(
        "munged",
        ["munged", "--foreground", "--force", f"--socket={munge_socket}", f"--key-file={key}"]
        + [f"--log-file={munge}/munged.log", f"--pid-file={munge}/munged.pid"]
        + [f"--seed-file={munge}/munged.seed"],
    )
    wait_for(munge_socket.exists, "munged", timeout_s=20, poll_s=0.2)
    conf = root / "slurm.conf"
    conf.write_text(slurm_conf(root, munge_socket))
    path = f"{_srun_shim(root, conf)}:{os.environ.get('PATH', '')}"
    env = {**os.environ, "SLURM_CONF": str(conf), "PATH": path}
    daemons.start("slurmctld", ["slurmctld", "-D", "-f", str(conf)], env=env)
    daemons.start("slurmd", ["slurmd", "-D", "-N", NODE, "-f", str(conf)], env=env)

    def node_idle() -> bool:
        if not (daemons.alive("slurmctld") and daemons.alive("slurmd")):
            raise AssertionError(
                f"a SLURM daemon exited:\n{daemons.log('slurmctld')}\n{daemons.log('slurmd')}"
            )
        state = subprocess.run(
            ["sinfo", "-h", "-N", "-o", "%t"], capture_output=True, text=True, env=env
        )
        return state.stdout.strip() == "idle"

    wait_for(node_idle, "SLURM node", timeout_s=60)
    return env


def stop_cluster(env: dict[str, str], daemons: Daemons) -> None:
    """Cancel every job of this cluster, then stop its daemons."""
    try:
        subprocess.run(["scancel", "--full", "--partition", PARTITION], env=env, timeout=30)
    finally:
        daemons.stop()
