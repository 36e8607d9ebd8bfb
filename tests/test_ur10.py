"""The simulated UR10 bottle opener (lfdbook.sim.ur10) and its experiments
(lfdbook.chapters.ur10_bottle).

Bands come from real runs (seed noted where it matters): a demonstration turns the cap through
99.6 % of the commanded twist angle (c = 3..6), tracking error on wrist 3 stays below 0.02 rad,
and replaying the recorded 400-step targets reproduces the cap angle within 5e-4 rad.
"""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from lfdbook.chapters import ur10_bottle as ux  # noqa: E402
from lfdbook.sim import ur10  # noqa: E402


@pytest.fixture(scope="module")
def demo4():
    return ur10.demonstrate(4, np.random.default_rng(0))


def test_model_loads_with_joints_and_actuators():
    model = ur10.load_model()
    names = [model.joint(i).name for i in range(model.njnt)]
    assert names == [*ur10.ARM_JOINTS, *ur10.FINGER_JOINTS, ur10.CAP_JOINT]
    acts = [model.actuator(i).name for i in range(model.nu)]
    assert acts == [*ur10.ARM_JOINTS, "finger_act_0", "finger_act_1", "finger_act_2"]
    assert model.opt.timestep == pytest.approx(ur10.TIMESTEP)
    assert ur10.ur_description_dir().is_dir()


def test_model_xml_is_cached():
    assert ur10.model_xml() is ur10.model_xml()


def test_gripper_points_down_at_the_cap():
    centre, axis = ur10.tool_pose(ur10.Q_GRASP)
    np.testing.assert_allclose(axis, [0, 0, -1], atol=1e-9)
    np.testing.assert_allclose(centre, ur10.cap_position(), atol=1e-5)  # MJCF keeps 6 digits
    above, axis_pre = ur10.tool_pose(ur10.Q_PREGRASP)
    np.testing.assert_allclose(axis_pre, [0, 0, -1], atol=1e-9)
    np.testing.assert_allclose(above - centre, [0, 0, 0.12], atol=1e-3)


def test_demonstration_turns_the_cap_by_friction(demo4):
    twist = demo4.targets[:, 5].max() - demo4.targets[:, 5].min()
    ratio = demo4.total_turn / (4 * twist)
    assert 0.97 < ratio < 1.01, ratio
    assert np.abs(demo4.wrist3 - demo4.targets[:, 5]).max() < 0.03
    assert demo4.targets.shape == (400, 7) and demo4.cap_angle.shape == (400,)
    # the other joints hold the grasp configuration
    np.testing.assert_allclose(demo4.targets[:, :5], np.tile(ur10.Q_GRASP[:5], (400, 1)))


def test_cap_holds_its_angle_while_released(demo4):
    released = demo4.targets[:, 6] < 0.05  # gripper open (and wrist 3 turning back)
    assert released.sum() > 50
    # within each release interval the cap angle stays put
    idx = np.flatnonzero(released)
    runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
    for run in runs:
        assert np.ptp(demo4.cap_angle[run]) < 0.01
        assert np.ptp(demo4.targets[run, 5]) > 0.3  # while wrist 3 does move back


def test_open_gripper_does_not_turn_the_cap(demo4):
    targets = demo4.targets.copy()
    targets[:, 6] = 0.0
    rollout = ur10.execute(targets, 4 * ur10.CYCLE_S)
    assert abs(rollout.total_turn) < 0.01


def test_execute_reproduces_the_demonstration(demo4):
    rollout = ur10.execute(demo4.targets, 4 * ur10.CYCLE_S)
    assert np.abs(rollout.cap_angle - demo4.cap_angle).max() < 5e-3
    assert rollout.qpos.shape[1] == ur10.load_model().nq


@pytest.mark.parametrize("bad, exc", [
    (np.zeros((10, 6)), ValueError),
    (np.zeros(7), ValueError),
    (np.full((10, 7), np.nan), ValueError),
    ("abc", TypeError),
])
def test_execute_rejects_bad_trajectories(bad, exc):
    with pytest.raises(exc):
        ur10.execute(bad, 2.0)


