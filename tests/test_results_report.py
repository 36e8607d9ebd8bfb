import json
import subprocess

import pytest

from lfdbook import results
from lfdbook.book import report
from lfdbook.book.targets import TARGETS, Target
from lfdbook.paths import RESULTS_DIR
from lfdbook.results import SCHEMA, ExperimentResult, ResultRow


def _result(**kw):
    base = dict(experiment="table_4_1", profile="full", seeds=[0, 1, 2],
                rows=[ResultRow("CNEP", "bimodal", "nearest_demo_mad", 0.014, 0.002, 3,
                                statistic="mean", spread_kind="std_over_seeds")],
                wall_time_s=12.0, command="make reproduce")
    base.update(kw)
    return ExperimentResult(**base)


def test_round_trip(tmp_path):
    res = _result()
    path = res.save(tmp_path)
    assert path.name == "table_4_1.json"
    data = json.loads(path.read_text())
    assert data["schema"] == SCHEMA and set(data) == {
        "schema", "experiment", "profile", "seeds", "rows", "versions", "wall_time_s",
        "command", "created", "provenance"}
    assert "numpy" in data["versions"] and "python" in data["versions"]
    back = ExperimentResult.load(path)
    assert back.rows == res.rows and back.seeds == [0, 1, 2]


@pytest.mark.parametrize("kw,match", [
    (dict(profile="fast"), "unknown PROFILE"),
    (dict(seeds=[]), "seeds"),
    (dict(rows=[]), "at least one row"),
    (dict(experiment="table 4.1"), "identifier"),
    (dict(wall_time_s=float("nan")), "wall_time_s"),
    (dict(rows=[ResultRow("a", "b", "c", 1.0, statistic="value")] * 2), "duplicate"),
])
def test_invalid_results_are_rejected(kw, match):
    with pytest.raises(ValueError, match=match):
        _result(**kw)


def test_rows_reject_nan_and_negative_std():
    with pytest.raises(ValueError, match="finite"):
        ResultRow("CNEP", "bimodal", "mad", float("nan"), statistic="mean")
    with pytest.raises(ValueError, match="std"):
        ResultRow("CNEP", "bimodal", "mad", 0.1, -1.0, statistic="mean",
                  spread_kind="std_over_seeds")
    with pytest.raises(TypeError, match="method"):
        ResultRow("", "bimodal", "mad", 0.1, statistic="mean")
    with pytest.raises(ValueError, match="test_std"):
        ResultRow("CNEP", "bimodal", "mad", 0.1, statistic="mean", test_std=-0.1)


def test_rows_say_what_statistic_and_spread_they_are():
    with pytest.raises(TypeError, match="statistic"):
        ResultRow("CNEP", "bimodal", "mad", 0.1)  # the missing keyword is the point
    with pytest.raises(ValueError, match="statistic must be one of"):
        ResultRow("CNEP", "bimodal", "mad", 0.1, statistic="average")
    with pytest.raises(ValueError, match="spread_kind must say what std"):
        ResultRow("CNEP", "bimodal", "mad", 0.1, 0.02, 3, statistic="mean")
    with pytest.raises(ValueError, match="spread_kind must be one of"):
        ResultRow("CNEP", "bimodal", "mad", 0.1, 0.02, 3, statistic="mean", spread_kind="std")
    with pytest.raises(ValueError, match="'none' needs std == 0"):
        ResultRow("CNEP", "bimodal", "mad", 0.1, 0.02, 3, statistic="median",
                  spread_kind="none")
    with pytest.raises(ValueError, match="lies in"):
        ResultRow("A vs B", "bimodal", "p", 1.5, statistic="p_value")
    with pytest.raises(ValueError, match="1.0 or 0.0"):
        ResultRow("A", "bimodal", "claim", 0.7, statistic="claim")
    with pytest.raises(ValueError, match="non-negative integer"):
        ResultRow("A", "bimodal", "n_trials", 2.5, statistic="count")
    row = ResultRow("CNEP", "bimodal", "mad", 0.1, statistic="median")
    assert row.spread_kind == "none" and row.value == 0.1 and row.test_std is None
    assert set(results.STATISTICS) >= {"mean", "median", "total", "count", "rate", "bound",
                                       "p_value", "claim", "value"}


