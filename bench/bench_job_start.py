"""The fixed cost of a workflow job, side by side for two trees (issue 15): the CPU a fresh
interpreter spends before a rule script's ``main()`` can start, i.e. Snakemake's preamble
(``snakemake.script``) and the script's module-level imports.

``python bench/bench_job_start.py --rev REV`` copies commit REV into a temporary folder and,
for every script in ``workflow_scripts/``, starts fresh interpreters that import
``snakemake.script`` and load the script without running it (``runpy.run_path`` under
another name than ``__main__``), once with the other tree's ``src`` first on the path and
once with this tree's, alternating, ``--repeats`` times each. It keeps each side's least
CPU (user + system of the child, ``resource.getrusage``): the noise of a shared machine
only ever adds. With ``--jobstats DIR`` (a ``bench_full`` run's ``results/bench/jobstats``)
each script is weighted by its job count in that run and the JSON gains the run's total.
Writes ``results/bench/job_start.json`` with the CPU model.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_full import copy_tree  # noqa: E402
from common import cpu_model  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

LOAD = (
    "import runpy, sys; import snakemake.script; "
    "runpy.run_path(sys.argv[1], run_name='bench_job_start')"
)


def child_cpu(tree: Path, script: Path) -> float:
    """CPU seconds of one fresh interpreter that loads ``script`` with ``tree/src`` first."""
    env = {**os.environ, "PYTHONPATH": str(tree / "src"), "MLFLOW_DISABLE_TELEMETRY": "true"}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([sys.executable, "-c", LOAD, str(script)], check=True, env=env, cwd=tree)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def job_counts(folder: Path) -> dict[str, int]:
    """Jobs per rule script in a bench_full run (its job statistics)."""
    counts: collections.Counter[str] = collections.Counter()
    for path in folder.glob("*.json"):
        counts[json.loads(path.read_text())["rule"]] += 1
    return dict(counts)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rev", required=True, help="the commit to compare the tree with")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--jobstats", type=Path, help="a bench_full run's jobstats folder")
    parser.add_argument("--out", type=Path, default=ROOT / "results/bench/job_start.json")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory(prefix="bench_job_start.") as tmp:
        other = Path(tmp)
        commit = copy_tree(other, args.rev)
        scripts = sorted(p.stem for p in (ROOT / "workflow_scripts").glob("*.py"))
        scripts = [s for s in scripts if (other / "workflow_scripts" / f"{s}.py").exists()]
        sides = {"before": other, "after": ROOT}
        best = {side: dict.fromkeys(scripts, float("inf")) for side in sides}
        start = time.perf_counter()
        for _ in range(args.repeats):
            for script in scripts:
                for side, tree in sides.items():
                    cpu = child_cpu(tree, tree / "workflow_scripts" / f"{script}.py")
                    best[side][script] = min(best[side][script], cpu)
    result: dict = {
        "cpu_model": cpu_model(),
        "date": time.strftime("%Y-%m-%dT%H:%M:%S"),
        "before": commit,
        "after": "working tree",
        "repeats": args.repeats,
        "what": "least CPU s of a fresh interpreter importing snakemake.script and loading "
        "the rule script without running main()",
        "bench_wall_s": round(time.perf_counter() - start, 1),
        "per_script": {
            s: {
                "before_cpu_s": round(best["before"][s], 3),
                "after_cpu_s": round(best["after"][s], 3),
                "ratio": round(best["after"][s] / best["before"][s], 3),
            }
            for s in scripts
        },
    }
    if args.jobstats:
        counts = job_counts(args.jobstats)
        result["jobs_from"] = str(args.jobstats)
        for side in sides:
            result[f"run_total_{side}_cpu_s"] = round(
                sum(best[side][s] * counts.get(s, 0) for s in scripts), 1
            )
        result["run_jobs"] = sum(counts.get(s, 0) for s in scripts)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    for s, row in result["per_script"].items():
        print(f"{s:32s} {row['before_cpu_s']:6.3f} -> {row['after_cpu_s']:6.3f} ({row['ratio']})")
    if args.jobstats:
        print(
            f"whole run ({result['run_jobs']} jobs): {result['run_total_before_cpu_s']} s -> "
            f"{result['run_total_after_cpu_s']} s"
        )


if __name__ == "__main__":
    main()
