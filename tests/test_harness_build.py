"""The harness keeps going past a failing notebook: every other page is built, the failed page
shows its error, and the command exits non-zero naming the notebook and its failing cell.

A two-page book in a temporary folder (one notebook that passes, one whose assert fails),
executed two notebooks at a time, stands in for the real one.
"""

import shutil
import textwrap

import pytest

from lfdbook.book import harness

HEADER = textwrap.dedent("""\
    # ---
    # jupyter:
    #   kernelspec:
    #     display_name: Python 3 (ipykernel)
    #     language: python
    #     name: python3
    # ---

    # %% tags=["parameters"]
    PROFILE = "quick"
    SEED = 0

    """)


def _notebook(path, body):
    path.write_text(HEADER + textwrap.dedent(body))
    return path


@pytest.fixture
def mini_book(tmp_path, monkeypatch):
    if not harness.MATHJAX_DIR.joinpath("tex-chtml.js").exists():
        pytest.skip("no local MathJax (make mathjax)")
    src = tmp_path / "notebooks"
    src.mkdir()
    good = _notebook(src / "a_good.py", """\
        # %%
        print("the good page ran with", PROFILE)
        """)
    bad = _notebook(src / "b_bad.py", """\
        # %%
        value = 0.714
        # %%
        assert value >= 0.85, f"gate split {value} below its band"
        """)
    book = tmp_path / "book"
    book.mkdir()
    shutil.copy(harness.BOOK_DIR / "_config.yml", book / "_config.yml")
    shutil.copytree(harness.BOOK_DIR / "_assets", book / "_assets")
    (book / "intro.md").write_text("# A two-page book\n")
    (book / "_toc.yml").write_text(textwrap.dedent("""\
        format: jb-book
        root: intro
        chapters:
          - file: executed/a_good
          - file: executed/b_bad
        """))
    monkeypatch.setattr(harness, "BOOK_DIR", book)
    monkeypatch.setattr(harness, "discover_notebooks", lambda *a, **k: [good, bad])
    return tmp_path


def test_a_failing_notebook_does_not_stop_the_book(mini_book, capsys):
    build = mini_book / "build"
    rc = harness.main(["book", "--profile", "smoke", "--build-dir", str(build), "--jobs", "2"])
    err = capsys.readouterr().err
    assert rc == 1
    assert "1 notebook(s) failed" in err
    assert "b_bad.py" in err and "a_good" not in err
    assert "AssertionError" in err and "gate split 0.714" in err and "cell" in err
    html = build / "site" / "smoke" / "_build" / "html" / "executed"
    assert "the good page ran with smoke" in (html / "a_good.html").read_text()
    bad_page = (html / "b_bad.html").read_text()
    assert "AssertionError" in bad_page  # the failed page is built and shows its error
    # the failed notebook is not marked done: the next run executes it again
    assert not (build / "executed" / "smoke" / "b_bad.fingerprint").exists()
    assert (build / "executed" / "smoke" / "a_good.fingerprint").exists()


def test_execute_keeps_going_and_names_the_failure(mini_book, capsys):
    build = mini_book / "build"
    rc = harness.main(["execute", "--profile", "smoke", "--build-dir", str(build)])
    captured = capsys.readouterr()
    assert rc == 1
    assert "FAILED  b_bad.py" in captured.out and "a_good.py" in captured.out
    assert "b_bad.py" in captured.err and "a_good" not in captured.err


def test_jobs_must_be_a_positive_integer(mini_book):
    with pytest.raises(ValueError, match="jobs"):
        harness.execute_all("smoke", jobs=0)
