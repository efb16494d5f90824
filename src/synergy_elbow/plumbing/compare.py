"""Compare every Parquet table of two completed runs: the same science, value for value.

``python -m synergy_elbow.compare BEFORE AFTER`` reads each ``results/**.parquet`` under
both working directories (the MLflow store and the logs aside), drops the wall-time columns
(``train_s``: how long a job took is no result), and requires the rest to be identical:
same files, columns, dtypes, rows in the same order and exactly equal values (NaN equal to
NaN). A differing column is named with its first differing row, how many of its values
differ and, if numeric, the largest difference (so a change said to be float rounding
shows its size; the table still differs). The tables' schema names ride in the Parquet
metadata and are not compared. It prints one line per differing file and exits 1 if any
differs, so a refactor can show that it changed no number (issue 12).

A refactor that renames a column says so: ``--renamed OLD=NEW`` compares the before run's
``OLD`` with the after run's ``NEW`` (in a table that had no ``NEW`` before and has one after;
a table that kept ``OLD`` as it was passes too), ``--added NAME`` leaves a column that only the
after run has out. Each table's rows and every other column must still be identical; where
either option touches a table, the columns' order is not compared. A column whose values
became text (study 1's ``inputs``: the code ``6`` became the name ``"6"``) is declared with
``--as-text NAME``: where the after run holds text and the before run did not, the before
values are compared as their text (``str``), so every value must still match.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

WALL_TIME_COLUMNS = frozenset({"train_s"})
SKIPPED = ("mlflow", "logs", "benchmarks", "bench")


@dataclass(frozen=True)
class Difference:
    path: str
    why: str


def tables(workdir: str | Path) -> dict[str, Path]:
    """The run's Parquet tables by path relative to the working directory."""
    root = Path(workdir)
    found = {}
    for path in sorted((root / "results").rglob("*.parquet")):
        rel = path.relative_to(root)
        if rel.parts[1] in SKIPPED:
            continue
        found[rel.as_posix()] = path
    return found


def _comparable(path: Path) -> pd.DataFrame:
    table = pd.read_parquet(path)
    return table.drop(columns=[c for c in table.columns if c in WALL_TIME_COLUMNS])


def compare_table(
    before: Path,
    after: Path,
    *,
    renamed: Mapping[str, str] | None = None,
    added: Collection[str] = (),
    as_text: Collection[str] = (),
) -> str | None:
    """Why two tables differ, or None when they are identical (wall time aside), read
    either with the columns ``renamed`` old -> new (where the after table has the new name
    and the before table has not) or as they are, a column ``added`` by the after run left
    out in both readings, the before values of a column in ``as_text`` (named as in the
    reading) read as text where the after run's are text and the before run's were not."""
    a0, b0 = _comparable(before), _comparable(after)
    rename = {
        o: n
        for o, n in (renamed or {}).items()
        if o in a0.columns and n not in a0.columns and n in b0.columns
    }
    reasons = []
    for a in [a0.rename(columns=rename)] * bool(rename) + [a0]:
        a = _as_text(a, b0, as_text)
        extra = [c for c in added if c in b0.columns and c not in a.columns]
        reasons.append(_compare_columns(a, b0.drop(columns=extra), ordered=not (rename or extra)))
        if reasons[-1] is None:
            return None
    return reasons[0]


def _is_text(column: pd.Series) -> bool:
    return pd.api.types.is_string_dtype(column) or (
        column.dtype == object and bool(column.map(lambda v: isinstance(v, str)).all())
    )


def _as_text(a: pd.DataFrame, b: pd.DataFrame, names: Collection[str]) -> pd.DataFrame:
    """``a`` with each column of ``names`` that is text in ``b`` and not in ``a`` as text,
    of ``b``'s dtype (missing values stay missing)."""
    cast = {
        c: a[c].map(str, na_action="ignore").astype(b[c].dtype)
        for c in names
        if c in a.columns and c in b.columns and _is_text(b[c]) and not _is_text(a[c])
    }
    return a.assign(**cast) if cast else a


