"""The Adroit Hammer expert, rollout measurements and the Chapter 5b experiment helpers."""

import numpy as np
import pytest

from lfdbook.chapters import adroit_hammer as ax
from lfdbook.sim import adroit


@pytest.fixture(scope="module")
def env():
    return adroit.make_env()


def test_expert_plan_shape_phases_and_strike_count():
    p = adroit.ExpertParams()
    q3, q6 = adroit.expert_targets(0.18, 3), adroit.expert_targets(0.18, 6)
    assert q3.shape == (adroit.N_STEPS, adroit.N_ACTIONS)
    np.testing.assert_array_equal(q3[: p.swing_start], q6[: p.swing_start])  # same grasp
    swing = q3[p.swing_start:, 2]
    # n raised-cosine cycles: the wrist swing reaches its forward extreme n times
    for n, q in ((3, q3), (6, q6)):
        s = q[p.swing_start:, 2]
        peaks = np.flatnonzero((s[1:-1] < s[:-2]) & (s[1:-1] <= s[2:])) + 1
        assert len(peaks) == n
    assert swing.min() == pytest.approx(p.swing0 + p.swing_amp, abs=1e-3)
    # a higher nail needs the arm pitched further up (negative pitch)
    high, low = adroit.expert_targets(0.24, 4), adroit.expert_targets(0.11, 4)
    assert high[-1, 0] < low[-1, 0]


@pytest.mark.parametrize("kwargs,error,match", [
    ({"nail_height": float("nan"), "n_strikes": 4}, ValueError, "nail_height"),
    ({"nail_height": "0.2", "n_strikes": 4}, TypeError, "nail_height"),
    ({"nail_height": 0.2, "n_strikes": 0}, ValueError, "n_strikes"),
    ({"nail_height": 0.2, "n_strikes": 40}, ValueError, "n_strikes"),
    ({"nail_height": 0.2, "n_strikes": 4, "jitter": np.zeros(2)}, ValueError, "jitter"),
])
def test_expert_plan_rejects_bad_input(kwargs, error, match):
    with pytest.raises(error, match=match):
        adroit.expert_targets(**kwargs)


def test_rollout_rejects_bad_actions(env):
    with pytest.raises(ValueError, match="shape"):
        adroit.rollout(env, np.zeros((10, 26)), 0)
    bad = np.zeros((200, 26))
    bad[3, 4] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        adroit.rollout(env, bad, 0)
    with pytest.raises(TypeError, match="actions"):
        adroit.rollout(env, [[0.0] * 26] * 200, 0)


def test_expert_drives_the_nail_home_and_holds_the_hammer(env):
    # measured on seeds 90000-90024: success 1.0 for every strike count, depth 8.2 cm
    for seed, n in ((90_001, 3), (90_002, 6)):
        r = adroit.expert_rollout(env, seed, n)
        assert r.success and r.held and r.held_fraction == 1.0
        assert r.final_depth > 0.075
        assert n <= r.strikes <= n + 1  # a bounce can add one contact
        assert r.qpos.shape == (201, env.unwrapped.model.nq)
        np.testing.assert_allclose(r.depth, r.qpos[:, adroit.NAIL_QPOS])


def test_a_hand_that_never_grasps_fails_every_measure(env):
    idle = adroit.targets_to_actions(env, np.zeros((200, 26)))
    r = adroit.rollout(env, idle, 3)
    assert not r.success and not r.held and r.strikes == 0
    assert r.final_depth == pytest.approx(0.0, abs=1e-4)


