"""The streaming elbow predictor: UDP frames in, UDP predictions out, a CSV log of every frame.

Run it as ``python -m synergy_elbow.realtime serve --model model.pt ...`` (docs/realtime.md).
One thread, ``torch.set_num_threads(1)``: per frame it reads a datagram, decides with
:class:`~synergy_elbow.realtime.predictor.FrameHandler`, sends the answer, and only then
formats the log row, so logging never sits between receive and send. The stream belongs to
one sender: the one named in ``ServiceConfig.sender``, or else the first that sends a valid
frame; datagrams from any other address are counted and logged as ``foreign``, never
decided or answered. SIGINT and SIGTERM set a stop flag that the loop sees within
``poll_s``; the datagrams still queued then are drained and counted, the log is flushed and
a JSON summary (latency, counts per status, CPU time) written on the way out.
"""

import gc
import json
import logging
import math
import os
import signal
import socket
import struct
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Literal

import numpy as np
import torch

from synergy_elbow.angles import ELBOW
from synergy_elbow.io.skeleton import JointNames
from synergy_elbow.realtime.axis_stream import AxisBvhStream
from synergy_elbow.realtime.export import load_realtime
from synergy_elbow.realtime.live import LiveRules, live_config
from synergy_elbow.realtime.predictor import Decision, FrameHandler, Predictor, goal_indices
from synergy_elbow.realtime.protocol import (
    MAX_DATAGRAM,
    MAX_FRAME_BYTES,
    Frame,
    FrameError,
    format_output,
    parse_frame,
)

_LOG = logging.getLogger(__name__)
Address = tuple[str, int]
InputFormat = Literal["text", "axis"]
WARMUP_FRAMES = 50
"""Predictions run before serving: TorchScript's profiling executor optimises the graph on
the first calls, which would otherwise land on the first real frames."""
DRAIN_S = 1.0
"""At shutdown, datagrams still queued are read and counted for at most this long."""
MAX_NAMED_FOREIGN = 16
"""Foreign senders named in a warning each; later ones are only counted."""
SO_RXQ_OVFL = getattr(socket, "SO_RXQ_OVFL", 40)
"""Linux: ask for the count of datagrams the kernel dropped on this socket (full buffer) as
ancillary data with every datagram (socket(7)); 40 where Python does not name it."""


@dataclass(frozen=True)
class ServiceConfig:
    """How to run the service."""

    model: Path
    """Exported TorchScript model (``export_torchscript``)."""
    listen: Address = ("127.0.0.1", 9870)
    """UDP address the input frames arrive at."""
    send_to: Address = ("127.0.0.1", 9871)
    """UDP address the predictions go to."""
    sender: Address | None = None
    """The one UDP sender served (port 0: any port of that host); None: the first address
    that sends a valid frame. Datagrams from any other address are ``foreign``."""
    log: Path | None = None
    """CSV log of every datagram (None: no log)."""
    summary: Path | None = None
    """JSON summary written at shutdown (None: none)."""
    input_format: InputFormat = "text"
    """``text``: the frame protocol of ``protocol``; ``axis``: Axis Neuron BVH string frames."""
    reference_bvh: Path | None = None
    """Hierarchy of the Axis Neuron stream (``input_format="axis"``)."""
    axis_tcp: Address | None = None
    """Connect to Axis Neuron's TCP broadcast here instead of listening on UDP (axis only)."""
    joints: JointNames = field(default_factory=JointNames)
    """Skeleton joints of the Axis Neuron stream."""
    threads: int = 1
    """``torch.set_num_threads``."""
    cpu: int | None = None
    """Pin the process to this CPU core (None: leave the affinity alone)."""
    poll_s: float = 0.1
    """Socket timeout: how soon a stop request is seen when no frame arrives."""
    flush_s: float = 1.0
    """Flush the log at least this often (seconds)."""
    live: Mapping[str, object] = field(default_factory=dict)
    """Overrides of the model's live rules (``live.LiveRules`` fields, e.g. ``filter``)."""


