"""ruff passes over the package, the tests, the notebooks and the benchmarks."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from lfdbook.book.harness import REPO_ROOT


def test_ruff_is_clean():
    ruff = Path(sys.executable).parent / "ruff"
    ruff = str(ruff) if ruff.exists() else shutil.which("ruff")
    if ruff is None:
        pytest.skip("ruff is not installed (it is in the dev extra of the lock)")
    proc = subprocess.run([ruff, "check", "lfdbook", "tests", "notebooks", "benchmarks"],
                          cwd=REPO_ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
