"""House rules for notebook sources, and the checks that enforce them."""

import json
import re
import shutil

import nbformat
import pytest

from lfdbook.book import harness
from lfdbook.paths import REPO_ROOT

NOTEBOOKS = harness.discover_notebooks()


@pytest.mark.parametrize("source", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_source_follows_the_house_rules(source):
    assert harness.check_notebook_source(harness.read_source(source), source.name) == []


def test_no_committed_notebook_has_outputs():
    offenders = [str(p) for p in harness.tracked_ipynb_files()
                 if harness.notebook_has_outputs(json.loads(p.read_text()))]
    assert offenders == [], f"commit jupytext sources, not executed notebooks: {offenders}"


def _nb(parameters: str | None, kernelspec=True):
    nb = nbformat.v4.new_notebook()
    if kernelspec:
        nb.metadata["kernelspec"] = {"name": "python3", "language": "python",
                                     "display_name": "Python 3"}
    nb.cells.append(nbformat.v4.new_markdown_cell("# title"))
    if parameters is not None:
        cell = nbformat.v4.new_code_cell(parameters)
        cell.metadata["tags"] = ["parameters"]
        nb.cells.append(cell)
    nb.cells.append(nbformat.v4.new_code_cell("print(PROFILE)"))
    return nb


@pytest.mark.parametrize("params,kernelspec,expected", [
    ('PROFILE = "quick"\nSEED = 0', True, []),
    (None, True, ["no code cell tagged 'parameters'"]),
    ("SEED = 0", True, ["does not set PROFILE"]),
    ('PROFILE = "smoke"\nSEED = 0', True, ["default PROFILE is 'smoke', expected 'quick'"]),
    ('PROFILE = "quick"', True, ["does not set SEED"]),
    ('PROFILE = "quick"\nSEED = 0.5', True, ["SEED must be an integer"]),
    ('PROFILE = "quick"\nSEED = 0', False, ["no kernelspec"]),
    ("PROFILE = (", True, ["does not parse"]),
])
def test_parameters_checks_catch_each_problem(params, kernelspec, expected):
    problems = harness.check_notebook_source(_nb(params, kernelspec), "x.py")
    assert len(problems) == len(expected)
    for problem, text in zip(problems, expected, strict=True):
        assert problem.startswith("x.py: ") and text in problem


def test_outputs_check_detects_outputs_and_execution_counts():
    nb = _nb('PROFILE = "quick"\nSEED = 0')
    clean = json.loads(nbformat.writes(nb))
    assert not harness.notebook_has_outputs(clean)
    nb.cells[-1].outputs = [nbformat.v4.new_output("stream", text="quick\n")]
    assert harness.notebook_has_outputs(json.loads(nbformat.writes(nb)))
    nb.cells[-1].outputs = []
    nb.cells[-1].execution_count = 3
    assert harness.notebook_has_outputs(json.loads(nbformat.writes(nb)))


def test_tracked_ipynb_files_sees_a_new_untracked_notebook(tmp_path):
    import subprocess

    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    (tmp_path / "a.ipynb").write_text("{}")
    (tmp_path / "build").mkdir()
    (tmp_path / ".gitignore").write_text("build/\n")
    (tmp_path / "build" / "b.ipynb").write_text("{}")
    found = harness.tracked_ipynb_files(tmp_path)
    assert [p.name for p in found] == ["a.ipynb"]


def test_execution_error_names_notebook_and_cell(tmp_path):
    src = tmp_path / "broken.py"
    src.write_text(
        "# ---\n# jupyter:\n#   kernelspec:\n#     display_name: Python 3\n"
        "#     language: python\n#     name: python3\n# ---\n\n"
        '# %% tags=["parameters"]\nPROFILE = "quick"\nSEED = 0\n\n'
        "# %%\nx = 1\n\n# %%\nraise ValueError('deliberate failure')\n"
    )
    with pytest.raises(harness.NotebookExecutionError) as info:
        harness.execute_notebook(src, "smoke", build_dir=tmp_path / "build")
    msg = str(info.value)
    assert "broken.py" in msg and "PROFILE=smoke" in msg
    assert "raise ValueError" in msg and "ValueError: deliberate failure" in msg
    assert "cell 3" in msg  # markdown-free source: header, parameters, injected, x=1, raise


def test_unchanged_notebooks_are_not_re_executed(tmp_path):
    src = tmp_path / "tiny.py"
    src.write_text(
        "# ---\n# jupyter:\n#   kernelspec:\n#     display_name: Python 3\n"
        "#     language: python\n#     name: python3\n# ---\n\n"
        '# %% tags=["parameters"]\nPROFILE = "quick"\nSEED = 0\n\n# %%\nprint(PROFILE)\n'
    )
    first = harness.execute_notebook(src, "smoke", build_dir=tmp_path / "b")
    second = harness.execute_notebook(src, "smoke", build_dir=tmp_path / "b")
    src.write_text(src.read_text() + "\n# %%\nprint('changed')\n")
    third = harness.execute_notebook(src, "smoke", build_dir=tmp_path / "b")
    assert (first.executed, second.executed, third.executed) == (True, False, True)
    assert first.output == tmp_path / "b" / "executed" / "smoke" / "tiny.ipynb"
    meta = nbformat.read(str(third.output), as_version=4).metadata["lfdbook"]
    assert meta["profile"] == "smoke" and meta["wall_time_s"] > 0


def _package_copy(tmp_path):
    """A copy of the package, notebooks and lock files to edit without touching the clone."""
    root = tmp_path / "clone"
    for name in ("lfdbook", "notebooks"):
        shutil.copytree(REPO_ROOT / name, root / name,
                        ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    for name in ("environment.lock", "environment.nodeps.lock"):
        shutil.copy(REPO_ROOT / name, root / name)
    return root


def test_fingerprint_covers_only_the_modules_a_notebook_imports(tmp_path):
    root = _package_copy(tmp_path)
    nav_nb = root / "notebooks" / "03a_nav_world.py"
    pemp_nb = root / "notebooks" / "05a_pemp_from_scratch.py"
    modules = harness.notebook_modules(nav_nb, root)
    assert "lfdbook.nav.sfm" in modules and "lfdbook" in modules and "lfdbook.nav" in modules
    assert not any(m.startswith("lfdbook.nav") for m in harness.notebook_modules(pemp_nb, root))
    before = {nb: harness.fingerprint(nb, "smoke", root=root) for nb in (nav_nb, pemp_nb)}
    sfm = root / "lfdbook" / "nav" / "sfm.py"
    sfm.write_text(sfm.read_text() + "\n# an edit\n")
    after = {nb: harness.fingerprint(nb, "smoke", root=root) for nb in (nav_nb, pemp_nb)}
    assert after[nav_nb] != before[nav_nb]
    assert after[pemp_nb] == before[pemp_nb]
    init = root / "lfdbook" / "__init__.py"  # every notebook loads the package itself
    init.write_text(init.read_text() + "\n# an edit\n")
    assert harness.fingerprint(pemp_nb, "smoke", root=root) != before[pemp_nb]
    assert harness.fingerprint(pemp_nb, "quick", root=root) != harness.fingerprint(
        pemp_nb, "smoke", root=root)


# --- the teaching frame: a box under the title, labelled exercises, the course pages ---------

BOX_OPEN = ":::{admonition} In this notebook"
EXERCISE_LABELS = ("check", "explore", "research")
QUICK_TIME = re.compile(r"\*\*Time\*\*: `quick` (about|under) ([\d.]+ minutes?|half a minute)")


def _markdown(nb) -> list[str]:
    return [cell.source for cell in nb.cells if cell.cell_type == "markdown"]


def teaching_box_problems(nb) -> list[str]:
    """What is missing from the box that opens a notebook (an empty list when nothing is)."""
    cells = _markdown(nb)
    if not cells:
        return ["no markdown cell"]
    lines = cells[0].splitlines()
    if len(lines) < 3 or not lines[0].startswith("# ") or lines[2] != BOX_OPEN:
        return [f"the first cell does not open with a title and then {BOX_OPEN!r}"]
    body = cells[0].split(BOX_OPEN, 1)[1]
    if "\n:::" not in body:
        return ["the box is not closed by ':::'"]
    box = body.split("\n:::", 1)[0]
    problems = []
    if "**Learning objectives**" not in box or "**Prerequisites**:" not in box:
        return ["the box lacks **Learning objectives** or **Prerequisites**:"]
    objectives = box.split("**Learning objectives**", 1)[1].split("**Prerequisites**", 1)[0]
    n = sum(1 for line in objectives.splitlines() if line.startswith("* "))
    if not 3 <= n <= 5:
        problems.append(f"{n} learning objectives, expected 3 to 5")
    if not QUICK_TIME.search(box.replace("\n", " ")):
        problems.append("no measured **Time**: of the `quick` run")
    return problems


def exercise_items(nb) -> list[str]:
    """The numbered items under a notebook's ``## Exercises`` heading."""
    cells = [src for src in _markdown(nb) if re.search(r"^## Exercises\s*$", src, re.M)]
    assert len(cells) == 1, "expected exactly one '## Exercises' heading"
    section = re.split(r"^## Exercises\s*$", cells[0], maxsplit=1, flags=re.M)[1]
    section = re.split(r"^#", section, maxsplit=1, flags=re.M)[0]  # up to the next heading
    return re.findall(r"^\d+\. (.*)$", section, re.M)


def unlabelled(items: list[str]) -> list[str]:
    label = re.compile(r"\*\*(" + "|".join(EXERCISE_LABELS) + r")\*\* ")
    return [item for item in items if not label.match(item)]


@pytest.mark.parametrize("source", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_opens_with_a_teaching_box(source):
    assert teaching_box_problems(harness.read_source(source)) == [], source.name


@pytest.mark.parametrize("source", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_every_exercise_is_labelled(source):
    items = exercise_items(harness.read_source(source))
    assert items, f"{source.name}: no numbered exercises"
    assert unlabelled(items) == [], source.name


def test_teaching_checks_catch_a_missing_box_and_an_unlabelled_exercise():
    nb = nbformat.v4.new_notebook()
    nb.cells.append(nbformat.v4.new_markdown_cell("# title\n\nNo box here."))
    assert teaching_box_problems(nb)
    box = (f"# title\n\n{BOX_OPEN}\n:class: tip\n**Learning objectives**: after it you can\n"
           "* a;\n* b.\n\n**Prerequisites**: none.\n\n**Time**: `quick` about 2 minutes.\n:::\n")
    nb.cells[0] = nbformat.v4.new_markdown_cell(box)
    assert teaching_box_problems(nb) == ["2 learning objectives, expected 3 to 5"]
    nb.cells[0] = nbformat.v4.new_markdown_cell(box.replace("* b.", "* b;\n* c.")
                                                .replace("about 2 minutes", "soon"))
    assert teaching_box_problems(nb) == ["no measured **Time**: of the `quick` run"]
    nb.cells.append(nbformat.v4.new_markdown_cell(
        "## Summary\n\n1. not an exercise\n\n## Exercises\n\n1. **check** Compute x.\n"
        "2. Try y.\n3. **research** Why z?\n"))
    items = exercise_items(nb)
    assert len(items) == 3 and unlabelled(items) == ["Try y."]


def _toc_files(node) -> list[str]:
    if isinstance(node, dict):
        return ([node["file"]] if "file" in node else []) + [
            f for value in node.values() for f in _toc_files(value)]
    if isinstance(node, list):
        return [f for value in node for f in _toc_files(value)]
    return []


def test_toc_lists_the_course_and_statistics_pages():
    import yaml

    files = _toc_files(yaml.safe_load((REPO_ROOT / "book" / "_toc.yml").read_text()))
    assert "course" in files and "executed/00s_statistics" in files
    assert (REPO_ROOT / "book" / "course.md").exists()
