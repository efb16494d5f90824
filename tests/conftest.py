"""Test-session order: ``make test`` runs the suite on two workers (pytest-xdist,
``--dist loadfile``: a file stays on one worker, so a module's fixtures run once). The
workflow files are the longest, so they are collected first: one worker starts them at
once while the other works through the rest."""


def pytest_collection_modifyitems(config, items):
    items.sort(key=lambda item: 0 if item.get_closest_marker("workflow") else 1)
