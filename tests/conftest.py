"""Test-session order and placement: ``make test`` runs the suite on two workers
(pytest-xdist, ``--dist loadgroup``). Every file is one group, so a file stays on one worker
and its module fixtures run once; the workflow-marked files form one group. That group is
the longest, so it is collected first: one worker starts it at once while the other works
through the rest. The SLURM test runs in a second, plain pytest call: inside an xdist
worker the local slurmd could not launch its jobs ("slurmstepd failed to send return code:
Resource temporarily unavailable"), alone it passes."""

import pytest


def pytest_collection_modifyitems(config, items):
    for item in items:
        workflow = item.get_closest_marker("workflow") is not None
        item.add_marker(pytest.mark.xdist_group("workflow" if workflow else item.path.name))
    items.sort(key=lambda item: 0 if item.get_closest_marker("workflow") else 1)
