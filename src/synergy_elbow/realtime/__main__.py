"""Command line: ``python -m synergy_elbow.realtime {export,serve,replay} ...``."""

import argparse
import json
import logging
import math
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

from synergy_elbow.angles import ELBOW
from synergy_elbow.io.skeleton import JointNames

Address = tuple[str, int]


def address(text: str) -> Address:
    """``HOST:PORT`` -> (host, port), the port 0-65535."""
    host, sep, port = text.rpartition(":")
    if not sep or not port.isascii() or not port.isdigit() or int(port) > 65535:
        raise argparse.ArgumentTypeError(f"expected HOST:PORT with a port 0-65535, got {text!r}")
    return host or "127.0.0.1", int(port)


def _number(text: str, *, what: str, ok: Callable[[float], bool]) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not ok(value):
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
    return value


def positive_finite(text: str) -> float:
    """A finite number > 0."""
    return _number(text, what="a finite number > 0", ok=lambda v: math.isfinite(v) and v > 0)


def positive(text: str) -> float:
    """A number > 0 (``inf`` allowed: "never")."""
    return _number(text, what="a number > 0 (inf: never)", ok=lambda v: v > 0)


def count(text: str) -> int:
    """A whole number >= 1."""
    if not (text.isascii() and text.isdigit() and int(text) >= 1):
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return int(text)


def cpu_core(text: str) -> int:
    """A CPU core this process may run on."""
    allowed = sorted(os.sched_getaffinity(0))
    if not (text.isascii() and text.isdigit() and int(text) in allowed):
        raise argparse.ArgumentTypeError(
            f"expected one of this machine's cores {allowed}, got {text!r}"
        )
    return int(text)


def _export(args: argparse.Namespace) -> None:
    from synergy_elbow.realtime.export import export_torchscript

    meta = export_torchscript(args.model, args.out, quantize=args.quantize)
    print(json.dumps(meta, indent=2))


def _serve(args: argparse.Namespace) -> None:
    from synergy_elbow.realtime.service import ServiceConfig, serve

    joints = JointNames(
        trunk=args.trunk_joint,
        upper_arm=args.upper_arm_joint,
        forearm=args.forearm_joint,
        head=None if args.head_joint == "none" else args.head_joint,
    )
    cfg = ServiceConfig(
        model=args.model,
        listen=args.listen,
        send_to=args.send_to,
        sender=args.sender,
        log=args.log,
        summary=args.summary,
        input_format=args.input,
        reference_bvh=args.reference,
        axis_tcp=args.axis_tcp,
        joints=joints,
        threads=args.threads,
        cpu=args.cpu,
        live=_live_overrides(args),
    )
    summary = serve(cfg)
    print(json.dumps(summary), file=sys.stderr)


def _live_overrides(args: argparse.Namespace) -> dict:
    """The live rules given on the command line (the model's stored ones otherwise)."""
    rom = {}
    for name in ELBOW:
        value = getattr(args, f"rom_{name}")
        if value is not None:
            rom[name] = value
    given = {
        "filter": False if args.no_filter else None,
        "input_bound_deg": args.input_bound_deg,
        "goal_bound_cm": args.goal_bound_cm,
        "max_jump": args.max_jump,
        "resync_frames": args.resync_frames,
        "unsure_sd_deg": args.unsure_sd_deg,
    }
    if rom:
        given["rom_deg"] = rom
    return {k: v for k, v in given.items() if v is not None}


def _range(text: str) -> tuple[float, float]:
    """``LO,HI`` degrees, finite, LO < HI."""
    lo, sep, hi = text.partition(",")
    try:
        low, high = float(lo), float(hi)
    except ValueError:
        low = high = math.nan
    if not (sep and math.isfinite(low) and math.isfinite(high) and low < high):
        raise argparse.ArgumentTypeError(
            f"expected LO,HI in degrees, finite, LO < HI, got {text!r}"
        ) from None
    return low, high


def _replay(args: argparse.Namespace) -> None:
    from synergy_elbow.realtime.export import load_realtime
    from synergy_elbow.realtime.replay import recording_frames, replay

    columns = args.columns.split(",") if args.columns else load_realtime(args.model)[1]["columns"]
    frames = recording_frames(args.recording, columns, fs_hz=args.rate_hz)
    stats = replay(frames, args.to, rate_hz=args.rate_hz, seconds=args.seconds)
    print(json.dumps(stats.summary(), indent=2))


