"""Test-session order: ``make test`` runs the suite on two workers (pytest-xdist,
``--dist loadfile``: a file stays on one worker, so its module fixtures run once). The
workflow file is the longest, so it is collected first: one worker starts it at once while
the other works through the rest (tests/test_xdist.py checks both). The SLURM test runs in a
second, plain pytest call: inside an xdist worker the local slurmd could not launch its jobs
("slurmstepd failed to send return code: Resource temporarily unavailable"), alone it passes.

``--dist loadgroup`` is not used: pytest-xdist 3.8 marks a group by rewriting
``item._nodeid``, which pytest 9 no longer reads, so every test became its own group and a
module's tests (and its tiny workflow run) were spread over both workers."""


def pytest_collection_modifyitems(config, items):
    items.sort(key=lambda item: 0 if item.get_closest_marker("workflow") else 1)
