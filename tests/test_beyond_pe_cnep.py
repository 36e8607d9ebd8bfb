"""PE-CNEP on periodic multimodal skills (notebook 06a, lfdbook.chapters.pe_cnep)."""

import numpy as np
import pytest
import torch

from lfdbook.chapters import pe_cnep as bp
from lfdbook.models.cnp import Prediction
from lfdbook.models.phases import LinearAndPositional, PositionalEncoding
from lfdbook.models.sizing import n_params


def small_set(seed=0, **kw):
    return bp.periodic_modes_set(4, 50, rng=np.random.default_rng(seed), **kw)


# -- data --------------------------------------------------------------------------------------
def test_set_shapes_labels_and_seeding():
    data = small_set()
    assert data.demos.Y.shape == (12, 50, 2)
    assert data.labels.tolist() == [0, 1, 2] * 4
    assert data.cycles.shape == data.amplitude.shape == data.drift_end.shape == (12,)
    assert np.all((data.cycles >= 2.0) & (data.cycles <= 3.0))
    choices = small_set(cycle_choices=[2, 4]).cycles
    assert set(choices.tolist()) <= {2.0, 4.0}
    np.testing.assert_array_equal(small_set().demos.Y, data.demos.Y)
    assert not np.allclose(small_set(1).demos.Y, data.demos.Y)


