"""A simulated Baxter in MuJoCo: the model, forward and inverse kinematics, contacts, camera.

The Baxter model (14 joints, meshes) and its Rethink electric gripper come from the
``robosuite==1.5.2`` wheel, which ``make setup`` installs *without* its dependencies: only its
asset files are used, robosuite itself is never imported (it would not run on MuJoCo 4).  The
files are located with :func:`importlib.util.find_spec`, so nothing is downloaded at run time.

What this module gives the Chapter 4 notebooks (4c obstacle avoidance, 4d pick-and-place):

- :func:`base_spec`: an ``mujoco.MjSpec`` with the robot, the gripper on the right hand, a floor,
  a table and a light; a chapter adds its own objects and compiles it into a :class:`Baxter`;
- :class:`Baxter`: the compiled scene with

  - :meth:`Baxter.fk` / :meth:`Baxter.fk_many`: the 7-D end-effector pose (position and unit
    quaternion ``w, x, y, z``) of the right gripper's grip site for one or many joint vectors;
  - :meth:`Baxter.ik` / :meth:`Baxter.ik_path`: inverse kinematics with ``mink`` (a maintained
    differential-IK library built on MuJoCo; a quadratic program per step solved with ``daqp``,
    joint limits respected), warm-started along a path;
  - :meth:`Baxter.contacts` / :meth:`Baxter.collisions`: MuJoCo's own contact detection between
    the arm and named obstacle geoms, per frame of a joint trajectory;
  - :meth:`Baxter.render`: an offscreen camera image (``MUJOCO_GL=egl``).

The arm is driven kinematically: a joint trajectory is replayed by setting ``qpos`` frame by frame
and letting MuJoCo compute the geometry and the contacts.  That is what a stiff position-controlled
arm like Baxter's does to within its tracking error, and it makes a collision an unambiguous
fact of the commanded motion rather than of controller tuning.  The left arm stays tucked.
"""

from __future__ import annotations

import functools
import importlib.util
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = [
    "ARM_JOINTS", "FINGER_JOINTS", "GRIP_SITE", "LEFT_JOINTS", "LEFT_PARK", "QUAT_DOWN", "Q_READY",
    "TABLE_TOP", "Baxter", "IKResult", "assets_dir", "bare", "base_spec", "quat_angle",
    "quat_normalise",
]

ROBOSUITE_VERSION = "1.5.2"

#: The right arm's joints, shoulder to wrist, in the order of every joint vector here.
ARM_JOINTS = ("right_s0", "right_s1", "right_e0", "right_e1", "right_w0", "right_w1", "right_w2")
LEFT_JOINTS = tuple(n.replace("right", "left") for n in ARM_JOINTS)
#: The left arm is parked out of the way (a pose near Baxter's "tucked" one).
LEFT_PARK = np.array([0.6, -0.9, 0.0, 2.0, 0.0, 0.5, 0.0])
#: A right-arm pose with the gripper above the table pointing down; the IK seed.
Q_READY = np.array([0.0, -0.55, 0.0, 1.2, 0.0, 0.9, 0.0])
#: The gripper prefix in the compiled model, and its grip site (between the finger tips).
GRIPPER_PREFIX = "rg_"
GRIP_SITE = GRIPPER_PREFIX + "grip_site"
FINGER_JOINTS = (GRIPPER_PREFIX + "l_finger_joint", GRIPPER_PREFIX + "r_finger_joint")
#: Finger positions (m) for an open and a closed gripper (left finger; the right one mirrors).
FINGER_OPEN, FINGER_CLOSED = 0.020833, -0.0115
#: Table: top surface height and extent (centre x, centre y, half sizes) in the world frame.
TABLE_TOP = -0.22
TABLE_CENTRE = (0.75, -0.45)
TABLE_HALF = (0.35, 0.55)
#: A gripper pointing straight down (tool z axis = world -z), as a w, x, y, z quaternion.
QUAT_DOWN = np.array([0.0, 0.70710678, -0.70710678, 0.0])


