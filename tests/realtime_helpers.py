"""Running the real-time service from tests: one UDP loopback set-up for every test."""

import socket
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from synergy_elbow.realtime.protocol import parse_output
from synergy_elbow.realtime.replay import replay
from synergy_elbow.realtime.service import Service, ServiceConfig


@contextmanager
def udp_service(
    model: Path, *, log: Path | None = None, timeout_s: float = 5.0, **options: object
) -> Iterator[tuple[Service, socket.socket]]:
    """The service on a free loopback port, answering to a bound sink; stopped on exit.
    ``options``: more ``ServiceConfig`` fields (``sender``, ``live``...)."""
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", 0))
    sink.settimeout(timeout_s)
    cfg = ServiceConfig(
        model=model, listen=("127.0.0.1", 0), send_to=sink.getsockname(), log=log, **options
    )
    service = Service(cfg)
    ready = threading.Event()
    thread = threading.Thread(target=service.run, kwargs={"ready": ready.set})
    thread.start()
    try:
        assert ready.wait(10), "the service did not start within 10 s"
        yield service, sink
    finally:
        service.stop.set()
        thread.join(5)
        sink.close()


def replay_through(model: Path, frames: np.ndarray, *, log: Path | None = None) -> list:
    """Replay ``frames`` at 120 Hz through a fresh service; the parsed answers, in order
    (read while the replay runs: a socket's default buffer holds about 250 answers)."""
    with udp_service(model, log=log) as (service, sink):
        answers: list = []
        sink.settimeout(1.0)

        def receive() -> None:
            while True:
                try:
                    answers.append(parse_output(sink.recv(256)))
                except TimeoutError:
                    return

        reader = threading.Thread(target=receive)
        reader.start()
        replay(frames, service.address, rate_hz=120.0)
        reader.join()
        return answers
