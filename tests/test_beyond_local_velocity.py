"""A local controller that sees pedestrian velocities:
lfdbook.chapters.local_velocity."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy import stats

from lfdbook.chapters import local_velocity as lv
from lfdbook.models.cnp import FFNN
from lfdbook.nav import local_controller as lc
from lfdbook.nav.demonstrations import LocalDataset, NavEpisodes, local_layout
from lfdbook.nav.sfm import SFMController
from lfdbook.nav.world import Scenario, SocialNavEnv, rollout

TINY = lc.LocalRecipe(n_iters=40, encoder_widths=(16,), latent_dim=16, decoder_widths=(16,),
                      n_max=5, m_max=5, n_steps=20, batch_size=8)


@pytest.fixture(scope="module")
def env():
    return SocialNavEnv()


@pytest.fixture(scope="module")
def sfm_episode(env):
    # one SFM run past a walker coming the other way and a standing person
    sc = Scenario(start=(-4.0, 0.0), goal=(4.0, 0.5), ped_pos=[(3.0, 0.2), (0.0, -1.5)],
                  ped_goals=[(-5.0, 0.2), (0.0, -1.5)], ped_static=[False, True])
    return rollout(env, SFMController.for_env(env), sc, max_steps=90)


@pytest.fixture(scope="module")
def tiny_model(sfm_episode):
    rows = lv.velocity_rows_of(NavEpisodes.from_episodes([sfm_episode]))
    return lv.train_velocity_cnp(rows, TINY, seed=0)


def test_row_hand_case_walker_towards_the_robot(env):
    # the robot waits at the origin, a person walks at it along -x from 3 m away
    sc = Scenario(start=(0.0, 0.0), goal=(8.0, 0.0), ped_pos=[(3.0, 0.0)],
                  ped_goals=[(-6.0, 0.0)], ped_static=[False])
    obs, _ = env.reset(options={"scenario": sc})
    for _ in range(10):
        obs, *_ = env.step(np.zeros(2))
    rel = lv.velocity_row(obs)
    ground = lv.velocity_row(obs, frame="ground")
    assert rel.shape == ground.shape == (lv.D_X_VEL,)
    # position, mask and goal are the position-only row's
    np.testing.assert_allclose(np.delete(rel, [4, 5]), lc.input_row(obs), atol=1e-6)
    assert rel[2] > 0 and rel[6] == 1.0
    assert rel[2:4] @ rel[4:6] < 0 and ground[2:4] @ ground[4:6] < 0  # the gap closes
    assert ground[4] < -0.3 and abs(ground[5]) < 0.1
    robot_vel = obs[2:4]
    np.testing.assert_allclose(rel[4:6], ground[4:6] - robot_vel, atol=1e-6)
    # hand-made observation: robot at 0.6 m/s along +x, person 2 m ahead walking at it at 1 m/s
    o = np.zeros(8 + 5 * env.num_peds_observed, np.float32)
    o[2:4], o[4:8], o[8:13] = (0.6, 0.0), (8.0, 0.0, 8.0, 0.0), (2.0, 0.0, -1.6, 0.0, 1.0)
    np.testing.assert_allclose(lv.velocity_row(o), [8, 0, 2, 0, -1.6, 0, 1], atol=1e-6)
    np.testing.assert_allclose(lv.velocity_row(o, frame="ground"), [8, 0, 2, 0, -1, 0, 1],
                               atol=1e-6)


def test_row_beyond_sensor_range_is_empty(env):
    sc = Scenario(start=(0.0, 0.0), goal=(8.0, 0.0), ped_pos=[(5.0, 0.0)],
                  ped_goals=[(-6.0, 0.0)], ped_static=[False])
    obs, _ = env.reset(options={"scenario": sc})
    for frame in lv.PED_VELOCITY_FRAMES:
        np.testing.assert_allclose(lv.velocity_row(obs, frame=frame), [8, 0, 0, 0, 0, 0, 0],
                                   atol=1e-6)


def test_training_rows_equal_control_rows_and_position_rows(env, sfm_episode):
    eps = NavEpisodes.from_episodes([sfm_episode])
    pos = lc.rows_of(eps)
    for frame in lv.PED_VELOCITY_FRAMES:
        rows = lv.velocity_rows_of(eps, frame=frame)
        assert rows.X.shape == (len(pos), lv.D_X_VEL)
        np.testing.assert_array_equal(np.delete(rows.X, [4, 5], axis=1), pos.X)
        np.testing.assert_array_equal(rows.Y, pos.Y)
        # the rows the controller builds from the observations of the same run
        sc = sfm_episode.scenario
        obs, info = env.reset(options={"scenario": sc})
        sfm = SFMController.for_env(env)
        feats = []
        for _ in range(len(rows)):
            feats.append(lv.velocity_row(obs, frame=frame))
            obs, _, term, trunc, info = env.step(sfm(obs, info))
            if term or trunc:
                break
        np.testing.assert_allclose(np.stack(feats), rows.X[:len(feats)], atol=2e-5)
    skipped = lv.velocity_rows_of(eps, skip_start=2.0)
    assert len(skipped) == len(pos) - 20 and skipped.step.min() == 20


def test_controller_runs_an_episode_and_batches(env, tiny_model):
    c = lv.VelocityCNPController.for_env(env, tiny_model, max_speed=0.5)
    sc = Scenario(start=(0.0, 0.0), goal=(5.0, 0.0), ped_pos=[(2.5, 0.5)],
                  ped_goals=[(-3.0, 0.5)], ped_static=[False])
    ep = rollout(env, c, sc, max_steps=30)
    assert ep.num_steps == 30 and np.all(np.linalg.norm(ep.actions, axis=1) <= 0.5 + 1e-9)
    rng = np.random.default_rng(0)
    rows = np.concatenate([rng.normal(0, 2, (40, 6)), rng.integers(0, 2, (40, 1))], axis=1)
    single = np.stack([c.velocity(r) for r in rows])
    np.testing.assert_allclose(single, c.predict_rows(rows), atol=1e-5)
    # it works with the Table 3.1 machinery
    table = lc.table_3_1({"v": c}, [Scenario(start=(0.0, 0.0), goal=(1.5, 0.0))], env=env)
    assert table.summaries["v"].n_episodes == 1
    probe = lv.approach_probe(c, [[2.0, 0.0], [1.0, 1.0]])
    assert probe["towards"].shape == probe["away"].shape == (2, 2)


def test_training_is_deterministic(sfm_episode):
    rows = lv.velocity_rows_of(NavEpisodes.from_episodes([sfm_episode]))
    a, b = (lv.train_velocity_cnp(rows, TINY, seed=2) for _ in range(2))
    for pa, pb in zip(a.parameters(), b.parameters(), strict=True):
        assert torch.equal(pa, pb)


def test_paired_wilcoxon_hand_cases():
    a = np.array([1.0, 2.0, 3.0, 4.0, np.nan, 6.0])
    b = np.array([0.5, 2.5, 1.0, 1.0, 1.0, 2.0])
    t = lv.paired_wilcoxon(a, b)
    d = np.array([0.5, -0.5, 2.0, 3.0, 4.0])
    ref = stats.wilcoxon(d)
    assert t.n == 5 and t.n_nonzero == 5
    assert t.pvalue == pytest.approx(ref.pvalue) and t.statistic == pytest.approx(ref.statistic)
    assert t.mean_diff == pytest.approx(1.8) and t.median_diff == pytest.approx(2.0)
    tied = lv.paired_wilcoxon([1.0, 2.0], [1.0, 2.0])
    assert tied.pvalue == 1.0 and not tied.significant()


def test_bad_inputs(tiny_model, sfm_episode):
    with pytest.raises(ValueError, match="frame"):
        lv.velocity_row(np.zeros(33), frame="world")
    with pytest.raises(TypeError, match="frame"):
        lv.velocity_row(np.zeros(33), frame=1)
    with pytest.raises(ValueError, match="obs"):
        lv.velocity_row(np.zeros((2, 33)))
    with pytest.raises(ValueError, match="sensor_range"):
        lv.velocity_row(np.zeros(33), sensor_range=-1.0)
    with pytest.raises(ValueError, match="goal"):
        lv.velocity_row(np.zeros(33), goal=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="skip_start"):
        lv.velocity_rows_of([], skip_start=-1.0)
    five = LocalDataset(X=np.zeros((40, 5)), Y=np.zeros((40, 2)), episode=np.zeros(40, int),
                        step=np.arange(40), t=np.linspace(0, 1, 40),
                        layout=local_layout(1, False), k_peds=1, include_ped_velocity=False,
                        dt=0.1)
    with pytest.raises(ValueError, match="7 columns"):
        lv.train_velocity_cnp(five, TINY)
    with pytest.raises(TypeError, match="recipe"):
        lv.build_velocity_cnp({"n_iters": 5})
    with pytest.raises(TypeError, match="model"):
        lv.VelocityCNPController(FFNN(7, 2))
    with pytest.raises(ValueError, match="d_gamma=7"):
        lv.VelocityCNPController(lc.build_local_cnp(TINY))
    with pytest.raises(ValueError, match="arm"):
        lv.study_controller("CNP-heading", "smoke")
    with pytest.raises(ValueError, match="PROFILE"):
        lv.study_controller("CNP-velocity", "fast")
    c = lv.VelocityCNPController(tiny_model)
    with pytest.raises(ValueError, match="row"):
        c.velocity(np.zeros(5))
    with pytest.raises(ValueError, match="rows"):
        c.predict_rows(np.zeros((3, 5)))
    with pytest.raises(ValueError, match="condition"):
        lv.VelocityCNPController(tiny_model, condition=(np.zeros((2, 7)), np.zeros((3, 2))))
    with pytest.raises(ValueError, match="ped_rel"):
        lv.approach_probe(c, [[5.0, 0.0]])
    with pytest.raises(TypeError, match="controller"):
        lv.approach_probe(object(), [[1.0, 0.0]])
    with pytest.raises(ValueError, match="pair up"):
        lv.paired_wilcoxon([1.0, 2.0], [1.0])
    with pytest.raises(ValueError, match="finite pair"):
        lv.paired_wilcoxon([np.nan], [1.0])
    with pytest.raises(TypeError, match="episodes"):
        lv.per_task_metrics([])
    with pytest.raises(ValueError, match="keys"):
        lv.per_task_metrics([sfm_episode], keys=("speed",))


def _walker_rows(n=3000, seed=0):
    """Rows where the demonstrator crawls (0.1 m/s) when the person ahead walks at it and
    drives (0.9 m/s) when they walk away: the same positions, opposite velocities."""
    rng = np.random.default_rng(seed)
    ped = np.stack([rng.uniform(0.5, 3.0, n), rng.uniform(-1.5, 1.5, n)], axis=1)
    sign = rng.choice([-1.0, 1.0], n)  # -1: walks at the robot
    ped_vel = sign[:, None] * ped / np.linalg.norm(ped, axis=1, keepdims=True)
    robot_vel = np.array([0.6, 0.0])
    goal = np.stack([rng.uniform(6.0, 9.0, n), rng.uniform(-0.5, 0.5, n)], axis=1)
    X = np.concatenate([goal, ped, ped_vel - robot_vel, np.ones((n, 1))], axis=1)
    Y = np.stack([np.where(sign < 0, 0.1, 0.9), np.zeros(n)], axis=1)
    return LocalDataset(X=X, Y=Y, episode=np.repeat(np.arange(n // 50), 50),
                        step=np.tile(np.arange(50), n // 50), t=np.zeros(n),
                        layout=local_layout(1, True), k_peds=1, include_ped_velocity=True,
                        dt=0.1)


def test_mechanism_velocity_input_resolves_the_towards_away_ambiguity():
    # The study's premise on controlled data (a real-data effect test would need a full
    # training, far over the test budget): trained identically, the position-only CNP can only
    # average 0.1 and 0.9 m/s, the velocity-aware one separates the two.  Real runs (300
    # iterations, about 3 s each): position 0.49 for both, velocity 0.09 (towards) and 0.89
    # (away) m/s.  Conditioned on training rows: the goal observation is foreign to this data.
    rows = _walker_rows()
    recipe = lc.LocalRecipe(n_iters=300, encoder_widths=(64, 64), latent_dim=64,
                            decoder_widths=(64, 64), n_steps=50, lr=3e-3)
    vel = lv.VelocityCNPController(lv.train_velocity_cnp(rows, recipe, seed=0),
                                   condition=(rows.X[:20], rows.Y[:20]))
    pos_rows = LocalDataset(X=np.delete(rows.X, [4, 5], axis=1), Y=rows.Y,
                            episode=rows.episode, step=rows.step, t=rows.t,
                            layout=local_layout(1, False), k_peds=1,
                            include_ped_velocity=False, dt=0.1)
    pos = lc.LocalCNPController(lc.train_local_cnp(pos_rows, recipe, seed=0),
                                condition=(pos_rows.X[:20], pos_rows.Y[:20]))
    grid = np.stack(np.meshgrid(np.linspace(0.8, 2.6, 5), np.linspace(-1.0, 1.0, 5)),
                    axis=-1).reshape(-1, 2)
    p_vel = lv.approach_probe(vel, grid, goal_rel=(7.5, 0.0))
    p_pos = lv.approach_probe(pos, grid, goal_rel=(7.5, 0.0))
    np.testing.assert_array_equal(p_pos["towards"], p_pos["away"])
    assert 0.4 < p_pos["towards"][:, 0].mean() < 0.6
    assert p_vel["towards"][:, 0].mean() < 0.25
    assert p_vel["away"][:, 0].mean() > 0.75
