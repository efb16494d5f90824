"""Rebuild the shipped UE_ADLdatabase files from a checkout of the original repository.

    .venv/bin/python resources/ue_adl/rebuild.py PATH/TO/UE_ADLdatabase [--out DIR]

PATH is a work tree of github.com/MiaH-kin/UE_ADLdatabase at commit ``SOURCE_COMMIT`` (a
clone, or ``git archive`` of it unpacked). ``--out`` defaults to this file's folder. Writes
``angles.parquet``, the ``MARKER_FILES``, ``static.parquet`` and ``subjects.csv`` (README.md
beside this file describes them). Deterministic: the same source and the locked pyarrow
give byte-identical files. Needs the installed package (its Vicon reader), numpy and pyarrow
(the subject sheet is read from the xlsx's XML directly; openpyxl is not a project
dependency).
"""

import argparse
import hashlib
import re
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from synergy_elbow.io.plain import RecordingError
from synergy_elbow.io.ue_adl import MARKER_FILES
from synergy_elbow.io.vicon import parse_number, parse_trajectories

SOURCE_REPO = "https://github.com/MiaH-kin/UE_ADLdatabase"
SOURCE_COMMIT = "d196e59b49d60e57e6ae2199bc6a266a804aac10"
SUBJECTS = tuple(f"ADL{n:03d}" for n in range(1, 17))
TASKS = ("A", "C", "D", "F")  # reaching Across, Comb hair, Drink, Forward reaching
TRIALS = (1, 2, 3, 4, 5)
RATE_HZ = 100
ANGLE_COLUMNS = (
    "Finger Velocity",
    "Scap_X",
    "Scap_Y",
    "Scap_Z",
    "Shoulder horiz abd-adduction",
    "Shoulder flexion-extension",
    "Shoulder internal-external rotation",
    "elbow flexion-extension",
    "forearm pronation-supination",
    "wrist flexion-extension",
    "wrist radial-ulnar deviation",
)
# Fixed-point steps: values are stored as int32 multiples of these (far below the data's
# resolution: Vicon's stated 2 mm; angles low-passed at 10 Hz), which with delta encoding
# keeps angles and markers together under the 10 MB budget that float32 would exceed.
ANGLE_STEP = 1e-4  # deg (Finger Velocity: its own, unstated unit)
MARKER_STEP = 0.1  # mm
# Dynamic trials: the right arm's clusters and markers, the sternum and the left shoulder
# cluster (a second trunk-side cluster for a thorax frame). The anatomical landmarks (GTH,
# LEP, MEP, SPR, SPU) are empty in every dynamic trial; they are in static.parquet.
DYNAMIC_MARKERS = (
    *(f"RSHO{i}" for i in range(1, 5)),
    *(f"RUAR{i}" for i in range(1, 5)),
    *(f"RLAR{i}" for i in range(1, 5)),
    *(f"RHAN{i}" for i in range(1, 5)),
    "RFTP",
    "RFB",
    "RTHUM",
    "STRN",
    *(f"LSHO{i}" for i in range(1, 5)),
)
SUBJECT_COLUMNS = (
    "Participant",
    "Age",
    "Gender",
    "Height",
    "Weight",
    "Injury",
    "Diagnosis",
    "HandednessScore",
    "LUA",
    "LLA",
    "RUA",
    "RLA",
    "HandtoStart",
    "Task1",
    "Task2",
    "Task3",
    "Task4",
    "Notes",
)
KEY_FIELDS = [
    pa.field("subject", pa.string()),
    pa.field("task", pa.string()),
    pa.field("trial", pa.int32()),
]
XLSX_NS = {"m": "http://schemas.openxmlformats.org/spreadsheetml/2006/main"}


class SourceError(ValueError):
    """A source file that is missing or not in the expected layout (names the file)."""


def trial_stem(subject: str, task: str, trial: int) -> str:
    """The original file stem of a right-arm trial, e.g. ``ADL001/ADL001FR1``."""
    return f"{subject}/{subject}{task}R{trial}"


