"""The search for CNEP's loss coefficients (lfdbook.chapters.cnep_benchmarks, Optuna).

Trials are tiny trainings here (20 iterations); what is checked is the plumbing: the study in
its SQLite file resumes (3 trials, stop, 3 more: 6 recorded, with the coefficients an
uninterrupted search suggests), a trial left unfinished is run again with its own coefficients,
and a trial is scored on the validation tests, never the test set.
"""

import numpy as np
import optuna
import pytest

from lfdbook.chapters import cnep_benchmarks as cx

TINY = {"n_iters": 20, "batch": 1, "cache_dir": None, "progress": False}


def _params(study):
    return [(t.number, t.params) for t in sorted(study.get_trials(), key=lambda t: t.number)]


def test_the_search_resumes_from_its_sqlite_file(tmp_path):
    db = tmp_path / "study.sqlite3"
    first = cx.search_coefficients(3, storage=db, **TINY)
    assert len(first.trials) == 3
    resumed = cx.search_coefficients(6, storage=db, **TINY)
    assert len(resumed.trials) == 6
    assert all(t.state == optuna.trial.TrialState.COMPLETE for t in resumed.trials)
    straight = cx.search_coefficients(6, storage=tmp_path / "straight.sqlite3", **TINY)
    assert _params(resumed) == _params(straight)
    assert [t.value for t in resumed.trials] == [t.value for t in straight.trials]


def test_a_trial_left_unfinished_is_run_again_with_its_coefficients(tmp_path):
    db = tmp_path / "study.sqlite3"
    cx.search_coefficients(1, storage=db, **TINY)
    name = optuna.get_all_study_names(f"sqlite:///{db}")[0]
    study = optuna.load_study(study_name=name, storage=f"sqlite:///{db}")
    stale = study.ask(cx.search_distributions())  # as if a search had stopped mid-trial
    done = cx.search_coefficients(2, storage=db, **TINY)
    again = done.trials[stale.number]
    assert again.state == optuna.trial.TrialState.COMPLETE
    assert again.params == stale.params
    job = cx.search_job([stale.params[k] for k in cx.SEARCH_SPACE], TINY["n_iters"])
    assert again.value == pytest.approx(np.mean(cx.train_job(job)["val_mad"]))


def test_a_trial_is_scored_on_the_validation_tests():
    job = cx.search_job((16.81, 10.672, 7.553), 20)
    out = cx.train_job(job)
    val = cx.validation_tests(cx.SEARCH_DATASET)
    assert len(out["val_mad"]) == len(val) and len(out["mad"]) == 50
    assert out["val_mad"] != out["mad"][:len(val)]
    # the author's coefficients given explicitly train the same network as the plain CNEP job
    plain = cx.train_job({k: v for k, v in job.items() if k != "weights"})
    assert plain["mad"] == out["mad"]


def test_history_and_bad_input(tmp_path):
    study = cx.search_coefficients(2, storage=None, **TINY)
    h = cx.search_history(study)
    assert h["number"] == [0, 1] and h["best"] == list(np.minimum.accumulate(h["value"]))
    assert h["best_value"] == min(h["value"])
    # the search starts from the author's coefficients
    assert [h[k][0] for k in cx.SEARCH_SPACE] == [16.81, 10.672, 7.553]
    with pytest.raises(ValueError, match="n_trials"):
        cx.search_coefficients(0, storage=None, **TINY)
    with pytest.raises(ValueError, match="weights"):
        cx.check_job({"method": "CNMP", "dataset": "multimodal", "n_iters": 5, "seed": 0,
                      "weights": [1, 1, 1]})
    with pytest.raises(ValueError, match="three"):
        cx.search_job([1.0, 2.0], 5)
    with pytest.raises(ValueError, match="batch"):
        cx.search_job([1.0, -2.0, 1.0], 5)


def test_the_author_point_found_again_compares_as_no_difference():
    """A search whose best trial is the author's point compares the same runs twice."""
    runs = {"author": [{"mad": [0.1, 0.2, 0.3]}], "found": [{"mad": [0.1, 0.2, 0.3]}]}
    cmp = cx.compare_coefficients(runs)
    for side in ("found_better", "author_better"):
        assert cmp[side]["wilcoxon_p"] == 1.0 and cmp[side]["identical"]
        assert cmp[side]["welch_p"] is None and cmp[side]["ratio"] == 1.0
    three = {k: [{"mad": [0.1, 0.2, 0.3 + s]} for s in (0.0, 0.1, 0.2)] for k in runs}
    assert cx.compare_coefficients(three)["found_better"]["welch_p"] == 1.0
    other = {"author": runs["author"], "found": [{"mad": [0.05, 0.1, 0.2]}]}
    assert 0.0 <= cx.compare_coefficients(other)["found_better"]["wilcoxon_p"] < 1.0
