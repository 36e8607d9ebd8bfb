"""Stable MP baseline (lfdbook.baselines.stable_mp) on tiny sets: shapes, stability, skills,
bad input."""

import numpy as np
import pytest
import torch

from lfdbook.baselines.stable_mp import StableMP
from lfdbook.data.demonstrations import Demonstrations
from lfdbook.evaluation import protocols

TINY = dict(width=32, latent_dim=16, window=5, batch_size=32, lr=3e-3)
T = np.linspace(0.0, 1.0, 50)
#: the two modes of the tiny set: a bump up (label 0) and a bump down (label 1)
MODES = np.stack([0.8 * np.sin(np.pi * T), -0.8 * np.sin(np.pi * T)])


def _two_bumps() -> Demonstrations:
    """Four demonstrations, modes alternating, with small constant offsets."""
    labels = np.array([0, 1, 0, 1])
    offsets = np.array([0.0, 0.05, -0.05, 0.0])
    return Demonstrations((MODES[labels] + offsets[:, None])[:, :, None], T, labels=labels)


@pytest.fixture(scope="module")
def tiny():
    demos = _two_bumps()
    return demos, StableMP(**TINY).fit(demos, n_iters=300, seed=0)


def test_shapes_of_predict_and_rollout(tiny):
    demos, model = tiny
    pred = model.predict(np.array([0.5, 1.0]), demos.Y[0, [25, -1]], np.linspace(0, 1, 17))
    assert pred.shape == (17, 1) and np.all(np.isfinite(pred))
    paths = model.rollout(np.zeros((3, 2)), np.ones((3, 2)), [0, 1, 0], 7)
    assert paths.shape == (8, 3, 2)
    np.testing.assert_array_equal(paths[0], np.zeros((3, 2)))
    assert model.skill_labels_.tolist() == [0, 1]


def test_same_seed_same_model_other_seed_other_model(tiny):
    demos, _ = tiny
    args = (np.array([0.3, 1.0]), demos.Y[1, [12, -1]], demos.t)
    first, again, other = (StableMP(**TINY).fit(demos, n_iters=30, seed=s) for s in (0, 0, 1))
    np.testing.assert_array_equal(first.predict(*args), again.predict(*args))
    assert first.history_["imitation"] == again.history_["imitation"]
    assert not np.allclose(first.predict(*args), other.predict(*args))
    # training leaves the global torch RNG alone
    state = torch.random.get_rng_state()
    StableMP(**TINY).fit(demos, n_iters=2, seed=0)
    assert torch.equal(state, torch.random.get_rng_state())


def test_imitation_loss_falls(tiny):
    _, model = tiny
    loss = np.array(model.history_["imitation"])
    assert len(loss) == 300 and len(model.history_["stability"]) == 300
    assert loss[-30:].mean() < 0.05 * loss[:30].mean()
    assert model.history_["wall_s"] > 0


def test_model_selection_keeps_the_best_training_rollouts(tiny):
    _, model = tiny
    h = model.history_
    assert h["rollout_iters"] == [250, 300]
    best = int(np.argmin(h["rollout_mad"]))
    assert h["best_iter"] == h["rollout_iters"][best]
    assert model._training_rollout_mad() == pytest.approx(h["rollout_mad"][best], rel=1e-6)
    plain = StableMP(**TINY, select_every=None).fit(_two_bumps(), n_iters=3, seed=0)
    assert plain.history_["rollout_mad"] == [] and plain.history_["best_iter"] == 3


def test_goal_is_an_exact_equilibrium(tiny):
    _, model = tiny
    goal = np.array([[1.0, 0.4], [1.0, -0.7]])
    paths = model.rollout(goal, goal, [0, 1], 25)
    np.testing.assert_allclose(paths, np.broadcast_to(goal, paths.shape), atol=1e-6)


def test_rollouts_from_perturbed_starts_reach_the_goal(tiny):
    _, model = tiny
    rng = np.random.default_rng(3)
    n = 12
    goal = np.column_stack([np.ones(n), rng.uniform(-0.1, 0.1, n)])
    start = np.column_stack([rng.uniform(0.0, 0.3, n), rng.uniform(-1.5, 1.5, n)])
    paths = model.rollout(start, goal, np.arange(n) % 2, 600)
    dist = np.linalg.norm(paths - goal[None], axis=-1)                 # (601, n)
    assert np.all(dist[-1] < 1e-3), dist[-1]
    # once close to the goal the distance keeps shrinking (the tail of the rollout)
    assert np.all(np.diff(dist[-100:], axis=0) <= 1e-6)


def test_skill_input_selects_the_mode(tiny):
    demos, model = tiny
    end = np.array([1.0]), np.zeros((1, 1))
    by_skill = np.stack([model.predict(*end, T, skill=k)[:, 0] for k in (0, 1)])
    err = np.abs(by_skill[:, None, :] - MODES[None, :, :]).mean(axis=-1)  # (skill, mode)
    assert err[0, 0] < 0.05 and err[1, 1] < 0.05
    assert err[0, 1] > 0.5 and err[1, 0] > 0.5
    # a via point picks the skill of its demonstration
    for demo, label in ((0, 0), (1, 1), (2, 0), (3, 1)):
        obs_t, obs_y = T[[20, -1]], demos.Y[demo, [20, -1]]
        assert model.choose_skill(obs_t, obs_y) == label
        np.testing.assert_array_equal(model.predict(obs_t, obs_y, T),
                                      model.predict(obs_t, obs_y, T, skill=label))