def read_text(path: Path) -> str:
    """A source CSV as text (UTF-8, a byte-order mark dropped)."""
    if not path.is_file():
        raise SourceError(f"{path}: missing")
    return path.read_bytes().decode("utf-8-sig")


def read_angles(path: Path) -> np.ndarray:
    """An ``*angles.csv`` file: header ``ANGLE_COLUMNS``, one row per 100 Hz frame."""
    lines = read_text(path).splitlines()
    header = tuple(lines[0].split(","))
    if header != ANGLE_COLUMNS:
        raise SourceError(f"{path}, line 1: header {header!r}, expected {ANGLE_COLUMNS!r}")
    rows = [line.split(",") for line in lines[1:] if line]
    bad = next((i for i, r in enumerate(rows) if len(r) != len(ANGLE_COLUMNS)), None)
    if bad is not None:
        raise SourceError(f"{path}, line {bad + 2}: {len(rows[bad])} values, expected 11")
    return np.array([[parse_number(v) for v in r] for r in rows], dtype=np.float64)


def read_trajectories(path: Path, subject: str) -> tuple[list[str], np.ndarray]:
    """A Vicon Nexus trajectory export: marker names and (frames, 2 + 3 * markers) values.

    Parsed by the package's reader (``synergy_elbow.io.vicon.parse_trajectories``, which
    documents the layout); here the rate must be 100 and every label ``<subject>:<marker>``.
    """
    try:
        parsed = parse_trajectories(path, read_text(path))
    except RecordingError as err:
        raise SourceError(str(err)) from None
    if parsed.rate != str(RATE_HZ):
        raise SourceError(f"{path}, line 2: rate {parsed.rate!r}, expected 100")
    names = [label.removeprefix(f"{subject}:") for label in parsed.labels]
    if any(":" in n for n in names):
        raise SourceError(f"{path}, line 3: marker names not all '{subject}:<marker>'")
    return names, parsed.values


def fixed_point(values: np.ndarray, step: float) -> pa.Array:
    """int32 multiples of ``step`` (round half to even), NaN as null."""
    scaled = np.round(values / step)
    if np.nanmax(np.abs(scaled), initial=0) >= 2**31:
        raise SourceError(f"a value beyond the int32 range at step {step}")
    mask = np.isnan(scaled)
    return pa.array(np.where(mask, 0, scaled).astype(np.int32), mask=mask)


def field(name: str, dtype: pa.DataType, unit: str = "", step: float | None = None) -> pa.Field:
    """A column carrying its unit and fixed-point step (if any) as field metadata."""
    meta = ({"unit": unit} if unit else {}) | ({"step": repr(step)} if step is not None else {})
    return pa.field(name, dtype, metadata=meta or None)


def key_columns(subject: str, task: str, trial: int, n: int) -> dict[str, pa.Array]:
    """The subject, task and trial keys repeated over ``n`` rows."""
    return {
        "subject": pa.array([subject] * n, pa.string()),
        "task": pa.array([task] * n, pa.string()),
        "trial": pa.array(np.full(n, trial, dtype=np.int32)),
    }


def angles_table(source: Path) -> pa.Table:
    """All right-arm angle files, long by frame (``frame`` 0 = the first cropped sample)."""
    parts = []
    for subject in SUBJECTS:
        for task in TASKS:
            for trial in TRIALS:
                values = read_angles(source / f"{trial_stem(subject, task, trial)}angles.csv")
                n = len(values)
                cols = key_columns(subject, task, trial, n)
                cols["frame"] = pa.array(np.arange(n, dtype=np.int32))
                for j, name in enumerate(ANGLE_COLUMNS):
                    cols[name] = fixed_point(values[:, j], ANGLE_STEP)
                parts.append(pa.table(cols))
    units = {"Finger Velocity": "as in the source (unstated)"}
    schema = pa.schema(
        [
            *KEY_FIELDS,
            field("frame", pa.int32(), "frame"),
            *(field(c, pa.int32(), units.get(c, "deg"), ANGLE_STEP) for c in ANGLE_COLUMNS),
        ]
    )
    return pa.concat_tables(parts).cast(schema)


