"""Fast checks of lfdbook.chapters.cnep_from_scratch (notebook 04a): shapes, argument errors,
the helpers."""

import numpy as np
import pytest
import torch

from lfdbook.chapters import cnep_from_scratch as cf
from lfdbook.chapters import common
from lfdbook.data import synthetic
from lfdbook.models.cnp import CNMP
from lfdbook.models.sizing import n_params


# -- helpers -------------------------------------------------------------------------------------
def test_split_score_separates_routing_from_uniform_and_collapsed_gates():
    assert cf.split_score([[1.0, 0.0], [0.0, 1.0]]) == pytest.approx(1.0)
    assert cf.split_score([[0.0, 1.0], [1.0, 0.0]]) == pytest.approx(1.0)  # labels are arbitrary
    assert cf.split_score([[0.5, 0.5], [0.5, 0.5]]) == pytest.approx(0.5)
    assert cf.split_score([[1.0, 0.0], [1.0, 0.0]]) == pytest.approx(0.5)  # a collapse
    # two modes, four experts: the best distinct pair
    assert cf.split_score([[0.1, 0.7, 0.1, 0.1], [0.1, 0.6, 0.3, 0.0]]) == pytest.approx(0.5)


@pytest.mark.parametrize("gates,match", [
    ([0.5, 0.5], "n_modes, K"),
    (np.zeros((0, 2)), "n_modes, K"),
    ([[0.5, np.nan], [0.5, 0.5]], "finite"),
    ([[1.0], [1.0]], "only 1 experts"),
])
def test_split_score_rejects_bad_gates(gates, match):
    with pytest.raises(ValueError, match=match):
        cf.split_score(gates)


@pytest.mark.parametrize("k", [2, 4])
def test_matched_cnmp_has_about_the_cnep_parameter_count(k):
    cnmp, cnep = cf.matched_cnmp(k, 200), common.make_cnep(k, 200)
    assert isinstance(cnmp, CNMP)
    assert abs(n_params(cnmp) - n_params(cnep)) / n_params(cnep) < 0.01
    assert cnmp.encoder_widths == cnep.encoder_widths and cnmp.d_phase == cnep.d_phase


def test_matched_cnmp_rejects_bad_sizes():
    with pytest.raises(ValueError, match="n_experts"):
        cf.matched_cnmp(0, 200)
    with pytest.raises(TypeError, match="n_steps"):
        cf.matched_cnmp(2, 200.0)


def test_cnep_candidates_returns_every_expert_and_the_argmax():
    torch.manual_seed(0)
    model = common.make_cnep(3, 200)
    t = np.linspace(0, 1, 200)
    out = cf.cnep_candidates(model, t[:2], np.array([[0.1], [0.2]]), t)
    assert out["experts"].shape == out["experts_std"].shape == (3, 200)
    assert out["gate"].shape == (3,) and out["gate"].sum() == pytest.approx(1.0, abs=1e-5)
    assert out["expert"] == int(np.argmax(out["gate"]))
    np.testing.assert_array_equal(out["mean"], out["experts"][out["expert"]])
    # the chosen expert is what predict() answers
    np.testing.assert_allclose(out["mean"], model.predict(t[:2], [[0.1], [0.2]], t).mean[:, 0],
                               atol=1e-6)
    with pytest.raises(TypeError, match="CNEP"):
        cf.cnep_candidates(cf.matched_cnmp(2, 200), t[:1], [[0.0]], t)
    with pytest.raises(ValueError, match="one context"):
        cf.cnep_candidates(model, t[None, :2], np.zeros((1, 2, 1)), t[None])


def test_intersection_contexts_lie_on_the_trajectories_they_name():
    demos = synthetic.intersecting_trajectories(1, 200, rng=np.random.default_rng(0))
    contexts = cf.intersection_contexts(demos)
    assert len(contexts) == 3
    for ctx in contexts:
        k = int(np.abs(demos.t - ctx["obs_t"][0]).argmin())
        dist = np.abs(demos.Y[:, k, 0] - ctx["obs_y"][0])
        assert set(np.flatnonzero(dist < 0.02)) == set(ctx["through"]), ctx["name"]
    with pytest.raises(ValueError, match="four intersecting"):
        cf.intersection_contexts(synthetic.two_demo_bimodal(200))


