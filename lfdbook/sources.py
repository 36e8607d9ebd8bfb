"""Which ``lfdbook`` source files a piece of code depends on, and a digest of them.

One walk of the package's imports, shared by everything that must notice a change of source:
the notebook harness (a notebook re-executes only when a module it imports, directly or through
other modules, changed) and the train-or-load cache (a cached product is stale when the source
that produced it changed).

The walk reads the files with :mod:`ast`; nothing is imported.  It follows every
``import lfdbook...`` and ``from lfdbook... import ...`` anywhere in a module (inside functions
too), relative imports, and entry-point strings such as ``"lfdbook.nav.world:SocialNavEnv"``.
Importing ``lfdbook.a.b`` runs ``lfdbook/__init__.py`` and ``lfdbook/a/__init__.py`` as well, so
the package ``__init__`` files on the way are part of every module's closure.

* :func:`module_imports` -- the ``lfdbook`` modules one module imports directly;
* :func:`transitive_modules` -- the closure of a set of modules, with their packages;
* :func:`source_digest` -- a SHA-256 over the source of that closure;
* :func:`package_digest` -- a SHA-256 over every ``lfdbook/**/*.py`` (for the results record).
"""

from __future__ import annotations

import ast
import hashlib
import re
from collections.abc import Iterable
from pathlib import Path

from lfdbook.paths import REPO_ROOT

__all__ = [
    "PACKAGE", "imports_in_source", "module_imports", "module_path", "package_digest",
    "source_digest", "transitive_modules",
]

#: The top-level package whose modules are followed.
PACKAGE = "lfdbook"

_ENTRY_POINT = re.compile(rf"^({PACKAGE}(?:\.\w+)*)(?::[\w.]+)?$")


def module_path(name: str, root: Path = REPO_ROOT) -> Path | None:
    """The file of module ``name`` under ``root`` (``<pkg>/__init__.py`` for a package), or
    ``None`` when there is no such module."""
    if not isinstance(name, str) or not name:
        raise TypeError(f"name must be a dotted module name, got {name!r}")
    base = Path(root).joinpath(*name.split("."))
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def _parents(name: str) -> list[str]:
    parts = name.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts))]


def _resolve(candidates: Iterable[str], root: Path) -> set[str]:
    return {name for name in candidates if module_path(name, root) is not None}


def imports_in_source(source: str, module: str | None = None, *, is_package: bool = False,
                      root: Path = REPO_ROOT) -> set[str]:
    """The ``lfdbook`` modules that Python ``source`` imports directly.

    Parameters
    ----------
    source : str
        Python source (a module, or a notebook's code).
    module : str, optional
        The module's own dotted name, needed to resolve relative imports.
    is_package : bool
        Whether ``module`` is a package (its ``__init__``), for relative imports.
    root : Path
        The folder holding the ``lfdbook`` package.

    Raises
    ------
    SyntaxError
        When ``source`` does not parse.
    """
    tree = ast.parse(source)
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.partition(".")[0] == PACKAGE}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                if module is None:
                    continue
                parts = module.split(".") if is_package else module.split(".")[:-1]
                parts = parts[: len(parts) - (node.level - 1)]
                base = ".".join([*parts, base] if base else parts)
            if base.partition(".")[0] != PACKAGE:
                continue
            found.add(base)
            # ``from lfdbook.nav import world`` imports the module lfdbook.nav.world
            found |= _resolve((f"{base}.{a.name}" for a in node.names), root)
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            match = _ENTRY_POINT.match(node.value)
            if match:
                found |= _resolve([match.group(1)], root)
    return _resolve(found, root)


def module_imports(name: str, root: Path = REPO_ROOT) -> set[str]:
    """The ``lfdbook`` modules that module ``name`` imports directly (anywhere in its source).

    Raises
    ------
    ValueError
        When ``name`` is not a module of the package under ``root``.
    """
    path = module_path(name, root)
    if path is None:
        raise ValueError(f"name: no module {name!r} under {root}")
    stat = path.stat()
    memo = (name, str(path), stat.st_mtime_ns, stat.st_size)
    if memo not in _IMPORTS:
        _IMPORTS[memo] = frozenset(imports_in_source(
            path.read_text(), name, is_package=path.name == "__init__.py", root=root) - {name})
    return set(_IMPORTS[memo])


#: Parsed imports, per module file and its modification time (parsing is the slow part).
_IMPORTS: dict[tuple, frozenset[str]] = {}


def transitive_modules(names: Iterable[str], root: Path = REPO_ROOT) -> list[str]:
    """Every ``lfdbook`` module that importing ``names`` can load, sorted: the modules, what
    they import (transitively) and the packages above each of them."""
    if isinstance(names, str):
        raise TypeError("names must be an iterable of module names, not one string")
    todo = list(names)
    seen: set[str] = set()
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        todo += [p for p in _parents(name) if p not in seen]
        todo += [m for m in module_imports(name, root) if m not in seen]
    return sorted(seen)


def read_bytes(path: Path) -> bytes:
    """The bytes of one source file, as every digest here reads them."""
    return Path(path).read_bytes()


def _digest(paths: Iterable[tuple[str, Path]]) -> str:
    h = hashlib.sha256()
    for label, path in paths:
        data = read_bytes(path)
        h.update(f"{label}\0{len(data)}\0".encode())
        h.update(data)
    return h.hexdigest()


def source_digest(*names: str | Iterable[str], root: Path = REPO_ROOT) -> str:
    """SHA-256 over the source of ``names`` and everything they import (see
    :func:`transitive_modules`); each argument is a module name or an iterable of them."""
    flat: list[str] = []
    for item in names:
        flat += [item] if isinstance(item, str) else list(item)
    if not flat:
        raise ValueError("source_digest needs at least one module name")
    for name in flat:
        if not isinstance(name, str) or name.partition(".")[0] != PACKAGE:
            raise ValueError(f"names must be {PACKAGE} modules, got {name!r}")
    modules = transitive_modules(flat, root)
    return _digest((m, module_path(m, root)) for m in modules)


def package_digest(root: Path = REPO_ROOT) -> str:
    """SHA-256 over every ``lfdbook/**/*.py`` under ``root``, in sorted path order."""
    package = Path(root) / PACKAGE
    files = sorted(package.rglob("*.py"))
    return _digest((p.relative_to(package).as_posix(), p) for p in files)