def marker_columns(names: list[str], values: np.ndarray, keep: tuple[str, ...], where: Path):
    """The ``keep`` markers' X, Y, Z columns (fixed point, mm), in ``keep`` order."""
    cols = {}
    for marker in keep:
        if marker not in names:
            raise SourceError(f"{where}: marker {marker!r} missing")
        k = 2 + 3 * names.index(marker)
        for a, axis in enumerate("XYZ"):
            cols[f"{marker}_{axis}"] = fixed_point(values[:, k + a], MARKER_STEP)
    return cols


def markers_schema(markers: tuple[str, ...], keys: list[pa.Field]) -> pa.Schema:
    """Key columns, the Vicon ``Frame`` number, then ``<marker>_<axis>`` in mm."""
    xyz = [field(f"{m}_{a}", pa.int32(), "mm", MARKER_STEP) for m in markers for a in "XYZ"]
    return pa.schema([*keys, field("Frame", pa.int32(), "frame"), *xyz])


def markers_table(source: Path, tasks: tuple[str, ...]) -> pa.Table:
    """The right-arm trials' marker trajectories of ``tasks``, every exported frame."""
    parts = []
    for subject in SUBJECTS:
        for task in tasks:
            for trial in TRIALS:
                path = source / f"{trial_stem(subject, task, trial)}.csv"
                names, values = read_trajectories(path, subject)
                cols = key_columns(subject, task, trial, len(values))
                cols["Frame"] = pa.array(values[:, 0].astype(np.int32))
                cols |= marker_columns(names, values, DYNAMIC_MARKERS, path)
                parts.append(pa.table(cols))
    schema = markers_schema(DYNAMIC_MARKERS, KEY_FIELDS)
    return pa.concat_tables(parts).cast(schema)


def has_samples(marker: str, names: list[str], values: np.ndarray) -> bool:
    """Whether ``marker`` is in the export and seen in at least one frame."""
    if marker not in names:
        return False
    k = 2 + 3 * names.index(marker)
    return bool(np.isfinite(values[:, k : k + 3]).any())


def static_table(source: Path) -> pa.Table:
    """Each subject's static calibration trial: every marker that holds any sample."""
    tables = {}
    for subject in SUBJECTS:
        path = source / subject / f"{subject}_static.csv"
        names, values = read_trajectories(path, subject)
        tables[subject] = (path, names, values)
    seen = [
        m
        for m in tables[SUBJECTS[0]][1]
        if any(has_samples(m, n, v) for _, n, v in tables.values())
    ]
    parts = []
    for subject, (path, names, values) in tables.items():
        cols = key_columns(subject, "static", 0, len(values))
        del cols["task"], cols["trial"]
        cols["Frame"] = pa.array(values[:, 0].astype(np.int32))
        cols |= marker_columns(names, values, tuple(seen), path)
        parts.append(pa.table(cols))
    return pa.concat_tables(parts).cast(markers_schema(tuple(seen), KEY_FIELDS[:1]))


def xlsx_rows(path: Path) -> list[dict[str, str]]:
    """The first sheet of an xlsx as rows of {column letter: cell text}, shared strings resolved."""
    if not path.is_file():
        raise SourceError(f"{path}: missing")
    with zipfile.ZipFile(path) as z:
        sst_root = ElementTree.fromstring(z.read("xl/sharedStrings.xml"))
        sheet = ElementTree.fromstring(z.read("xl/worksheets/sheet1.xml"))
    strings = ["".join(t.text or "" for t in si.iter(f"{{{XLSX_NS['m']}}}t")) for si in sst_root]
    rows = []
    for row in sheet.find("m:sheetData", XLSX_NS).findall("m:row", XLSX_NS):
        cells = {}
        for c in row.findall("m:c", XLSX_NS):
            v = c.find("m:v", XLSX_NS)
            if v is not None:
                text = strings[int(v.text)] if c.get("t") == "s" else v.text
                cells[re.sub(r"\d+", "", c.get("r"))] = text.strip()
        rows.append(cells)
    return rows