def _compare_columns(a: pd.DataFrame, b: pd.DataFrame, *, ordered: bool) -> str | None:
    if set(a.columns) != set(b.columns):
        return f"columns {sorted(set(a.columns) ^ set(b.columns))} in one run only"
    if not ordered:
        return compare_values(a, b[list(a.columns)])
    if list(a.columns) != list(b.columns):
        same = compare_values(a, b[list(a.columns)])
        return "columns in another order" + (" (values identical)" if same is None else f"; {same}")
    return compare_values(a, b)


def compare_values(a: pd.DataFrame, b: pd.DataFrame) -> str | None:
    """Why two tables with the same columns differ in their rows, or None."""
    if len(a) != len(b):
        return f"{len(a)} rows before, {len(b)} after"
    for column in a.columns:
        x, y = a[column], b[column]
        if x.dtype != y.dtype:
            return f"column {column}: dtype {x.dtype} before, {y.dtype} after"
        same = (x.isna() & y.isna()) | (x == y).fillna(False)
        if not bool(same.all()):
            row = int((~same).to_numpy().nonzero()[0][0])
            first = f"column {column}, row {row}: {x.iloc[row]!r} before, {y.iloc[row]!r} after"
            return first + _extent(x, y, same)
    return None


def _extent(x: pd.Series, y: pd.Series, same: pd.Series) -> str:
    """How many of a column's values differ and, for a numeric column, the largest absolute
    difference and the largest relative to the before value (each its own maximum): a
    change said to be float rounding shows it, the tables still count as differing."""
    text = f"; {int((~same).sum())} of {len(same)} values differ"
    if not (pd.api.types.is_numeric_dtype(x) and not pd.api.types.is_bool_dtype(x)):
        return text
    a = x[~same].to_numpy(dtype=float)
    b = y[~same].to_numpy(dtype=float)
    both = np.isfinite(a) & np.isfinite(b)
    if not both.any():
        return text
    delta = np.abs(b[both] - a[both])
    scale = np.abs(a[both])
    relative = np.divide(delta, scale, out=np.full_like(delta, np.inf), where=scale > 0)
    return text + f", largest |difference| {delta.max():.3g}, largest relative {relative.max():.3g}"


def compare_runs(
    before: str | Path,
    after: str | Path,
    *,
    renamed: Mapping[str, str] | None = None,
    added: Collection[str] = (),
    as_text: Collection[str] = (),
) -> tuple[int, list[Difference]]:
    """The number of tables compared and every difference between the two runs."""
    old, new = tables(before), tables(after)
    diffs = [Difference(p, "only before") for p in sorted(set(old) - set(new))]
    diffs += [Difference(p, "only after") for p in sorted(set(new) - set(old))]
    for rel in sorted(set(old) & set(new)):
        why = compare_table(old[rel], new[rel], renamed=renamed, added=added, as_text=as_text)
        if why is not None:
            diffs.append(Difference(rel, why))
    return len(set(old) | set(new)), diffs


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", help="working directory of the first run")
    parser.add_argument("after", help="working directory of the second run")
    parser.add_argument(
        "--renamed",
        action="append",
        default=[],
        metavar="OLD=NEW",
        help="a column the after run calls NEW (repeatable)",
    )
    parser.add_argument(
        "--added",
        action="append",
        default=[],
        metavar="NAME",
        help="a column only the after run has, not compared (repeatable)",
    )
    parser.add_argument(
        "--as-text",
        action="append",
        default=[],
        metavar="NAME",
        help="a column whose values the after run writes as text (repeatable)",
    )
    args = parser.parse_args(argv)
    bad = [r for r in args.renamed if r.count("=") != 1 or "" in r.split("=")]
    if bad:
        parser.error(f"--renamed takes OLD=NEW, got {bad}")
    renamed = dict(r.split("=") for r in args.renamed)
    n, diffs = compare_runs(
        args.before, args.after, renamed=renamed, added=args.added, as_text=args.as_text
    )
    for d in diffs:
        print(f"DIFFERS {d.path}: {d.why}")
    print(f"{n} tables, {n - len(diffs)} identical, {len(diffs)} differ")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