def test_a_file_row_without_a_statistic_is_rejected_naming_file_and_row(tmp_path):
    path = _result().save(tmp_path)
    data = json.loads(path.read_text())
    del data["rows"][0]["statistic"]
    path.write_text(json.dumps(data))
    with pytest.raises(ValueError, match=r"table_4_1.json: table_4_1: rows\[0\] "
                                         r"\(CNEP/bimodal/nearest_demo_mad\) has no 'statistic'"):
        ExperimentResult.load(path)
    with pytest.raises(ValueError, match="table_4_1.json"):
        report.load_results(tmp_path)


def test_version_1_files_are_refused(tmp_path):
    path = _result().save(tmp_path)
    data = json.loads(path.read_text())
    data["schema"] = "lfdbook.results/1"
    path.write_text(json.dumps(data))
    with pytest.raises(ValueError, match="version '1' is not supported"):
        ExperimentResult.load(path)


def test_corrupt_files_name_themselves(tmp_path):
    bad = tmp_path / "table_4_1.json"
    bad.write_text("{not json")
    with pytest.raises(ValueError, match="table_4_1.json: not valid JSON"):
        report.load_results(tmp_path)
    bad.write_text(json.dumps({"experiment": "table_4_1"}))
    with pytest.raises(ValueError, match="table_4_1.json: not a lfdbook.results file"):
        report.load_results(tmp_path)
    bad.write_text(json.dumps({"schema": "lfdbook.results/3", "experiment": "table_4_1"}))
    with pytest.raises(ValueError, match="version '3' is not supported"):
        report.load_results(tmp_path)
    bad.write_text(json.dumps({"schema": SCHEMA, "experiment": "table_4_1"}))
    with pytest.raises(ValueError, match="fields missing"):
        report.load_results(tmp_path)


def test_file_name_must_match_experiment(tmp_path):
    path = _result().save(tmp_path)
    path.rename(tmp_path / "table_4_2.json")
    with pytest.raises(ValueError, match="does not match file name"):
        report.load_results(tmp_path)


def test_status_rules():
    t = Target("x", "T", "m", "d", "k", 0.100)
    assert report.status_of(t, None) == report.NOT_YET
    def row(metric, value, statistic="mean"):
        return ResultRow("m", "d", metric, value, statistic=statistic)

    assert report.status_of(t, row("k", 0.124)) == report.MATCHES
    assert report.status_of(t, row("k", 0.126)) == report.DIFFERS
    assert report.status_of(t, row("k", 0.1, "median")) == report.NOT_COMPARABLE
    small = Target("x", "T", "m", "d", "k", 0.004)  # near zero: the absolute tolerance applies
    assert report.status_of(small, row("k", 0.008)) == report.MATCHES
    claim = Target("x", "T", "m", "d", "claim", "A beats B")
    assert report.status_of(claim, row("claim", 1.0, "claim")) == report.CLAIM_HOLDS
    assert report.status_of(claim, row("claim", 0.0, "claim")) == report.CLAIM_FAILS


def test_table_3_2_compares_totals_with_the_thesis_totals():
    by_key = {(t.experiment, *t.key): t for t in TARGETS}
    t = by_key[("table_3_2", "CNP-D1500", "cluttered_50", "pzic")]
    assert t.statistic == "total" and t.thesis == 0
    # a per-test mean of 0.04 intrusions is not the thesis' total of 0 ...
    mean = ResultRow("CNP-D1500", "cluttered_50", "pzic", 0.04, 0.2, 50, statistic="mean",
                     spread_kind="std_over_tests")
    assert report.status_of(t, mean) == report.NOT_COMPARABLE
    # ... the total over the 50 tests (2) is compared, and differs
    total = ResultRow("CNP-D1500", "cluttered_50", "pzic", 2.0, 0.0, 50, statistic="total")
    assert report.status_of(t, total) == report.DIFFERS
    committed = report.compare(report.load_results(RESULTS_DIR))
    for r in committed:
        if r.target.experiment == "table_3_2" and r.ours is not None:
            assert r.status != report.NOT_COMPARABLE, r
            if r.target.metric != "ade":
                assert r.ours.statistic == "total" and r.ours.mean == int(r.ours.mean)


def test_empty_results_list_every_target_as_not_yet_reproduced():
    page = report.render_markdown({})
    assert f"**0 of {len(TARGETS)} targets have a result so far.**" in page
    assert page.count(report.NOT_YET) == len(TARGETS)
    for source in ("Table 3.1", "Table 3.2", "Figure 3.9", "Table 4.1", "Table 4.2", "Table 4.3",
                   "Table 5.1", "Figure 5.4", "Figure 3.15", "Figure 3.13"):
        assert f"## {source}" in page


