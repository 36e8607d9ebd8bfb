"""Every notebook under papermill with PROFILE=smoke: it runs, and within its budget.

Notebooks are discovered from ``notebooks/*.py``; there is no list to maintain.  A failure names
the notebook and the failing cell.  ``LFDBOOK_REUSE_EXECUTED=1`` reuses an executed copy whose
fingerprint is unchanged (handy locally; CI always executes).
"""

import os

import pytest

from lfdbook.book import harness
from lfdbook.profiles import get_profile

from .conftest import notebook_done, record_notebook_time

SMOKE = get_profile("smoke")
NOTEBOOKS = harness.discover_notebooks()


def test_there_are_notebooks_to_run():
    assert any(p.name == "00_tour.py" for p in NOTEBOOKS)


@pytest.mark.notebook
@pytest.mark.parametrize("source", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs_in_smoke_profile_within_budget(source, request):
    reuse = os.environ.get("LFDBOOK_REUSE_EXECUTED") == "1"
    failure = None
    try:
        rec = harness.execute_notebook(source, SMOKE.name, force=not reuse)
    except harness.NotebookExecutionError as exc:
        failure = str(exc)
    finally:
        notebook_done(source.stem)  # the rendered book (on either worker) waits for this
    if failure:
        pytest.fail(failure, pytrace=False)
    if rec.executed:
        record_notebook_time(request.node, source.name, SMOKE.name, rec.wall_s, SMOKE.budget_s)
        assert rec.wall_s <= SMOKE.budget_s, (
            f"{source.name} took {rec.wall_s:.1f} s under PROFILE=smoke; budget {SMOKE.budget_s} s"
        )
    import nbformat

    nb = nbformat.read(str(rec.output), as_version=4)
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
              if o.get("output_type") == "error"]
    assert not errors
    # papermill injected the profile: the executed copy really ran in smoke
    injected = [c for c in nb.cells if "injected-parameters" in c.metadata.get("tags", [])]
    assert injected and 'PROFILE = "smoke"' in injected[0].source
