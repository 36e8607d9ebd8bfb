"""A small planar two-link arm in MuJoCo, used by the tour to replay a movement primitive.

The arm moves in the x-z plane: the shoulder sits at ``SHOULDER`` and both hinges turn about the
y axis, so joint angles ``q = (q1, q2)`` put the fingertip at

    x = x0 + l1 sin q1 + l2 sin(q1 + q2),    z = z0 + l1 cos q1 + l2 cos(q1 + q2)

(``q = 0`` points straight up).  Position actuators track joint targets; the scene uses every geom
type the meshcat exporter supports (plane, box, cylinder, capsule, sphere, mesh).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "LINK_LENGTHS", "SHOULDER", "forward_kinematics", "inverse_kinematics", "planar_arm_model",
    "track_joint_trajectory",
]

#: Link lengths (m) and the shoulder position (x0, z0) of :data:`PLANAR_ARM_XML`.
LINK_LENGTHS = (0.35, 0.30)
SHOULDER = (0.0, 0.25)

PLANAR_ARM_XML = """
<mujoco model="planar_arm">
  <compiler angle="radian"/>
  <option timestep="0.002" gravity="0 0 -9.81"/>
  <asset>
    <material name="floor" rgba="0.82 0.84 0.88 1"/>
    <material name="link" rgba="0.15 0.45 0.85 1"/>
    <material name="joint" rgba="0.25 0.25 0.28 1"/>
    <material name="tip" rgba="0.95 0.45 0.10 1"/>
    <mesh name="marker" vertex="0 0 0  0.04 0 0.06  -0.02 0.035 0.06  -0.02 -0.035 0.06"/>
  </asset>
  <default>
    <!-- A kinematic replay: the arm does not collide with its base or the floor. -->
    <geom contype="0" conaffinity="0"/>
    <joint damping="2.0" armature="0.01"/>
    <position kp="400" kv="20"/>
  </default>
  <worldbody>
    <light pos="0 -1 2" dir="0 0.5 -1"/>
    <geom name="floor" type="plane" size="0.7 0.45 0.05" material="floor"/>
    <geom name="base" type="box" size="0.08 0.08 0.1" pos="0 0 0.1" material="joint"/>
    <geom name="target" type="mesh" mesh="marker" pos="0.45 0.2 0.0" rgba="0.2 0.7 0.3 1"/>
    <body name="upper" pos="0 0 0.25">
      <joint name="shoulder" type="hinge" axis="0 1 0" range="-2.6 2.6"/>
      <geom name="shoulder_housing" type="cylinder" size="0.05 0.05" euler="1.5708 0 0"
            material="joint"/>
      <geom name="upper_link" type="capsule" fromto="0 0 0  0 0 0.35" size="0.03"
            material="link"/>
      <body name="fore" pos="0 0 0.35">
        <joint name="elbow" type="hinge" axis="0 1 0" range="-2.8 2.8"/>
        <geom name="elbow_housing" type="cylinder" size="0.04 0.045" euler="1.5708 0 0"
              material="joint"/>
        <geom name="fore_link" type="capsule" fromto="0 0 0  0 0 0.30" size="0.025"
              material="link"/>
        <site name="tip" pos="0 0 0.30"/>
        <geom name="tip" type="sphere" pos="0 0 0.30" size="0.04" material="tip"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="shoulder" joint="shoulder" ctrlrange="-2.6 2.6"/>
    <position name="elbow" joint="elbow" ctrlrange="-2.8 2.8"/>
  </actuator>
