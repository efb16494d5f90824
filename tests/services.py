"""Local services for the cluster and dashboard tests: Debian packages, daemons, free ports.

Every daemon is a child process started here and stopped by the caller's finalizer, so a
failing test leaves nothing running.
"""

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import time
import urllib.request
from collections.abc import Callable, Sequence
from pathlib import Path

import pytest

APT_TIMEOUT_S = 900


def ensure_debian_packages(packages: Sequence[str], binaries: Sequence[str]) -> None:
    """Install Debian packages whose binaries are missing, or skip the test saying why."""
    if all(shutil.which(b) or Path(b).exists() for b in binaries):
        return
    if os.geteuid() != 0 or not shutil.which("apt-get"):
        pytest.skip(f"needs {', '.join(packages)} (apt-get as root is not available)")
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    for cmd in (["apt-get", "update", "-q"], ["apt-get", "install", "-y", "-q", *packages]):
        try:
            done = subprocess.run(
                cmd, capture_output=True, text=True, env=env, timeout=APT_TIMEOUT_S
            )
        except subprocess.TimeoutExpired:
            pytest.skip(f"{' '.join(cmd)} timed out")
        if done.returncode != 0:
            pytest.skip(f"{' '.join(cmd)} failed: {done.stderr[-500:]}")
    missing = [b for b in binaries if not (shutil.which(b) or Path(b).exists())]
    if missing:
        pytest.skip(f"installed {', '.join(packages)} but {missing} still missing")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(check: Callable[[], bool], what: str, *, timeout_s: float, poll_s: float = 0.5):
    """Poll ``check`` until it holds; fail naming ``what`` after ``timeout_s`` seconds."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            if check():
                return
        except OSError:  # not up yet: connection refused or reset
            pass
        time.sleep(poll_s)
    raise AssertionError(f"{what} not ready after {timeout_s:.0f} s")


def http_ok(url: str) -> bool:
    with urllib.request.urlopen(url, timeout=5) as response:
        return response.status == 200


class Daemons:
    """Processes started for one test, each in its own process group, stopped in reverse."""

    def __init__(self, logdir: Path):
        self.logdir = logdir
        self.procs: list[tuple[str, subprocess.Popen]] = []
        self._logs = []

    def start(
        self, name: str, cmd: Sequence[str], *, stdout: Path | None = None, **kwargs
    ) -> subprocess.Popen:
        """Start ``cmd`` logging to ``<logdir>/<name>.log`` (its stdout to ``stdout`` if
        given); ``kwargs`` go to Popen."""
        log = open(self.logdir / f"{name}.log", "w")  # noqa: SIM115 (closed in stop)
        out = open(stdout, "w") if stdout else None  # noqa: SIM115 (closed in stop)
        proc = subprocess.Popen(
            list(cmd),
            stdin=subprocess.DEVNULL,  # not the test runner's (an xdist worker's is a pipe)
            stdout=out or log,
            stderr=log if out else subprocess.STDOUT,
            start_new_session=True,
            **kwargs,
        )
        self.procs.append((name, proc))
        self._logs += [f for f in (log, out) if f]
        return proc

    def alive(self, name: str) -> bool:
        return any(n == name and p.poll() is None for n, p in self.procs)

    def log(self, name: str) -> str:
        path = self.logdir / f"{name}.log"
        return path.read_text(errors="replace")[-3000:] if path.exists() else ""

    def stop(self, timeout_s: float = 10) -> None:
        """SIGTERM each process group, SIGKILL what is left after ``timeout_s``."""
        for _, proc in reversed(self.procs):
            _signal_group(proc, signal.SIGTERM)
        for _, proc in reversed(self.procs):
            try:
                proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                _signal_group(proc, signal.SIGKILL)
                proc.wait(timeout=timeout_s)
        for log in self._logs:
            log.close()
        self.procs.clear()
        self._logs.clear()


def _signal_group(proc: subprocess.Popen, sig: int) -> None:
    with contextlib.suppress(ProcessLookupError):  # the group has already gone
        os.killpg(proc.pid, sig)
