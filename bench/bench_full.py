"""The whole default reproduction, timed (issue #15): wall and CPU of the run, per stage, per
rule and per job, the fixed cost of a job, the critical path, the trainers' GFLOP/s against
the machine's single-thread sgemm, the no-op re-run, a one-subject change, and the
summaries' headline RMSEs. Writes ``results/bench/full.json``.

    python bench/bench_full.py                 # the working tree as it is, this venv
    python bench/bench_full.py --setup         # also time `make setup` (a fresh venv)
    python bench/bench_full.py --rev f7be2f6   # another commit, for a before/after pair
    python bench/bench_full.py --overlay config/cohort_minimum_jerk.yaml   # with an overlay

It copies the tree (tracked and untracked, not ignored files; or ``git archive REV``) into a
fresh folder and runs ``snakemake --cores N`` there, with ``SYNERGY_ELBOW_JOBSTATS`` set so
every job writes its own start, end and CPU (``tracking.run_script``; a commit older than
that gives the totals only). CPU is the run's children's user + system time
(``getrusage``), the snakemake process included. Run it on a quiet machine: the wall times
are only as good as the machine is idle. ``schedule`` sets the wall against CPU per core,
with and without the time the hypervisor stole from the machine over the run (``/proc/stat``
steal; no process's CPU counts it), and the share other processes took.
"""

import argparse
import json
import os
import re
import resource
import subprocess
import sys
import tarfile
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import yaml
from common import cpu_model, machine_cpu_seconds, write_json

ROOT = Path(__file__).resolve().parents[1]
SUMMARIES = {
    "study1": "results/study1/summary.md",
    "study2": "results/study2/summary.md",
    "study3": "results/study3/summary.md",
    "closed_loop": "results/study3/closed_loop/summary.md",
}
# A table cell's numbers in degrees: "3.99°", "-0.4°".
DEGREES = re.compile(r"(-?\d+(?:\.\d+)?)\s*°")
NUMBER = re.compile(r"-?\d+(?:\.\d+)?")  # a cell of a row labelled "RMSE ... (deg)"


def copy_tree(dest: Path, rev: str | None) -> str:
    """The project's files into ``dest``; return what was copied (a commit or "worktree")."""
    dest.mkdir(parents=True, exist_ok=True)
    if rev:
        commit = subprocess.run(
            ["git", "rev-parse", rev], cwd=ROOT, check=True, capture_output=True, text=True
        ).stdout.strip()
        archive = subprocess.run(
            ["git", "archive", "--format=tar", commit], cwd=ROOT, check=True, capture_output=True
        ).stdout
        with tempfile.TemporaryFile() as fh:
            fh.write(archive)
            fh.seek(0)
            with tarfile.open(fileobj=fh) as tar:
                tar.extractall(dest, filter="data")
        return commit
    listed = subprocess.run(
        ["git", "ls-files", "-z", "-co", "--exclude-standard"],
        cwd=ROOT,
        check=True,
        capture_output=True,
    ).stdout
    for name in filter(None, listed.decode().split("\0")):
        source = ROOT / name
        if source.is_file():
            target = dest / name
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(source.read_bytes())
            target.chmod(source.stat().st_mode)
    head = subprocess.run(
        ["git", "rev-parse", "HEAD"], cwd=ROOT, check=True, capture_output=True, text=True
    ).stdout.strip()
    dirty = subprocess.run(
        ["git", "status", "--porcelain"], cwd=ROOT, check=True, capture_output=True, text=True
    ).stdout.strip()
    return f"{head}{'+worktree' if dirty else ''}"


def sgemm_peak(n: int = 2048, repeats: int = 5, dtype: str = "float32") -> float:
    """Single-thread n x n matrix product in torch, best of ``repeats``, GFLOP/s: with fp32
    the practical peak a one-thread training job can reach on this CPU (a bf16 job, on AMX,
    can pass it: ``dtype="bfloat16"`` gives that peak)."""
    import torch

    torch.set_num_threads(1)
    kind = getattr(torch, dtype)
    a, b = torch.randn(n, n).to(kind), torch.randn(n, n).to(kind)
    torch.mm(a, b)
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        torch.mm(a, b)
        best = min(best, time.perf_counter() - start)
    return 2 * n**3 / best / 1e9