class FrameLog:
    """The CSV log: one row per datagram, written after the answer has been sent."""

    def __init__(
        self, path: Path | None, columns: list[str], outputs: list[str], *, flush_s: float = 1.0
    ) -> None:
        self.flush_s = flush_s
        self.n_in, self.n_out = len(columns), len(outputs)
        self._fh: IO[str] | None = None
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            self._fh = open(path, "w", buffering=1 << 16)  # noqa: SIM115 (closed in close())
            spread = [f"sd_{o}" for o in outputs]
            head = ["seq", "t_s", "recv_s", "send_s", "status", "sent", *columns, *outputs]
            self._fh.write(",".join([*head, *spread, "note"]) + "\n")
        self._last_flush = time.perf_counter()

    def write(self, d: Decision, t: float | None, values, recv: float, send: float | None) -> None:
        if self._fh is None:
            return
        ins = [repr(float(v)) for v in values] if values is not None else [""] * self.n_in
        outs = [f"{v:.6f}" for v in d.output] if d.output is not None else [""] * self.n_out
        sds = [f"{v:.6f}" for v in d.spread] if d.spread is not None else [""] * self.n_out
        row = [
            "" if d.seq is None else str(d.seq),
            "" if t is None else repr(t),
            f"{recv:.7f}",
            "" if send is None else f"{send:.7f}",
            d.status,
            d.sent,
            *ins,
            *outs,
            *sds,
            '"' + d.note.replace('"', "'") + '"' if d.note else "",
        ]
        self._fh.write(",".join(row) + "\n")

    def maybe_flush(self) -> None:
        now = time.perf_counter()
        if self._fh is not None and now - self._last_flush >= self.flush_s:
            self._fh.flush()
            self._last_flush = now

    def close(self) -> None:
        if self._fh is not None:
            self._fh.flush()
            os.fsync(self._fh.fileno())
            self._fh.close()
            self._fh = None


class LatencyHistogram:
    """Streaming latency quantiles in bounded memory: log-spaced bins 1 % wide from 1 µs to
    100 s (1,853 counters), so a quantile is within 1 % of the exact one however long the
    service runs; count, mean and max are exact."""

    LOW_S = 1e-6
    STEP = math.log(1.01)
    BINS = int(math.ceil(math.log(100.0 / 1e-6) / math.log(1.01))) + 1

    def __init__(self) -> None:
        self.counts = np.zeros(self.BINS, dtype=np.int64)
        self.n = 0
        self.total_s = 0.0
        self.max_s = 0.0

    def add(self, seconds: float) -> None:
        k = int(math.log(max(seconds, self.LOW_S) / self.LOW_S) / self.STEP)
        self.counts[min(k, self.BINS - 1)] += 1
        self.n += 1
        self.total_s += seconds
        self.max_s = max(self.max_s, seconds)

    def quantile(self, q: float) -> float | None:
        """The q-quantile (0..1), seconds: the geometric centre of its bin."""
        if self.n == 0:
            return None
        k = int(np.searchsorted(np.cumsum(self.counts), q * self.n, side="left"))
        return min(self.LOW_S * math.exp((k + 0.5) * self.STEP), self.max_s)

    def summary(self) -> dict:
        ms = {p: self.quantile(q) for p, q in (("median", 0.5), ("p99", 0.99), ("p999", 0.999))}
        return {
            **{f"latency_{p}_ms": None if v is None else v * 1e3 for p, v in ms.items()},
            "latency_max_ms": self.max_s * 1e3 if self.n else None,
            "latency_mean_ms": self.total_s / self.n * 1e3 if self.n else None,
        }


@dataclass
class Stats:
    """Counters and latencies of one run (memory bounded: no per-frame lists)."""

    latency: LatencyHistogram = field(default_factory=LatencyHistogram)
    statuses: Counter = field(default_factory=Counter)
    sent: Counter = field(default_factory=Counter)
    datagrams: int = 0
    """Datagrams read while serving (each logged with its status, ``foreign`` included)."""
    drained: int = 0
    """Datagrams still queued at shutdown, read and counted but not decided."""
    clamped: int = 0
    kernel_drops: int | None = None
    """Datagrams the kernel dropped for a full receive buffer (SO_RXQ_OVFL; None: unknown)."""
    first_cpu_s: float | None = None
    first_wall_s: float | None = None
    last_cpu_s: float = 0.0
    last_wall_s: float = 0.0

    def frame_seen(self) -> None:
        now_cpu, now_wall = time.process_time(), time.perf_counter()
        if self.first_cpu_s is None:
            self.first_cpu_s, self.first_wall_s = now_cpu, now_wall
        self.last_cpu_s, self.last_wall_s = now_cpu, now_wall

    def summary(self) -> dict:
        first_wall = self.last_wall_s if self.first_wall_s is None else self.first_wall_s
        first_cpu = self.last_cpu_s if self.first_cpu_s is None else self.first_cpu_s
        wall, cpu = self.last_wall_s - first_wall, self.last_cpu_s - first_cpu
        return {
            "datagrams": self.datagrams,
            "drained": self.drained,
            "kernel_drops": self.kernel_drops,
            "statuses": dict(self.statuses),
            "sent": dict(self.sent),
            "clamped": self.clamped,
            **self.latency.summary(),
            "stream_wall_s": wall,
            "stream_cpu_s": cpu,
            "cpu_percent_of_one_core": 100.0 * cpu / wall if wall > 0 else None,
        }


