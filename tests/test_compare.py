"""The run comparison: identical tables pass, any changed number is named."""

import numpy as np
import pandas as pd

from synergy_elbow.plumbing.compare import compare_runs, main


def _run(root, tables):
    for rel, table in tables.items():
        path = root / "results" / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        table.to_parquet(path)
    return root


def _table(**changes):
    table = pd.DataFrame({"subject": ["S01", "S02"], "value": [1.5, np.nan], "train_s": [3.0, 4.0]})
    return table.assign(**changes)


def test_identical_runs_and_wall_time_ignored(tmp_path):
    a = _run(tmp_path / "a", {"study1/x.parquet": _table(), "mlflow/m.parquet": _table()})
    b = _run(tmp_path / "b", {"study1/x.parquet": _table(train_s=[9.0, 1.0])})
    assert compare_runs(a, b) == (1, [])
    assert main([str(a), str(b)]) == 0


def test_a_changed_value_a_dtype_and_a_missing_table_are_named(tmp_path, capsys):
    a = _run(
        tmp_path / "a", {"s/x.parquet": _table(), "s/y.parquet": _table(), "s/z.parquet": _table()}
    )
    b = _run(
        tmp_path / "b",
        {
            "s/x.parquet": _table(value=[1.5000001, np.nan]),
            "s/y.parquet": _table(value=["1.5", None]),
        },
    )
    n, diffs = compare_runs(a, b)
    assert n == 3
    why = {d.path: d.why for d in diffs}
    assert why["results/s/x.parquet"].startswith("column value, row 0")
    assert "dtype" in why["results/s/y.parquet"]
    assert why["results/s/z.parquet"] == "only before"
    assert main([str(a), str(b)]) == 1
    assert "3 tables, 0 identical, 3 differ" in capsys.readouterr().out


def test_a_differing_column_says_how_many_values_differ_and_by_how_much(tmp_path):
    before = pd.DataFrame({"x": [1.0, 2.0, 4.0, np.nan], "s": ["a", "b", "c", "d"]})
    after = before.assign(x=[1.0, 2.0 + 1e-7, 4.0 - 4e-6, np.nan])
    a = _run(tmp_path / "a", {"s/x.parquet": before, "s/t.parquet": before})
    b = _run(tmp_path / "b", {"s/x.parquet": after, "s/t.parquet": before.assign(s=list("abzz"))})
    why = {d.path: d.why for d in compare_runs(a, b)[1]}
    x = why["results/s/x.parquet"]
    assert x.startswith("column x, row 1")
    assert "2 of 4 values differ" in x
    assert "largest |difference| 4e-06, largest relative 1e-06" in x
    assert why["results/s/t.parquet"].endswith("2 of 4 values differ")


def test_a_renamed_and_an_added_column_compare_as_declared(tmp_path, capsys):
    """Study 3's vocabulary change: ``model`` (the kind) became ``kind``, and ``model`` now
    holds a new name; declared, the tables compare equal, and a changed value still counts.
    A table that had both already (study 2), or whose model was a name already and gained a
    kind (the live exports), is compared as it is."""
    before = _table(model=["p", "g"])
    after = before.rename(columns={"model": "kind"}).assign(model=["p_3dof_S01", "g_3dof"])
    study2 = _table(model=["HumanAvg_S01", "DRL"], kind=["HumanAvg", "DRL"])
    exports = _table(model=["g_3dof", "g_6dof"])  # model was a name already; kind is new
    a = _run(
        tmp_path / "a",
        {"s/x.parquet": before, "s/y.parquet": before, "t.parquet": study2, "u.parquet": exports},
    )
    b = _run(
        tmp_path / "b",
        {
            "s/x.parquet": after,
            "s/y.parquet": after.assign(kind=["p", "gavg"]),
            "t.parquet": study2,
            "u.parquet": exports.assign(kind=["g", "g"]),
        },
    )
    assert len(compare_runs(a, b)[1]) == 3
    n, diffs = compare_runs(a, b, renamed={"model": "kind"}, added=["model", "kind"])
    assert [(d.path, d.why) for d in diffs] == [
        (
            "results/s/y.parquet",
            "column kind, row 1: 'g' before, 'gavg' after; 1 of 2 values differ",
        )
    ]
    argv = [str(a), str(b), "--renamed", "model=kind", "--added", "model", "--added", "kind"]
    assert main(argv) == 1
    assert "4 tables, 3 identical, 1 differ" in capsys.readouterr().out


def test_a_column_declared_as_text_compares_its_values_as_text(tmp_path, capsys):
    """Study 1's ``inputs``: the int code 6 became the name "6". Declared, the before
    values are read as text and must still match one for one; undeclared, the dtype
    differs; a changed value or a text column that stayed text is compared as it is."""
    before = _table(inputs=[6, 2])
    a = _run(tmp_path / "a", {"x.parquet": before, "y.parquet": before, "z.parquet": _table()})
    b = _run(
        tmp_path / "b",
        {
            "x.parquet": before.assign(inputs=["6", "2"]),
            "y.parquet": before.assign(inputs=["6", "3"]),
            "z.parquet": _table(),
        },
    )
    assert "dtype" in dict((d.path, d.why) for d in compare_runs(a, b)[1])["results/x.parquet"]
    n, diffs = compare_runs(a, b, as_text=["inputs", "subject"])
    assert [(d.path, d.why) for d in diffs] == [
        (
            "results/y.parquet",
            "column inputs, row 1: '2' before, '3' after; 1 of 2 values differ",
        )
    ]
    assert main([str(a), str(b), "--as-text", "inputs"]) == 1
    assert "3 tables, 2 identical, 1 differ" in capsys.readouterr().out


def test_a_renamed_column_declared_as_text_is_read_as_text_under_its_new_name(tmp_path):
    """``--renamed code=inputs --as-text inputs``: the before run's int ``code`` column is
    the after run's text ``inputs``; its values must still match one for one."""
    a = _run(tmp_path / "a", {"x.parquet": _table(code=[6, 2])})
    b = _run(tmp_path / "b", {"x.parquet": _table(inputs=["6", "2"])})
    assert compare_runs(a, b, renamed={"code": "inputs"}, as_text=["inputs"]) == (1, [])
    c = _run(tmp_path / "c", {"x.parquet": _table(inputs=["6", "3"])})
    (diff,) = compare_runs(a, c, renamed={"code": "inputs"}, as_text=["inputs"])[1]
    assert "'2' before, '3' after" in diff.why