def timed(cmd: list[str], cwd: Path, env: dict[str, str], log: Path) -> dict:
    """Run ``cmd``; its wall seconds, its (and its children's) CPU seconds, exit code, and
    the machine's CPU time by kind over the same span (``machine_cpu_s``: every process's,
    and the hypervisor's ``steal``), where the machine tells it."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    machine_before = machine_cpu_seconds()
    start = time.perf_counter()
    with log.open("w") as out:
        rc = subprocess.run(cmd, cwd=cwd, env=env, stdout=out, stderr=subprocess.STDOUT).returncode
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    machine_after = machine_cpu_seconds()
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    out = {"wall_s": round(wall, 2), "cpu_s": round(cpu, 2), "rc": rc}
    if machine_before and machine_after:
        out["machine_cpu_s"] = {
            k: round(machine_after[k] - machine_before[k], 2) for k in machine_before
        }
    return out


def schedule(run: dict, cores: int) -> dict:
    """Issue 29's wall criterion, wall <= 1.05 x CPU / cores: the run's wall against its
    CPU over the cores, and against its CPU plus the time the hypervisor stole from the
    machine over the run (``steal``: no process's CPU counts it), and the share of the
    machine's core-seconds that was stolen, and that other processes took (the machine's
    user and system time beyond the run's own)."""
    out = {"wall_over_cpu_per_core": round(run["wall_s"] / (run["cpu_s"] / cores), 3)}
    machine = run.get("machine_cpu_s")
    if machine:
        steal = machine["steal"]
        busy = machine["user"] + machine["nice"] + machine["system"]
        core_s = cores * run["wall_s"]
        out.update(
            steal_s=round(steal, 1),
            steal_share=round(steal / core_s, 4),
            others_cpu_share=round(max(busy - run["cpu_s"], 0.0) / core_s, 4),
            wall_over_cpu_and_steal_per_core=round(
                run["wall_s"] / ((run["cpu_s"] + steal) / cores), 3
            ),
        )
    return out


def load_jobs(folder: Path) -> list[dict]:
    jobs = [json.loads(p.read_text()) for p in sorted(folder.glob("*.json"))]
    for job in jobs:
        job["wall_s"] = (job["end_ms"] - job["start_ms"]) / 1000
        job["fixed_s"] = (job["main_ms"] - job["start_ms"]) / 1000
        parts = Path(job["log"][0]).parts if job.get("log") else ()
        job["stage"] = parts[parts.index("logs") + 1] if "logs" in parts[:-1] else "?"
        job["name"] = "-".join([job["rule"], *job["wildcards"].values()])
    return jobs


def critical_path(jobs: list[dict]) -> list[dict]:
    """The chain that set the wall time: from the job that ended last, back through the
    input-making job that ended last, to a job with none."""
    if not jobs:
        return []
    maker = {out: job for job in jobs for out in job["output"]}
    job = max(jobs, key=lambda j: j["end_ms"])
    chain = [job]
    while True:
        deps = [maker[i] for i in job["input"] if i in maker and maker[i] is not job]
        if not deps:
            break
        job = max(deps, key=lambda j: j["end_ms"])
        chain.append(job)
    return chain[::-1]


def group(jobs: list[dict], key: str, peak: float) -> dict:
    out: dict[str, dict] = defaultdict(lambda: {"jobs": 0, "wall_s": 0.0, "cpu_s": 0.0})
    flops: dict[str, float] = defaultdict(float)
    for job in jobs:
        row = out[job[key]]
        row["jobs"] += 1
        row["wall_s"] += job["wall_s"]
        row["cpu_s"] += job["cpu_s"]
        flops[job[key]] += job.get("work", {}).get("flops", 0.0)
    for name, row in out.items():
        row["wall_s"], row["cpu_s"] = round(row["wall_s"], 1), round(row["cpu_s"], 1)
        if flops[name] > 0:
            gflops = flops[name] / row["cpu_s"] / 1e9
            row["gflop"] = round(flops[name] / 1e9, 1)
            row["gflops_per_cpu_s"] = round(gflops, 2)
            row["share_of_peak"] = round(gflops / peak, 3)
    return dict(sorted(out.items(), key=lambda kv: -kv[1]["cpu_s"]))


def headline_rmses(workdir: Path) -> dict[str, dict[str, list[float]]]:
    """Each summary's table rows -> the degrees in its "ours" column (the second cell)."""
    found: dict[str, dict[str, list[float]]] = {}
    for study, rel in SUMMARIES.items():
        path = workdir / rel
        if not path.exists():
            continue
        rows: dict[str, list[float]] = {}
        for line in path.read_text().splitlines():
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if len(cells) < 2 or set(cells[1]) <= set("-: "):
                continue
            values = [float(v) for v in DEGREES.findall(cells[1])]
            if not values and "RMSE" in cells[0] and "(deg)" in cells[0]:
                values = [float(v) for v in NUMBER.findall(cells[1])]
            if values:
                rows[cells[0]] = values
        found[study] = rows
    return found


def change_one_subject(workdir: Path) -> str:
    """One sample of one P1 subject's recording changed (as a user's corrected file)."""
    raw = sorted((workdir / "results/data/raw/P1").glob("*/*.csv"))
    raw = [p for p in raw if not p.name.endswith(".events.csv")]
    target = raw[0]
    lines = target.read_text().splitlines()
    lines[50] = lines[50][:-1] + ("1" if lines[50][-1] != "1" else "2")
    target.write_text("\n".join(lines) + "\n")
    return str(target.relative_to(workdir))


def summarise(run: dict, jobs: list[dict], peak: float, cores: int) -> dict:
    job_cpu = sum(j["cpu_s"] for j in jobs)
    chain = critical_path(jobs)
    first = min((j["start_ms"] for j in jobs), default=0)
    return {
        "jobs": len(jobs),
        "jobs_cpu_s": round(job_cpu, 1),
        "snakemake_and_untracked_cpu_s": round(run["cpu_s"] - job_cpu, 1),
        "cores_busy_share": round(sum(j["wall_s"] for j in jobs) / (cores * run["wall_s"]), 3)
        if jobs
        else None,
        "fixed_cost_per_job": {
            "mean_wall_s": round(sum(j["fixed_s"] for j in jobs) / max(len(jobs), 1), 3),
            "mean_cpu_s": round(sum(j["cpu_before_main_s"] for j in jobs) / max(len(jobs), 1), 3),
            "what": "the job's process start (interpreter, Snakemake preamble, imports) to "
            "the first line of its main()",
        },
        "per_stage": group(jobs, "stage", peak),
        "per_rule": group(jobs, "rule", peak),
        "critical_path": [
            {
                "job": j["name"],
                "start_s": round((j["start_ms"] - first) / 1000, 1),
                "end_s": round((j["end_ms"] - first) / 1000, 1),
                "wall_s": round(j["wall_s"], 1),
            }
            for j in chain
        ],
        "critical_path_wall_s": round(sum(j["wall_s"] for j in chain), 1),
        "slowest_jobs": [
            {"job": j["name"], "wall_s": round(j["wall_s"], 1), "cpu_s": round(j["cpu_s"], 1)}
            for j in sorted(jobs, key=lambda j: -j["wall_s"])[:15]
        ],
    }


def sac_flops(workdir: Path) -> dict:
    """The SAC runs' update FLOPs: for each trained policy (``results/study2/drl/*/
    policy.zip``) its number of gradient updates (SB3's ``_n_updates``) times one update's
    matrix-product FLOPs from its layer shapes (``bench_sac.update_mflop``; lean or SB3's
    own update as the config says). SAC's environment steps and rollouts are not counted."""
    from bench_sac import update_mflop
    from stable_baselines3 import SAC

    from synergy_elbow.plumbing.config import validate_config

    raw = validate_config(yaml.safe_load((workdir / "config.yaml").read_text()))
    lean = raw["study2"]["drl"]["sac"]["lean_update"]
    runs = {}
    for path in sorted((workdir / "results" / "study2" / "drl").glob("*/policy.zip")):
        model = SAC.load(path, device="cpu")
        mflop = update_mflop(model, lean=lean)
        runs[path.parent.name] = {
            "updates": int(model._n_updates),
            "update_mflop": round(mflop, 1),
            "flops": float(model._n_updates * mflop * 1e6),
        }
    return runs


def efficiency(result: dict, jobs: list[dict], sac: dict, peak: float) -> dict:
    """Issue 29's whole-run arithmetic efficiency: F / (total CPU-s x R), F the training
    FLOPs the configuration implies (the trainers' counted forward and backward passes,
    ``train.WORK``, and SAC's updates), R the single-thread fp32 sgemm rate of this run."""
    trainers = sum(j.get("work", {}).get("flops", 0.0) for j in jobs)
    flops = trainers + sum(r["flops"] for r in sac.values())
    return {
        "efficiency": round(flops / (result["cpu_s"] * peak * 1e9), 4),
        "flops": flops,
        "sgemm_gflops": peak,
        "efficiency_how": {
            "flops": "the trainers' matrix-product FLOPs counted from the layer shapes per "
            "window (train.WORK: 3x forward for a training window, 1x for an evaluation "
            "one) plus each SAC run's updates x its update's FLOPs (bench_sac.update_mflop)",
            "sgemm_gflops": "single-thread fp32 2048x2048 torch matmul, best of 5, the "
            "better of the readings before and after the run (sgemm_peak_used_gflops)",
            "cpu_s": "every process of the run (the cpu_s field)",
            "trainer_flops": trainers,
            "sac": sac,
        },
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rev", help="a commit to measure instead of the working tree")
    parser.add_argument("--setup", action="store_true", help="time `make setup` (fresh venv)")
    parser.add_argument("--cores", type=int, default=2)
    parser.add_argument("--workdir", type=Path, help="where to run (default: a temp folder)")
    parser.add_argument("--configfile", type=Path, help="another config (default: the tree's)")
    parser.add_argument(
        "--overlay",
        type=Path,
        action="append",
        default=[],
        help="a config overlay on top of the tree's config.yaml (as `--configfile config.yaml "
        "OVERLAY`; repeatable)",
    )
    parser.add_argument("--no-incremental", action="store_true", help="skip the P1 change")
    parser.add_argument("--out", type=Path, default=ROOT / "results/bench/full.json")
    args = parser.parse_args()

    workdir = args.workdir or Path(tempfile.mkdtemp(prefix="bench_full."))
    source = copy_tree(workdir, args.rev)
    if args.configfile:
        (workdir / "config.yaml").write_text(args.configfile.read_text())
    stats = workdir / "results/bench/jobstats"
    env = {**os.environ, "SYNERGY_ELBOW_JOBSTATS": str(stats), "PYTHONPATH": str(workdir / "src")}
    env["MLFLOW_DISABLE_TELEMETRY"] = "true"
    logs = workdir / "results/bench"
    logs.mkdir(parents=True, exist_ok=True)
    result: dict = {
        "cpu_model": cpu_model(),
        "cores": args.cores,
        "source": source,
        "workdir": str(workdir),
        "date": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }
    python = Path(sys.executable)
    if args.setup:
        setup = timed(["make", "setup"], workdir, env, logs / "setup.log")
        result["setup"] = setup
        python = workdir / ".venv/bin/python"
    env["PATH"] = f"{python.parent}{os.pathsep}{env['PATH']}"
    snakemake = [str(python.parent / "snakemake"), "--cores", str(args.cores)]
    if args.overlay:  # copied beside the run, so that editing the original cannot reach it
        result["overlays"] = {str(p): p.read_text() for p in args.overlay}
        copies = [logs / f"overlay{i}_{p.name}" for i, p in enumerate(args.overlay)]
        for copy, text in zip(copies, result["overlays"].values(), strict=True):
            copy.write_text(text)
        snakemake += ["--configfile", "config.yaml", *map(str, copies)]

    result["sgemm_peak_gflops"] = round(sgemm_peak(), 1)
    # Without native bf16 (AVX2) torch emulates it: the 2048² product then took about 7 min
    # of CPU on an AMD EPYC (2026-12-21), and no trainer uses bf16 there (precision auto).
    from synergy_elbow.train import cpu_has_bf16

    if cpu_has_bf16():
        result["bf16_gemm_peak_gflops"] = round(sgemm_peak(dtype="bfloat16"), 1)
    else:
        result["bf16_gemm_peak_gflops"] = None
    run = timed(snakemake, workdir, env, logs / "run.log")
    jobs = load_jobs(stats)
    result.update(wall_s=run["wall_s"], cpu_s=run["cpu_s"], rc=run["rc"])
    result["schedule"] = schedule(run, args.cores)
    if args.setup:
        result["wall_with_setup_s"] = round(run["wall_s"] + result["setup"]["wall_s"], 1)
    result["sgemm_peak_gflops_after"] = round(sgemm_peak(), 1)
    # the practical peak: the better of the two (on these machines one reading fell to 97,
    # the other gave 153 GFLOP/s in the same hour)
    peak = max(result["sgemm_peak_gflops"], result["sgemm_peak_gflops_after"])
    result["sgemm_peak_used_gflops"] = peak
    result.update(summarise(run, jobs, peak, args.cores))
    result.update(efficiency(result, jobs, sac_flops(workdir), peak))
    result["headline_rmse_deg"] = headline_rmses(workdir)

    if run["rc"] == 0:
        result["noop"] = timed(snakemake, workdir, env, logs / "noop.log")
        if not args.no_incremental:
            changed = change_one_subject(workdir)
            done = set(stats.glob("*.json"))
            step = timed(snakemake, workdir, env, logs / "incremental.log")
            new = [json.loads(p.read_text())["rule"] for p in set(stats.glob("*.json")) - done]
            counts: dict[str, int] = defaultdict(int)
            for rule in new:
                counts[rule] += 1
            step.update(
                changed=changed,
                jobs=len(new),
                rules=dict(sorted(counts.items())),
                cpu_share_of_full=round(step["cpu_s"] / run["cpu_s"], 4),
            )
            result["one_p1_subject_changed"] = step

    write_json(args.out, result)
    print(json.dumps({k: result[k] for k in ("wall_s", "cpu_s", "rc", "jobs")}, indent=2))


if __name__ == "__main__":
    main()