</mujoco>
"""


def planar_arm_model():
    """Compile :data:`PLANAR_ARM_XML` into a ``mujoco.MjModel``."""
    import mujoco

    return mujoco.MjModel.from_xml_string(PLANAR_ARM_XML)


def _as_points(name, a):
    a = np.asarray(a, dtype=float)
    if a.ndim == 0:
        a = a[None]
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return a


def forward_kinematics(q, link_lengths=LINK_LENGTHS, shoulder=SHOULDER):
    """Fingertip (x, z) for joint angles ``q`` of shape (..., 2)."""
    q = _as_points("q", q)
    if q.shape[-1] != 2:
        raise ValueError(f"q must have shape (..., 2), got {q.shape}")
    l1, l2 = link_lengths
    x = shoulder[0] + l1 * np.sin(q[..., 0]) + l2 * np.sin(q[..., 0] + q[..., 1])
    z = shoulder[1] + l1 * np.cos(q[..., 0]) + l2 * np.cos(q[..., 0] + q[..., 1])
    return np.stack([x, z], axis=-1)


def inverse_kinematics(xz, link_lengths=LINK_LENGTHS, shoulder=SHOULDER, elbow_up=True):
    """Closed-form joint angles (..., 2) that put the fingertip at ``xz`` (..., 2).

    Raises
    ------
    ValueError
        If a point is outside the reachable annulus ``|l1 - l2| <= r <= l1 + l2``.
    """
    xz = _as_points("xz", xz)
    if xz.shape[-1] != 2:
        raise ValueError(f"xz must have shape (..., 2), got {xz.shape}")
    l1, l2 = link_lengths
    dx, dz = xz[..., 0] - shoulder[0], xz[..., 1] - shoulder[1]
    r2 = dx**2 + dz**2
    cos_q2 = (r2 - l1**2 - l2**2) / (2 * l1 * l2)
    if np.any(np.abs(cos_q2) > 1 + 1e-9):
        worst = float(np.sqrt(r2.flat[np.argmax(np.abs(cos_q2))]))
        raise ValueError(
            f"xz has points out of reach: distance {worst:.3f} m from the shoulder, "
            f"reachable range [{abs(l1 - l2):.3f}, {l1 + l2:.3f}] m"
        )
    q2 = np.arccos(np.clip(cos_q2, -1.0, 1.0)) * (-1.0 if elbow_up else 1.0)
    # Angles are measured from +z towards +x, so atan2(x, z) is the direction of the target.
    q1 = np.arctan2(dx, dz) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    return np.stack([q1, q2], axis=-1)


def track_joint_trajectory(model, q_ref, control_dt: float = 0.02):
    """Drive the arm's position actuators through ``q_ref`` (n_steps, 2) and record the motion.

    Each target is held for ``control_dt`` seconds of simulated time.  The arm starts at rest at
    ``q_ref[0]``.

    Returns
    -------
    qpos : ndarray (n_steps, nq)
        Joint positions at the end of each control period (what meshcat replays).
    tip : ndarray (n_steps, 2)
        Fingertip (x, z) from MuJoCo's own kinematics (the ``tip`` site).
    """
    import mujoco

    q_ref = np.asarray(q_ref, dtype=float)
    if q_ref.ndim != 2 or q_ref.shape[1] != model.nu or len(q_ref) == 0:
        raise ValueError(f"q_ref must have shape (n_steps, {model.nu}) with n_steps >= 1, "
                         f"got {q_ref.shape}")
    if not np.all(np.isfinite(q_ref)):
        raise ValueError("q_ref contains NaN or infinite values")
    if control_dt < model.opt.timestep:
        raise ValueError(f"control_dt must be at least the timestep {model.opt.timestep}")
    substeps = int(round(control_dt / model.opt.timestep))
    data = mujoco.MjData(model)
    data.qpos[: model.nu] = q_ref[0]
    mujoco.mj_forward(model, data)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "tip")
    qpos = np.empty((len(q_ref), model.nq))
    tip = np.empty((len(q_ref), 2))
    for k, target in enumerate(q_ref):
        data.ctrl[:] = target
        mujoco.mj_step(model, data, nstep=substeps)
        qpos[k] = data.qpos
        tip[k] = data.site_xpos[site][[0, 2]]
    return qpos, tip
