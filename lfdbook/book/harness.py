"""The notebook harness: discover, check, execute (headless, under papermill) and stage the book.

``make book``, ``make test`` and ``make reproduce`` all go through this module, so a notebook runs
the same way everywhere::

    python -m lfdbook.book.harness execute --profile smoke    # every notebook (changed ones only)
    python -m lfdbook.book.harness book --profile quick --out book --jobs 2   # execute, build
    python -m lfdbook.book.harness check                      # hygiene checks, no execution

Both ``execute`` and ``book`` run every notebook even when one fails (``book`` builds the site
with the failed pages showing their error) and exit non-zero at the end, naming each failed
notebook and its failing cell.  ``--jobs 2`` executes two notebooks at a time, one torch thread
each.

Executed notebooks go to ``build/executed/<profile>/`` (never into ``notebooks/``).  A notebook is
re-executed only when its *fingerprint* changed: a hash of its source, the source of the
``lfdbook`` modules it imports (directly or through other modules), ``environment.lock`` and the
profile.
"""

from __future__ import annotations

import argparse
import ast
import hashlib
import json
import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from lfdbook import headless, results, sources
from lfdbook.book.robustness import (
    BOOK_SEED,
    ROBUSTNESS_PATH,
    SeedRun,
    load_robustness,
    write_robustness,
)
from lfdbook.paths import BUILD_DIR, REPO_ROOT, RESULTS_DIR
from lfdbook.profiles import DEFAULT_PROFILE, get_profile

NOTEBOOK_DIR = REPO_ROOT / "notebooks"
BOOK_DIR = REPO_ROOT / "book"
#: Where ``make`` unpacks the npm ``mathjax`` package (see the Makefile).
MATHJAX_DIR = REPO_ROOT / ".cache" / "mathjax" / "es5"


class NotebookExecutionError(RuntimeError):
    """A notebook failed: the message names the notebook, the cell and the exception."""


class NotebookCheckError(ValueError):
    """A notebook source breaks a house rule (see :func:`check_notebook_source`)."""


# -- discovery and hygiene ------------------------------------------------------------------
def discover_notebooks(notebook_dir: Path = NOTEBOOK_DIR) -> list[Path]:
    """Every jupytext source ``notebooks/*.py``, sorted by name (no list to maintain)."""
    return sorted(p for p in Path(notebook_dir).glob("*.py") if not p.name.startswith("_"))


def read_source(path: Path):
    """Read a jupytext percent source into an ``nbformat`` notebook."""
    import jupytext

    return jupytext.read(str(path), fmt="py:percent")


def parameters_cell(nb):
    """The first code cell tagged ``parameters``, or ``None``."""
    for cell in nb.cells:
        if cell.cell_type == "code" and "parameters" in cell.get("metadata", {}).get("tags", []):
            return cell
    return None


def _assignments(source: str) -> dict[str, object]:
    values: dict[str, object] = {}
    for node in ast.parse(source).body:
        if isinstance(node, ast.Assign | ast.AnnAssign):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for target in targets:
                if isinstance(target, ast.Name) and node.value is not None:
                    try:
                        values[target.id] = ast.literal_eval(node.value)
                    except ValueError:
                        values[target.id] = ...  # assigned, but not a literal
    return values


def check_notebook_source(nb, name: str = "notebook") -> list[str]:
    """House rules for a notebook source; returns the problems found (empty when it is fine).

    * a ``kernelspec`` in the metadata (papermill needs it);
    * a code cell tagged ``parameters`` that assigns ``PROFILE`` and ``SEED`` as literals;
    * the default ``PROFILE`` is ``"quick"`` (what a reader gets), and ``SEED`` is an integer.
    """
    problems = []
    if "kernelspec" not in nb.get("metadata", {}):
        problems.append(f"{name}: no kernelspec in the jupytext header")
    cell = parameters_cell(nb)
    if cell is None:
        problems.append(f"{name}: no code cell tagged 'parameters'")
        return problems
    try:
        values = _assignments(cell.source)
    except SyntaxError as exc:
        return problems + [f"{name}: the parameters cell does not parse: {exc}"]
    if "PROFILE" not in values:
        problems.append(f"{name}: the parameters cell does not set PROFILE")
    elif values["PROFILE"] != DEFAULT_PROFILE:
        problems.append(
            f"{name}: default PROFILE is {values['PROFILE']!r}, expected {DEFAULT_PROFILE!r}"
        )
    if "SEED" not in values:
        problems.append(f"{name}: the parameters cell does not set SEED")
    elif isinstance(values["SEED"], bool) or not isinstance(values["SEED"], int):
        problems.append(f"{name}: SEED must be an integer literal, got {values['SEED']!r}")
    return problems