class _Parser(argparse.ArgumentParser):
    """A bad flag is one line (which flag, what is allowed), not the usage block."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (--help lists the flags)\n")


def parser() -> argparse.ArgumentParser:
    p = _Parser(prog="python -m synergy_elbow.realtime", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    ex = sub.add_parser("export", help="save_model file -> self-contained TorchScript file")
    ex.add_argument("model", type=Path)
    ex.add_argument("out", type=Path)
    ex.add_argument("--quantize", action="store_true", help="int8 dynamic quantisation")
    ex.set_defaults(func=_export)
    sv = sub.add_parser("serve", help="run the streaming predictor until SIGINT/SIGTERM")
    sv.add_argument("--model", type=Path, required=True, help="exported TorchScript file")
    sv.add_argument("--listen", type=address, default=("127.0.0.1", 9870))
    sv.add_argument("--send-to", type=address, default=("127.0.0.1", 9871))
    sv.add_argument(
        "--sender",
        type=address,
        help="serve only this sender HOST:PORT (port 0: any port of HOST); "
        "default: the first that sends a valid frame",
    )
    sv.add_argument("--log", type=Path, help="CSV log of every frame")
    sv.add_argument("--summary", type=Path, help="JSON summary written at shutdown")
    sv.add_argument("--input", choices=("text", "axis"), default="text")
    sv.add_argument("--reference", type=Path, help="reference BVH (hierarchy) for --input axis")
    sv.add_argument("--axis-tcp", type=address, help="connect to Axis Neuron's TCP broadcast")
    sv.add_argument("--trunk-joint", default="Spine3")
    sv.add_argument("--upper-arm-joint", default="RightArm")
    sv.add_argument("--forearm-joint", default="RightForeArm")
    sv.add_argument("--head-joint", default="Head", help="'none' for a skeleton without head")
    sv.add_argument("--threads", type=count, default=1)
    sv.add_argument("--cpu", type=cpu_core, help="pin the service to this CPU core")
    sv.add_argument("--no-filter", action="store_true", help="feed raw frames (no causal low-pass)")
    sv.add_argument(
        "--input-bound-deg", type=positive_finite, help="physiological input bound (360)"
    )
    sv.add_argument(
        "--goal-bound-cm", type=positive_finite, help="a goal model's goal bound, cm (200)"
    )
    sv.add_argument("--rom-el-x", type=_range, help="el_x range of motion LO,HI (-80,80)")
    sv.add_argument("--rom-el-y", type=_range, help="el_y range of motion LO,HI (0,150)")
    sv.add_argument("--max-jump", type=count, help="largest seq step taken as the stream (120)")
    sv.add_argument("--resync-frames", type=count, help="frames that confirm a new numbering (3)")
    sv.add_argument("--unsure-sd-deg", type=positive, help="ensemble spread above which: unsure")
    sv.set_defaults(func=_serve)
    rp = sub.add_parser("replay", help="stream a recording at its true rate")
    rp.add_argument("recording", type=Path)
    rp.add_argument("--to", type=address, default=("127.0.0.1", 9870))
    rp.add_argument("--model", type=Path, help="take the input columns from this export")
    rp.add_argument("--columns", help="comma-separated input columns (instead of --model)")
    rp.add_argument("--rate-hz", type=positive_finite, default=120.0)
    rp.add_argument(
        "--seconds", type=positive_finite, help="stream this long, looping (default: once)"
    )
    rp.set_defaults(func=_replay)
    return p


def main(argv: list[str] | None = None) -> None:
    """Run a command; a bad flag or file is one line on stderr and exit status 2."""
    p = parser()
    args = p.parse_args(argv)
    if args.command == "replay" and not (args.model or args.columns):
        p.error("replay needs --model or --columns")
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(message)s")
    try:
        args.func(args)
    except (ValueError, OSError) as err:  # a model file, a port in use, a rule out of range
        text = " ".join(str(err).split()) or type(err).__name__
        print(f"{p.prog} {args.command}: error: {text}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