# -- the experiment functions (tiny budgets: shapes and finiteness only) ------------------------
def test_gate_trace_shapes():
    tr = cf.gate_trace("CNEP", 20, 0, 10)
    np.testing.assert_array_equal(tr["iters"], [10, 20])
    assert tr["gates"].shape == (2, 2, 2) and tr["split"].shape == (2,)
    assert np.allclose(tr["gates"].sum(-1), 1, atol=1e-5)
    assert tr["final_gates"].shape == (2, 2) and 0.5 <= tr["final_split"] <= 1
    assert len(tr["loss_iters"]) == len(tr["rec"]) == len(tr["batch_entropy"]) > 0
    assert tr["usage"].shape == (2,) and tr["usage"].sum() == pytest.approx(1)
    for key in ("routing", "mad", "wall_s"):
        assert np.isfinite(tr[key]), key
    assert "model" not in tr


@pytest.mark.parametrize("kwargs,error,match", [
    ({"variant": "CNEP-X"}, ValueError, "variant"),
    ({"n_iters": 0}, ValueError, "n_iters"),
    ({"n_iters": 10, "every": 20}, ValueError, "every"),
    ({"every": 0}, ValueError, "every"),
    ({"seed": -1}, ValueError, "seed"),
    ({"seed": 1.5}, TypeError, "seed"),
    ({"dataset": "nope"}, ValueError, "data set"),
    ({"dataset": "multimodal", "n_experts": 2}, ValueError, "n_experts"),
])
def test_gate_trace_rejects_bad_arguments(kwargs, error, match):
    with pytest.raises(error, match=match):
        cf.gate_trace(**kwargs)


def test_figure_4_5_shapes():
    out = cf.figure_4_5(10, 0, keep_models=True)
    m = len(out["t"])
    assert out["demos"].shape == (2, m) and out["cnep_experts"].shape == (2, m)
    for key in ("cnep_mean", "cnep_std", "cnmp_mean", "cnmp_std", "average"):
        assert out[key].shape == (m,) and np.isfinite(out[key]).all(), key
    np.testing.assert_allclose(out["average"], 0, atol=1e-12)
    assert out["cnep_nearest"] in (0, 1) and out["own_start_cnep"].shape == (2,)
    assert set(out["models"]) == {"CNEP", "CNMP"}
    # the deviation from the nearest demonstration is what the arrays say it is
    dev = np.abs(out["demos"] - out["cnmp_mean"]).mean(1).min()
    assert out["cnmp_to_nearest"] == pytest.approx(dev)


def test_figure_4_6_shapes():
    out = cf.figure_4_6(10, 0)
    m = len(out["t"])
    assert out["demos"].shape == (4, m) and out["train_gates"].shape == (4, 4)
    assert len(out["contexts"]) == 3
    for ctx in out["contexts"]:
        assert ctx["cnep_experts"].shape == (4, m) and ctx["cnep_gate"].shape == (4,)
        assert np.isfinite(ctx["cnmp_mean"]).all() and np.isfinite(ctx["cnep_to_nearest"])


@pytest.mark.parametrize("fn", [cf.figure_4_5, cf.figure_4_6])
def test_figures_reject_bad_budgets(fn):
    with pytest.raises(TypeError, match="n_iters"):
        fn(10.0)
    with pytest.raises(ValueError, match="n_iters"):
        fn(0)
    with pytest.raises(ValueError, match="seed"):
        fn(10, -3)


def test_gate_splits_the_bimodal_modes_within_2000_iterations():
    """The effect of notebook 04a, Section 4, at a fraction of its budget.

    Measured (seed 0): the split passes 0.9 at iteration 1400 and is about 0.95 at 2000.
    """
    tr = cf.gate_trace("CNEP", 2000, 0, 500)
    assert tr["split"][0] < 0.7, tr["split"]  # still undecided after 500 iterations
    assert tr["split"][-1] >= 0.85, tr["split"]
