"""A folder of recordings: ``<folder>/<protocol>/<subject>/<session>.<csv|bvh>``.

Beside each recording, optionally, ``<session>.events.csv`` (cue timing) and
``<session>.json`` (metadata: ``amputee``, ``segments``, ``targets``...). Subject and session
names are letters, digits, ``_`` and ``-`` (the workflow's wildcard constraints). Hidden
files, the sidecars and other files (notes) are not recordings; a folder or a ``.csv`` /
``.bvh`` file that looks meant as a subject or a recording but cannot be read as one (a bad
name, a broken link, not a regular file) is skipped with a warning line naming it and why.
"""

import os
import re
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from synergy_elbow.angles import ELBOW
from synergy_elbow.io.plain import RecordingError, sidecar_paths
from synergy_elbow.io.sidecar import read_meta

NAME = re.compile(r"[A-Za-z0-9_-]+")  # whole names (fullmatch): the wildcard constraints
ALLOWED = "A-Z a-z 0-9 _ -"
SUFFIXES = (".csv", ".bvh")


def _name_problem(name: str, what: str) -> str | None:
    """Why a subject or session name cannot be a wildcard value (None: it can)."""
    if NAME.fullmatch(name):
        return None
    odd = sorted({c for c in name if not NAME.fullmatch(c)})
    shown = ", ".join(f"{c!r} (U+{ord(c):04X})" for c in odd)
    return f"{what} name has characters outside {ALLOWED}: {shown}"


def _broken(path: Path) -> bool:
    return path.is_symlink() and not path.exists()


def _has_recording_suffix(path: Path) -> bool:
    """A recording's name: not hidden, ``.csv`` or ``.bvh``, not a ``.events.csv`` sidecar."""
    name = path.name.lower()
    return (
        not name.startswith(".")
        and path.suffix.lower() in SUFFIXES
        and not name.endswith(".events.csv")
    )


def _subject_problem(path: Path) -> str | None:
    """Why an entry of a protocol folder is skipped (None: it is a subject folder)."""
    if _broken(path):
        return "a broken symbolic link"
    if not path.is_dir():
        return "a recording outside a subject folder"
    return _name_problem(path.name, "subject folder")


def _recording_problem(path: Path) -> str | None:
    """Why a file with a recording's name is skipped (None: it is a recording)."""
    if _broken(path):
        return "a broken symbolic link"
    if not path.is_file():
        return "not a regular file"
    return _name_problem(path.stem, "session")


@dataclass(frozen=True)
class Scan:
    """What a protocol folder holds: its recordings and the entries skipped, with why."""

    recordings: list[tuple[str, str, str]]  # sorted (subject, session, path)
    skipped: list[str]  # one line per entry: "<path>: skipped: <why>"


def scan_folder(folder: str | os.PathLike, protocol: str) -> Scan:
    """The recordings of one protocol, and every entry that looks meant as a subject folder
    or a recording but is skipped (a bad name, a broken link, not a regular file). Hidden
    entries, sidecars and other files (notes) are not recordings and are not listed.

    Two recordings of one session (``s1.csv`` and ``s1.bvh``) are ambiguous: an error.
    """
    root = Path(folder) / protocol
    if not root.is_dir():
        return Scan([], [])
    found: dict[tuple[str, str], str] = {}
    skipped: list[str] = []
    for entry in sorted(root.iterdir()):
        if entry.name.startswith(".") or not (
            entry.is_dir() or _broken(entry) or _has_recording_suffix(entry)
        ):
            continue
        if why := _subject_problem(entry):
            skipped.append(f"{entry}: skipped: {why}")
            continue
        for path in sorted(p for p in entry.iterdir() if _has_recording_suffix(p)):
            if why := _recording_problem(path):
                skipped.append(f"{path}: skipped: {why}")
                continue
            _add(found, (entry.name, path.stem), path)
    return Scan([(s, k, p) for (s, k), p in sorted(found.items())], skipped)


def _add(found: dict[tuple[str, str], str], key: tuple[str, str], path: Path) -> None:
    if key in found:
        raise RecordingError(
            f"{path}: two recordings of session {key[1]!r} ({Path(found[key]).name} "
            f"and {path.name}); keep one"
        )
    found[key] = str(path)


def discover_recordings(folder: str | os.PathLike, protocol: str) -> list[tuple[str, str, str]]:
    """Sorted ``(subject, session, path)`` of one protocol's recordings (:func:`scan_folder`)."""
    return scan_folder(folder, protocol).recordings


def load_options(importer: Mapping[str, Any]) -> dict[str, Any]:
    """The ``load_recording`` options of the ``data.importer`` config slice."""
    return {k: v for k, v in importer.items() if k != "max_target_distance_m"}


@dataclass(frozen=True)
class Discovered:
    """One protocol's recordings in a folder, and which subjects have no elbow angles."""

    files: dict[tuple[str, str], str]  # (subject, session) -> recording
    without_elbow: dict[str, str]  # subject -> why (an amputee, or no elbow in any session)
    skipped: tuple[str, ...] = ()  # entries not read, one line each with why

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


def discover(
    folder: str | os.PathLike,
    protocol: str,
    *,
    options: Mapping[str, Any],
    targets: Collection[int],
) -> Discovered:
    """The recordings of ``protocol`` and the subjects without elbow angles.

    A subject has none only when a sidecar says ``"amputee": true`` or when every one of
    its sessions lacks both elbow columns; a subject with elbow data in some session is
    able-bodied, and a session missing a column fails its own check, naming the column.
    A sidecar that says ``"amputee": false`` on a session without elbow columns is an error
    naming both files. Every sidecar is read (``io.sidecar``), ``targets`` being the
    protocol's target numbers (``cohort.params.PROTOCOL_TARGETS``).
    """
    listing = scan_folder(folder, protocol)
    files = {(s, k): p for s, k, p in listing.recordings}
    without: dict[str, str] = {}
    for subject in sorted({s for s, _ in files}):
        paths = [p for (s, _), p in sorted(files.items()) if s == subject]
        flagged = []
        lacking = []
        for path in paths:
            meta_path = sidecar_paths(path)["meta"]
            amputee = read_meta(meta_path, targets=targets).get("amputee")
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
    return Discovered(files=files, without_elbow=without, skipped=tuple(listing.skipped))
