"""Chapter 5a experiment functions: set-up, bookkeeping, and PEMP's advantage over CNMP."""

import numpy as np
import pytest

from lfdbook.chapters import pemp_from_scratch as px
from lfdbook.chapters.common import make_periodic_model
from lfdbook.evaluation.stats import compare_methods
from lfdbook.results import ResultRow


@pytest.fixture(scope="module")
def tiny():
    return px.periodic_setup("simple", n_demos=40, n_steps=120, n_tests=30, max_obs=10)


def test_setup_splits_like_the_thesis_and_is_seeded():
    s = px.periodic_setup("complex")
    assert (s.train.n_demos, s.test.n_demos, len(s.tests)) == (180, 20, 1000)
    assert s.fit_part.n_demos + s.val.n_demos == s.train.n_demos
    again = px.periodic_setup("complex")
    np.testing.assert_array_equal(s.test.Y, again.test.Y)
    np.testing.assert_array_equal(s.tests.traj, again.tests.traj)
    assert all(np.array_equal(a, b) for a, b in zip(s.tests.obs, again.tests.obs, strict=True))
    other = px.periodic_setup("complex", data_seed=1)
    assert not np.array_equal(s.test.Y, other.test.Y)
    # the held-out trajectories are not in the training set
    assert not any(np.allclose(y, x) for y in s.test.Y for x in s.train.Y)


def test_setup_and_models_reject_bad_arguments():
    with pytest.raises(ValueError, match="set_name"):
        px.periodic_setup("triangle")
    with pytest.raises(ValueError, match="kind"):
        make_periodic_model("ProMP")
    with pytest.raises(ValueError, match="size"):
        make_periodic_model("PEMP", "huge")
    with pytest.raises(ValueError, match="profile"):
        px.periodic_jobs("fast")
    with pytest.raises(ValueError, match="lacks"):
        px.run_periodic_grid([{"kind": "PEMP", "set": "simple"}])
    with pytest.raises(ValueError, match="empty"):
        px.run_periodic_grid([])


def test_train_periodic_rejects_unknown_recipe_settings(tiny):
    with pytest.raises(ValueError, match="recipe"):
        px.train_periodic("PEMP", tiny, n_iters=1, learning_rate=1e-3)


def test_models_differ_only_in_the_phase_input():
    pemp, cnmp = make_periodic_model("PEMP"), make_periodic_model("CNMP")
    n_pemp = sum(p.numel() for p in pemp.parameters())
    n_cnmp = sum(p.numel() for p in cnmp.parameters())
    # 26 extra input columns in the first encoder layer and the first decoder layer (256 each)
    assert n_pemp - n_cnmp == 2 * 26 * 256


def test_profiles_list_every_training_once():
    jobs = px.periodic_jobs("full")
    keys = [(j["kind"], j.get("size", "thesis"), j["set"], j["seed"]) for j in jobs]
    assert len(keys) == len(set(keys)) == 2 * 3 * 2 + 2 * 3
    assert {j["set"] for j in jobs} == set(px.PERIODIC_SETS)
    assert all(j["n_iters"] == px.PERIODIC_PROFILES["full"]["n_iters"] for j in jobs)


def test_smoothed_and_iterations_to_reach_hand_computed():
    np.testing.assert_allclose(px.smoothed([4.0, 2.0, 0.0, 2.0], window=2),
                               [4.0, 3.0, 1.0, 1.0])
    # smoothed: 4, 3, 1, 1 -> first at or below 1.0 is the third logged iteration
    assert px.iterations_to_reach([10, 20, 30, 40], [4.0, 2.0, 0.0, 2.0], 1.0, window=2) == 30
    assert px.iterations_to_reach([10, 20], [4.0, 2.0], 0.5, window=2) is None


def _fake_run(kind, seed, losses, unobserved, size="thesis"):
    iters = list(range(10, 10 * len(losses) + 1, 10))
    return {"kind": kind, "set": "simple", "size": size, "seed": seed, "n_iters": iters[-1],
            "n_params": 100, "wall_s": 1.0, "unobserved": list(unobserved),
            "full": list(np.asarray(unobserved) * 0.9),
            "history": {"iters": iters, "loss": list(losses),
                        "wall_s": [i / 100 for i in iters]},
            "curve": {"iters": [], "unobserved": []}, "examples": []}


def _fake_promp(values):
    return {name: {"count": 10, "unobserved": np.asarray(values, float),
                   "full": np.asarray(values, float)}
            for name in ("ProMP", "ProMP (oracle count)", "ProMP (frequency only)")}


def test_table_5_1_rows_and_significance_on_a_made_up_case():
    rng = np.random.default_rng(0)
    good = [rng.uniform(0.0, 0.1, 40) for _ in range(3)]
    bad = [rng.uniform(0.2, 0.3, 40) for _ in range(3)]
    runs = ([_fake_run("PEMP", s, [1.0], g) for s, g in enumerate(good)]
            + [_fake_run("CNMP", s, [1.0], b) for s, b in enumerate(bad)])
    out = px.table_5_1(runs, {"simple": _fake_promp(rng.uniform(0.5, 0.6, 40))})
    assert all(isinstance(r, ResultRow) for r in out["rows"])
    keys = {(r.method, r.dataset, r.metric) for r in out["rows"]}
    assert ("PEMP", "simple", "whole_trajectory_error") in keys
    assert ("ProMP (frequency only)", "simple", "unobserved_mse") in keys
    pemp = next(r for r in out["rows"] if r.method == "PEMP" and r.metric == "unobserved_mse")
    per_seed = [g.mean() for g in good]
    assert pemp.mean == pytest.approx(np.mean(per_seed))
    assert pemp.std == pytest.approx(np.std(per_seed, ddof=1))
    assert pemp.n == 3
    assert pemp.test_std == pytest.approx(np.mean(good, axis=0).std())
    vs = out["tests"]["simple"]["CNMP"]
    assert vs["tests_won"] == 1.0 and vs["wilcoxon_p"] < 1e-6 and vs["welch_p"] < 1e-3
    # the test is one-sided: the reverse comparison is not significant
    assert compare_methods(bad, good)["wilcoxon_p"] > 0.99


def test_figure_5_4_convergence_on_made_up_curves():
    cnmp = _fake_run("CNMP", 0, [2.0] * 5 + [1.0] * 5, [0.2])   # smoothed final (window 2): 1.0
    pemp = _fake_run("PEMP", 0, [2.0, 1.0, 0.5, 0.5] + [0.2] * 6, [0.1])
    out = px.figure_5_4([cnmp, pemp], "simple", window=2)
    (conv,) = out["convergence"]
    # PEMP smoothed: 2, 1.5, 0.75 -> reaches 1.0 at its third logged iteration, 30 of 100
    assert conv["pemp_iters_to_cnmp_final"] == 30
    assert conv["fraction"] == pytest.approx(0.3)
    assert conv["pemp_seconds_to_cnmp_final"] == pytest.approx(0.3)
    assert len(out["curves"]) == 2


def test_example_tests_pick_one_per_cycle_count(tiny):
    idx = px.example_test_indices(tiny, n_obs=(1, 10))
    labels = tiny.test.labels[tiny.tests.traj[idx]]
    assert len(set(labels.tolist())) == len(idx)
    assert list(labels) == sorted(labels)
