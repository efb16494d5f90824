"""Shared by the workflow benchmarks: one timed snakemake run of the default config."""

import json
import os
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


def write_json(path: Path, result: dict) -> None:
    """``result`` as indented JSON at ``path``, written whole or not at all (a temp file
    renamed), its folder made."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(result, indent=2))
    os.replace(tmp, path)


def cpu_model() -> str:
    """The CPU's model name (/proc/cpuinfo), or what platform knows."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


PROC_STAT_FIELDS = ("user", "nice", "system", "idle", "iowait", "irq", "softirq", "steal")


def machine_cpu_seconds(stat: str | None = None) -> dict[str, float] | None:
    """The machine's CPU time since boot by kind, seconds summed over its cores (the first
    line of ``/proc/stat``, in USER_HZ = 1/100 s), or None where there is none. ``steal``
    is the time the hypervisor ran something else while this machine's vCPUs were ready:
    no process's CPU time counts it, so a run's wall exceeds CPU / cores by about it."""
    if stat is None:
        try:
            stat = Path("/proc/stat").read_text()
        except OSError:
            return None
    fields = stat.splitlines()[0].split()
    if fields[0] != "cpu":
        return None
    ticks = [int(v) for v in fields[1 : 1 + len(PROC_STAT_FIELDS)]]
    return {k: v / 100.0 for k, v in zip(PROC_STAT_FIELDS, ticks, strict=True)}


def recording_movements(rec, subject: str, pre: dict):
    """A generated recording's movements as the workflow's preprocessing makes them: the
    check, the low-pass and the cut at the cues, with the ``preprocess`` config section."""
    from synergy_elbow.preprocess import butterworth_lowpass, check_recording, segment_recording

    clean = check_recording(
        rec.samples,
        source=subject,
        fs_hz=pre["fs_hz"],
        max_gap_s=pre["max_gap_s"],
        min_duration_s=pre["min_duration_s"],
    )
    smooth = butterworth_lowpass(clean, fs_hz=pre["fs_hz"], **pre["filter"])
    return segment_recording(
        smooth, rec.events, source=subject, fs_hz=pre["fs_hz"], **pre["segment"]
    )