def notebook_has_outputs(nb_json: dict) -> bool:
    """True when an ``.ipynb`` (as parsed JSON) carries outputs or execution counts."""
    for cell in nb_json.get("cells", []):
        if cell.get("cell_type") != "code":
            continue
        if cell.get("outputs") or cell.get("execution_count") is not None:
            return True
    return False


def tracked_ipynb_files(root: Path = REPO_ROOT) -> list[Path]:
    """``.ipynb`` files in the repository (git-tracked ones, or all outside build folders)."""
    try:
        out = subprocess.run(
            ["git", "ls-files", "--cached", "--others", "--exclude-standard", "*.ipynb"],
            cwd=root, capture_output=True, text=True, check=True,
        ).stdout
        return [root / line for line in out.splitlines() if line]
    except (OSError, subprocess.CalledProcessError):
        skip = {".venv", "build", "_build", ".ipynb_checkpoints"}
        return [p for p in root.rglob("*.ipynb") if not skip & set(p.relative_to(root).parts)]


# -- execution ------------------------------------------------------------------------------
def notebook_modules(source: Path, root: Path = REPO_ROOT) -> list[str] | None:
    """The ``lfdbook`` modules a notebook source loads: those its code imports and, transitively,
    theirs (see :mod:`lfdbook.sources`); ``None`` when the source does not parse as Python."""
    try:
        direct = sources.imports_in_source(Path(source).read_text(), root=root)
    except SyntaxError:
        return None
    return sources.transitive_modules(direct | {sources.PACKAGE}, root)


def fingerprint(source: Path, profile: str, *, root: Path = REPO_ROOT) -> str:
    """Hash of what a notebook's executed output depends on: the profile, the notebook source,
    the source of the ``lfdbook`` modules it imports (transitively) and the lock files.  A source
    that does not parse falls back to every package file."""
    return _digest(source, profile, Path(source).read_bytes(), root)


def code_fingerprint(source: Path, profile: str, *, root: Path = REPO_ROOT) -> str:
    """:func:`fingerprint` over the notebook's code cells only: what decides whether its asserts
    pass and how long it runs (an edit of the prose leaves it unchanged)."""
    code = [c.source for c in read_source(source).cells if c.cell_type == "code"]
    return _digest(source, profile, "\n# %%\n".join(code).encode(), root)


def _digest(source: Path, profile: str, text: bytes, root: Path) -> str:
    h = hashlib.sha256()
    h.update(profile.encode())
    h.update(text)
    modules = notebook_modules(source, root)
    if modules is None:
        package = Path(root) / sources.PACKAGE
        files = sorted(package.rglob("*.py"))
    else:
        files = [sources.module_path(m, root) for m in modules]
    for path in files:
        h.update(path.relative_to(root).as_posix().encode())
        h.update(path.read_bytes())
    for name in ("environment.lock", "environment.nodeps.lock"):
        lock = Path(root) / name
        if lock.exists():
            h.update(lock.read_bytes())
    return h.hexdigest()


@dataclass
class ExecutionRecord:
    """What happened to one notebook."""

    name: str
    output: Path
    wall_s: float
    executed: bool  # False when the cached output was still valid
    error: str | None = None  # set by execute_all(keep_going=True) for a notebook that failed


def executed_dir(profile: str, build_dir: Path = BUILD_DIR) -> Path:
    return Path(build_dir) / "executed" / get_profile(profile).name


