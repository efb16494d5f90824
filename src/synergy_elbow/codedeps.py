"""The package modules a workflow script runs: its import closure, read from the source.

Each rule declares the package sources whose change re-runs it. Written by hand those lists
drift (every one missed modules); here they are computed from the script's AST and the ASTs
of the modules it reaches, including imports inside functions, so a change to any module a
rule can execute, directly or not, re-runs that rule and no other. Standard library only: the
Snakefile calls it at parse time, for every rule, without importing the package itself.
"""

from __future__ import annotations

import ast
from functools import cache
from pathlib import Path

PACKAGE = "synergy_elbow"


@cache
def module_file(name: str, root: Path) -> Path | None:
    """The source of a dotted module name under the package root, or None if it is no
    module of the package (a function or class imported from one, another package)."""
    parts = name.split(".")
    if parts[0] != PACKAGE:
        return None
    base = root.joinpath(*parts[1:])
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def module_name(path: Path, root: Path) -> str:
    """The dotted name of a package source file under the package root."""
    rel = path.relative_to(root).with_suffix("")
    parts = [PACKAGE, *rel.parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


@cache
def _imported_names(path: Path, root: Path) -> tuple[str, ...]:
    """Dotted names a source file imports anywhere in it: modules, and for ``from m import
    x`` both ``m`` and ``m.x`` (``x`` may be a submodule)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    inside = path.is_relative_to(root)
    package = module_name(path, root) if inside else ""
    if inside and path.name != "__init__.py":
        package = package.rpartition(".")[0]
    names: list[str] = []
    for node in _statements(tree.body):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                if not inside:
                    continue
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            names.append(base)
            names += [f"{base}.{alias.name}" for alias in node.names]
    return tuple(names)


def _statements(body: list[ast.stmt]):
    """Every statement, nested ones included (imports are statements: expressions, the bulk
    of a tree, need no visit)."""
    for node in body:
        yield node
        for field in ("body", "orelse", "finalbody", "handlers", "cases"):
            inner = getattr(node, field, None)
            if inner:
                yield from _statements(inner)


def _with_parents(name: str) -> list[str]:
    """A module and every package above it: importing ``a.b.c`` runs ``a`` and ``a.b`` too."""
    parts = name.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts) + 1)]


def import_closure(script: str | Path, root: str | Path) -> list[Path]:
    """Every package source file that importing or running ``script`` can execute: the
    modules it imports, the packages above them, and theirs in turn (sorted)."""
    root = Path(root).resolve()
    seen: set[Path] = set()
    todo = [Path(script).resolve()]
    while todo:
        for name in _imported_names(todo.pop(), root):
            for parent in _with_parents(name):
                path = module_file(parent, root)
                if path is not None and path not in seen:
                    seen.add(path)
                    todo.append(path)
    return sorted(seen)