def test_a_result_fills_its_row():
    page = report.render_markdown({"table_4_1": _result()})
    row = next(line for line in page.splitlines() if line.startswith("| CNEP | bimodal ·"))
    assert "0.013 ± 0.013" in row and "0.014 ± 0.002" in row
    assert "+0.001" in row and report.MATCHES in row
    section = page.split("## Table 4.1")[1].split("## ")[0]
    head = next(line for line in section.splitlines() if line.startswith("| method | dataset"))
    assert "thesis ± over tests" in head and "ours ± std over 3 seeds" in head
    assert "ours ± over tests" in head and "not in this results file yet" in section
    assert "Profile `full`, seeds [0, 1, 2]" in page


def test_the_spread_over_tests_sits_beside_the_thesis_one():
    rows = [ResultRow.over_seeds("CNEP", "bimodal", "nearest_demo_mad", [0.012, 0.016],
                                 test_std=0.011)]
    page = report.render_markdown({"table_4_1": _result(rows=rows)})
    row = next(line for line in page.splitlines() if line.startswith("| CNEP | bimodal"))
    section = page.split("## Table 4.1")[1].split("## ")[0]
    assert "| 0.014 ± 0.011 |" in row and "not in this results file yet" not in section


def test_cells_name_statistics_that_are_not_means():
    assert report.format_row(ResultRow("a", "b", "c", 8.3, 4.1, 60, statistic="median",
                                       spread_kind="iqr")) == "median 8.3 (IQR 4.1, n=60)"
    assert report.format_row(ResultRow("a", "b", "c", 17.0, 0.0, 50, statistic="total")) \
        == "total 17 over 50 tests"
    assert report.format_row(ResultRow("a", "b", "c", 0.003, 0.0, 50,
                                       statistic="p_value")) == "p = 0.003 (n=50)"
    assert report.format_row(ResultRow.over_seeds("a", "b", "c", [1.0, 3.0])) \
        == "2 ± 1.4 (std over 2 seeds)"


def test_targets_carry_the_thesis_numbers():
    by_key = {(t.experiment, *t.key): t for t in TARGETS}
    assert by_key[("table_4_1", "CNEP", "multimodal", "nearest_demo_mad")].thesis == 0.027
    assert by_key[("table_4_1", "ProMP", "bimodal", "nearest_demo_mad")].thesis == 0.312
    assert by_key[("table_5_1", "PEMP", "complex", "whole_trajectory_error")].thesis == 0.006
    key = ("table_3_1", "CNP-SCAND-like", "table_3_1_tests", "time_to_goal")
    assert by_key[key].thesis == 69.86
    assert by_key[("table_3_2", "CNP-D500", "cluttered_50", "pzic")].thesis == 10
    assert len(by_key) == len(TARGETS)  # keys are unique


def test_committed_results_are_valid():
    from lfdbook.book.harness import RESULTS_DIR

    report.load_results(RESULTS_DIR)  # raises on any malformed file


def test_rows_without_a_thesis_number_are_listed_under_their_experiment():
    seeds = dict(statistic="mean", spread_kind="std_over_seeds")
    rows = [ResultRow("PEMP", "simple", "whole_trajectory_error", 0.02, 0.001, 3, **seeds),
            ResultRow("PEMP", "simple", "unobserved_mse", 0.021, 0.001, 3, **seeds)]
    page = report.render_markdown({"table_5_1": ExperimentResult(
        "table_5_1", "full", [0, 1, 2], rows, 10.0, "make reproduce")})
    section = page.split("## Table 5.1")[1].split("## ")[0]
    assert "Further rows of this experiment" in section
    assert "| PEMP | simple · `unobserved_mse` | 0.021 ± 0.001 (std over 3 seeds) |" in section
    assert "Further rows" not in page.split("## Table 5.1")[0]