def execute_notebook(
    source: Path,
    profile: str,
    *,
    build_dir: Path = BUILD_DIR,
    seed: int | None = None,
    force: bool = False,
    timeout_s: float | None = None,
) -> ExecutionRecord:
    """Convert ``source`` with jupytext and execute it under papermill with ``PROFILE=profile``.

    The output goes to ``build/executed/<profile>/<name>.ipynb``.  It is skipped when the output
    exists and its fingerprint is unchanged (unless ``force``).

    Raises
    ------
    NotebookExecutionError
        Naming the notebook, the failing cell (index and first source line) and the exception.
    """
    import nbformat
    import papermill

    prof = get_profile(profile)
    source = Path(source)
    out_dir = executed_dir(prof.name, build_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    output = out_dir / f"{source.stem}.ipynb"
    stamp = out_dir / f"{source.stem}.fingerprint"
    digest = fingerprint(source, prof.name)
    if not force and output.exists() and stamp.exists() and stamp.read_text() == digest:
        return ExecutionRecord(source.stem, output, 0.0, executed=False)

    nb = read_source(source)
    problems = check_notebook_source(nb, source.name)
    if problems:
        raise NotebookCheckError("; ".join(problems))
    converted = Path(build_dir) / "converted" / f"{source.stem}.ipynb"
    converted.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, str(converted))

    params = {"PROFILE": prof.name}
    if seed is not None:
        params["SEED"] = int(seed)
    stamp.unlink(missing_ok=True)
    old_env = dict(os.environ)
    os.environ.update(headless.kernel_env())
    # what lfdbook.results.provenance() records in every results file the notebook writes
    os.environ[results.PARAMETERS_ENV] = json.dumps(params, sort_keys=True)
    os.environ[results.COMMAND_ENV] = json.dumps(list(sys.argv))
    os.environ[results.NOTEBOOK_ENV] = source.name
    start = time.perf_counter()
    try:
        for attempt in range(2):
            try:
                papermill.execute_notebook(
                    str(converted), str(output), parameters=params, kernel_name="python3",
                    cwd=str(source.parent), progress_bar=False, log_output=False,
                    execution_timeout=timeout_s,
                )
                break
            except RuntimeError as exc:
                # two kernels started at the same moment can pick the same port; the kernel
                # then dies before it runs any cell, and a second start succeeds
                if attempt or "Kernel died before replying" not in str(exc):
                    raise
                print(f"[lfdbook] {source.name}: the kernel did not start ({exc}); starting "
                      "it again", flush=True)
                start = time.perf_counter()
    except papermill.PapermillExecutionError as exc:
        first_line = (exc.source or "").strip().splitlines()[:1]
        raise NotebookExecutionError(
            f"notebook {source.name} (PROFILE={prof.name}) failed in cell {exc.cell_index} "
            f"(execution count {exc.exec_count}, starting {first_line[0] if first_line else ''!r}):"
            f" {exc.ename}: {exc.evalue}\n  executed copy with the traceback: {output}"
        ) from None
    finally:
        os.environ.clear()
        os.environ.update(old_env)
    wall = time.perf_counter() - start
    _record_wall_time(output, wall, prof.name)
    stamp.write_text(digest)
    return ExecutionRecord(source.stem, output, wall, executed=True)


def _record_wall_time(output: Path, wall_s: float, profile: str) -> None:
    """Store the wall time in the executed notebook's metadata (the book shows it)."""
    import nbformat

    nb = nbformat.read(str(output), as_version=4)
    nb.metadata.setdefault("lfdbook", {}).update(
        {"profile": profile, "wall_time_s": round(wall_s, 2)}
    )
    nbformat.write(nb, str(output))


def _execute_job(job: tuple) -> ExecutionRecord:
    """One notebook of :func:`execute_all` (top-level, so that a worker process can run it)."""
    source, profile, build_dir, force, keep_going = job
    try:
        rec = execute_notebook(source, profile, build_dir=build_dir, force=force)
    except (NotebookExecutionError, NotebookCheckError) as exc:
        if not keep_going:
            raise
        output = executed_dir(profile, build_dir) / f"{Path(source).stem}.ipynb"
        rec = ExecutionRecord(Path(source).stem, output, 0.0, executed=True, error=str(exc))
        print(f"[lfdbook] {profile:5s}   FAILED  {Path(source).name}", flush=True)
        return rec
    state = f"{rec.wall_s:6.1f} s" if rec.executed else "   cached"
    print(f"[lfdbook] {profile:5s} {state}  {Path(source).name}", flush=True)
    return rec


def _last_wall_times(profile: str) -> dict[Path, float]:
    """Each notebook's wall time under ``profile`` as ``results/robustness.json`` last recorded it
    for the book's own seed (0 for a notebook it does not list), keyed by source path."""
    try:
        runs = load_robustness() if profile == "quick" else []
    except ValueError:
        runs = []
    recorded = {r.notebook: r.wall_time_s for r in runs if r.seed == BOOK_SEED}
    return {s: recorded.get(s.stem, 0.0) for s in discover_notebooks()}