class Service:
    """A loaded model, the frame rules, the sockets and the log (see module docstring)."""

    def __init__(self, cfg: ServiceConfig) -> None:
        self.cfg = cfg
        if cfg.threads < 1:
            raise ValueError(f"threads must be >= 1, got {cfg.threads}")
        torch.set_num_threads(cfg.threads)
        if cfg.cpu is not None:
            allowed = sorted(os.sched_getaffinity(0))
            if cfg.cpu not in allowed:
                raise ValueError(f"cpu {cfg.cpu}: not one of this machine's cores {allowed}")
            os.sched_setaffinity(0, {cfg.cpu})
        module, self.meta = load_realtime(cfg.model)
        self.columns = list(self.meta["columns"])
        self.live: LiveRules = live_config(self.meta, **cfg.live)
        self.predictor = Predictor(
            module,
            n_inputs=len(self.columns),
            window=self.meta["window"],
            members=int(self.meta.get("members", 1)),
            goal=goal_indices(self.columns),
        )
        self.handler = FrameHandler(
            self.predictor, self.live, outputs=tuple(self.meta.get("outputs", ELBOW))
        )
        self.axis = None
        if cfg.input_format == "axis":
            if cfg.reference_bvh is None:
                raise ValueError("ServiceConfig: input_format 'axis' needs reference_bvh")
            if self.predictor.goal:
                raise ValueError(
                    f"{cfg.model}: a goal model (inputs {self.columns}) needs the goal in "
                    "every frame; Axis Neuron's stream carries none (use input_format text)"
                )
            self.axis = AxisBvhStream(cfg.reference_bvh, columns=self.columns, names=cfg.joints)
        self.stop = threading.Event()
        self.stats = Stats()
        self._axis_seq = 0
        self.address: Address | None = None
        """The bound UDP address (a port 0 in ``listen`` picks a free one)."""
        self.sender: Address | None = None if cfg.sender is None else _numeric(cfg.sender)
        """The sender the stream belongs to (None until the first valid frame)."""
        self._foreign_named: set[Address] = set()
        self._warm_up()

    def _warm_up(self) -> None:
        rng = np.random.default_rng(0)
        for _ in range(WARMUP_FRAMES):
            self.predictor.push(rng.uniform(-30, 30, len(self.columns)))
            self.predictor.predict()
        self.handler.reset()

    # --- sources: (datagram bytes, receive time) or None on a poll timeout -------------------

    def _udp(self, sock: socket.socket) -> Iterator[tuple[bytes, float, Address | None] | None]:
        ancillary = socket.CMSG_SPACE(4)
        # text frames: one byte over the limit, so a longer datagram arrives truncated and is
        # seen as too long; Axis Neuron's BVH frames are long by nature
        size = MAX_FRAME_BYTES + 1 if self.axis is None else MAX_DATAGRAM
        while not self.stop.is_set():
            try:
                data, anc, _, sender = sock.recvmsg(size, ancillary)
            except TimeoutError:
                yield None
                continue
            except InterruptedError:
                continue
            except OSError as err:  # never seen on a bound UDP socket; do not spin on it
                _LOG.warning("udp receive failed: %s", err)
                self.stop.wait(self.cfg.poll_s)
                continue
            recv = time.perf_counter()
            self._note_drops(anc)
            yield data, recv, sender

    def _note_drops(self, ancillary: list[tuple[int, int, bytes]]) -> None:
        for level, kind, value in ancillary:
            if level == socket.SOL_SOCKET and kind == SO_RXQ_OVFL and len(value) >= 4:
                self.stats.kernel_drops = struct.unpack("=I", value[:4])[0]

    def _tcp(self, address: Address) -> Iterator[tuple[bytes, float, Address | None] | None]:
        while not self.stop.is_set():
            try:
                conn = socket.create_connection(address, timeout=self.cfg.poll_s * 10)
            except OSError as err:
                _LOG.warning("axis tcp %s:%d: %s; retrying", *address, err)
                self.stop.wait(1.0)
                continue
            conn.settimeout(self.cfg.poll_s)
            with conn:
                yield from self._stream(conn)
            if self.axis is not None:
                self.axis.reset()  # a half frame of the closed connection is dropped
            self.stop.wait(1.0)

    def _stream(self, conn: socket.socket) -> Iterator[tuple[bytes, float, Address | None] | None]:
        while not self.stop.is_set():
            try:
                data = conn.recv(MAX_DATAGRAM)
            except TimeoutError:
                yield None
                continue
            except OSError as err:
                _LOG.warning("axis tcp: %s; reconnecting", err)
                return
            if not data:
                _LOG.warning("axis tcp: the sender closed the connection; reconnecting")
                return
            yield data, time.perf_counter(), None  # the connection is the sender

    # --- one datagram -------------------------------------------------------------------------

    def _parsed(self, data: bytes, recv: float) -> list[Frame | FrameError]:
        if self.axis is None:
            try:
                return [parse_frame(data, len(self.columns))]
            except FrameError as err:
                return [err]
        out: list[Frame | FrameError] = []
        for text in self.axis.split(data):
            seq, self._axis_seq = self._axis_seq, self._axis_seq + 1
            try:
                values = self.axis.angles(self.axis.values(text))
                out.append(Frame(seq, recv, tuple(values)))
            except FrameError as err:
                err.seq, err.t = seq, recv
                out.append(err)
            except Exception as err:  # a frame the decomposition cannot use
                out.append(FrameError("error", repr(err), seq, recv))
        return out

    def _decide(self, item: Frame | FrameError, recv: float) -> Decision:
        try:
            if isinstance(item, Frame):
                return self.handler.frame(item, recv)
            return self.handler.error(item, recv)
        except Exception as err:  # never crash on a frame; log it
            _LOG.exception("frame failed")
            return Decision("error", item.seq, note=repr(err))

    def _answer(
        self, d: Decision, t: float | None, recv: float, out: socket.socket
    ) -> float | None:
        if d.output is None:
            return None
        try:  # t is 0.0 when a bad frame's time stamp was unreadable
            packet = format_output(d.seq, t or 0.0, d.output, d.sent, d.spread)
            out.sendto(packet, self.cfg.send_to)
        except OSError as err:
            d.note, d.sent = f"send failed: {err}", ""
            return None
        send = time.perf_counter()
        self.stats.latency.add(send - recv)
        self.stats.sent[d.sent] += 1
        self.stats.clamped += d.clamped
        return send

    def handle(
        self, data: bytes, recv: float, out: socket.socket, sender: Address | None = None
    ) -> None:
        """Decide on, answer and log one datagram from ``sender`` (None: the TCP stream);
        never raises (errors are logged)."""
        self.stats.datagrams += 1
        if sender is not None and not self._serves(sender):
            self._record(self._foreign(sender), None, None, recv, None)
            return
        items = self._parsed(data, recv)
        if sender is not None and self.sender is None:
            if not any(isinstance(item, Frame) for item in items):  # no stream, no state
                for item in items:
                    self._record(
                        Decision(item.reason, item.seq, note=str(item)), item.t, None, recv, None
                    )
                return
            self.sender = sender
            _LOG.info("the stream belongs to %s:%d (its first valid frame)", *sender)
        for item in items:
            d = self._decide(item, recv)
            send = self._answer(d, item.t, recv, out)
            values = item.values if isinstance(item, Frame) else None
            self._record(d, item.t, values, recv, send)

    def _record(
        self, d: Decision, t: float | None, values, recv: float, send: float | None
    ) -> None:
        self.stats.statuses[d.status] += 1
        self.stats.frame_seen()
        try:
            self.log.write(d, t, values, recv, send)
        except OSError as err:  # a full disk must not stop the predictions
            _LOG.error("log write failed: %s", err)

    def _serves(self, sender: Address) -> bool:
        """Whether a datagram from ``sender`` belongs to the stream (any, before binding)."""
        bound = self.sender
        if bound is None:
            return True
        return sender[0] == bound[0] and bound[1] in (0, sender[1])

    def _foreign(self, sender: Address) -> Decision:
        bound = "{}:{}".format(*self.sender) if self.sender else "?"
        note = f"from {sender[0]}:{sender[1]}; the stream belongs to {bound}"
        if sender not in self._foreign_named and len(self._foreign_named) < MAX_NAMED_FOREIGN:
            self._foreign_named.add(sender)
            _LOG.warning("ignoring datagrams %s (--sender names the one served)", note)
        return Decision("foreign", None, note=note)

    # --- the loop -----------------------------------------------------------------------------

    def run(self, *, ready: Callable[[], None] | None = None) -> dict:
        """Serve until ``stop`` is set; returns (and writes) the summary."""
        cfg = self.cfg
        self.log = FrameLog(cfg.log, self.columns, list(self.meta["outputs"]), flush_s=cfg.flush_s)
        out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            if cfg.axis_tcp is not None:
                source = self._tcp(cfg.axis_tcp)
            else:
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
                try:
                    sock.setsockopt(socket.SOL_SOCKET, SO_RXQ_OVFL, 1)
                    self.stats.kernel_drops = 0
                except OSError:  # not Linux: drops stay unknown (None in the summary)
                    _LOG.warning("SO_RXQ_OVFL not supported: kernel drops are not counted")
                try:
                    sock.bind(cfg.listen)
                except OSError as err:
                    where = "{}:{}".format(*cfg.listen)
                    raise OSError(f"cannot listen on {where}: {err.strerror or err}") from None
                self.address = sock.getsockname()
                sock.settimeout(cfg.poll_s)
                source = self._udp(sock)
            gc.collect()
            gc.freeze()  # the model and buffers are never collected: keep GC passes short
            _LOG.info("serving %s on %s:%d -> %s:%d", cfg.model, *cfg.listen, *cfg.send_to)
            if ready is not None:
                ready()
            for item in source:
                if item is not None:
                    self.handle(*item[:2], out, item[2])
                self.log.maybe_flush()
        finally:
            self._drain(sock)
            self._final_drops(sock)
            sock.close()
            out.close()
            self.log.close()
        return self._write_summary()

    def _drain(self, sock: socket.socket) -> None:
        """Read and count the datagrams still queued at shutdown (for at most ``DRAIN_S``), so
        that datagrams seen, drained and dropped by the kernel add up to those sent."""
        if self.address is None or sock.fileno() < 0:
            return
        sock.setblocking(False)
        ancillary = socket.CMSG_SPACE(4)
        deadline = time.perf_counter() + DRAIN_S
        while time.perf_counter() < deadline:
            try:
                _, anc, _, _ = sock.recvmsg(1, ancillary)
            except InterruptedError:
                continue
            except OSError:  # BlockingIOError: the queue is empty
                return
            self.stats.drained += 1
            self._note_drops(anc)
        _LOG.warning(
            "still receiving after %g s of draining: later datagrams are not counted", DRAIN_S
        )

    def _final_drops(self, sock: socket.socket) -> None:
        """The drop count at shutdown: a datagram carries the count as of its own arrival,
        so drops after the last one are read from /proc/net/udp (Linux) instead."""
        if self.stats.kernel_drops is None or sock.fileno() < 0:
            return
        found = proc_udp_drops(os.fstat(sock.fileno()).st_ino)
        if found is not None:
            self.stats.kernel_drops = max(self.stats.kernel_drops, found)

    def _write_summary(self) -> dict:
        live = {k: getattr(self.live, k) for k in ("filter", "cutoff_hz", "order", "fs_hz")}
        summary = {"model": str(self.cfg.model), "live": live, **self.stats.summary()}
        if self.cfg.summary is not None:
            self.cfg.summary.parent.mkdir(parents=True, exist_ok=True)
            self.cfg.summary.write_text(json.dumps(summary, indent=2))
        return summary