def assets_dir() -> Path:
    """The robosuite wheel's ``models/assets`` folder (robosuite is not imported)."""
    spec = importlib.util.find_spec("robosuite")
    if spec is None or not spec.submodule_search_locations:
        raise FileNotFoundError(
            f"the Baxter model comes from the robosuite=={ROBOSUITE_VERSION} wheel, which is not "
            "installed in this environment: run `make setup` (it installs it with --no-deps)")
    root = Path(next(iter(spec.submodule_search_locations))) / "models" / "assets"
    robot = root / "robots" / "baxter" / "robot.xml"
    if not robot.is_file():
        raise FileNotFoundError(f"the robosuite wheel has no Baxter model at {robot}")
    return root


def base_spec(*, table: bool = True):
    """``MjSpec`` of Baxter, the right gripper, a floor, a table and a light.

    Baxter's torque motors are removed (the arm is driven kinematically).  Collision geoms of the
    robot keep robosuite's groups (0: collision primitives, 1: visual meshes).
    """
    import mujoco

    root = assets_dir()
    spec = mujoco.MjSpec.from_file(str(root / "robots" / "baxter" / "robot.xml"))
    gripper = mujoco.MjSpec.from_file(str(root / "grippers" / "rethink_gripper.xml"))
    spec.modelname = "baxter_scene"
    for actuator in list(spec.actuators):
        spec.delete(actuator)
    for actuator in list(gripper.actuators):
        gripper.delete(actuator)
    frame = spec.body("right_hand").add_frame()
    frame.attach_body(gripper.worldbody.first_body(), GRIPPER_PREFIX, "")
    world = spec.worldbody
    floor_z = TABLE_TOP - 0.75
    world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2.5, 2.5, 0.05],
                   pos=[0.5, -0.3, floor_z], rgba=[0.88, 0.88, 0.86, 1], contype=0,
                   conaffinity=0, group=2)
    if table:
        hx, hy = TABLE_HALF
        world.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX,
                       size=[hx, hy, (TABLE_TOP - floor_z) / 2],
                       pos=[TABLE_CENTRE[0], TABLE_CENTRE[1], (TABLE_TOP + floor_z) / 2],
                       rgba=[0.62, 0.47, 0.33, 1], contype=1, conaffinity=1, group=2)
    world.add_light(pos=[0.8, -0.4, 2.2], dir=[0, 0, -1], diffuse=[0.7, 0.7, 0.7],
                    castshadow=False)
    world.add_light(pos=[-0.5, -1.5, 1.5], dir=[0.6, 0.6, -0.6], diffuse=[0.4, 0.4, 0.4],
                    castshadow=False)
    return spec


def _check_gripper(gripper) -> float:
    try:
        g = float(gripper)
    except (TypeError, ValueError):
        raise TypeError(f"gripper must be a number in [0, 1], got {gripper!r}") from None
    if not np.isfinite(g):
        raise ValueError(f"gripper must be a finite number in [0, 1], got {gripper}")
    # a learned gripper command may overshoot a little: the fingers stop at their travel limits
    return min(max(g, 0.0), 1.0)


@dataclass
class IKResult:
    """Joint vectors found by :meth:`Baxter.ik_path` and how far each missed its target."""

    q: np.ndarray  # (T, 7)
    position_error: np.ndarray  # (T,) metres
    orientation_error: np.ndarray  # (T,) radians


def _as_poses(name: str, x, n_dims: int) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim == 1:
        a = a[None]
    if a.ndim != 2 or a.shape[1] != n_dims:
        raise ValueError(f"{name} must have shape ({n_dims},) or (T, {n_dims}), got {np.shape(x)}")
    if a.shape[0] == 0:
        raise ValueError(f"{name} is empty")
    if not np.isfinite(a).all():
        raise ValueError(f"{name} contains NaN or inf")
    return a


def quat_normalise(quat, name: str = "quat") -> np.ndarray:
    """Unit quaternions ``(4,)`` or ``(T, 4)``; along a path each row takes the sign that gives
    a non-negative dot product with the row before (no sign flips; the first row is kept)."""
    q = np.asarray(quat, dtype=float)
    if q.ndim not in (1, 2) or q.shape[-1] != 4:
        raise ValueError(f"{name} must have shape (4,) or (T, 4), got {q.shape}")
    if not np.isfinite(q).all():
        raise ValueError(f"{name} contains NaN or inf")
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    if (norm < 1e-9).any():
        raise ValueError(f"{name} has a zero-length quaternion")
    q = q / norm
    if q.ndim == 2 and len(q) > 1:
        # flip[t] = -1 where row t points away from row t-1; the running product of the flips
        # gives each row the sign that keeps the whole path continuous
        flip = np.where(np.sum(q[1:] * q[:-1], axis=1) < 0, -1.0, 1.0)
        q = q * np.concatenate([[1.0], np.cumprod(flip)])[:, None]
    return q


