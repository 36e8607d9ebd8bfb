"""The Data-Driven Local Controller (thesis Section 3.2.2): lfdbook.nav.local_controller."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from lfdbook.models.cnp import FFNN
from lfdbook.nav import local_controller as lc
from lfdbook.nav import metrics
from lfdbook.nav.demonstrations import NavEpisodes, simulate_sfm_demonstrations
from lfdbook.nav.sfm import SFMController
from lfdbook.nav.world import Scenario, ScenarioConfig, SocialNavEnv, rollout

TINY = lc.LocalRecipe(n_iters=40, encoder_widths=(16,), latent_dim=16, decoder_widths=(16,),
                      n_max=5, m_max=5, n_steps=20, batch_size=8)


@pytest.fixture(scope="module")
def env():
    return SocialNavEnv()


@pytest.fixture(scope="module")
def demos():
    return simulate_sfm_demonstrations(20, seed=0)


@pytest.fixture(scope="module")
def tiny_model(demos):
    return lc.train_local_cnp(lc.rows_of(demos), TINY, seed=0)


@pytest.fixture(scope="module")
def trained():
    # a small but real training run (about 3 s): 30 SFM runs in an empty arena, 1000 iterations
    empty = simulate_sfm_demonstrations(30, seed=0, config=ScenarioConfig(min_peds=0, max_peds=0))
    recipe = lc.LocalRecipe(n_iters=1000, encoder_widths=(64, 64), latent_dim=64,
                            decoder_widths=(64, 64), n_steps=40, lr=3e-3)
    return lc.LocalCNPController(lc.train_local_cnp(lc.rows_of(empty), recipe, seed=0))


def _obs(env, scenario):
    return env.reset(options={"scenario": scenario})[0]


def test_features_hand_case(env, tiny_model):
    c = lc.LocalCNPController(tiny_model)
    sc = Scenario(start=(0.0, 0.0), goal=(3.0, 4.0), ped_pos=[(1.0, 0.5), (-3.0, 0.0)])
    row = c.features(_obs(env, sc))
    assert row.shape == (lc.D_X,)
    np.testing.assert_allclose(row, [3.0, 4.0, 1.0, 0.5, 1.0], atol=1e-6)
    c.set_goal((1.0, -1.0))  # a via point in world coordinates
    np.testing.assert_allclose(c.features(_obs(env, sc))[:2], [1.0, -1.0], atol=1e-6)
    c.reset()
    assert c.goal is None
    far = Scenario(start=(0.0, 0.0), goal=(3.0, 4.0), ped_pos=[(5.0, 0.0)])
    np.testing.assert_allclose(c.features(_obs(env, far)), [3.0, 4.0, 0.0, 0.0, 0.0], atol=1e-6)
    alone = Scenario(start=(0.0, 0.0), goal=(3.0, 4.0))
    np.testing.assert_allclose(c.features(_obs(env, alone)), [3.0, 4.0, 0.0, 0.0, 0.0],
                               atol=1e-6)


def test_features_equal_training_rows(env, tiny_model):
    c = lc.LocalCNPController(tiny_model)
    sc = Scenario(start=(-4.0, 0.0), goal=(4.0, 0.5), ped_pos=[(0.0, 0.3), (6.0, 3.0)],
                  ped_goals=[(0.0, 0.3), (-6.0, -3.0)], ped_static=[True, False])
    sfm = SFMController.for_env(env)
    obs, info = env.reset(options={"scenario": sc})
    feats = []
    for _ in range(80):
        feats.append(c.features(obs))
        obs, _, term, trunc, info = env.step(sfm(obs, info))
        if term or trunc:
            break
    ep = rollout(env, sfm, sc, max_steps=len(feats))
    rows = lc.rows_of(NavEpisodes.from_episodes([ep]))
    assert rows.X.shape == (len(feats), lc.D_X)
    np.testing.assert_allclose(np.stack(feats), rows.X, atol=2e-5)
    assert rows.X[:, 4].min() == 0.0 < rows.X[:, 4].max()  # the walker leaves the range


def test_shapes_and_batched_prediction(tiny_model):
    c = lc.LocalCNPController(tiny_model)
    rng = np.random.default_rng(0)
    rows = np.concatenate([rng.normal(0, 3, (50, 4)), rng.integers(0, 2, (50, 1))], axis=1)
    batched = c.predict_rows(rows)
    assert batched.shape == (50, 2)
    single = np.stack([c.velocity(r) for r in rows])
    assert single.shape == (50, 2) and single.dtype == np.float64
    np.testing.assert_allclose(single, batched, atol=1e-5)
    # the author's conditioning observation, through the model's own predict
    pred = tiny_model.predict(np.zeros(1), np.zeros((1, 2)), np.zeros(50),
                              obs_context=np.zeros((1, lc.D_X)), query_context=rows)
    np.testing.assert_allclose(single, pred.mean, atol=1e-5)
    cond = c.conditioning()
    assert cond["obs_y"].shape == (1, 2) and cond["obs_context"].shape == (1, lc.D_X)
    pred = tiny_model.predict(cond["obs_t"], cond["obs_y"], [0.0],
                              obs_context=cond["obs_context"], query_context=rows[:1])
    np.testing.assert_allclose(single[0], pred.mean[0], atol=1e-5)
    # another conditioning set
    ctx = (rows[:7], rng.normal(0, 0.3, (7, 2)))
    c2 = lc.LocalCNPController(tiny_model, condition=ctx)
    np.testing.assert_allclose(np.stack([c2.velocity(r) for r in rows[:5]]),
                               c2.predict_rows(rows[:5]), atol=1e-5)


def test_protocol_short_rollout(env, tiny_model):
    c = lc.LocalCNPController.for_env(env, tiny_model, max_speed=0.5)
    sc = Scenario(start=(0.0, 0.0), goal=(5.0, 0.0), ped_pos=[(2.5, 0.5)])
    ep = rollout(env, c, sc, max_steps=15)
    assert ep.num_steps == 15 and ep.actions.shape == (15, 2)
    assert np.all(np.linalg.norm(ep.actions, axis=1) <= 0.5 + 1e-9)
    obs, info = env.reset(options={"scenario": sc})
    a = c(obs, info)
    assert a.shape == (2,) and np.all(np.isfinite(a))


def test_determinism(demos):
    rows = lc.rows_of(demos)
    a = lc.train_local_cnp(rows, TINY, seed=3)
    b = lc.train_local_cnp(rows, TINY, seed=3)
    for pa, pb in zip(a.parameters(), b.parameters(), strict=True):
        assert torch.equal(pa, pb)
    x = np.array([2.0, 1.0, 0.5, 0.5, 1.0])
    np.testing.assert_array_equal(lc.LocalCNPController(a).velocity(x),
                                  lc.LocalCNPController(b).velocity(x))
    p1, p2 = lc.pooled_rows(rows, 20, seed=1), lc.pooled_rows(rows, 20, seed=1)
    np.testing.assert_array_equal(p1.X, p2.X)
    assert len(p1) == (len(rows) // 20) * 20
    assert sorted(map(tuple, p1.X[:5])) != sorted(map(tuple, rows.X[:5]))


def test_bad_inputs(tiny_model):
    with pytest.raises(ValueError, match="data"):
        lc.trained_local_controller("real", "quick")
    with pytest.raises(TypeError, match="data"):
        lc.trained_local_controller(1, "quick")
    with pytest.raises(ValueError, match="PROFILE"):
        lc.trained_local_controller("sim", "fast")
    with pytest.raises(ValueError, match="n_demos"):
        lc.trained_local_controller("sim", "smoke", n_demos=0)
    with pytest.raises(ValueError, match="n_demos"):
        lc.local_training_set("sim", "smoke", n_demos=-3)
    with pytest.raises(TypeError, match="model"):
        lc.LocalCNPController(FFNN(5, 2))
    with pytest.raises(ValueError, match="max_speed"):
        lc.LocalCNPController(tiny_model, max_speed=-1.0)
    c = lc.LocalCNPController(tiny_model)
    with pytest.raises(ValueError, match="row"):
        c.velocity(np.zeros(4))
    with pytest.raises(ValueError, match="xy"):
        c.set_goal([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="obs"):
        c.features(np.zeros(7))
    with pytest.raises(ValueError, match="condition"):
        lc.LocalCNPController(tiny_model, condition=(np.zeros((3, 5)), np.zeros((2, 2))))
    with pytest.raises(TypeError, match="controllers"):
        lc.table_3_1({}, [Scenario(start=(0, 0), goal=(1, 0))])
    with pytest.raises(TypeError, match="suite"):
        lc.evaluate(c, Scenario(start=(0, 0), goal=(1, 0)))
    with pytest.raises(TypeError, match="sizes"):
        lc.table_3_2("smoke", sizes=50)
    with pytest.raises(TypeError, match="rows"):
        lc.train_local_cnp(np.zeros((5, 5)), TINY)


@pytest.mark.parametrize("start, goal", [((-3.0, -1.0), (2.0, 2.0)), ((3.0, 3.0), (-3.0, -2.0))])
def test_tiny_trained_controller_reaches_goal(env, trained, start, goal):
    sc = Scenario(start=start, goal=goal)
    ep = rollout(env, trained, sc, max_steps=400)
    assert ep.success, ep.outcome
    # it heads for the goal from the first steps and keeps near the straight line (real runs:
    # cosine 0.999 and 1.000, ADE 0.11 and 0.14 m, 9.3 and 17.9 s)
    heading = ep.robot[20] - ep.robot[0]
    to_goal = sc.goal - sc.start
    assert heading @ to_goal / (np.linalg.norm(heading) * np.linalg.norm(to_goal)) > 0.98
    assert metrics.ade_to_straight_line(ep.robot, sc.start, sc.goal) < 0.4
    assert ep.num_steps * ep.dt < 30.0


def test_table_3_2_writes_totals_over_the_tests(monkeypatch):
    """Collisions, IZIC and PZIC are totals over the tests (the thesis' integers); ADE a mean
    with its std over the tests (a fake controller and evaluation: no training, no rollout)."""
    from types import SimpleNamespace

    per_test = [dict(success=not c, collisions=float(c), ade=a, izic=float(i), pzic=float(p))
                for c, a, i, p in ((1, 0.5, 2, 3), (0, 1.5, 0, 1), (1, 1.0, 1, 0))]
    monkeypatch.setattr(lc, "trained_local_controller", lambda *a, **k: object())
    monkeypatch.setattr(lc, "evaluate", lambda controller, scenarios, env=None: (
        [SimpleNamespace(collision=bool(r["collisions"])) for r in per_test],
        metrics.aggregate(per_test)))
    suite = [Scenario(start=(0.0, 0.0), goal=(1.0, 0.0))] * 3
    table = lc.table_3_2("smoke", sizes=[50], suite=suite)
    rows = {r.metric: r for r in table.rows}
    assert (rows["collisions"].mean, rows["collisions"].statistic) == (2.0, "total")
    assert (rows["izic"].mean, rows["pzic"].mean) == (3.0, 4.0)
    assert all(rows[k].spread_kind == "none" and rows[k].n == 3
               for k in ("collisions", "izic", "pzic"))
    assert rows["ade"].statistic == "mean" and rows["ade"].spread_kind == "std_over_tests"
    assert rows["ade"].std == pytest.approx(0.5)
