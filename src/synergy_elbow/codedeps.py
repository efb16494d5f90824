"""The package modules a workflow script runs: its import closure, read from the source.

Each rule declares the package sources whose change re-runs it. Written by hand those lists
drift (every one missed modules); here they are computed from the script's AST and the ASTs
of the modules it reaches, including imports inside functions, so a change to any science
module a rule can execute, directly or not, re-runs that rule and no other. Standard library
only: the Snakefile calls it at parse time, for every rule, without importing the package.

The **plumbing** (:data:`PLUMBING`: the config entry point, dataset discovery, table I/O,
tracking, logs, these code dependencies, the job server, compare, the dashboard, and the
rules' config slices) is left out
of every closure and not followed: it moves results between rules and records them but does
not compute them, and what it passes on is tracked by Snakemake already (a setting as the
rule's params, a table as its input file). A change to it re-runs nothing; a change of a
setting's default in the config re-runs the rules whose params it changes.
"""

from __future__ import annotations

import ast
from functools import cache
from pathlib import Path

PACKAGE = "synergy_elbow"
PLUMBING = frozenset(
    {
        "config",
        "dataset",
        "tables",
        "tracking",
        "logs",
        "codedeps",
        "jobserver",
        "compare",
        "dashboard",
    }
)
"""The package's plumbing modules (``synergy_elbow.<name>``): never in a rule's closure."""


def is_plumbing(name: str) -> bool:
    """Whether a dotted module name is (inside) one of the :data:`PLUMBING` modules, or a
    rules' config slices module (``slices``, ``studies.<study>.slices``: what config keys a
    rule gets, which Snakemake tracks as the rule's params)."""
    parts = name.split(".")
    return (
        len(parts) > 1 and parts[0] == PACKAGE and (parts[1] in PLUMBING or parts[-1] == "slices")
    )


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
    for node in _statements(tree.body, top=True):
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


def _lazy(node: ast.stmt) -> bool:
    """A module-level ``def __getattr__`` (PEP 562): its imports run only when an importer
    asks the module for a name it does not define (``lazy_names``)."""
    return isinstance(node, ast.FunctionDef) and node.name == "__getattr__"


@cache
def lazy_names(path: Path, root: Path) -> tuple[str, ...]:
    """What a module's ``__getattr__`` imports: run for ``from <module> import <name>`` of
    a name that is neither a submodule nor defined there (the cohort's generator)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    lazy = [n for n in tree.body if _lazy(n)]
    names: list[str] = []
    for node in _statements([s for f in lazy for s in f.body]):
        if isinstance(node, ast.ImportFrom) and not node.level and node.module:
            names += [node.module, *(f"{node.module}.{a.name}" for a in node.names)]
        elif isinstance(node, ast.Import):
            names += [a.name for a in node.names]
    return tuple(names)


def _statements(body: list[ast.stmt], *, top: bool = False):
    """Every statement, nested ones included (imports are statements: expressions, the bulk
    of a tree, need no visit); at the top of a module, not into a lazy ``__getattr__``."""
    for node in body:
        if top and _lazy(node):
            continue
        yield node
        for field in ("body", "orelse", "finalbody", "handlers", "cases"):
            inner = getattr(node, field, None)
            if inner:
                yield from _statements(inner)


def _with_parents(name: str) -> list[str]:
    """A module and every package above it: importing ``a.b.c`` runs ``a`` and ``a.b`` too."""
    parts = name.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts) + 1)]


def import_closure(
    script: str | Path, root: str | Path, *, follow_plumbing: bool = False
) -> list[Path]:
    """Every package source file that importing or running ``script`` can execute: the
    modules it imports, the packages above them, and theirs in turn (sorted), the
    :data:`PLUMBING` left out (``follow_plumbing``: in, and followed, as Python loads it)."""
    root = Path(root).resolve()
    seen: set[Path] = set()
    todo = [Path(script).resolve()]
    while todo:
        names = list(_imported_names(todo.pop(), root))
        while names:
            name = names.pop()
            for parent in _with_parents(name):
                if is_plumbing(parent) and not follow_plumbing:
                    break  # neither it nor what it imports
                path = module_file(parent, root)
                if path is None and parent == name and "." in name:
                    # a name imported from a module: its lazy __getattr__ may provide it
                    owner = module_file(name.rpartition(".")[0], root)
                    if owner is not None:
                        names += [n for n in lazy_names(owner, root) if n not in names]
                if path is not None and path not in seen:
                    seen.add(path)
                    todo.append(path)
    return sorted(seen)
