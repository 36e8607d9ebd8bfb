"""The claims that open the reproduction report: verdicts from results, tests named, figures."""

import ast
import re

import pytest

from lfdbook.book import claims, report
from lfdbook.book.claims import (
    CLAIMS,
    DOES_NOT,
    HOLDS,
    NOT_RUN,
    PARTLY,
    Check,
    Claim,
    evaluate,
    render_claims,
    write_report_figures,
)
from lfdbook.paths import REPO_ROOT, RESULTS_DIR
from lfdbook.results import ExperimentResult, ResultRow


def _result(experiment, rows):
    return ExperimentResult(experiment, "full", [0, 1, 2],
                            [ResultRow(m, d, k, v, 0.0, 3,
                                       statistic="p_value" if k == "p" else "mean")
                             for m, d, k, v in rows],
                            1.0, "test", versions={}, provenance=None)


# A made-up claim in the shape of the real ones: A's error below B's, and significant.
_A = ("toy", "A", "set", "error")
_B = ("toy", "B", "set", "error")
_P = ("toy", "A vs B", "set", "p")
TOY = Claim("toy", "A beats B", "A makes smaller errors than B (p < 0.05)", "Table 0.1",
            checks=(Check("A < B", (_A, _B), lambda a, b: a < b),
                    Check("significant", (_P,), lambda p: p < 0.05)),
            shown=(("A", _A), ("B", _B)), section=("00_tour", "summary"), p_value=_P)


def _toy(a, b, p):
    return {"toy": _result("toy", [("A", "set", "error", a), ("B", "set", "error", b),
                                   ("A vs B", "set", "p", p)])}


@pytest.mark.parametrize("a,b,p,status", [(0.1, 0.2, 0.01, HOLDS), (0.1, 0.2, 0.3, PARTLY),
                                          (0.3, 0.2, 0.01, PARTLY), (0.3, 0.2, 0.3, DOES_NOT)])
def test_the_verdict_counts_the_parts_that_hold(a, b, p, status):
    verdict = evaluate(TOY, _toy(a, b, p))
    assert verdict.status == status
    assert verdict.p == p and verdict.missing == ()
    assert [ok for _, ok in verdict.parts] == [a < b, p < 0.05]


def test_a_missing_file_or_row_is_not_yet_run():
    assert evaluate(TOY, {}).status == NOT_RUN
    assert evaluate(TOY, {}).parts == (("A < B", None), ("significant", None))
    partial = {"toy": _result("toy", [("A", "set", "error", 0.1), ("B", "set", "error", 0.2)])}
    verdict = evaluate(TOY, partial)
    assert verdict.status == NOT_RUN and verdict.missing == (_P,) and verdict.p is None
    assert verdict.parts == (("A < B", True), ("significant", None))


def test_a_real_claim_on_made_up_numbers():
    claim = next(c for c in CLAIMS if c.id == "cnep_avoids_obstacle")

    def obstacle(cnep, cnmp, p):
        return {"baxter_obstacle": _result("baxter_obstacle", [
            row for space in ("cartesian", "joint") for row in (
                ("CNEP", space, "collision_rate", cnep), ("CNMP", space, "collision_rate", cnmp),
                ("CNMP vs CNEP", space, "mcnemar_p", p))])}

    assert evaluate(claim, obstacle(0.0, 0.9, 1e-6)).status == HOLDS
    assert evaluate(claim, obstacle(0.0, 0.9, 0.2)).status == DOES_NOT
    assert evaluate(claim, obstacle(0.9, 0.0, 1e-6)).status == DOES_NOT
    assert evaluate(claim, {}).status == NOT_RUN


def test_the_value_accessor_is_the_only_reader_of_a_rows_number():
    # a rename of the row's field (mean -> value) is then a one-line change in row_value
    source = (REPO_ROOT / "lfdbook" / "book" / "claims.py").read_text()
    assert len(re.findall(r"\.mean\b", source)) == 1