def test_execute_rejects_far_targets_and_bad_duration(demo4):
    far = demo4.targets.copy()
    far[:, 1] += 3.0
    with pytest.raises(ValueError, match="shoulder_lift"):
        ur10.execute(far, 8.0)
    with pytest.raises(ValueError, match="duration"):
        ur10.execute(demo4.targets, -1.0)
    with pytest.raises(TypeError, match="duration"):
        ur10.execute(demo4.targets, "8")


def test_demonstrate_rejects_bad_cycles():
    with pytest.raises(ValueError, match="n_cycles"):
        ur10.demonstrate(0)
    with pytest.raises(TypeError, match="n_cycles"):
        ur10.demonstrate(3.5)


def test_dataset_is_deterministic_and_split_by_cycles():
    a = ux.ur10_dataset(8, 100, data_seed=3)
    b = ux.ur10_dataset(8, 100, data_seed=3)
    np.testing.assert_array_equal(a.demos.Y, b.demos.Y)
    np.testing.assert_array_equal(a.cap_angle, b.cap_angle)
    np.testing.assert_array_equal(a.test_idx, b.test_idx)
    assert sorted(a.demos.labels[a.test_idx]) == list(ux.CYCLE_COUNTS)
    np.testing.assert_allclose(a.demos.context[:, 0], a.demos.labels / 6)
    c = ux.ur10_dataset(8, 100, data_seed=4)
    assert not np.array_equal(a.demos.Y, c.demos.Y)


def test_short_training_gives_finite_predictions_of_the_right_shape():
    data = ux.ur10_dataset(8, 100)
    for kind in ("CNMP", "PEMP"):
        run = ux.train_ur10(kind, data, n_iters=20, size="small", batch_size=4, n_max=5,
                            m_max=20)
        pred = ux.heldout_predictions(run["model"], data)
        assert pred.shape == (4, 100, 7) and np.all(np.isfinite(pred))
        mse = ux.heldout_wrist3_mse(pred, data)
        assert mse.shape == (4,) and np.all(np.isfinite(mse))
        assert run["model"].d_y == 7 and run["model"].nll_beta == ux.NLL_BETA == 1.0
        assert "nll" in run["history"].parts  # the plain NLL is logged beside the beta-NLL
    with pytest.raises(ValueError, match="kind"):
        ux.make_ur10_model("GMM")
    with pytest.raises(ValueError, match="obs_steps"):
        ux.heldout_predictions(run["model"], data, obs_steps=[500])
    with pytest.raises(ValueError, match="7 columns"):
        ux.heldout_predictions(ux.make_ur10_model("PEMP", "small", 100, d_y=2), data)
    with pytest.raises(ValueError, match="nll_beta"):
        ux.make_ur10_model("CNMP", nll_beta=2.0)
    with pytest.raises(TypeError, match="data"):
        ux.train_ur10("PEMP", data.demos, n_iters=5)


def test_beta_nll_learns_wrist3_where_the_plain_nll_does_not():
    # all seven columns, five of them exactly constant; measured (seed 0, 1500 iterations,
    # medium size, 8 demonstrations of 200 steps): plain NLL 0.160, beta-NLL 0.048 rad^2
    # (seed 1: 0.159 and 0.069), against 0.168 for a flat prediction at the mean angle
    data = ux.ur10_dataset(8, 200)
    flat = data.test.Y[..., ux.WRIST3].var(axis=1).mean()
    mse = {}
    for beta in (0.0, 1.0):
        run = ux.train_ur10("PEMP", data, n_iters=1500, size="medium", nll_beta=beta,
                            batch_size=8)
        mse[beta] = ux.heldout_wrist3_mse(ux.heldout_predictions(run["model"], data),
                                          data).mean()
    assert mse[0.0] > 0.85 * flat, (mse, flat)
    assert mse[1.0] < 0.1 < 0.6 * flat, (mse, flat)