def test_noise_free_set_shares_its_start_and_matches_its_templates():
    data = small_set(noise_std=0.0)
    np.testing.assert_allclose(data.demos.Y[:, 0], 0.0, atol=1e-12)
    own = data.templates()[np.arange(len(data)), data.labels]
    np.testing.assert_allclose(own, data.demos.Y, atol=1e-12)
    # the drift reaches its end value, the rhythm has the drawn number of cycles
    np.testing.assert_allclose(data.demos.Y[:, -1, 1], data.drift_end, atol=1e-12)
    # another mode's template keeps the trajectory's offset from its own mode's drift level
    levels = np.array(bp.DRIFT_LEVELS)
    ends = data.templates()[:, :, -1, 1]
    offset = (data.drift_end - levels[data.labels])[:, None]
    np.testing.assert_allclose(ends - levels, np.broadcast_to(offset, ends.shape), atol=1e-12)
    np.testing.assert_allclose(bp.mode_waveform(0, [0.25, 1.25]), [1.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(bp.mode_waveform(2, [0.0, 0.5]), [0.0, -1.2], atol=1e-12)


def test_split_is_stratified_and_disjoint():
    data = bp.periodic_modes_set(8, 40, rng=np.random.default_rng(0))
    rest, held = data.split(0.25, seed=3)
    assert np.bincount(held.labels).tolist() == [2, 2, 2]
    assert len(rest) + len(held) == len(data)
    ys = {tuple(np.round(y[5], 9)) for y in data.demos.Y}
    assert len(ys) == len(data)
    assert not {tuple(np.round(y[5], 9)) for y in rest.demos.Y} & {
        tuple(np.round(y[5], 9)) for y in held.demos.Y}


@pytest.mark.parametrize("kwargs,exc", [
    ({"n_per_mode": 0}, ValueError),
    ({"rng": 0}, TypeError),
    ({"min_cycles": 3.0, "max_cycles": 2.0}, ValueError),
    ({"noise_std": -1.0}, ValueError),
    ({"n_steps": 3}, ValueError),
    ({"cycle_choices": [2, -1]}, ValueError),
])
def test_set_rejects_bad_input(kwargs, exc):
    args = {"n_per_mode": 2, "n_steps": 20, "rng": np.random.default_rng(0), **kwargs}
    with pytest.raises(exc):
        bp.periodic_modes_set(**args)


def test_other_functions_reject_bad_input():
    with pytest.raises(ValueError, match="mode"):
        bp.mode_waveform(3, 0.5)
    with pytest.raises(ValueError, match="method"):
        bp.make_model("GMM")
    with pytest.raises(ValueError, match="kind"):
        bp.make_phase("angular")
    data = small_set()
    with pytest.raises(ValueError, match="protocol"):
        bp.conditioning_tests(data, "last_cycle", rng=np.random.default_rng(0))
    with pytest.raises(TypeError, match="rng"):
        bp.conditioning_tests(data, "random", rng=1)
    with pytest.raises(ValueError, match="fraction"):
        data.split(1.5)
    with pytest.raises(ValueError, match="one value per curve"):
        bp.mode_curves(np.linspace(0, 1, 5), [2.0, 2.5], [1.0], [0.5, 0.5], 0)
    with pytest.raises(TypeError, match="ConditioningTests"):
        bp.predict_tests(None, data, np.zeros((12, 1, 5), int))


# -- protocols and metrics ---------------------------------------------------------------------
def test_conditioning_tests_observe_the_start_and_respect_the_first_cycle():
    data = small_set()
    start = bp.conditioning_tests(data, "start_only", n_reps=2, rng=np.random.default_rng(0))
    assert start.obs.shape == (12, 2, 1) and np.all(start.obs == 0)
    for protocol in ("random", "first_cycle"):
        tests = bp.conditioning_tests(data, protocol, n_points=4, n_reps=3,
                                      rng=np.random.default_rng(0))
        assert tests.obs.shape == (12, 3, 5)
        assert np.all(tests.obs[:, :, 0] == 0)
        assert np.all(np.diff(tests.obs, axis=-1) > 0)  # distinct and sorted
    t_obs = data.demos.t[tests.obs]  # the first-cycle tests
    assert np.all(t_obs <= 1.0 / data.cycles[:, None, None] + 1e-12)


def test_expert_mode_map_and_accuracy_by_hand():
    experts = np.array([0, 0, 1, 1, 2, 2, 2])
    labels = np.array([1, 1, 0, 2, 2, 2, 0])
    mapping = bp.expert_mode_map(experts, labels, n_experts=4)
    # expert 1 saw one 0 and one 2: the tie goes to the smaller label; expert 3 is never used
    assert mapping.tolist() == [1, 0, 2, -1]
    assert bp.mode_accuracy(mapping[experts], labels) == pytest.approx(5 / 7)
    with pytest.raises(ValueError):
        bp.expert_mode_map(experts, labels[:-1], 3)
    with pytest.raises(ValueError):
        bp.expert_mode_map(experts, labels, 2)  # expert 2 does not exist
    with pytest.raises(ValueError):
        bp.mode_accuracy([], [])


class TemplateModel:
    """A stand-in model that answers every test with a fixed curve per trajectory."""

    def __init__(self, curves, n_reps):
        self.curves = np.repeat(curves, n_reps, axis=0)

    def predict(self, obs_t, obs_y, query_t):
        assert len(obs_t) == len(self.curves)
        return Prediction(self.curves, np.ones_like(self.curves))


def test_evaluate_tells_a_chooser_from_an_averager():
    data = small_set(noise_std=0.0)
    tests = bp.conditioning_tests(data, "random", n_reps=2, rng=np.random.default_rng(0))
    templates = data.templates()
    # the true mode's curve: zero error, the nearest template is the true one
    chooser = bp.evaluate(TemplateModel(templates[np.arange(12), data.labels], 2), data, tests)
    np.testing.assert_allclose(chooser["mse"], 0.0, atol=1e-20)
    assert chooser["template_accuracy"] == 1.0
    assert np.all(chooser["mse_nearest_mode"] < chooser["mse_mode_mean"])
    # the average of the modes: zero distance to the mode mean, far from every mode
    averager = bp.evaluate(TemplateModel(templates.mean(axis=1), 2), data, tests)
    np.testing.assert_allclose(averager["mse_mode_mean"], 0.0, atol=1e-20)
    assert np.all(averager["mse_mode_mean"] < averager["mse_nearest_mode"])
    by_hand = ((templates.mean(axis=1) - data.demos.Y) ** 2).mean(axis=(1, 2))
    np.testing.assert_allclose(averager["mse"], by_hand)


def test_paired_wilcoxon_sees_a_consistent_difference():
    rng = np.random.default_rng(0)
    b = rng.random(30) + 1
    res = bp.paired_wilcoxon(b - 0.1 - 0.01 * rng.random(30), b)
    assert res["p"] < 1e-4 and res["a_better"] == 1.0 and res["median_diff"] < 0
    with pytest.raises(ValueError):
        bp.paired_wilcoxon([1.0], [2.0])


# -- models ------------------------------------------------------------------------------------
def test_five_models_are_parameter_matched_and_have_their_phases():
    models = {m: bp.make_model(m) for m in bp.METHODS}
    counts = [n_params(m) for m in models.values()]
    assert (max(counts) - min(counts)) / max(counts) < 0.02
    assert isinstance(models["PE-CNEP"].phase, PositionalEncoding)
    assert isinstance(models["PE-CNEP-both"].phase, LinearAndPositional)
    assert models["PE-CNEP-both"].d_phase == 1 + bp.PE_DIM
    assert models["CNEP"].d_phase == 1 and models["PE-CNEP"].n_experts == bp.N_MODES


def test_pe_cnep_trains_with_falling_loss_and_round_trips_the_cache(tmp_path):
    torch.set_num_threads(1)
    data = {"n_per_mode": 6, "n_steps": 60, "data_seed": 0}
    split = bp.study_split(**data)
    model, info = bp.train_method("PE-CNEP-both", split, n_iters=80, seed=0, data=data,
                                  cache_dir=tmp_path)
    loss = np.array(info["loss"])
    assert not info["cached"] and loss[-3:].mean() < loss[:3].mean()
    again, info2 = bp.train_method("PE-CNEP-both", split, n_iters=80, seed=0, data=data,
                                   cache_dir=tmp_path)
    assert info2["cached"] and isinstance(again.phase, LinearAndPositional)
    tests = bp.conditioning_tests(split.test, "random", rng=np.random.default_rng(0))
    a = bp.predict_tests(model, split.test, tests)
    b = bp.predict_tests(again, split.test, tests)
    np.testing.assert_allclose(a["mean"], b["mean"], atol=1e-6)
    assert a["gate"].shape == (len(split.test), 4, bp.N_MODES)
    # the winner-take-all mean is the argmax expert's mean
    n = len(split.test)
    chosen = a["experts"][np.arange(n)[:, None], np.arange(4)[None, :], a["expert"]]
    np.testing.assert_allclose(chosen, a["mean"], atol=1e-5)
    ev = bp.evaluate(model, split.test, tests)
    assert ev["expert_drift_end"].shape == (bp.N_MODES,) and ev["drift_end"].shape == (n,)
    assert np.all((ev["top_gate"] >= 1 / bp.N_MODES) & (ev["top_gate"] <= 1))


def test_the_encoding_effect_shows_after_a_short_training():
    """The study's main comparison (PE-CNEP against the best other model) needs the full
    budget and cannot be rerun here; this checks its first ingredient instead: with the same
    sizes, seed and 300 iterations, PEMP draws the rhythm of held-out trajectories clearly
    better than CNMP.  Measured: 0.235 vs 0.382 (ratio 0.62) for this seed."""
    torch.set_num_threads(1)
    split = bp.study_split(n_per_mode=20, n_steps=100, data_seed=0)
    tests = bp.conditioning_tests(split.test, "random", rng=np.random.default_rng(0))
    err = {}
    for method in ("CNMP", "PEMP"):
        model, _ = bp.train_method(method, split, n_iters=300, seed=0, cache_dir=None)
        err[method] = bp.evaluate(model, split.test, tests)["mse_periodic"].mean()
    assert err["PEMP"] < 0.8 * err["CNMP"], err
    assert 0.15 < err["PEMP"] < 0.32 and 0.3 < err["CNMP"] < 0.45, err
