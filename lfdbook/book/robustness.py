"""Seed robustness: every notebook's ``quick`` run under several seeds, and the record of it.

A reader who changes a notebook's ``SEED`` should see the same lesson and the same checks pass.
:func:`run_robustness` executes each notebook once per seed (papermill sets ``SEED``) and writes
``results/robustness.json``: for every notebook and seed, whether the run passed or the failing
cell and its error, the wall time, and the notebook's fingerprint and commit.

Seed 0 is what ``make book`` runs: its executed copy in ``build/executed/quick/`` is reused when
its fingerprint is unchanged.  Other seeds go to ``build/robustness/seed-<n>/`` and are reused the
same way, so after an edit only the notebooks it touched run again::

    python -m lfdbook.book.harness robustness --seeds 0 1 2 --jobs 2     # make robustness
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

from lfdbook.jsonfile import read_versioned, write_versioned
from lfdbook.paths import BUILD_DIR, RESULTS_DIR

__all__ = ["ROBUSTNESS_FORMAT", "ROBUSTNESS_PATH", "ROBUSTNESS_VERSION", "SeedRun",
           "load_robustness", "render_markdown", "run_robustness", "seed_build_dir"]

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


def seed_build_dir(seed: int, build_dir: Path = BUILD_DIR) -> Path:
    """Where a seed's executed notebooks go: the book's own build folder for :data:`BOOK_SEED`."""
    return Path(build_dir) if seed == BOOK_SEED else Path(build_dir) / "robustness" / f"seed-{seed}"


def _wall_time(output: Path) -> float:
    meta = json.loads(Path(output).read_text()).get("metadata", {}).get("lfdbook", {})
    return float(meta.get("wall_time_s", 0.0))


def _run_one(job: tuple) -> SeedRun:
    """Execute one (notebook, seed) job (top-level, so that a worker process can run it)."""
    from lfdbook.book import harness
    from lfdbook.results import git_state

    source, profile, seed, build_dir, force = job
    source = Path(source)
    digest = harness.fingerprint(source, profile)
    error = None
    try:
        rec = harness.execute_notebook(source, profile, build_dir=seed_build_dir(seed, build_dir),
                                       seed=None if seed == BOOK_SEED else seed, force=force)
        wall = rec.wall_s if rec.executed else _wall_time(rec.output)
    except (harness.NotebookExecutionError, harness.NotebookCheckError) as exc:
        error = str(exc).split("\n  executed copy")[0]
        wall = 0.0
    state = "passed" if error is None else "FAILED"
    print(f"[lfdbook] seed {seed}  {state:6s} {wall:6.1f} s  {source.name}", flush=True)
    return SeedRun(source.stem, int(seed), error is None, error, round(float(wall), 1), digest,
                   git_state()[0])


def load_robustness(path: Path = ROBUSTNESS_PATH) -> list[SeedRun]:
    """The runs recorded in ``path`` (empty when it does not exist)."""
    path = Path(path)
    if not path.exists():
        return []
    body = read_versioned(path, ROBUSTNESS_FORMAT, ROBUSTNESS_VERSION)
    return [SeedRun(**run) for run in body["runs"]]


def run_robustness(seeds=(0, 1, 2), *, names: list[str] | None = None, profile: str = "quick",
                   jobs: int = 2, build_dir: Path = BUILD_DIR, path: Path | None = ROBUSTNESS_PATH,
                   force: bool = False) -> list[SeedRun]:
    """Run every notebook (or those in ``names``) under each of ``seeds``; record it at ``path``.

    Runs of notebooks and seeds not asked for this time are kept from the existing file, so a
    partial re-run updates only its own rows.  The longest notebooks (by their last recorded
    wall time) start first.  Nothing is raised for a failing notebook: its row says what failed.

    Raises
    ------
    ValueError
        When ``seeds`` is empty or holds a negative seed, or a name is not a notebook.
    """
    from lfdbook.book import harness
    from lfdbook.profiles import get_profile
    from lfdbook.runner import run_jobs
    from lfdbook.seeding import check_seed
    from lfdbook.validation import check_bool, check_positive_int

    prof = get_profile(profile)
    jobs = check_positive_int("jobs", jobs)
    check_bool("force", force)
    seeds = [check_seed(s) for s in seeds]
    if not seeds:
        raise ValueError("seeds must hold at least one seed")
    sources = harness.discover_notebooks()
    if names:
        unknown = sorted(set(names) - {s.stem for s in sources})
        if unknown:
            raise ValueError(f"names: no notebook called {', '.join(unknown)}")
        sources = [s for s in sources if s.stem in names]
    old = {(r.notebook, r.seed): r for r in (load_robustness(path) if path else [])}
    work = [(s, prof.name, seed, Path(build_dir), force) for s in sources for seed in seeds]

    def last_wall(job) -> float:
        key = (job[0].stem, job[2])
        if key in old:
            return old[key].wall_time_s
        book_copy = harness.executed_dir(prof.name, build_dir) / f"{job[0].stem}.ipynb"
        return _wall_time(book_copy) if book_copy.exists() else 0.0

    work.sort(key=last_wall, reverse=True)
    runs = run_jobs(_run_one, work, processes=jobs, threads=1 if jobs > 1 else None,
                    desc=f"{prof.name} x seeds", progress=jobs > 1, engine="local")
    merged = dict(old)
    merged.update({(r.notebook, r.seed): r for r in runs})
    ordered = sorted(merged.values(), key=lambda r: (r.notebook, r.seed))
    if path is not None:
        write_versioned(path, ROBUSTNESS_FORMAT, ROBUSTNESS_VERSION,
                        {"profile": prof.name, "runs": [asdict(r) for r in ordered]}, rows="runs")
    return ordered


def render_markdown(runs: list[SeedRun]) -> str:
    """The report's seed-robustness section: one row per notebook, one column per seed."""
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
        f"failing assert. Recorded at commit(s) {', '.join(commits)}.", "",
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
                cells.append(f"passed, {r.wall_time_s:.0f} s")
            else:
                failures.append(r)
                cells.append(f"**failed** ({len(failures)})")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines.append("")
    for i, r in enumerate(failures, 1):
        lines.append(f"({i}) {r.notebook}, seed {r.seed}: `{(r.error or '')[:300]}`")
        lines.append("")
    return "\n".join(lines)
