"""A folder of recordings: ``<folder>/<protocol>/<subject>/<session>.<csv|bvh>``.

Beside each recording, optionally, ``<session>.events.csv`` (cue timing) and
``<session>.json`` (metadata: ``amputee``, ``segments``, ``targets``...). Subject and session
names are letters, digits, ``_`` and ``-`` (the workflow's wildcard constraints); anything
else in the folder (notes, hidden files, sidecars) is not a recording.
"""

import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from synergy_elbow.angles import ELBOW
from synergy_elbow.io.plain import PROTOCOL_TARGETS, RecordingError, sidecar_paths
from synergy_elbow.io.sidecar import read_meta

NAME = re.compile(r"^[A-Za-z0-9_-]+$")
SUFFIXES = (".csv", ".bvh")


def discover_recordings(folder: str | os.PathLike, protocol: str) -> list[tuple[str, str, str]]:
    """Sorted ``(subject, session, path)`` of one protocol's recordings.

    Two recordings of one session (``s1.csv`` and ``s1.bvh``) are ambiguous: an error.
    """
    root = Path(folder) / protocol
    if not root.is_dir():
        return []
    found: dict[tuple[str, str], str] = {}
    for subject_dir in sorted(p for p in root.iterdir() if p.is_dir() and NAME.match(p.name)):
        for path in sorted(subject_dir.iterdir()):
            if path.suffix.lower() not in SUFFIXES or not path.is_file():
                continue
            session = path.name[: -len(path.suffix)]
            if not NAME.match(session):  # s1.events.csv, .hidden.csv, "s 1.csv"
                continue
            key = (subject_dir.name, session)
            if key in found:
                raise RecordingError(
                    f"{path}: two recordings of session {session!r} ({Path(found[key]).name} "
                    f"and {path.name}); keep one"
                )
            found[key] = str(path)
    return [(s, k, p) for (s, k), p in sorted(found.items())]


def load_options(importer: Mapping[str, Any]) -> dict[str, Any]:
    """The ``load_recording`` options of the ``data.importer`` config slice."""
    return {k: v for k, v in importer.items() if k != "max_target_distance_m"}


@dataclass(frozen=True)
class Discovered:
    """One protocol's recordings in a folder, and which subjects have no elbow angles."""

    files: dict[tuple[str, str], str]  # (subject, session) -> recording
    without_elbow: dict[str, str]  # subject -> why (an amputee, or no elbow in any session)

    def subjects(self) -> list[str]:
        return sorted({s for s, _ in self.files})

    def sessions(self, subject: str) -> list[str]:
        return sorted(k for s, k in self.files if s == subject)


def _elbow_columns(path: str, options: Mapping[str, Any]) -> list[str]:
    """The elbow columns a recording provides; an empty or unreadable file is an error."""
    from synergy_elbow.io import available_columns  # the readers import this module

    if os.path.getsize(path) == 0:
        raise RecordingError(f"{path}: empty file (expected a CSV or BVH recording)")
    try:
        columns = available_columns(path, **options)
    except (OSError, UnicodeError) as err:
        raise RecordingError(f"{path}: unreadable ({err})") from err
    return [c for c in ELBOW if c in columns]


def discover(folder: str | os.PathLike, protocol: str, *, options: Mapping[str, Any]) -> Discovered:
    """The recordings of ``protocol`` and the subjects without elbow angles.

    A subject has none only when a sidecar says ``"amputee": true`` or when every one of
    its sessions lacks both elbow columns; a subject with elbow data in some session is
    able-bodied, and a session missing a column fails its own check, naming the column.
    A sidecar that says ``"amputee": false`` on a session without elbow columns is an error
    naming both files.
    """
    files = {(s, k): p for s, k, p in discover_recordings(folder, protocol)}
    without: dict[str, str] = {}
    for subject in sorted({s for s, _ in files}):
        paths = [p for (s, _), p in sorted(files.items()) if s == subject]
        flagged = []
        lacking = []
        for path in paths:
            meta_path = sidecar_paths(path)["meta"]
            amputee = read_meta(meta_path, targets=PROTOCOL_TARGETS[protocol]).get("amputee")
            elbow = _elbow_columns(path, options)
            if amputee is True:
                flagged.append(path)
            elif amputee is False and not elbow:
                raise RecordingError(
                    f"{path}: no elbow columns ({', '.join(ELBOW)}), but its sidecar "
                    f'{meta_path} says "amputee": false; add the columns or set it true'
                )
            if not elbow:
                lacking.append(path)
        if flagged:
            without[subject] = f"amputee in its sidecar ({Path(flagged[0]).with_suffix('.json')})"
        elif len(lacking) == len(paths):
            without[subject] = f"no elbow columns in any of its {len(paths)} recording(s)"
    return Discovered(files=files, without_elbow=without)