def _numeric(address: Address) -> Address:
    """``address`` with its host resolved to the IPv4 address datagrams arrive from."""
    host, port = address
    try:
        return socket.gethostbyname(host), port
    except OSError as err:
        raise ValueError(f"sender {host}:{port}: the host does not resolve ({err})") from None


def proc_udp_drops(inode: int, path: str = "/proc/net/udp") -> int | None:
    """The kernel's drop counter of the UDP socket with this inode (None: not found)."""
    try:
        lines = Path(path).read_text().splitlines()[1:]
    except OSError:
        return None
    for line in lines:
        fields = line.split()
        if len(fields) >= 13 and fields[9] == str(inode):
            return int(fields[12])
    return None


def install_signal_handlers(stop: threading.Event) -> None:
    """SIGINT and SIGTERM set ``stop`` (main thread only)."""

    def handler(signum: int, _frame: object) -> None:
        stop.set()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)


def serve(cfg: ServiceConfig, *, announce: bool = True) -> dict:
    """Run the service in the main thread with signal handlers; prints ``ready HOST:PORT``
    (the bound address) on stdout once it serves."""
    service = Service(cfg)
    install_signal_handlers(service.stop)

    def ready() -> None:
        host, port = service.address or ("tcp", 0)
        print(f"ready {host}:{port}", flush=True)

    return service.run(ready=ready if announce else None)
