"""Seed robustness: the runner's bookkeeping (on a stand-in for papermill) and the committed record
``results/robustness.json``: every notebook's quick run passes for seeds 0, 1 and 2."""

from pathlib import Path

import pytest

from lfdbook.book import harness, robustness
from lfdbook.book.harness import run_robustness
from lfdbook.book.robustness import SeedRun, load_robustness, render_markdown

SEEDS = (0, 1, 2)


@pytest.fixture
def fake_execute(monkeypatch):
    """papermill replaced: 01 fails under seed 2, everything else passes in 1.5 s."""
    calls = []

    def execute_notebook(source, profile, *, build_dir, seed=None, force=False):
        calls.append((Path(source).stem, seed, Path(build_dir), force))
        if Path(source).stem == "01_movement_primitives" and seed == 2:
            raise harness.NotebookExecutionError(
                "notebook 01 (PROFILE=quick) failed in cell 7: AssertionError: 0.71\n"
                "  executed copy with the traceback: x.ipynb")
        return harness.ExecutionRecord(Path(source).stem, Path(build_dir) / "x.ipynb", 1.5, True)

    monkeypatch.setattr(harness, "execute_notebook", execute_notebook)
    return calls


def test_runs_every_seed_records_failures_and_keeps_other_rows(tmp_path, fake_execute):
    path = tmp_path / "robustness.json"
    names = ["00_tour", "01_movement_primitives"]
    runs = run_robustness(SEEDS, names=names, jobs=1, build_dir=tmp_path, path=path)
    assert [(r.notebook, r.seed) for r in runs] == [(n, s) for n in names for s in SEEDS]
    failed = [r for r in runs if not r.passed]
    assert [(r.notebook, r.seed) for r in failed] == [("01_movement_primitives", 2)]
    assert "AssertionError: 0.71" in failed[0].error and "executed copy" not in failed[0].error
    # seed 0 is the book's own build folder and the notebook's own SEED; others their own
    dirs = {(n, s): d for n, s, d, _ in fake_execute}
    assert all(force for *_, force in fake_execute)  # without from_book every run executes
    assert dirs["00_tour", None] == tmp_path
    assert dirs["00_tour", 1] == tmp_path / "robustness" / "seed-1"
    assert load_robustness(path) == runs
    # a passed run is kept while the notebook's code is unchanged; a failed one is repeated
    n_calls = len(fake_execute)
    again = run_robustness(SEEDS, names=names, jobs=1, build_dir=tmp_path, path=path)
    assert fake_execute[n_calls:] == [("01_movement_primitives", 2,
                                       tmp_path / "robustness" / "seed-2", True)]
    assert len(again) == len(runs) and load_robustness(path) == again
    # force repeats a partial selection, and replaces only its own rows
    forced = run_robustness([1], names=["00_tour"], jobs=1, build_dir=tmp_path, path=path,
                            force=True)
    assert len(fake_execute) == n_calls + 2 and len(forced) == len(runs)
    # from_book: seed 0 may take make book's copy (execute_notebook then skips an unchanged one)
    run_robustness([0, 1], names=["00_tour"], jobs=1, build_dir=tmp_path, path=path,
                   force=True, from_book=True)
    assert [c[3] for c in fake_execute[-2:]] == [False, True]
    table = render_markdown(again)
    assert "| 01_movement_primitives | passed, 2 s | passed, 2 s | **failed** (1) |" in table
    assert "AssertionError: 0.71" in table and "s (older code)" not in table
    current = {"00_tour": "another", "01_movement_primitives": runs[3].fingerprint}
    assert "| 00_tour | passed, 2 s (older code) |" in render_markdown(again, current)


def test_the_code_fingerprint_ignores_the_prose(tmp_path):
    text = harness.NOTEBOOK_DIR.joinpath("00_tour.py").read_text()
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text(text)
    b.write_text(text.replace("# %% [markdown]\n", "# %% [markdown]\n# Another sentence.\n", 1))
    assert harness.fingerprint(a, "quick") != harness.fingerprint(b, "quick")
    assert harness.code_fingerprint(a, "quick") == harness.code_fingerprint(b, "quick")
    c = tmp_path / "c.py"
    c.write_text(text.replace("SEED = 0", "SEED = 0\nEXTRA = 1", 1))
    assert harness.code_fingerprint(a, "quick") != harness.code_fingerprint(c, "quick")


def test_bad_arguments_are_refused(tmp_path, fake_execute):
    with pytest.raises(ValueError, match="seeds"):
        run_robustness([], path=None, build_dir=tmp_path)
    with pytest.raises(ValueError, match="names"):
        run_robustness([1], names=["no_such_notebook"], path=None, build_dir=tmp_path)
    with pytest.raises(ValueError):
        run_robustness([-1], path=None, build_dir=tmp_path)


def test_every_notebook_passes_its_quick_run_for_every_recorded_seed():
    """Every notebook has a passing quick run for every seed the record holds (at least 1 and 2).

    Seed 0 is what ``make book`` runs; ``make robustness`` (``--from-book`` after a ``make
    book``) records it, and from then on this test asks it of every notebook too.
    """
    runs = load_robustness()
    assert runs, "results/robustness.json is missing: run `make robustness`"
    seeds = {r.seed for r in runs}
    assert {1, 2} <= seeds, seeds
    recorded = {(r.notebook, r.seed): r for r in runs}
    notebooks = [s.stem for s in harness.discover_notebooks()]
    missing = [(n, s) for n in notebooks for s in sorted(seeds) if (n, s) not in recorded]
    assert not missing, f"no quick run recorded for {missing}"
    failed = [f"{r.notebook} seed {r.seed}: {r.error}" for r in runs if not r.passed]
    assert not failed, "\n".join(failed)
    assert all(r.commit for r in runs)


def test_the_record_is_the_quick_profile():
    from lfdbook.jsonfile import read_versioned

    body = read_versioned(robustness.ROBUSTNESS_PATH, robustness.ROBUSTNESS_FORMAT,
                          robustness.ROBUSTNESS_VERSION)
    assert body["profile"] == "quick"
    assert all(SeedRun(**r) for r in body["runs"])
