"""Benchmark: the real-time predictor under a 120 Hz replay on loopback.

Per-frame latency (the service's receive -> prediction sent, and the replay's send -> the
output's arrival), frames dropped, and the CPU use of the service process, pinned to one
core with one torch thread, with the live path as it runs by default (causal low-pass,
bad-frame rules, clamping). Variants side by side in one run: float32, int8 and an ensemble
of ``--members`` float32 networks. Beside each: the forward pass alone (the floor), and a
sleep-only loop pinned to the service's core during the replay (the machine's scheduling).
Goal (issue 11): p99 <= 2 ms and zero dropped frames. Writes results/bench/realtime.json.

    .venv/bin/python bench/bench_realtime.py [--seconds 600] [--variants float32,int8,ensemble]

Without ``--model`` it exports a full-size study-3 network (CNN-LSTM, conv 32 x 3, two LSTM
layers of 256, 6 inputs, 3 synergy activations) with untrained weights: latency does not
depend on the weights. The replayed movement is a smooth synthetic reach-like signal.
"""

import argparse
import json
import os
import platform
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import psutil
import torch
from bench_realtime_forward import timed
from common import cpu_model

from synergy_elbow.models import ModelSpec, build_model
from synergy_elbow.realtime.export import (
    export_ensemble,
    export_torchscript,
    load_realtime,
    save_realtime_source,
)
from synergy_elbow.realtime.protocol import parse_output
from synergy_elbow.realtime.replay import replay
from synergy_elbow.train import realtime_extra

ROOT = Path(__file__).resolve().parents[1]
COLUMNS = ["sh_x", "sh_y", "sh_z", "hd_x", "hd_y", "hd_z"]
DOFS = ["sh_x", "sh_y", "sh_z", "el_x", "el_y"]
SPEC = ModelSpec(kind="cnn_lstm", n_inputs=6, n_outputs=3, conv_channels=32, kernel_size=3)


def default_model(folder: Path, *, variant: str, members: int = 3) -> Path:
    """A full-size exported model (or ensemble) with untrained weights, plausible scaling."""
    scaling = pd.DataFrame(
        {
            "column": COLUMNS + ["el_x", "el_y"],
            "center_deg": [0.0, 45.0, 30.0, 0.0, 0.0, 0.0, 0.0, 60.0],
            "half_range_deg": [40.0, 60.0, 40.0, 20.0, 40.0, 15.0, 45.0, 70.0],
        }
    )
    W, _ = np.linalg.qr(np.random.default_rng(0).normal(size=(len(DOFS), 3)))
    extra = realtime_extra(COLUMNS, scaling, synergy_dofs=DOFS, synergy_W=W)
    folder.mkdir(parents=True, exist_ok=True)
    sources = [folder / f"model{k}.pt" for k in range(members if variant == "ensemble" else 1)]
    for k, path in enumerate(sources):
        save_realtime_source(path, build_model(SPEC, seed=k), SPEC, extra)
    out = folder / f"model_{variant}.ts"
    if variant == "ensemble":
        export_ensemble(sources, out)
    else:
        export_torchscript(sources[0], out, quantize=variant == "int8")
    return out


SLEEP_LOOP = """
import json, os, sys, time
os.sched_setaffinity(0, {int(sys.argv[1])}) if sys.argv[1] != "-1" else None
n, late = int(sys.argv[2]), []
t0 = time.perf_counter()
for i in range(n):
    due = t0 + i / 120.0
    left = due - time.perf_counter()
    if left > 0:
        time.sleep(left)
    late.append(time.perf_counter() - due)
late.sort()
print(json.dumps({"frames": n, "median_ms": late[n // 2] * 1e3,
                  "p99_ms": late[int(n * 0.99)] * 1e3, "p999_ms": late[int(n * 0.999)] * 1e3,
                  "max_ms": late[-1] * 1e3}))
"""


def sleep_loop(cpu: int | None, seconds: float) -> subprocess.Popen:
    """A loop that only sleeps until each 1/120 s frame is due, pinned to ``cpu``: its
    lateness is the machine's scheduling, with no work in it."""
    frames = int(seconds * 120)
    cmd = [sys.executable, "-c", SLEEP_LOOP, str(-1 if cpu is None else cpu), str(frames)]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)


def forward_floor(model: Path, frames: int = 1200) -> dict:
    """The exported module's forward pass alone, one call per frame due every 1/120 s."""
    module, meta = load_realtime(model)
    torch.set_num_threads(1)
    x = torch.zeros(1, meta["window"], len(meta["columns"]), dtype=torch.float64)
    if int(meta.get("members", 1)) > 1:
        return timed(lambda t: module.members(t), x, frames, 120.0)
    return timed(module, x, frames, 120.0)


def movement(n: int = 1200) -> np.ndarray:
    """Ten seconds of smooth 6-DOF motion (deg) at 120 Hz, looped by the replay."""
    t = np.arange(n)[:, None] / 120.0
    amp = np.array([30.0, 50.0, 30.0, 15.0, 30.0, 10.0])
    phase = np.linspace(0, np.pi, 6)
    return amp * np.sin(2 * np.pi * 0.3 * t + phase)


class Sink(threading.Thread):
    """Receives the predictions and stamps their arrival (perf_counter, same clock)."""

    def __init__(self) -> None:
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.2)
        self.arrivals: list[tuple[bytes, float]] = []
        self.done = threading.Event()

    def run(self) -> None:
        while not self.done.is_set():
            try:
                data = self.sock.recv(512)
            except TimeoutError:
                continue
            self.arrivals.append((data, time.perf_counter()))


