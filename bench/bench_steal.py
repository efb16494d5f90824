"""How much of a loaded machine the hypervisor takes (issue 29's wall criterion): N busy
one-thread processes, one per core, for S seconds; the machine's CPU time by kind over
that span (``/proc/stat``). Every process's CPU time leaves the stolen time out, so a run
that keeps every core busy has a wall of at least CPU / cores / (1 - steal share): the
floor under ``bench_full``'s ``schedule.wall_over_cpu_per_core`` on this machine today.
Run it on an otherwise idle machine (``spinners_cpu_share`` near 1 - ``steal_share`` says
it was). Writes ``results/bench/steal.json``.

    python bench/bench_steal.py [--seconds 60] [--cores 2]
"""

import argparse
import json
import multiprocessing
import os
import time
from pathlib import Path

from common import ROOT, cpu_model, machine_cpu_seconds, write_json


def spin(seconds: float) -> float:
    """Busy arithmetic for ``seconds`` of wall; the CPU seconds this process got."""
    start, cpu0 = time.perf_counter(), time.process_time()
    x = 0
    while time.perf_counter() - start < seconds:
        for i in range(10_000):
            x += i * i
    return time.process_time() - cpu0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--cores", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--out", type=Path, default=ROOT / "results/bench/steal.json")
    args = parser.parse_args()
    before = machine_cpu_seconds()
    if before is None:
        raise SystemExit("no /proc/stat on this machine: the hypervisor's steal is not known")
    start = time.perf_counter()
    with multiprocessing.Pool(args.cores) as pool:
        cpu = pool.map(spin, [args.seconds] * args.cores)
    wall = time.perf_counter() - start
    after = machine_cpu_seconds()
    delta = {k: round(after[k] - before[k], 2) for k in before}
    core_s = args.cores * wall
    steal_share = delta["steal"] / core_s
    result = {
        "cpu_model": cpu_model(),
        "cores": args.cores,
        "date": time.strftime("%Y-%m-%dT%H:%M:%S"),
        "wall_s": round(wall, 2),
        "spinners_cpu_s": round(sum(cpu), 2),
        "machine_cpu_s": delta,
        "steal_share": round(steal_share, 4),
        "spinners_cpu_share": round(sum(cpu) / core_s, 4),
        "wall_over_cpu_per_core_floor": round(1 / (1 - steal_share), 3),
    }
    write_json(args.out, result)
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
