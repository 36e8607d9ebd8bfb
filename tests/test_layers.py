"""The package's layering, enforced: the import-linter contracts of ``pyproject.toml``, the
runtime check that the light modules load without torch or gymnasium, and no module reaching
into another module's ``_private`` names."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from lfdbook.paths import REPO_ROOT

PACKAGE = REPO_ROOT / "lfdbook"
LINT_IMPORTS = Path(sys.executable).parent / "lint-imports"
CONTRACTS = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text())["tool"]["importlinter"][
    "contracts"
]

pytestmark = pytest.mark.skipif(not LINT_IMPORTS.exists(),
                                reason="import-linter is not installed (the dev extra)")


def lint_imports(root: Path, *contracts: str) -> subprocess.CompletedProcess:
    """Run ``lint-imports`` on the clone (or copy) at ``root`` for the named contracts."""
    cmd = [str(LINT_IMPORTS), "--no-cache", "--config", str(root / "pyproject.toml")]
    for contract in contracts:
        cmd += ["--contract", contract]
    env = {"PATH": "/usr/bin:/bin", "PYTHONPATH": str(root), "NO_COLOR": "1", "COLUMNS": "200"}
    return subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("contract", [c["id"] for c in CONTRACTS])
def test_import_contract_is_kept(contract):
    proc = lint_imports(REPO_ROOT, contract)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]


def test_a_wrong_import_breaks_the_layers_contract(tmp_path):
    """A plumbing module that imports the book layer is caught (the contract is not vacuous)."""
    shutil.copytree(PACKAGE, tmp_path / "lfdbook",
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    shutil.copy(REPO_ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    assert lint_imports(tmp_path, "layers").returncode == 0
    low = tmp_path / "lfdbook" / "validation.py"
    low.write_text(low.read_text() + "\nimport lfdbook.book.report  # noqa: E402,F401\n")
    proc = lint_imports(tmp_path, "layers")
    assert proc.returncode == 1, proc.stdout
    assert "BROKEN" in proc.stdout
    assert "lfdbook.validation -> lfdbook.book.report" in proc.stdout


#: Modules that ``import lfdbook`` users and the numpy-only code paths load; they must import
#: with torch (and, for the first group, gymnasium) unavailable.
WITHOUT_TORCH_OR_GYMNASIUM = [
    "lfdbook", "lfdbook.validation", "lfdbook.paths", "lfdbook.seeding", "lfdbook.profiles",
    "lfdbook.headless", "lfdbook.results", "lfdbook.evaluation.stats",
]
#: ``lfdbook.nav`` registers its world with Gymnasium on import, so these need gymnasium only.
WITHOUT_TORCH = ["lfdbook.nav.sfm", "lfdbook.nav.metrics", "lfdbook.nav.world",
                 "lfdbook.nav.scenarios"]

_BLOCKER = """
import importlib, importlib.abc, sys
BLOCKED = set(sys.argv[2].split(","))
class Blocker(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in BLOCKED:
            raise ImportError(f"{name} is blocked in this test")
        return None
sys.meta_path.insert(0, Blocker())
importlib.import_module(sys.argv[1])
loaded = sorted(BLOCKED & {m.partition(".")[0] for m in sys.modules})
assert not loaded, loaded
"""


@pytest.mark.parametrize(
    ("module", "blocked"),
    [(m, "torch,gymnasium,gymnasium_robotics") for m in WITHOUT_TORCH_OR_GYMNASIUM]
    + [(m, "torch") for m in WITHOUT_TORCH],
)
def test_light_modules_load_without_heavy_packages(module, blocked):
    proc = subprocess.run([sys.executable, "-c", _BLOCKER, module, blocked],
                          capture_output=True, text=True, timeout=120,
                          env={"PYTHONPATH": str(REPO_ROOT), "PATH": "/usr/bin:/bin"})
    assert proc.returncode == 0, f"{module} with {blocked} blocked:\n{proc.stderr[-3000:]}"


# -- no reaching into another module's private names -----------------------------------------
def _module_name(path: Path) -> str:
    parts = list(path.relative_to(REPO_ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _is_module(name: str) -> bool:
    path = REPO_ROOT.joinpath(*name.split("."))
    return path.with_suffix(".py").exists() or (path / "__init__.py").exists()


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def private_imports(path: Path) -> list[str]:
    """``from lfdbook.x import _y`` and ``x._y`` on an imported ``lfdbook`` module, in ``path``."""
    here = _module_name(path)
    tree = ast.parse(path.read_text(), str(path))
    modules: dict[str, str] = {}  # local name -> lfdbook module it is bound to
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module and (
                node.module == "lfdbook" or node.module.startswith("lfdbook.")):
            for alias in node.names:
                target = f"{node.module}.{alias.name}"
                if _is_module(target):
                    modules[alias.asname or alias.name] = target
                elif _private(alias.name) and node.module != here:
                    found.append(f"{here}:{node.lineno} imports {node.module}.{alias.name}")
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("lfdbook.") and alias.asname:
                    modules[alias.asname] = alias.name
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and _private(node.attr)
                and isinstance(node.value, ast.Name) and node.value.id in modules
                and modules[node.value.id] != here):
            found.append(f"{here}:{node.lineno} uses {modules[node.value.id]}.{node.attr}")
    return found


def test_no_module_imports_another_modules_private_names():
    found = [hit for path in sorted(PACKAGE.rglob("*.py")) for hit in private_imports(path)]
    assert not found, "private names used across modules:\n" + "\n".join(found)


def test_the_private_name_check_catches_both_forms(tmp_path, monkeypatch):
    pkg = tmp_path / "lfdbook" / "nav"
    pkg.mkdir(parents=True)
    (tmp_path / "lfdbook" / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "world.py").write_text("_SECRET = 1\n")
    user = pkg / "user.py"
    user.write_text("from lfdbook.nav import world\nfrom lfdbook.nav.world import _SECRET\n"
                    "x = world._SECRET + _SECRET\n")
    monkeypatch.setattr(sys.modules[__name__], "REPO_ROOT", tmp_path)
    assert private_imports(user) == ["lfdbook.nav.user:2 imports lfdbook.nav.world._SECRET",
                                     "lfdbook.nav.user:3 uses lfdbook.nav.world._SECRET"]