def execute_all(profile: str, *, build_dir: Path = BUILD_DIR, force: bool = False,
                names: list[str] | None = None, jobs: int = 1,
                keep_going: bool = False) -> list[ExecutionRecord]:
    """Execute every discovered notebook (or those in ``names``) that changed; print wall times.

    Parameters
    ----------
    jobs
        Notebooks executed at a time, through :func:`lfdbook.runner.run_jobs`; with ``jobs > 1``
        each runs in its own worker process and its kernel on one torch thread.  ``1`` runs them
        one after another in this process, with the kernel's threads left alone.
    keep_going
        Execute every notebook even when one fails: a failed notebook's record carries the error
        (its executed copy, with the traceback, is kept for the book) instead of raising.
    """
    from lfdbook.runner import run_jobs
    from lfdbook.validation import check_bool, check_positive_int

    prof = get_profile(profile)
    jobs = check_positive_int("jobs", jobs)
    check_bool("keep_going", keep_going)
    sources_ = [s for s in discover_notebooks() if not names or s.stem in names]
    if not sources_:
        return []
    if jobs > 1:  # the longest first, by their last recorded quick run, so the two queues even out
        sources_ = sorted(sources_, key=_last_wall_times(prof.name).get, reverse=True)
    work = [(s, prof.name, Path(build_dir), force, keep_going) for s in sources_]
    return run_jobs(_execute_job, work, processes=jobs, threads=1 if jobs > 1 else None,
                    desc=f"{prof.name} notebooks", progress=jobs > 1, engine="local")


def failure_summary(records: list[ExecutionRecord]) -> str:
    """One paragraph per failed notebook (its failing cell and error); empty when none failed."""
    failed = [r for r in records if r.error]
    if not failed:
        return ""
    lines = [f"{len(failed)} notebook(s) failed:"]
    lines += [f"  - {r.name}: {r.error}" for r in failed]
    return "\n".join(lines)


# -- seed robustness (the record: lfdbook.book.robustness) ---------------------------------
def seed_build_dir(seed: int, build_dir: Path = BUILD_DIR) -> Path:
    """Where a seed's executed notebooks go: the book's own build folder for :data:`BOOK_SEED`."""
    return Path(build_dir) if seed == BOOK_SEED else Path(build_dir) / "robustness" / f"seed-{seed}"


def _wall_time(output: Path) -> float:
    meta = json.loads(Path(output).read_text()).get("metadata", {}).get("lfdbook", {})
    return float(meta.get("wall_time_s", 0.0))


def _run_one(job: tuple) -> SeedRun:
    """Execute one (notebook, seed) job (top-level, so that a worker process can run it)."""
    from lfdbook.results import git_state

    source, profile, seed, build_dir, from_book = job
    source = Path(source)
    digest = code_fingerprint(source, profile)
    error = None
    try:
        # with from_book, make book's own run of this very code counts for the book's seed
        rec = execute_notebook(source, profile, build_dir=seed_build_dir(seed, build_dir),
                               seed=None if seed == BOOK_SEED else seed,
                               force=not (from_book and seed == BOOK_SEED))
        wall = rec.wall_s if rec.executed else _wall_time(rec.output)
    except Exception as exc:  # noqa: BLE001 - a run that cannot execute is recorded, not raised
        error = (str(exc) if isinstance(exc, NotebookExecutionError | NotebookCheckError)
                 else f"{type(exc).__name__}: {exc}").split("\n  executed copy")[0]
        wall = 0.0
    state = "passed" if error is None else "FAILED"
    print(f"[lfdbook] seed {seed}  {state:6s} {wall:6.1f} s  {source.name}", flush=True)
    return SeedRun(source.stem, int(seed), error is None, error, round(float(wall), 1), digest,
                   git_state()[0])