def start_service(model: Path, folder: Path, send_to: tuple, cpu: int | None) -> tuple:
    cmd = [sys.executable, "-m", "synergy_elbow.realtime", "serve", "--model", str(model)]
    cmd += ["--listen", "127.0.0.1:0", "--send-to", f"{send_to[0]}:{send_to[1]}"]
    cmd += ["--log", str(folder / "frames.csv"), "--summary", str(folder / "summary.json")]
    cmd += ["--cpu", str(cpu)] if cpu is not None else []
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    line = proc.stdout.readline()
    if not line.startswith("ready "):
        proc.kill()
        raise RuntimeError(f"service did not start: {line!r} {proc.stderr.read()}")
    host, port = line.split()[1].rsplit(":", 1)
    return proc, (host, int(port))


def percentiles(values_ms: np.ndarray) -> dict:
    if not len(values_ms):
        return {"median_ms": None, "p99_ms": None, "max_ms": None}
    return {
        "median_ms": float(np.median(values_ms)),
        "p99_ms": float(np.percentile(values_ms, 99)),
        "p999_ms": float(np.percentile(values_ms, 99.9)),
        "max_ms": float(values_ms.max()),
    }


def run(args: argparse.Namespace, folder: Path, variant: str) -> dict:
    model = args.model or default_model(folder, variant=variant, members=args.members)
    folder.mkdir(parents=True, exist_ok=True)
    floor = forward_floor(model)
    sink = Sink()
    sink.start()
    load_before = os.getloadavg()
    proc, address = start_service(model, folder, sink.sock.getsockname(), args.cpu)
    sleeper = sleep_loop(args.cpu, args.seconds)
    try:
        ps = psutil.Process(proc.pid)
        cpu_before = ps.cpu_times()
        stats = replay(movement(), address, rate_hz=120.0, seconds=args.seconds, spin_s=args.spin_s)
        time.sleep(0.5)
        cpu_after = ps.cpu_times()
        proc.send_signal(signal.SIGTERM)
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
        sink.done.set()
        sink.join(2)
    sleep_only = json.loads(sleeper.communicate(timeout=60)[0])
    summary = json.loads((folder / "summary.json").read_text())
    log = pd.read_csv(folder / "frames.csv")
    answered = {}
    for data, at in sink.arrivals:
        out = parse_output(data)
        answered.setdefault(out.seq, at)
    seqs = np.array(sorted(answered))
    e2e = np.array([answered[s] - stats.send_s[s] for s in seqs if s < stats.frames]) * 1e3
    service = ((log["send_s"] - log["recv_s"]).dropna().to_numpy()) * 1e3
    busy = (cpu_after.user + cpu_after.system) - (cpu_before.user + cpu_before.system)
    span = float(stats.send_s[-1] - stats.send_s[0]) + 0.5
    return {
        "variant": variant if args.model is None else "given",
        "seconds": args.seconds,
        "rate_hz": 120.0,
        "frames_sent": stats.frames,
        "frames_answered": int(len(seqs)),
        "frames_dropped": int(stats.frames - len(seqs)),
        "answered_in_order": bool(
            [parse_output(d).seq for d, _ in sink.arrivals] == sorted(answered)
        ),
        "log_statuses": log["status"].value_counts().to_dict(),
        "service_latency": percentiles(service),
        "end_to_end_latency": percentiles(e2e),
        "service_cpu_percent_of_one_core": 100.0 * busy / span,
        "service_summary": summary,
        "replay": stats.summary(),
        "forward_floor": floor,
        "sleep_only_loop_lateness": sleep_only,
        "kernel_drops": summary.get("kernel_drops"),
        "live": summary.get("live"),
        "members": args.members if variant == "ensemble" else 1,
        "goal": {"p99_ms": 2.0, "dropped": 0},
        "goal_met": bool(percentiles(service)["p99_ms"] <= 2.0 and stats.frames == len(seqs)),
        "model": str(args.model) if args.model else f"untrained {SPEC.to_dict()}",
        "service_cpu_core": args.cpu,
        "loadavg_before": load_before,
        "loadavg_after": os.getloadavg(),
        "machine": {
            "cpu": cpu_model(),
            "cores": os.cpu_count(),
            "python": platform.python_version(),
            "torch": torch.__version__,
        },
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=600.0, help="replay length [600]")
    parser.add_argument("--model", type=Path, help="exported model (default: full-size, untrained)")
    parser.add_argument(
        "--cpu", type=int, default=(os.cpu_count() or 1) - 1, help="service core (-1: no pin)"
    )
    parser.add_argument(
        "--variants",
        default="float32,int8,ensemble",
        help="comma-separated: float32 (exact), int8, ensemble [all three]",
    )
    parser.add_argument("--members", type=int, default=3, help="ensemble members [3]")
    parser.add_argument("--spin-s", type=float, default=0.0, help="replay busy-wait before a frame")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "bench" / "realtime.json")
    parser.add_argument("--keep", action="store_true", help="keep the log folder")
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="bench-realtime-"))
    if args.cpu is not None and args.cpu < 0:
        args.cpu = None
    variants = [v.strip() for v in args.variants.split(",")] if args.model is None else ["given"]
    unknown = sorted(set(variants) - {"float32", "int8", "ensemble", "given"})
    if unknown:
        parser.error(f"unknown variants {unknown}; use float32, int8, ensemble")
    result = {"runs": [run(args, folder / v, v) for v in variants]}
    if args.keep:
        result["folder"] = str(folder)
    else:
        shutil.rmtree(folder, ignore_errors=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    keys = ("variant", "frames_sent", "frames_dropped", "service_latency", "end_to_end_latency")
    keys += ("forward_floor", "sleep_only_loop_lateness", "service_cpu_percent_of_one_core")
    keys += ("loadavg_before",)
    print(json.dumps([{k: r[k] for k in keys} for r in result["runs"]], indent=2))


if __name__ == "__main__":
    main()