def subjects_csv(source: Path) -> str:
    """``ADLinfo.xlsx``'s rows of the 16 recorded subjects, every column, as CSV text.

    The sheet also lists ADL017-ADL158 with a planned start hand and task order only (never
    recorded); those rows are left out. Cell text is kept as the sheet stores it.
    """
    path = source / "ADLinfo.xlsx"
    rows = xlsx_rows(path)
    letters = [chr(ord("A") + i) for i in range(len(SUBJECT_COLUMNS))]
    header = tuple(rows[0].get(x, "") for x in letters)
    if header != SUBJECT_COLUMNS:
        raise SourceError(f"{path}: header {header!r}, expected {SUBJECT_COLUMNS!r}")
    by_id = {r.get("A"): r for r in rows[1:]}
    lines = [",".join(SUBJECT_COLUMNS)]
    for subject in SUBJECTS:
        if subject not in by_id:
            raise SourceError(f"{path}: no row for {subject}")
        cells = [by_id[subject].get(x, "") for x in letters]
        if any("," in c or '"' in c for c in cells):
            raise SourceError(f"{path}: a cell of {subject} holds a comma or a quote")
        lines.append(",".join(cells))
    return "\n".join(lines) + "\n"


def source_digest(source: Path) -> str:
    """sha256 over the names and bytes of every source file read, in a fixed order."""
    files = ["ADLinfo.xlsx", *(f"{s}/{s}_static.csv" for s in SUBJECTS)]
    for s in SUBJECTS:
        for t in TASKS:
            for k in TRIALS:
                files += [f"{trial_stem(s, t, k)}.csv", f"{trial_stem(s, t, k)}angles.csv"]
    h = hashlib.sha256()
    for name in files:
        h.update(name.encode() + b"\0" + (source / name).read_bytes())
    return h.hexdigest()


def write_parquet(table: pa.Table, path: Path, description: str, digest: str) -> None:
    """zstd Parquet, delta-encoded integers, provenance in the file metadata."""
    meta = {
        "source_repo": SOURCE_REPO,
        "source_commit": SOURCE_COMMIT,
        "source_sha256": digest,
        "rate_hz": str(RATE_HZ),
        "description": description,
        "licence": "MIT, Copyright (c) 2021 MiaH-kin (LICENSE beside this file)",
    }
    table = table.replace_schema_metadata({k: v.encode() for k, v in meta.items()})
    strings = [f.name for f in table.schema if pa.types.is_string(f.type)]
    encodings = {f.name: "DELTA_BINARY_PACKED" for f in table.schema if f.name not in strings}
    pq.write_table(
        table,
        path,
        compression="zstd",
        compression_level=19,
        use_dictionary=strings,
        column_encoding=encodings,
        row_group_size=1 << 20,
    )


def rebuild(source: Path, out: Path) -> list[Path]:
    """Write the four shipped files from the checkout ``source`` into ``out``; their paths."""
    digest = source_digest(source) if (source / "ADLinfo.xlsx").is_file() else ""
    if not digest:
        raise SourceError(f"{source / 'ADLinfo.xlsx'}: missing (not a UE_ADLdatabase checkout?)")
    out.mkdir(parents=True, exist_ok=True)
    write_parquet(angles_table(source), out / "angles.parquet", "right-arm angles", digest)
    for name, tasks in MARKER_FILES.items():
        what = f"right-arm trials, tasks {', '.join(tasks)}"
        write_parquet(markers_table(source, tasks), out / name, what, digest)
    write_parquet(static_table(source), out / "static.parquet", "static trials", digest)
    (out / "subjects.csv").write_text(subjects_csv(source), encoding="utf-8", newline="\n")
    names = ("angles.parquet", *MARKER_FILES, "static.parquet", "subjects.csv")
    return [out / n for n in names]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("source", type=Path, help="a checkout of UE_ADLdatabase")
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent)
    args = parser.parse_args(argv)
    try:
        written = rebuild(args.source, args.out)
    except (SourceError, RecordingError, OSError) as err:
        print(f"rebuild.py: {err}", file=sys.stderr)
        return 1
    for path in written:
        print(f"{path}  {path.stat().st_size} bytes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