def test_claims_are_about_fifteen_with_unique_ids_and_a_section_each():
    assert 12 <= len(CLAIMS) <= 20
    assert len({c.id for c in CLAIMS}) == len(CLAIMS)
    for c in CLAIMS:
        assert c.checks and c.shown and c.source, c.id
        assert (REPO_ROOT / "notebooks" / f"{c.section[0]}.py").exists(), c.id
        assert re.fullmatch(r"[a-z0-9-]+", c.section[1]), c.id


def test_every_deciding_number_is_a_row_of_the_committed_results():
    results = report.load_results(RESULTS_DIR)
    for c in CLAIMS:
        verdict = evaluate(c, results)
        assert verdict.missing == (), (c.id, verdict.missing)


def _test_exists(node_id: str) -> bool:
    path, _, name = node_id.partition("::")
    file = REPO_ROOT / path
    if not file.exists() or not name:
        return False
    tree = ast.parse(file.read_text())
    return any(isinstance(n, ast.FunctionDef) and n.name == name.split("[")[0]
               for n in tree.body)


def test_named_effect_tests_exist():
    for c in CLAIMS:
        if c.test is not None:
            assert _test_exists(c.test), (c.id, c.test)


def test_every_claim_that_holds_names_an_existing_effect_test():
    results = report.load_results(RESULTS_DIR)
    untested = [c.id for c in CLAIMS if evaluate(c, results).status == HOLDS
                and not (c.test is not None and _test_exists(c.test))
                and not (c.test is None and c.test_note)]
    assert untested == [], f"claims that hold without an effect test: {untested}"
    # a named test must exist even where a note explains its scope
    assert all(_test_exists(c.test) for c in CLAIMS if c.test is not None)


def test_the_table_has_one_short_row_per_claim_and_notes_below():
    text = render_claims(_toy(0.1, 0.2, 0.01), [TOY])
    rows = [line for line in text.splitlines() if line.startswith("| 1 |")]
    assert len(rows) == 1
    cells = [c.strip() for c in rows[0].strip("|").split(" | ")]
    assert len(cells) == 6
    assert cells[2] == "**holds**" and cells[4] == "no test, p = 0.01"
    assert cells[5] == '<a href="executed/00_tour.html#summary">00_</a>'
    assert "A 0.1 vs B 0.2" == cells[3]
    notes = text.split("Notes on the claims:")[1]
    assert "✓ A < B; ✓ significant" in notes and "no effect test yet" in notes
    assert "1 hold, 0 partly, 0 do not, 0 not yet run" in text


def test_the_committed_results_render_and_the_report_opens_with_them():
    results = report.load_results(RESULTS_DIR)
    page = report.render_markdown(results)
    assert page.index("## Claims at a glance") < page.index("targets have a result so far")
    table = [line for line in page.split("## Claims at a glance")[1].split("Notes on")[0]
             .splitlines() if re.match(r"\| \d+ \|", line)]
    assert len(table) == len(CLAIMS)
    assert "![table_4_1: ours against the thesis](report_figures/table_4_1.png)" in page


def test_figures_one_per_number_table_rewritten_only_when_changed(tmp_path):
    results = {"table_4_1": _result("table_4_1", [
        ("CNEP", "bimodal", "nearest_demo_mad", 0.02), ("CNMP", "bimodal", "nearest_demo_mad",
                                                        0.1)]),
               "baxter_obstacle": _result("baxter_obstacle", [
                   ("CNMP vs CNEP", "obstacle_midpoint_starts", "claim", 1.0)])}
    (tmp_path / "old_experiment.png").write_bytes(b"stale")
    paths = write_report_figures(results, tmp_path)
    assert [p.name for p in paths] == ["table_4_1.png"]  # a claim-only experiment has none
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table_4_1.png"]
    assert paths[0].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    mtime = paths[0].stat().st_mtime_ns
    write_report_figures(results, tmp_path)
    assert paths[0].stat().st_mtime_ns == mtime
    assert claims.figure_line("table_4_1", results) != []
    assert claims.figure_line("baxter_obstacle", results) == []


def test_bad_inputs():
    with pytest.raises(TypeError, match="claim"):
        evaluate("toy", {})
    with pytest.raises(TypeError, match="results"):
        evaluate(TOY, [])
    with pytest.raises(TypeError, match="results"):
        render_claims(None)
