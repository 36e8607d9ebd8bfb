"""The simulated Baxter (lfdbook.sim.baxter): model from the robosuite wheel, FK, IK, contacts.

Bands come from real runs: mink reaches poses in the table workspace to < 1e-4 m and < 1e-3 rad;
a reachability scan at 12 cm above the table covered x 0.45-0.85 m in front of the right arm.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from lfdbook.sim import baxter  # noqa: E402

ABOVE = baxter.TABLE_TOP + 0.15


@pytest.fixture(scope="module")
def robot():
    return baxter.bare()


def test_assets_come_from_the_installed_wheel_without_importing_robosuite():
    root = baxter.assets_dir()
    assert (root / "robots" / "baxter" / "robot.xml").is_file()
    assert (root / "grippers" / "rethink_gripper.xml").is_file()
    assert "robosuite" not in sys.modules  # only its files are used


def test_model_has_both_arms_the_gripper_and_no_motors(robot):
    m = robot.model
    names = {m.joint(i).name for i in range(m.njnt)}
    assert set(baxter.ARM_JOINTS) <= names and set(baxter.LEFT_JOINTS) <= names
    assert set(baxter.FINGER_JOINTS) <= names
    assert m.nu == 0  # driven kinematically
    assert m.geom("table").id >= 0
    assert len(robot.arm_geoms) > 20


def test_qpos_parks_the_left_arm_and_sets_the_fingers(robot):
    q = robot.qpos(baxter.Q_READY, gripper=0.0)
    np.testing.assert_allclose(q[robot.left_qpos], baxter.LEFT_PARK)
    np.testing.assert_allclose(q[robot.arm_qpos], baxter.Q_READY)
    np.testing.assert_allclose(q[robot.finger_qpos], [baxter.FINGER_CLOSED, -baxter.FINGER_CLOSED])
    path = robot.qpos_path(np.tile(baxter.Q_READY, (3, 1)), gripper=[1.0, 0.5, 0.0])
    assert path.shape == (3, robot.model.nq)
    left = path[:, robot.finger_qpos[0]]
    assert left[0] > left[1] > left[2]


def test_fk_matches_mujoco_site_and_quaternions_are_unit(robot):
    pose = robot.fk(baxter.Q_READY)
    d = mujoco.MjData(robot.model)
    d.qpos[:] = robot.qpos(baxter.Q_READY)
    mujoco.mj_kinematics(robot.model, d)
    np.testing.assert_allclose(pose[:3], d.site(baxter.GRIP_SITE).xpos, atol=1e-12)
    assert np.linalg.norm(pose[3:]) == pytest.approx(1.0)
    # Q_READY points the gripper down: the site's z axis is world -z to within a few degrees
    z_axis = d.site(baxter.GRIP_SITE).xmat.reshape(3, 3)[:, 2]
    assert z_axis[2] < -0.99


def test_fk_reference_picks_the_quaternion_sign(robot):
    q = np.tile(baxter.Q_READY, (3, 1))
    q[:, 6] += [0.0, 0.2, 0.4]  # turn the wrist along a short path
    for ref in (baxter.QUAT_DOWN, -baxter.QUAT_DOWN):
        poses = robot.fk_many(q, reference=ref)
        assert poses[0, 3:] @ ref >= 0
        assert np.all(np.sum(poses[1:, 3:] * poses[:-1, 3:], axis=1) > 0)  # still continuous
        np.testing.assert_allclose(poses[:, :3], robot.fk_many(q)[:, :3])
    single = robot.fk(baxter.Q_READY, reference=-baxter.QUAT_DOWN)
    assert single[3:] @ -baxter.QUAT_DOWN >= 0
    with pytest.raises(ValueError, match="reference"):
        robot.fk(baxter.Q_READY, reference=np.zeros((2, 4)))


def test_ik_round_trip_reaches_a_pose_and_respects_limits(robot):
    target = np.r_[0.65, -0.45, ABOVE, baxter.QUAT_DOWN]
    q, pos_err, rot_err = robot.ik(target)
    assert pos_err < 1e-3 and rot_err < 1e-2
    np.testing.assert_allclose(robot.fk(q)[:3], target[:3], atol=1e-3)
    assert np.all(q >= robot.lower - 1e-9) and np.all(q <= robot.upper + 1e-9)


def test_ik_path_follows_a_line_and_reports_unreachable_poses(robot):
    poses = np.tile(np.r_[0.6, -0.6, ABOVE, baxter.QUAT_DOWN], (30, 1))
    poses[:, 1] += np.linspace(0.0, 0.3, 30)
    result = robot.ik_path(poses)
    assert result.q.shape == (30, 7)
    assert result.position_error.max() < 1e-3
    reached = robot.fk_many(result.q)[:, :3]
    np.testing.assert_allclose(reached, poses[:, :3], atol=1e-3)
    # a point 2 m away cannot be reached: the error says so instead of raising
    far = robot.ik_path(np.r_[2.5, -0.5, ABOVE, baxter.QUAT_DOWN], iters=20, first_iters=50)
    assert far.position_error[0] > 0.5


def test_contacts_come_from_mujoco_collision_detection():
    spec = baxter.base_spec()
    spec.worldbody.add_geom(name="probe", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.05, 0.05, 0.05],
                            pos=[0.65, -0.45, ABOVE], contype=1, conaffinity=1, group=2)
    robot = baxter.Baxter(spec)
    inside, *_ = robot.ik(np.r_[0.65, -0.45, ABOVE, baxter.QUAT_DOWN])
    away, *_ = robot.ik(np.r_[0.65, -0.45, ABOVE + 0.25, baxter.QUAT_DOWN])
    depth = robot.contacts(np.stack([inside, away]), ["probe"])
    assert depth[0] > 0.01 and depth[1] == 0.0
    assert robot.collisions(np.stack([inside, away]), ["probe"]).tolist() == [True, False]


def test_type_errors_name_the_argument(robot):
    with pytest.raises(TypeError, match="list of geom names"):
        robot.contacts(np.zeros((2, 7)), "table")
    with pytest.raises(TypeError, match="iters must be an int"):
        robot.ik_path(np.r_[0.6, -0.4, 0.0, baxter.QUAT_DOWN], iters=2.5)
    with pytest.raises(TypeError, match="gripper must be a number"):
        robot.qpos(baxter.Q_READY, gripper="open")


def test_ik_iters_limit_a_single_solve(robot):
    target = np.r_[0.65, -0.45, ABOVE, baxter.QUAT_DOWN]
    _, one_step, _ = robot.ik(target, iters=1, tol_pos=0.0, tol_rot=0.0)
    _, converged, _ = robot.ik(target)
    assert one_step > 10 * converged


def test_quaternion_path_has_no_sign_flips():
    q = np.array([[1.0, 0, 0, 0], [-1.0, 0, 0, 0], [0.9, 0.1, 0, 0], [-0.8, -0.2, 0, 0]])
    out = baxter.quat_normalise(q)
    assert np.all(np.sum(out[1:] * out[:-1], axis=1) > 0)
    np.testing.assert_allclose(np.linalg.norm(out, axis=1), 1.0)
    assert out[0, 0] == 1.0


def test_render_gives_an_rgb_image(robot):
    img = robot.render(width=64, height=48)
    assert img.shape == (48, 64, 3) and img.dtype == np.uint8
    assert img.std() > 5  # not blank


@pytest.mark.parametrize("call, match", [
    (lambda r: r.fk(np.zeros(6)), "q must have shape"),
    (lambda r: r.fk(np.full(7, np.nan)), "NaN"),
    (lambda r: r.fk_many(np.zeros((0, 7))), "empty"),
    (lambda r: r.ik_path(np.zeros((3, 6))), "poses must have shape"),
    (lambda r: r.ik_path(np.zeros((3, 7))), "zero-length"),
    (lambda r: r.ik_path(np.r_[0.6, -0.4, 0.0, baxter.QUAT_DOWN], iters=0), "iters"),
    (lambda r: r.contacts(np.zeros((2, 7)), ["no_such_geom"]), "no geom named"),
    (lambda r: r.qpos(baxter.Q_READY, gripper=float("nan")), "gripper must be a finite"),
    (lambda r: r.qpos_path(np.zeros((3, 7)), gripper=[1.0, 0.0]), "gripper must be a number"),
    (lambda r: r.ik_path(np.r_[0.6, -0.4, 0.0, baxter.QUAT_DOWN], tol_pos=-1.0), "tol_pos"),
    (lambda r: r.ik_path(np.r_[0.6, -0.4, 0.0, np.nan, 0, 0, 1]), "NaN"),
    (lambda r: r.render(np.zeros(3)), "qpos must have shape"),
])
def test_bad_input_is_refused(robot, call, match):
    with pytest.raises(ValueError, match=match):
        call(robot)