def test_conditioning_on_the_end_point_reaches_it(tiny):
    demos, model = tiny
    obs_t, obs_y = np.array([0.5, 1.0]), np.array([[-0.7], [0.1]])
    pred = model.predict(obs_t, obs_y, np.array([0.0, 0.5, 1.0]))
    assert pred[2, 0] == pytest.approx(0.1, abs=0.01)      # the goal is reached
    assert pred[0, 0] == pytest.approx(0.1, abs=0.05)      # the skill's start relative to it
    assert pred[1, 0] == pytest.approx(-0.7, abs=0.1)      # the bump down passes the via point
    start = model.predict(np.array([0.0, 1.0]), np.array([[0.2], [0.3]]), np.array([0.0]))
    assert start[0, 0] == pytest.approx(0.2, abs=1e-9)  # a point at t = 0 is the start


def test_plugs_into_the_via_point_protocol(tiny):
    demos, model = tiny
    tests = protocols.via_point_tests(demos, MODES, 4, rng=np.random.default_rng(1),
                                      threshold=0.4)
    res = protocols.evaluate_via_point_tests(model.predict, demos, tests)
    assert res["mad"].shape == (4,) and np.all(res["mad"] < 0.05)


def test_predict_many_is_predict_for_every_test_in_one_batch(tiny):
    demos, model = tiny
    tests = protocols.via_point_tests(demos, MODES, 6, rng=np.random.default_rng(2),
                                      threshold=0.4)
    points = [(t.obs_t, t.obs_y) for t in tests]
    many = model.predict_many(points, demos.t)
    one = np.stack([model.predict(t, y, demos.t) for t, y in points])
    assert many.shape == (6, demos.n_steps, 1)
    np.testing.assert_allclose(many, one, atol=1e-6)
    with pytest.raises(TypeError, match="points"):
        model.predict_many([], demos.t)


def test_read_paths_hand_computed():
    # one path through (0, 0), (0.5, 1), (1, 3), then a step back in time that is ignored
    path = np.array([[0.0, 0.0], [0.5, 1.0], [1.0, 3.0], [0.9, 5.0]])[:, None, :]
    got = StableMP._read_paths(path, np.array([0.0, 0.25, 0.75, 1.0]))
    np.testing.assert_allclose(got[0, :, 0], [0.0, 0.5, 2.0, 3.0])


def test_unlabelled_demonstrations_make_one_skill():
    demos = Demonstrations(_two_bumps().Y[::2])
    model = StableMP(**TINY).fit(demos, n_iters=5, seed=0)
    assert model.skill_labels_.tolist() == [0]
    assert model.predict(np.array([1.0]), demos.Y[0, -1:], demos.t[:5]).shape == (5, 1)


def test_two_output_dimensions():
    y = _two_bumps().Y
    demos = Demonstrations(np.concatenate([y, 2 * y], axis=-1), T)
    model = StableMP(**TINY).fit(demos, n_iters=5, seed=0)
    pred = model.predict(np.array([0.4, 1.0]), demos.Y[0, [20, -1]], T[:7])
    assert pred.shape == (7, 2)
    assert model.rollout(np.zeros((4, 3)), np.ones((4, 3)), 0, 2).shape == (3, 4, 3)


def test_bad_input(tiny):
    demos, model = tiny
    ok_t, ok_y, q = np.array([0.5, 1.0]), demos.Y[0, [25, -1]], demos.t
    with pytest.raises(RuntimeError, match="fit"):
        StableMP().predict(ok_t, ok_y, q)
    with pytest.raises(ValueError, match="NaN"):
        model.predict(ok_t, np.array([[np.nan], [0.0]]), q)
    with pytest.raises(ValueError, match=r"obs_t must lie in \[0, 1\]"):
        model.predict(np.array([0.5, 1.5]), ok_y, q)
    with pytest.raises(ValueError, match=r"query_t must lie in \[0, 1\]"):
        model.predict(ok_t, ok_y, np.array([-0.1, 0.5]))
    with pytest.raises(ValueError, match="obs_y must have size 1"):
        model.predict(ok_t, np.zeros((2, 3)), q)
    with pytest.raises(ValueError, match="one row per time"):
        model.predict(ok_t, np.zeros((3, 1)), q)
    with pytest.raises(ValueError, match="query_t must have 1 dimensions"):
        model.predict(ok_t, ok_y, q[:, None])
    with pytest.raises(TypeError, match="obs_t must be a numeric array"):
        model.predict(["a", "b"], ok_y, q)
    with pytest.raises(ValueError, match="skill must be one of"):
        model.predict(ok_t, ok_y, q, skill=5)
    with pytest.raises(TypeError, match="skill must be one integer"):
        model.predict(ok_t, ok_y, q, skill=[0, 1])
    with pytest.raises(ValueError, match="start must have size 2"):
        model.rollout(np.zeros((2, 3)), np.zeros((2, 3)), 0, 3)
    with pytest.raises(ValueError, match="2 labels"):
        model.rollout(np.zeros((2, 2)), np.zeros((2, 2)), [0, 1, 0], 3)
    with pytest.raises(TypeError, match="Demonstrations"):
        StableMP().fit(demos.Y)
    with pytest.raises(ValueError, match="context"):
        StableMP().fit(Demonstrations(demos.Y, context=np.zeros((demos.n_demos, 1))))
    with pytest.raises(TypeError, match="n_iters"):
        StableMP().fit(demos, n_iters=2.5)
    with pytest.raises(ValueError, match="alpha"):
        StableMP(alpha=1.0)
    with pytest.raises(ValueError, match="window"):
        StableMP(window=0)
    with pytest.raises(ValueError, match="rollout_factor"):
        StableMP(rollout_factor=0.5)
    with pytest.raises(TypeError, match="select_every"):
        StableMP(select_every=2.0)
