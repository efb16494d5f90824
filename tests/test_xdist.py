"""``make test``'s parallel call keeps a test file on one worker (its module fixtures, such
as the tiny workflow run, run once) and starts the workflow file first."""

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

FILE = """
import os
import pytest
{mark}

@pytest.fixture(scope="module")
def once():
    with open(os.environ["XDIST_LOG"], "a") as log:
        log.write("fixture {name} " + os.environ["PYTEST_XDIST_WORKER"] + "\\n")


@pytest.mark.parametrize("i", range(6))
def test_it(once, i):
    with open(os.environ["XDIST_LOG"], "a") as log:
        log.write("test {name} " + os.environ["PYTEST_XDIST_WORKER"] + "\\n")
"""


def make_test_options() -> list[str]:
    """The options of the Makefile's parallel pytest call (``-n``, ``--dist``)."""
    line = next(x for x in (ROOT / "Makefile").read_text().splitlines() if " -n " in x)
    words = shlex.split(line.split("pytest", 1)[1])
    options = words[: words.index("-m")] if "-m" in words else words
    assert "-n" in options and "--dist" in options, line
    return options


def test_make_test_keeps_each_file_on_one_worker(tmp_path):
    shutil.copy(ROOT / "tests" / "conftest.py", tmp_path / "conftest.py")
    (tmp_path / "pytest.ini").write_text("[pytest]\nmarkers =\n    workflow: slow\n")
    names = ["test_a", "test_b", "test_c", "test_z_workflow"]
    for name in names:
        mark = "pytestmark = pytest.mark.workflow" if "workflow" in name else ""
        (tmp_path / f"{name}.py").write_text(FILE.format(mark=mark, name=name))
    log = tmp_path / "log.txt"
    env = {**os.environ, "XDIST_LOG": str(log)}
    cmd = [sys.executable, "-m", "pytest", "-p", "no:cacheprovider", *make_test_options()]
    done = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-3000:]
    events = [line.split() for line in log.read_text().splitlines()]
    for name in names:
        workers = {w for kind, n, w in events if n == name}
        fixtures = [w for kind, n, w in events if n == name and kind == "fixture"]
        assert len(workers) == 1 and len(fixtures) == 1, (name, events)
    assert len({w for _, _, w in events}) == 2  # both workers were used
    first = {}
    for _, name, worker in events:
        first.setdefault(worker, name)
    assert "test_z_workflow" in first.values()  # collected first though named last
    assert re.search(r"24 passed", done.stdout)