def run_robustness(seeds=(0, 1, 2), *, names: list[str] | None = None, profile: str = "quick",
                   jobs: int = 2, build_dir: Path = BUILD_DIR, path: Path | None = ROBUSTNESS_PATH,
                   force: bool = False, from_book: bool = False) -> list[SeedRun]:
    """Run every notebook (or those in ``names``) under each of ``seeds``; record it at ``path``.

    A recorded run that passed is kept, not repeated, while the notebook's code cells and the
    modules they import are unchanged (:func:`code_fingerprint`; ``force`` repeats it anyway).
    With ``from_book``, seed 0 takes ``make book``'s executed copy where it is of the current
    notebook (its fingerprint stamp matches) instead of executing the notebook again.
    Runs of notebooks and seeds not asked for this time are kept from the existing file, so a
    partial re-run updates only its own rows.  The longest notebooks (by their last recorded
    wall time) start first.  Nothing is raised for a failing notebook: its row says what failed.

    Raises
    ------
    ValueError
        When ``seeds`` is empty or holds a negative seed, or a name is not a notebook.
    """
    from lfdbook.profiles import get_profile
    from lfdbook.runner import run_jobs
    from lfdbook.seeding import check_seed
    from lfdbook.validation import check_bool, check_positive_int

    prof = get_profile(profile)
    jobs = check_positive_int("jobs", jobs)
    check_bool("force", force)
    check_bool("from_book", from_book)
    seeds = [check_seed(s) for s in seeds]
    if not seeds:
        raise ValueError("seeds must hold at least one seed")
    sources = discover_notebooks()
    if names:
        unknown = sorted(set(names) - {s.stem for s in sources})
        if unknown:
            raise ValueError(f"names: no notebook called {', '.join(unknown)}")
        sources = [s for s in sources if s.stem in names]
    old = {(r.notebook, r.seed): r for r in (load_robustness(path) if path else [])}
    current = {s.stem: code_fingerprint(s, prof.name) for s in sources}
    work = [(s, prof.name, seed, Path(build_dir), from_book) for s in sources for seed in seeds
            if force or not (old.get((s.stem, seed)) and old[s.stem, seed].passed
                             and old[s.stem, seed].fingerprint == current[s.stem])]

    def last_wall(job) -> float:
        key = (job[0].stem, job[2])
        if key in old:
            return old[key].wall_time_s
        book_copy = executed_dir(prof.name, build_dir) / f"{job[0].stem}.ipynb"
        return _wall_time(book_copy) if book_copy.exists() else 0.0

    work.sort(key=last_wall, reverse=True)
    kept = len(sources) * len(seeds) - len(work)
    print(f"[lfdbook] {len(work)} run(s) to execute; {kept} unchanged since their recorded pass",
          flush=True)
    runs = run_jobs(_run_one, work, processes=jobs, threads=1 if jobs > 1 else None,
                    desc=f"{prof.name} x seeds", progress=jobs > 1,
                    engine="local") if work else []
    merged = dict(old)
    merged.update({(r.notebook, r.seed): r for r in runs})
    ordered = sorted(merged.values(), key=lambda r: (r.notebook, r.seed))
    if path is not None:
        write_robustness(ordered, prof.name, path)
    return ordered


# -- the book -------------------------------------------------------------------------------
def _sync_tree(src: Path, dst: Path) -> None:
    """Copy ``src`` into ``dst``, touching only files whose content differs (Sphinx rebuilds by
    modification time, so untouched files stay untouched)."""
    for path in src.rglob("*"):
        rel = path.relative_to(src)
        if rel.parts and rel.parts[0] == "_build":
            continue
        target = dst / rel
        if path.is_dir():
            target.mkdir(parents=True, exist_ok=True)
        elif not target.exists() or target.read_bytes() != path.read_bytes():
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(path, target)


def stage_book(profile: str, *, build_dir: Path = BUILD_DIR) -> Path:
    """Assemble the book sources for ``profile`` in ``build/site/<profile>/``.

    The stage holds ``book/`` itself, the executed notebooks under ``executed/``, the generated
    reproduction report, the API reference pages (``api/<layer>.md``, from each module's
    ``__all__``; see :mod:`lfdbook.book.api`) and the local MathJax copy.
    """
    from lfdbook.book import api, claims, report

    prof = get_profile(profile)
    stage = Path(build_dir) / "site" / prof.name
    stage.mkdir(parents=True, exist_ok=True)
    _sync_tree(BOOK_DIR, stage)
    _sync_tree(executed_dir(prof.name, build_dir), stage / "executed")
    for junk in (stage / "executed").glob("*.fingerprint"):
        junk.unlink()
    api.write_pages(stage / "api")
    found = report.load_results(RESULTS_DIR)
    runs = load_robustness(RESULTS_DIR / ROBUSTNESS_PATH.name)
    current = {s.stem: code_fingerprint(s, "quick") for s in discover_notebooks()}
    text = report.render_markdown(found, seed_runs=runs, seed_fingerprints=current)
    claims.write_report_figures(found, stage / claims.FIGURE_DIR)  # the report's figures
    page = stage / "report.md"
    if not page.exists() or page.read_text() != text:
        page.write_text(text)
    if not MATHJAX_DIR.joinpath("tex-chtml.js").exists():
        raise FileNotFoundError(
            f"local MathJax not found at {MATHJAX_DIR}; run `make mathjax` (the Makefile's book "
            "target does this) so that math renders offline"
        )
    mj = stage / "_assets" / "mathjax"
    if not mj.joinpath("tex-chtml.js").exists():
        shutil.copytree(MATHJAX_DIR, mj, dirs_exist_ok=True)
    return stage


