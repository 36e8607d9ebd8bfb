"""Where things live in a clone of the book: one place, so no module counts ``parents[n]``.

* :data:`REPO_ROOT` -- the clone itself (the folder above the package).
* :data:`DATA_DIR` -- committed data sets and saved test suites (``data/``).
* :data:`RESULTS_DIR` -- committed results, one JSON file per experiment (``results/``).
* :data:`BUILD_DIR` -- build products, never committed (``build/``).
* :data:`CACHE_DIR` -- trained models and recorded sets kept between runs (``build/cache/``).
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["BUILD_DIR", "CACHE_DIR", "DATA_DIR", "REPO_ROOT", "RESULTS_DIR"]

REPO_ROOT = Path(__file__).resolve().parent.parent
DATA_DIR = REPO_ROOT / "data"
RESULTS_DIR = REPO_ROOT / "results"
BUILD_DIR = REPO_ROOT / "build"
CACHE_DIR = BUILD_DIR / "cache"