def test_a_row_over_seeds_has_their_mean_sample_std_and_count():
    from lfdbook.results import ResultRow

    row = ResultRow.over_seeds("CNEP", "bimodal", "nearest_demo_mad", [0.02, 0.06])
    assert (row.mean, row.n) == (pytest.approx(0.04), 2)
    assert (row.statistic, row.spread_kind) == ("mean", "std_over_seeds")
    assert row.std == pytest.approx(0.02 * 2**0.5)
    assert ResultRow.over_seeds("ProMP", "bimodal", "nearest_demo_mad", [0.3]).std == 0.0
    with pytest.raises(ValueError, match="no values"):
        ResultRow.over_seeds("ProMP", "bimodal", "nearest_demo_mad", [])


def test_beyond_studies_get_their_own_section_with_the_verdict_from_their_rows():
    def study(name, helped):
        rows = [ResultRow("PE-CNEP", "periodic_bimodal", "heldout_mse", 0.01, 0.002, 3,
                          statistic="mean", spread_kind="std_over_seeds"),
                ResultRow("PE-CNEP", "periodic_bimodal", "helped", float(helped), 0.0, 1,
                          statistic="claim")]
        return ExperimentResult(name, "full", [0, 1, 2], rows, 5.0, "make reproduce")

    page = report.render_markdown({"beyond_pe_cnep": study("beyond_pe_cnep", True),
                                   "beyond_expert_count": study("beyond_expert_count", False)})
    beyond = page.split("## Beyond the thesis")[1]
    pe = beyond.split("### PE-CNEP")[1].split("###")[0]
    assert "Verdict: PE-CNEP **helped**." in pe
    assert "`heldout_mse` | 0.01 ± 0.002 (std over 3 seeds)" in pe
    assert "`helped`" not in pe  # the verdict row is read, not listed
    assert "Verdict: PE-CNEP **did not help**." in beyond.split("### How many experts?")[1]
    assert "Further results (no thesis target)" not in page


def _git(root, *args):
    subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@example.org", *args],
                   cwd=root, check=True, capture_output=True)


def test_a_result_records_the_commit_dirty_flag_and_package_digest(tmp_path, monkeypatch):
    (tmp_path / "lfdbook").mkdir()
    module = tmp_path / "lfdbook" / "m.py"
    module.write_text("X = 1\n")
    _git(tmp_path, "init", "-q")
    _git(tmp_path, "add", "-A")
    _git(tmp_path, "commit", "-qm", "first")
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=tmp_path, capture_output=True,
                          text=True, check=True).stdout.strip()
    monkeypatch.setenv(results.PARAMETERS_ENV, '{"PROFILE": "smoke", "SEED": 3}')
    monkeypatch.setenv(results.COMMAND_ENV, '["python", "-m", "lfdbook.book.harness"]')
    monkeypatch.setenv(results.NOTEBOOK_ENV, "04b_cnep_benchmarks.py")
    clean = results.provenance(tmp_path)
    assert clean["commit"] == head and clean["dirty"] is False
    assert clean["parameters"] == {"PROFILE": "smoke", "SEED": 3}
    assert clean["argv"] == ["python", "-m", "lfdbook.book.harness"]
    assert clean["notebook"] == "04b_cnep_benchmarks.py"
    module.write_text("X = 2\n")
    dirty = results.provenance(tmp_path)
    assert dirty["commit"] == head and dirty["dirty"] is True
    assert dirty["package_digest"] != clean["package_digest"]
    path = _result(provenance=dirty).save(tmp_path / "out")
    assert ExperimentResult.load(path).provenance == dirty


def test_provenance_outside_git_and_outside_the_harness(tmp_path, monkeypatch):
    for name in (results.PARAMETERS_ENV, results.COMMAND_ENV, results.NOTEBOOK_ENV):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("GIT_CEILING_DIRECTORIES", str(tmp_path))
    (tmp_path / "lfdbook").mkdir()
    record = results.provenance(tmp_path)
    assert record["commit"] is None and record["dirty"] is None
    assert record["parameters"] is None and record["notebook"] is None
    assert isinstance(record["argv"], list) and record["argv"]
    assert len(record["package_digest"]) == 64


def test_a_new_result_carries_provenance_and_old_files_still_load(tmp_path):
    data = _result().to_dict()
    assert len(data["provenance"]["package_digest"]) == 64
    del data["provenance"]  # a file written before provenance was recorded
    path = tmp_path / "table_4_1.json"
    path.write_text(json.dumps(data))
    assert ExperimentResult.load(path).provenance is None
    for committed in sorted(RESULTS_DIR.glob("*.json")):
        if committed.name != "robustness.json":  # the seed-robustness record (test_robustness)
            ExperimentResult.load(committed)
