"""Seed robustness: every notebook's ``quick`` run under several seeds, and the record of it.

A reader who changes a notebook's ``SEED`` should see the same lesson and the same checks pass.
:func:`lfdbook.book.harness.run_robustness` executes each notebook once per seed (papermill sets
``SEED``) and writes
``results/robustness.json``: for every notebook and seed, whether the run passed or the failing
cell and its error, the wall time, and the notebook's fingerprint and commit.

Seed 0 is what ``make book`` runs: its executed copy in ``build/executed/quick/`` is reused when
its fingerprint is unchanged.  Other seeds go to ``build/robustness/seed-<n>/`` and are reused the
same way, so after an edit only the notebooks it touched run again::

    python -m lfdbook.book.harness robustness --seeds 0 1 2 --jobs 2     # make robustness
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

from lfdbook.jsonfile import read_versioned, write_versioned
from lfdbook.paths import RESULTS_DIR

__all__ = ["BOOK_SEED", "ROBUSTNESS_FORMAT", "ROBUSTNESS_PATH", "ROBUSTNESS_VERSION", "SeedRun",
           "load_robustness", "render_markdown", "write_robustness"]

ROBUSTNESS_FORMAT = "lfdbook.robustness"
ROBUSTNESS_VERSION = 1
ROBUSTNESS_PATH = RESULTS_DIR / "robustness.json"
#: The seed every notebook's parameters cell sets, and ``make book`` runs.
BOOK_SEED = 0


@dataclass(frozen=True)
class SeedRun:
    """One notebook under one seed."""

    notebook: str
    seed: int
    passed: bool
    error: str | None  # the failing cell and its exception, when not passed
    wall_time_s: float
    fingerprint: str
    commit: str | None


def load_robustness(path: Path = ROBUSTNESS_PATH) -> list[SeedRun]:
    """The runs recorded in ``path`` (empty when it does not exist)."""
    path = Path(path)
    if not path.exists():
        return []
    body = read_versioned(path, ROBUSTNESS_FORMAT, ROBUSTNESS_VERSION)
    return [SeedRun(**run) for run in body["runs"]]


def write_robustness(runs: list[SeedRun], profile: str,
                     path: Path = ROBUSTNESS_PATH) -> Path:
    """Write ``runs`` (sorted by notebook and seed) to ``path``."""
    ordered = sorted(runs, key=lambda r: (r.notebook, r.seed))
    return write_versioned(path, ROBUSTNESS_FORMAT, ROBUSTNESS_VERSION,
                           {"profile": profile, "runs": [asdict(r) for r in ordered]},
                           rows="runs")


def render_markdown(runs: list[SeedRun], current: dict[str, str] | None = None) -> str:
    """The report's seed-robustness section: one row per notebook, one column per seed.

    ``current`` maps a notebook to the code fingerprint of its source today
    (:func:`lfdbook.book.harness.code_fingerprint`); a run recorded on other code is marked.
    """
    if not runs:
        return ""
    seeds = sorted({r.seed for r in runs})
    by_nb: dict[str, dict[int, SeedRun]] = {}
    for r in runs:
        by_nb.setdefault(r.notebook, {})[r.seed] = r
    n_pass = sum(r.passed for r in runs)
    commits = sorted({(r.commit or "?")[:7] for r in runs})
    lines = [
        "## Seed robustness of the `quick` runs", "",
        f"Every notebook's `quick` profile executed with `SEED` = {', '.join(map(str, seeds))} "
        f"(`make robustness`): {n_pass} of {len(runs)} runs passed every assert. A cell gives the "
        "wall time on this 2-core machine (two notebooks at a time, one torch thread each) or the "
        f"failing assert. Recorded at commit(s) {', '.join(commits)}; *older code* marks a run "
        "whose notebook code or imported modules have changed since (`make robustness` repeats "
        "exactly those).", "",
        "| notebook | " + " | ".join(f"seed {s}" for s in seeds) + " |",
        "|---|" + "---|" * len(seeds),
    ]
    failures = []
    for name in sorted(by_nb):
        cells = []
        for s in seeds:
            r = by_nb[name].get(s)
            if r is None:
                cells.append("not run")
            elif r.passed:
                older = current is not None and current.get(name) != r.fingerprint
                cells.append(f"passed, {r.wall_time_s:.0f} s" + (" (older code)" if older else ""))
            else:
                failures.append(r)
                cells.append(f"**failed** ({len(failures)})")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines.append("")
    for i, r in enumerate(failures, 1):
        lines.append(f"({i}) {r.notebook}, seed {r.seed}: `{(r.error or '')[:300]}`")
        lines.append("")
    return "\n".join(lines)