def build_book(profile: str = DEFAULT_PROFILE, *, out: Path | None = None,
               build_dir: Path = BUILD_DIR, force: bool = False, jobs: int = 1) -> Path:
    """Execute what changed, stage, and run ``jupyter-book build``; return ``index.html``.

    Every notebook is executed even when one fails, and the book is built with the failed pages
    showing their error; then :class:`NotebookExecutionError` names every failed notebook and its
    failing cell.  ``jobs`` notebooks run at a time (see :func:`execute_all`).
    """
    prof = get_profile(profile)
    records = execute_all(prof.name, build_dir=build_dir, force=force, jobs=jobs,
                          keep_going=True)
    stage = stage_book(prof.name, build_dir=build_dir)
    out = Path(out) if out is not None else stage
    jb = Path(sys.executable).parent / "jupyter-book"
    if not jb.exists():
        raise FileNotFoundError(f"{jb} not found: install the 'book' extra (make setup does)")
    cmd = [str(jb), "build", str(stage), "--path-output", str(out)]
    start = time.perf_counter()
    proc = subprocess.run(cmd, env=headless.script_env(), capture_output=True, text=True)
    if proc.returncode != 0:
        sys.stderr.write(proc.stdout[-6000:] + proc.stderr[-6000:])
        raise RuntimeError(f"jupyter-book build failed (exit {proc.returncode})")
    index = out / "_build" / "html" / "index.html"
    print(f"[lfdbook] book built in {time.perf_counter() - start:.1f} s: {index}", flush=True)
    failures = failure_summary(records)
    if failures:
        raise NotebookExecutionError(f"the book was built, but {failures}")
    return index


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m lfdbook.book.harness", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    for name in ("execute", "book"):
        p = sub.add_parser(name)
        p.add_argument("--profile", default=DEFAULT_PROFILE)
        p.add_argument("--force", action="store_true", help="re-execute even if unchanged")
        p.add_argument("--build-dir", type=Path, default=BUILD_DIR)
        p.add_argument("--jobs", type=int, default=1,
                       help="notebooks executed at a time, one torch thread each (default: 1)")
        if name == "execute":
            p.add_argument("names", nargs="*", help="notebook names (default: all)")
        else:
            p.add_argument("--out", type=Path, default=None,
                           help="where _build/html goes (default: the staging folder)")
    p = sub.add_parser("robustness", help="every notebook under several seeds "
                       "(writes results/robustness.json)")
    p.add_argument("--profile", default=DEFAULT_PROFILE)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--force", action="store_true", help="re-execute even if unchanged")
    p.add_argument("--from-book", action="store_true",
                   help="seed 0: take make book's executed copies of the current notebooks")
    p.add_argument("--build-dir", type=Path, default=BUILD_DIR)
    p.add_argument("names", nargs="*", help="notebook names (default: all)")
    sub.add_parser("check")
    args = parser.parse_args(argv)
    headless.apply_defaults()
    if args.command == "check":
        problems = []
        for source in discover_notebooks():
            problems += check_notebook_source(read_source(source), source.name)
        for path in tracked_ipynb_files():
            if notebook_has_outputs(json.loads(path.read_text())):
                problems.append(f"{path.relative_to(REPO_ROOT)}: committed with outputs")
        print("\n".join(problems) or "[lfdbook] notebooks: all checks pass")
        return 1 if problems else 0
    try:
        if args.command == "robustness":
            runs = run_robustness(args.seeds, names=args.names or None, profile=args.profile,
                                  jobs=args.jobs, build_dir=args.build_dir, force=args.force,
                                  from_book=args.from_book)
            failed = [r for r in runs if not r.passed]
            for r in failed:
                print(f"[lfdbook] seed {r.seed}: {r.error}", file=sys.stderr)
            return 1 if failed else 0
        if args.command == "execute":
            records = execute_all(args.profile, build_dir=args.build_dir, force=args.force,
                                  names=args.names or None, jobs=args.jobs, keep_going=True)
            failures = failure_summary(records)
            if failures:
                raise NotebookExecutionError(failures)
        else:
            build_book(args.profile, out=args.out, build_dir=args.build_dir, force=args.force,
                       jobs=args.jobs)
    except (NotebookExecutionError, NotebookCheckError, ValueError) as exc:
        print(f"[lfdbook] error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
