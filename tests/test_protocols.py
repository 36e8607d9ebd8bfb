"""The evaluation protocol of Table 4.1 and the synthetic sets, on hand-checkable cases."""

import numpy as np
import pytest

from lfdbook.chapters.cnp_from_scratch import bimodal_setup, make_bimodal_model
from lfdbook.data import synthetic, toy_data
from lfdbook.data.demonstrations import Demonstrations
from lfdbook.evaluation import protocols
from lfdbook.models.cnp import Prediction


def test_bimodal_set_follows_its_formula():
    d = synthetic.bimodal_sinusoids(4, 50, rng=np.random.default_rng(0), offset_std=0.0)
    np.testing.assert_allclose(d.Y[0, :, 0], 1.5 * np.sin(2 * np.pi * d.t))
    np.testing.assert_allclose(d.Y[1, :, 0], np.cos(5 * np.pi * d.t), atol=1e-12)
    assert d.labels.tolist() == [0, 1] * 4


def test_sine_demonstrations_shapes_and_range():
    t, y = toy_data.sine_demonstrations(10, 30, np.random.default_rng(0), noise_std=0.0)
    assert y.shape == (10, 30, 1) and t.shape == (30,)
    assert np.abs(y).max() <= 1.5 + 1e-12


def test_bimodal_setup_and_parameter_matched_models():
    train, val, tests = bimodal_setup()
    assert (len(train), len(val), len(tests)) == (128, 32, 50)
    means = synthetic.bimodal_mode_means(train.t)
    for test in tests:
        k = int(np.argmin(np.abs(train.t - test.obs_t[0])))
        assert abs(means[0, k] - means[1, k]) < 0.2  # where the modes come close
        assert test.obs_t[1] == 1.0
    counts = [sum(p.numel() for p in make_bimodal_model(k).parameters())
              for k in ("CNEP", "CNMP")]
    assert counts == [50950, 50954]
    with pytest.raises(ValueError, match="kind"):
        make_bimodal_model("GMM")


def test_nearest_demo_and_scores_hand_computed():
    t = np.linspace(0, 1, 5)
    y = np.stack([np.zeros(5), np.ones(5), 2 * np.ones(5)])[:, :, None]
    demos = Demonstrations(y, t)
    test = protocols.ViaPointTest(1, np.array([0.5, 1.0]), np.array([[0.9], [1.2]]))
    assert protocols.nearest_demo(demos, test.obs_t, test.obs_y) == 1
    res = protocols.evaluate_via_point_tests(lambda ot, oy, qt: np.full((5, 1), 1.5), demos,
                                             [test])
    assert res["mad"][0] == pytest.approx(0.5) and res["mse"][0] == pytest.approx(0.25)
    perfect = protocols.evaluate_via_point_tests(lambda ot, oy, qt: np.ones((5, 1)), demos, [test])
    assert perfect["mad"][0] == 0.0
    with pytest.raises(ValueError, match="NaN"):
        protocols.evaluate_via_point_tests(lambda ot, oy, qt: np.full((5, 1), np.nan), demos,
                                           [test])


def test_routing_accuracy_maps_experts_to_modes():
    class Fake:
        def __init__(self, experts):
            self.experts = np.asarray(experts)

        def predict(self, obs_t, obs_y, query_t, context=None):
            return Prediction(np.zeros(1), np.zeros(1), expert=self.experts)

    demos = synthetic.bimodal_sinusoids(4, 20, rng=np.random.default_rng(0))  # labels 0,1,0,1..
    rng = np.random.default_rng(0)
    assert protocols.routing_accuracy(Fake([1, 0] * 4), demos, rng=rng)[0] == 1.0  # swapped ok
    assert protocols.routing_accuracy(Fake([0] * 8), demos, rng=rng)[0] == 0.5
    assert protocols.routing_accuracy(Fake([0, 1, 1, 1, 0, 1, 0, 1]), demos, rng=rng)[0] == 0.875


def test_close_mode_steps_needs_close_modes():
    t = np.linspace(0, 1, 10)
    with pytest.raises(ValueError, match="no modes come closer"):
        protocols.close_mode_steps(np.stack([np.zeros(10), np.ones(10)]), t, 0.2)