def quat_angle(a, b) -> np.ndarray:
    """Rotation angle (radians) between unit quaternions ``a`` and ``b`` (broadcast)."""
    dot = np.abs(np.sum(np.asarray(a, float) * np.asarray(b, float), axis=-1))
    return 2.0 * np.arccos(np.clip(dot, -1.0, 1.0))


class Baxter:
    """A compiled Baxter scene: kinematics, inverse kinematics, contacts and rendering.

    Parameters
    ----------
    spec
        An ``MjSpec`` from :func:`base_spec` with the chapter's objects added (not yet compiled),
        or ``None`` for the bare table scene.
    """

    def __init__(self, spec=None):
        import mujoco

        self.spec = base_spec() if spec is None else spec
        self.model = self.spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.arm_qpos = np.array([m.joint(n).qposadr[0] for n in ARM_JOINTS])
        self.arm_dof = np.array([m.joint(n).dofadr[0] for n in ARM_JOINTS])
        self.left_qpos = np.array([m.joint(n).qposadr[0] for n in LEFT_JOINTS])
        self.finger_qpos = np.array([m.joint(n).qposadr[0] for n in FINGER_JOINTS])
        self.lower = m.jnt_range[[m.joint(n).id for n in ARM_JOINTS], 0].copy()
        self.upper = m.jnt_range[[m.joint(n).id for n in ARM_JOINTS], 1].copy()
        self.site_id = m.site(GRIP_SITE).id
        bodies = {m.body(n).id for n in (
            "right_upper_shoulder", "right_lower_shoulder", "right_upper_elbow",
            "right_lower_elbow", "right_upper_forearm", "right_lower_forearm", "right_wrist",
            "right_hand")}
        bodies |= {i for i in range(m.nbody) if m.body(i).name.startswith(GRIPPER_PREFIX)}
        #: Geoms that belong to the right arm and the gripper (collision checks use these).
        self.arm_geoms = np.array([g for g in range(m.ngeom) if int(m.geom_bodyid[g]) in bodies])
        self._ik = None

    # ----------------------------------------------------------------- configuration
    def qpos(self, q=None, gripper: float = 1.0) -> np.ndarray:
        """A full ``qpos`` with right-arm joints ``q`` (default :data:`Q_READY`), the left arm
        parked and the gripper open (``gripper = 1``) or closed (``0``); a command outside
        [0, 1] stops at the fingers' travel limits, NaN is refused."""
        full = self.model.qpos0.copy()
        full[self.arm_qpos] = Q_READY if q is None else _as_poses("q", q, len(ARM_JOINTS))[0]
        full[self.left_qpos] = LEFT_PARK
        g = _check_gripper(gripper)
        left = FINGER_CLOSED + g * (FINGER_OPEN - FINGER_CLOSED)
        full[self.finger_qpos] = [left, -left]
        return full

    def qpos_path(self, q, gripper=None) -> np.ndarray:
        """``(T, nq)`` full joint positions for a right-arm path ``q`` ``(T, 7)``."""
        q = _as_poses("q", q, len(ARM_JOINTS))
        if gripper is None:
            g = np.ones(len(q))
        else:
            g = np.asarray(gripper, float)
            if g.ndim > 1 or (g.ndim == 1 and len(g) != len(q)):
                raise ValueError(f"gripper must be a number or have shape ({len(q)},), "
                                 f"got {g.shape}")
            g = np.broadcast_to(g, (len(q),))
        out = np.empty((len(q), self.model.nq))
        for t in range(len(q)):
            out[t] = self.qpos(q[t], g[t])
        return out

    # ----------------------------------------------------------------- kinematics
    def fk(self, q, reference=None) -> np.ndarray:
        """7-D pose ``[x, y, z, qw, qx, qy, qz]`` of the grip site for right-arm joints ``q``.

        ``q`` and ``-q`` are the same rotation; pass a ``reference`` quaternion (e.g.
        :data:`QUAT_DOWN`) to get the sign that agrees with it, as a learned model needs."""
        return self.fk_many(q, reference)[0]

    def fk_many(self, q, reference=None) -> np.ndarray:
        """``(T, 7)`` grip-site poses for ``(T, 7)`` joint vectors; the quaternions are
        sign-continuous along the path, and with a ``reference`` quaternion the path's sign is
        the one whose first row agrees with it."""
        import mujoco

        q = _as_poses("q", q, len(ARM_JOINTS))
        out = np.empty((len(q), 7))
        d = self.data
        for t in range(len(q)):
            d.qpos[:] = self.qpos(q[t])
            mujoco.mj_kinematics(self.model, d)
            out[t, :3] = d.site_xpos[self.site_id]
            mujoco.mju_mat2Quat(out[t, 3:], d.site_xmat[self.site_id])
        out[:, 3:] = quat_normalise(out[:, 3:])
        if reference is not None:
            ref = quat_normalise(reference, "reference")
            if ref.shape != (4,):
                raise ValueError(f"reference must be one quaternion (4,), got {ref.shape}")
            if out[0, 3:] @ ref < 0:
                out[:, 3:] *= -1.0
        return out

    def _ik_parts(self):
        if self._ik is None:
            import mink

            cfg = mink.Configuration(self.model)
            task = mink.FrameTask(GRIP_SITE, "site", position_cost=1.0, orientation_cost=0.3,
                                  lm_damping=1e-3)
            # Only the right arm moves: freeze the left arm and the fingers.
            frozen = [int(self.model.joint(n).dofadr[0]) for n in LEFT_JOINTS + FINGER_JOINTS]
            posture = mink.PostureTask(self.model, cost=1e-3)
            self._ik = (mink, cfg, task, posture,
                        [mink.ConfigurationLimit(self.model)],
                        [mink.DofFreezingTask(self.model, dof_indices=frozen)])
        return self._ik

    def ik(self, pose, q0=None, *, iters: int = 300, tol_pos: float = 1e-4,
           tol_rot: float = 1e-3) -> tuple[np.ndarray, float, float]:
        """Joints reaching the 7-D ``pose`` from seed ``q0`` within ``iters`` differential-IK
        steps; returns ``(q, pos_err, rot_err)``."""
        r = self.ik_path(pose, q0, iters=iters, first_iters=iters, tol_pos=tol_pos,
                         tol_rot=tol_rot)
        return r.q[0], float(r.position_error[0]), float(r.orientation_error[0])

    def ik_path(self, poses, q0=None, *, iters: int = 60, tol_pos: float = 1e-4,
                tol_rot: float = 1e-3, first_iters: int = 300) -> IKResult:
        """Inverse kinematics along a path of 7-D poses, each solve seeded with the previous one.

        ``poses`` is ``(T, 7)`` (position, quaternion ``w, x, y, z``; quaternions are normalised);
        ``q0`` the seed of the first pose (default :data:`Q_READY`).  Each pose gets up to
        ``iters`` differential-IK steps (``first_iters`` for the first), stopping once within
        ``tol_pos`` metres and ``tol_rot`` radians.  Joint limits always hold; an unreachable
        pose shows up as a large error in the result rather than an exception.
        """
        poses = _as_poses("poses", poses, 7)
        for name, value in (("iters", iters), ("first_iters", first_iters)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise TypeError(f"{name} must be an int, got {type(value).__name__}")
            if value < 1:
                raise ValueError(f"{name} must be >= 1, got {value}")
        for name, value in (("tol_pos", tol_pos), ("tol_rot", tol_rot)):
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value}")
        quats = quat_normalise(poses[:, 3:], "poses[:, 3:]")
        mink, cfg, task, posture, limits, constraints = self._ik_parts()
        q = Q_READY if q0 is None else _as_poses("q0", q0, len(ARM_JOINTS))[0]
        full = self.qpos(q)
        cfg.update(full)
        posture.set_target(full)
        out = np.empty((len(poses), 7))
        perr = np.empty(len(poses))
        rerr = np.empty(len(poses))
        dt = 0.05
        for t in range(len(poses)):
            target = mink.SE3.from_rotation_and_translation(
                mink.SO3(wxyz=quats[t]), poses[t, :3])
            task.set_target(target)
            for _ in range(first_iters if t == 0 else iters):
                vel = mink.solve_ik(cfg, [task, posture], dt, "daqp", damping=1e-6,
                                    limits=limits, constraints=constraints)
                cfg.integrate_inplace(vel, dt)
                err = task.compute_error(cfg)
                if np.linalg.norm(err[:3]) < tol_pos and np.linalg.norm(err[3:]) < tol_rot:
                    break
            q_now = cfg.q[self.arm_qpos]
            out[t] = q_now
            reached = self.fk(q_now)
            perr[t] = np.linalg.norm(reached[:3] - poses[t, :3])
            rerr[t] = quat_angle(reached[3:], quats[t])
            cfg.update(self.qpos(q_now))
        return IKResult(out, perr, rerr)

    # ----------------------------------------------------------------- contacts
    def geom_ids(self, names) -> np.ndarray:
        """Geom ids for geom names (a clear error on an unknown name)."""
        if isinstance(names, str):
            raise TypeError(f"obstacles must be a list of geom names, got the string {names!r} "
                            f"(write [{names!r}])")
        ids = []
        for n in names:
            try:
                ids.append(self.model.geom(n).id)
            except KeyError:
                raise ValueError(f"no geom named {n!r} in the scene") from None
        return np.array(ids, dtype=int)

    def contacts(self, q, obstacles, gripper=None) -> np.ndarray:
        """Per frame of a joint path ``q`` ``(T, 7)``: the deepest penetration (m, >= 0) between
        any arm/gripper geom and any geom in ``obstacles`` (names), from MuJoCo's collision
        detection; 0 where they do not touch."""
        import mujoco

        obst = set(self.geom_ids(obstacles).tolist())
        arm = set(self.arm_geoms.tolist())
        full = self.qpos_path(q, gripper)
        depth = np.zeros(len(full))
        d = self.data
        for t in range(len(full)):
            d.qpos[:] = full[t]
            mujoco.mj_forward(self.model, d)
            for c in d.contact[: d.ncon]:
                g1, g2 = int(c.geom1), int(c.geom2)
                if (g1 in obst and g2 in arm) or (g2 in obst and g1 in arm):
                    depth[t] = max(depth[t], -float(c.dist))
        return depth

    def collisions(self, q, obstacles, gripper=None) -> np.ndarray:
        """Boolean per frame: does the arm touch any of ``obstacles``?"""
        return self.contacts(q, obstacles, gripper) > 0.0

    # ----------------------------------------------------------------- rendering
    def render(self, qpos=None, *, camera=None, width: int = 320, height: int = 240,
               hide_groups=()) -> np.ndarray:
        """``(height, width, 3)`` uint8 image from ``camera`` (a camera name, or a free camera
        looking at the table) of full joint positions ``qpos`` (default: :meth:`qpos`).
        ``hide_groups`` lists geom groups not to draw (e.g. 1 hides the robot's meshes)."""
        import mujoco

        d = self.data
        if qpos is None:
            full = self.qpos()
        else:
            full = np.asarray(qpos, float)
            if full.shape != (self.model.nq,):
                raise ValueError(f"qpos must have shape ({self.model.nq},) (a full joint "
                                 f"vector, see Baxter.qpos), got {full.shape}")
            if not np.isfinite(full).all():
                raise ValueError("qpos contains NaN or inf")
        d.qpos[:] = full
        mujoco.mj_forward(self.model, d)
        option = mujoco.MjvOption()
        for g in hide_groups:
            option.geomgroup[int(g)] = 0
        with mujoco.Renderer(self.model, height=height, width=width) as renderer:
            if camera is None:
                cam = mujoco.MjvCamera()
                cam.lookat[:] = [TABLE_CENTRE[0] - 0.1, TABLE_CENTRE[1], TABLE_TOP]
                cam.distance, cam.azimuth, cam.elevation = 2.2, 200.0, -30.0
                renderer.update_scene(d, camera=cam, scene_option=option)
            else:
                renderer.update_scene(d, camera=camera, scene_option=option)
            return renderer.render().copy()


@functools.lru_cache(maxsize=1)
def bare() -> Baxter:
    """A shared Baxter with only the table (for kinematics that need no objects)."""
    return Baxter()