def test_demonstrations_are_seeded_and_carry_scaled_context(env):
    a = adroit.record_demonstrations(1, seed=4, strikes=(3, 6), env=env)
    b = adroit.record_demonstrations(1, seed=4, strikes=(3, 6), env=env)
    np.testing.assert_array_equal(a.actions, b.actions)
    assert a.actions.shape == (2, 200, 26) and np.abs(a.actions).max() <= 1.0
    np.testing.assert_array_equal(a.strikes_planned, [3, 6])
    np.testing.assert_allclose(a.context[:, 0], [0.0, 1.0])
    np.testing.assert_allclose(a.context[:, 1], (a.nail_height - 0.10) / 0.15)
    demos = ax.demonstrations_of(a)
    assert demos.d_y == 26 and demos.d_gamma == 2
    with pytest.raises(ValueError, match="n_per_count"):
        adroit.record_demonstrations(0, env=env)


def test_context_by_hand():
    np.testing.assert_allclose(adroit.context_of(4, 0.175), [1 / 3, 0.5])
    np.testing.assert_allclose(adroit.context_of([3, 6], [0.10, 0.25]), [[0, 0], [1, 1]])


def test_networks_plan_finite_trajectories_of_the_right_shape(env):
    demos = ax.demonstrations_of(adroit.record_demonstrations(1, seed=0, env=env))
    for kind in ("CNMP", "PEMP"):
        run = ax.train_network(kind, demos, n_iters=5, seed=0)
        plan = ax.network_plan(run["model"], demos.Y[0, 0], demos.context[0])
        assert plan.shape == (200, 26) and np.all(np.isfinite(plan))
    with pytest.raises(ValueError, match="kind"):
        ax.make_network("GMM")


def test_depth_test_and_summary_on_hand_made_cases():
    deep, shallow = 0.08 + np.linspace(0, 1e-3, 20), np.linspace(0.0, 0.03, 20)
    assert ax.depth_test(deep, shallow)["welch_p"] < 1e-6
    assert ax.depth_test(shallow, deep)["welch_p"] > 0.99
    same = np.full(20, 0.08)
    assert ax.depth_test(same, same) == {"difference": 0.0, "welch_p": 1.0,
                                         "mannwhitney_p": 1.0}
    # home slightly further in most rollouts but short in a few: ranks say "deeper", the
    # mean does not (the case of PEMP against ProMP in the full run)
    mostly = np.r_[np.full(18, 0.0820), 0.02, 0.03]
    steady = np.full(20, 0.0817) + np.linspace(0, 1e-5, 20)
    t = ax.depth_test(mostly, steady)
    assert t["difference"] < 0 and t["welch_p"] > 0.5 and t["mannwhitney_p"] < 0.05
    fake = [adroit.Rollout(0, 0.2, np.array([0.0, d]), d > 0.07, d > 0.07, s, np.arange(s),
                           h, float(h), np.zeros((2, 33)), np.zeros((200, 26)),
                           np.zeros((2, 46)))
            for d, s, h in ((0.08, 4, True), (0.01, 1, False))]
    out = ax.summarise(fake, [4, 5])
    np.testing.assert_allclose(out["depth"], [0.08, 0.01])
    np.testing.assert_allclose(out["strike_error"], [0, 4])
    np.testing.assert_allclose(out["held"], [1, 0])
    np.testing.assert_allclose(out["success"], [1, 0])


def test_closure_rise_and_swing_rmse_by_hand(env):
    plan = adroit.targets_to_actions(env, adroit.expert_targets(0.18, 4))
    assert ax.closure_rise_steps(plan) == 1.0  # the expert closes in one step
    slow = plan.copy()
    start = adroit.ExpertParams().settle + adroit.ExpertParams().lowering
    lo, hi = plan[start - 8, 5], plan[start + 20, 5]
    slow[start:start + 10, 5] = np.linspace(lo, hi, 10)
    assert 7 <= ax.closure_rise_steps(slow) <= 9
    episodes = {"nail_height": np.array([0.18]), "strikes": np.array([4])}
    np.testing.assert_allclose(ax.swing_rmse(env, [plan], episodes), 0.0, atol=1e-12)
    flat = plan.copy()
    flat[adroit.ExpertParams().swing_start:, 2] = 0.0
    assert ax.swing_rmse(env, [flat], episodes)[2] > 0.3
