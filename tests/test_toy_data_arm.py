import numpy as np
import pytest

from lfdbook.data import toy_data
from lfdbook.sim import arm


def test_lift_demonstrations_shapes_range_and_seed():
    t, y = toy_data.lift_demonstrations(5, 40, np.random.default_rng(0))
    assert t.shape == (40,) and y.shape == (5, 40, 1)
    assert t[0] == 0.0 and t[-1] == 1.0
    # start heights in [0.33, 0.37] (+ noise), a bump of at least 0.10 m above the chord mid-way
    assert np.all((y[:, 0, 0] > 0.32) & (y[:, 0, 0] < 0.38))
    chord_mid = 0.5 * (y[:, 0, 0] + y[:, -1, 0])
    assert np.all(y[:, 20, 0] - chord_mid > 0.09)
    _, y2 = toy_data.lift_demonstrations(5, 40, np.random.default_rng(0))
    np.testing.assert_array_equal(y, y2)


@pytest.mark.parametrize("kwargs,exc,match", [
    (dict(n_demos=0, n_steps=10), ValueError, "n_demos"),
    (dict(n_demos=2, n_steps=1), ValueError, "n_steps"),
    (dict(n_demos=2.0, n_steps=10), TypeError, "n_demos"),
    (dict(n_demos=2, n_steps=10, noise_std=float("nan")), ValueError, "noise_std"),
])
def test_lift_demonstrations_bad_input(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        toy_data.lift_demonstrations(rng=np.random.default_rng(0), **kwargs)


def test_lift_demonstrations_needs_a_generator():
    with pytest.raises(TypeError, match="rng"):
        toy_data.lift_demonstrations(2, 10, rng=0)


def test_kinematics_hand_computed():
    l1, l2 = arm.LINK_LENGTHS
    x0, z0 = arm.SHOULDER
    # straight up, and the elbow bent by 90 degrees towards +x
    np.testing.assert_allclose(arm.forward_kinematics([0.0, 0.0]), [x0, z0 + l1 + l2])
    np.testing.assert_allclose(arm.forward_kinematics([0.0, np.pi / 2]), [x0 + l2, z0 + l1],
                               atol=1e-12)


def test_ik_inverts_fk_and_matches_mujoco():
    import mujoco

    rng = np.random.default_rng(1)
    q = np.stack([rng.uniform(-1.2, 1.2, 50), rng.uniform(-2.0, -0.2, 50)], axis=1)
    xz = arm.forward_kinematics(q)
    np.testing.assert_allclose(arm.forward_kinematics(arm.inverse_kinematics(xz)), xz, atol=1e-9)
    model = arm.planar_arm_model()
    data = mujoco.MjData(model)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "tip")
    for qi, xzi in zip(q[:5], xz[:5], strict=True):
        data.qpos[:] = qi
        mujoco.mj_kinematics(model, data)
        np.testing.assert_allclose(data.site_xpos[site][[0, 2]], xzi, atol=1e-9)


def test_ik_rejects_unreachable_and_nan():
    with pytest.raises(ValueError, match="out of reach"):
        arm.inverse_kinematics([[2.0, 0.25]])
    with pytest.raises(ValueError, match="NaN"):
        arm.inverse_kinematics([[np.nan, 0.3]])
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 2\)"):
        arm.inverse_kinematics([[0.1, 0.2, 0.3]])


def test_position_control_tracks_a_slow_path():
    model = arm.planar_arm_model()
    s = np.linspace(0, 1, 100)
    path = np.stack([0.15 + 0.3 * s, 0.45 + 0.1 * np.sin(np.pi * s)], axis=1)
    qpos, tip = arm.track_joint_trajectory(model, arm.inverse_kinematics(path))
    assert qpos.shape == (100, model.nq) and tip.shape == (100, 2)
    assert np.sqrt(np.mean(np.sum((tip - path) ** 2, axis=1))) < 0.01


def test_track_rejects_bad_reference():
    model = arm.planar_arm_model()
    with pytest.raises(ValueError, match="q_ref must have shape"):
        arm.track_joint_trajectory(model, np.zeros((10, 3)))
    with pytest.raises(ValueError, match="NaN"):
        arm.track_joint_trajectory(model, np.full((3, 2), np.nan))
