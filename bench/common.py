"""Shared by the workflow benchmarks: one timed snakemake run of the default config."""

import platform
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = str(Path(sys.executable).parent / "snakemake")


def timed_snakemake(workdir: Path, cores: int, *targets: str) -> float:
    """Wall time (s) of ``snakemake <targets>`` on the default config in ``workdir``."""
    cmd = [
        SNAKEMAKE,
        *targets,
        "-s",
        str(ROOT / "Snakefile"),
        "-d",
        str(workdir),
        "--cores",
        str(cores),
        "--workflow-profile",
        str(ROOT / "profiles" / "default"),
        "--configfile",
        str(ROOT / "config.yaml"),
    ]
    start = time.perf_counter()
    subprocess.run(cmd, check=True, cwd=workdir, capture_output=True)
    return time.perf_counter() - start


def cpu_model() -> str:
    """The CPU's model name (/proc/cpuinfo), or what platform knows."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()
