"""Pick-and-place with camera features and online expert switching on a simulated Baxter.

Thesis Section 4.4.5.2 (Figures 4.13-4.16): Baxter picks a wine glass from the table and puts it
on a dish rack.  A glass can be grasped at the **rim** (then it is hung, right side up, on the
side of the rack: *Hang #1*, *Hang #2*) or at the **stem** (then it is turned upside down and put
on top: *Put #1*, *Put #2*).  Which behaviour was taught depends on which places are occupied
(four scenarios, :data:`SCENARIOS`).  A CNEP with four experts is trained on 40 demonstrations of
``SM(t) = [camera features(t), end-effector pose(t), gripper(t)]`` and then runs as an online
controller: at every step it is conditioned on the current observation, so when the scene
changes the gate can hand the task to another expert (the experts also get the glass-crop
features of the run's first frame as task parameters: :data:`RECIPE`, :func:`train_cnep`).

What this module holds (the notebook ``04d_baxter_pick_place`` walks through it):

- the scene (:func:`scene_spec`, :func:`scene`): :mod:`lfdbook.sim.baxter`'s robot and table, a
  glass made of three cylinders on a free joint, a rack with two hooks, three "occupier" glasses
  that sit on a place or are parked out of view, and a fixed top camera;
- pose algebra on 7-D poses ``[x, y, z, qw, qx, qy, qz]`` (:func:`pose_mul`, :func:`pose_inv`);
- the kinematic grasp (:class:`GlassSim`): when the gripper closes within a tolerance of the rim
  or the stem, the glass follows the gripper rigidly; when it opens the glass stays (or, let go
  upside down just above the rack, drops onto it: :func:`settle`); :func:`placement` judges
  where it ended;
- scripted demonstrations (:func:`demonstrate`, :func:`demonstrations`) executed through IK;
- collision checks (:func:`penetrations`): MuJoCo's own contacts of arm, gripper and glass with
  the table, the rack, the hooks and the occupiers; a run with a penetration beyond
  :data:`CONTACT_TOL` fails;
- camera features (:class:`PCAFeatures`): PCA of two crops of rendered top-camera images
  (:func:`camera_view`: the glass's corner of the table and the rack), the stand-in for the
  thesis' MobileNet-v2 features;
- the CNEP training (:func:`train_cnep`, :data:`RECIPE`; with restarts chosen by the gate's
  :func:`lfdbook.models.cnep.gate_information`, no labels used), the expert-to-scenario map
  (:func:`expert_map`) and the online controller (:func:`run_online`) with scene changes during
  a run (:func:`random_switch_schedule`, :func:`switch_latencies`).

Everything is kinematic: the arm follows its IK solutions exactly and nothing is simulated
with ``mj_step``.
"""

from __future__ import annotations

import functools
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lfdbook import paths
from lfdbook.sim import baxter
from lfdbook.sim.baxter import QUAT_DOWN, TABLE_TOP
from lfdbook.validation import check_choice, check_instance

# ----------------------------------------------------------------------------- geometry
#: The glass (its body frame is the centre of the foot's underside, z along the stem).
FOOT_R, FOOT_H = 0.035, 0.008
STEM_R, STEM_H = 0.006, 0.07
BOWL_R, BOWL_H = 0.04, 0.08
GLASS_H = FOOT_H + STEM_H + BOWL_H  # the rim's height above the foot
#: Nominal glass position on the table (x, y) and the half-width of its random offsets.
GLASS_XY = (0.62, -0.72)
GLASS_JITTER = 0.035
#: The rack: a box on the table; hooks stick out of its face towards the robot (-x).
RACK_CENTRE = (0.80, -0.30)
RACK_HALF = (0.05, 0.16)
RACK_TOP = TABLE_TOP + 0.24
RACK_FACE_X = RACK_CENTRE[0] - RACK_HALF[0]
HOOK_Z = RACK_TOP - 0.02
PLACE_Y = {"1": -0.40, "2": -0.20}
#: How far a hook sticks out of the rack's face (short enough that the opening fingers, at the
#: near side of a hanging glass's rim, stay clear of it).
HOOK_LEN = 0.03
#: A glass upside down (180 degrees about x).
QUAT_FLIP = np.array([0.0, 1.0, 0.0, 0.0])
QUAT_UP = np.array([1.0, 0.0, 0.0, 0.0])

PLACES = ("Hang #1", "Hang #2", "Put #1", "Put #2")
N_OCCUPIERS = 3
#: Where a parked occupier waits: inside the (opaque) table, out of every view.
PARK_XY = ((0.55, -0.9), (0.65, -0.9), (0.75, -0.9))
PARK_Z = TABLE_TOP - 0.4


#: How far a hung glass's bowl stays off the rack's face (m): the rim's far side sits this far
#: out on its hook (of :data:`HOOK_LEN`), so that a glass held a few millimetres off its
#: demonstrated grip does not scrape the rack when it is hung.
HANG_GAP = 0.012


def place_pose(place: str) -> np.ndarray:
    """The glass's 7-D pose when it sits on ``place`` (right side up on a hook, upside down on
    top of the rack)."""
    check_choice("place", place, PLACES)
    kind, num = place.split(" #")
    y = PLACE_Y[num]
    if kind == "Hang":
        # the rim's far side rests on the hook: the bowl hangs in front of the rack's face
        x = RACK_FACE_X - BOWL_R - HANG_GAP
        z = HOOK_Z - 0.004 - GLASS_H + 0.01
        return np.r_[x, y, z, QUAT_UP]
    return np.r_[RACK_CENTRE[0], y, RACK_TOP + GLASS_H, QUAT_FLIP]


def place_kind(place: str) -> str:
    """``"hang"`` or ``"put"``."""
    check_choice("place", place, PLACES)
    return "hang" if place.startswith("Hang") else "put"


@dataclass(frozen=True)
class Scenario:
    """Which places are occupied, and what the demonstrator does then."""

    name: str
    occupied: tuple[str, ...]
    grasp: str  # "rim" or "stem"
    place: str


#: The four taught scenarios (the first three as in the thesis; the fourth is ours).
SCENARIOS = (
    Scenario("rack empty", (), "rim", "Hang #1"),
    Scenario("Hang #1 occupied", ("Hang #1",), "stem", "Put #1"),
    Scenario("Hang #1 + Put #1 occupied", ("Hang #1", "Put #1"), "rim", "Hang #2"),
    Scenario("Hang #1, #2 + Put #1 occupied", ("Hang #1", "Hang #2", "Put #1"), "stem", "Put #2"),
)


def check_scenario(scenario) -> int:
    """A scenario index 0..3 (an int, not a bool)."""
    if isinstance(scenario, bool) or not isinstance(scenario, int | np.integer):
        raise TypeError(f"scenario must be an integer 0..3, got {scenario!r}")
    if not 0 <= int(scenario) < len(SCENARIOS):
        raise ValueError(f"scenario must lie in 0..{len(SCENARIOS) - 1}, got {scenario}")
    return int(scenario)


# ----------------------------------------------------------------------------- pose algebra
def quat_mul(a, b) -> np.ndarray:
    """Hamilton product of ``w, x, y, z`` quaternions (broadcast over leading axes)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def quat_conj(q) -> np.ndarray:
    q = np.asarray(q, float)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_rotate(q, v) -> np.ndarray:
    """Rotate vectors ``v`` (..., 3) by unit quaternions ``q`` (..., 4)."""
    v = np.asarray(v, float)
    qv = np.concatenate([np.zeros(v.shape[:-1] + (1,)), v], axis=-1)
    return quat_mul(quat_mul(q, qv), quat_conj(q))[..., 1:]


def axis_angle_quat(axis, angle: float) -> np.ndarray:
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.r_[np.cos(angle / 2), np.sin(angle / 2) * axis]


def pose_mul(a, b) -> np.ndarray:
    """Compose 7-D poses: ``a * b`` (``b`` expressed in ``a``'s frame)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    pos = a[..., :3] + quat_rotate(a[..., 3:], b[..., :3])
    return np.concatenate([pos, quat_mul(a[..., 3:], b[..., 3:])], axis=-1)


def pose_inv(a) -> np.ndarray:
    a = np.asarray(a, float)
    qi = quat_conj(a[..., 3:])
    return np.concatenate([-quat_rotate(qi, a[..., :3]), qi], axis=-1)


def slerp(q0, q1, s) -> np.ndarray:
    """Spherical interpolation from ``q0`` to ``q1`` at fractions ``s`` (shortest way)."""
    q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
    if q0 @ q1 < 0:
        q1 = -q1
    dot = float(np.clip(q0 @ q1, -1.0, 1.0))
    s = np.asarray(s, float)[..., None]
    if dot > 0.9995:
        out = q0 + s * (q1 - q0)
    else:
        th = np.arccos(dot)
        out = (np.sin((1 - s) * th) * q0 + np.sin(s * th) * q1) / np.sin(th)
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


#: The gripper pointing along world +x (horizontal), from the straight-down gripper.
QUAT_SIDE = quat_mul(axis_angle_quat([0, 1, 0], -np.pi / 2), QUAT_DOWN)
#: The stem grasp's orientation: from the side, tilted down by :data:`STEM_TILT` so that the
#: wrist stays above the table (horizontal, it dipped 17 mm into it).
STEM_TILT = np.deg2rad(20.0)
QUAT_STEM = quat_mul(axis_angle_quat([0, 1, 0], -np.pi / 2 + STEM_TILT), QUAT_DOWN)
#: The carried glass's centre passes this x on its way to the rack, in front of the hooks, so
#: that it never sweeps through a hanging occupier; it turns towards the rack at the target's y.
CARRY_X = 0.565
#: Grip-site pose in the glass frame for each grasp (rim: from above at the near side of the
#: rim, fingers across the wall; stem: from the side, fingers around the stem).
GRASPS = {
    "rim": np.r_[-BOWL_R, 0.0, GLASS_H - 0.012,
                 quat_mul(QUAT_DOWN, axis_angle_quat([0, 0, 1], np.pi / 2))],
    "stem": np.r_[0.0, 0.0, FOOT_H + 0.6 * STEM_H, QUAT_STEM],
}
#: Approach direction in the gripper frame (the tool's z axis): back off along -z.
APPROACH = 0.09
#: How far (m, in x and y; half in z) a demonstration's pre-grasp point may lie off the line of
#: approach, so that the last part of every approach is a correction towards the glass.
PRE_JITTER = 0.03


# ----------------------------------------------------------------------------- the scene
CAMERA = "top"
#: Top-camera image size the features are cut from (the camera sees the whole table).
IMAGE_W, IMAGE_H = 192, 144
#: The two regions of that image the features look at, (row0, row1, col0, col1) in pixels:
#: the table around the glass's start (every start position, with a margin: 22 cm square) and
#: the rack with its four places.  A glass covers only a few pixels of the whole image, so a PCA
#: of the whole image spends its components on the glass's flight across the table; cut out,
#: where the glass stands decides the first region and which places are taken the second.
CROP_GLASS = (26, 54, 95, 123)
CROP_RACK = (62, 126, 74, 110)
#: Geom groups hidden in the camera image: the robot's collision primitives (0) and meshes (1).
#: The arm's pose is already in SM(t); hiding it keeps the arm from covering the rack and makes
#: the image describe the scene (glass, rack, occupiers) only.
CAMERA_HIDE = (0, 1)


def view_regions() -> tuple[tuple[int, int, int, int], ...]:
    """Where :func:`camera_view` puts the two crops in its canvas: the feature regions for
    :class:`PCAFeatures` (``regions=view_regions()``)."""
    gh, gw = CROP_GLASS[1] - CROP_GLASS[0], CROP_GLASS[3] - CROP_GLASS[2]
    rh, rw = CROP_RACK[1] - CROP_RACK[0], CROP_RACK[3] - CROP_RACK[2]
    return ((0, gh, 0, gw), (0, rh, gw, gw + rw))


def camera_view(images) -> np.ndarray:
    """The feature view of top-camera images ``(..., IMAGE_H, IMAGE_W, 3)``: the glass crop and
    the rack crop side by side on one canvas (unused pixels 0), ``(..., H', W', 3)`` uint8."""
    a = np.asarray(images)
    if a.shape[-3:] != (IMAGE_H, IMAGE_W, 3):
        raise ValueError(f"images must end in ({IMAGE_H}, {IMAGE_W}, 3), got {a.shape}")
    (g, r) = view_regions()
    out = np.zeros(a.shape[:-3] + (max(g[1], r[1]), r[3], 3), np.uint8)
    out[..., g[0]:g[1], g[2]:g[3], :] = a[..., CROP_GLASS[0]:CROP_GLASS[1],
                                          CROP_GLASS[2]:CROP_GLASS[3], :]
    out[..., r[0]:r[1], r[2]:r[3], :] = a[..., CROP_RACK[0]:CROP_RACK[1],
                                          CROP_RACK[2]:CROP_RACK[3], :]
    return out
GLASS_RGBA = (0.2, 0.45, 0.95, 1.0)
OCCUPIER_RGBA = (0.95, 0.55, 0.1, 1.0)


def _add_glass(world, name: str, pos, rgba):
    import mujoco

    body = world.add_body(name=name, pos=list(pos))
    body.add_freejoint(name=name + "_free")
    cyl = mujoco.mjtGeom.mjGEOM_CYLINDER
    for part, r, z0, h in (("foot", FOOT_R, 0.0, FOOT_H), ("stem", STEM_R, FOOT_H, STEM_H),
                           ("bowl", BOWL_R, FOOT_H + STEM_H, BOWL_H)):
        body.add_geom(name=f"{name}_{part}", type=cyl, size=[r, h / 2, 0],
                      pos=[0, 0, z0 + h / 2], rgba=list(rgba), contype=1, conaffinity=1,
                      group=2, mass=0.05)
    return body


def scene_spec():
    """``MjSpec``: Baxter and the table (:func:`lfdbook.sim.baxter.base_spec`), the glass, the rack
    with its hooks, :data:`N_OCCUPIERS` occupier glasses and the top camera."""
    import mujoco

    spec = baxter.base_spec()
    world = spec.worldbody
    box, cyl = mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CYLINDER
    h = (RACK_TOP - TABLE_TOP) / 2
    world.add_geom(name="rack", type=box, size=[RACK_HALF[0], RACK_HALF[1], h],
                   pos=[RACK_CENTRE[0], RACK_CENTRE[1], TABLE_TOP + h],
                   rgba=[0.35, 0.38, 0.42, 1], contype=1, conaffinity=1, group=2)
    for num, y in PLACE_Y.items():
        world.add_geom(name=f"hook{num}", type=cyl, size=[0.006, HOOK_LEN / 2, 0],
                       pos=[RACK_FACE_X - HOOK_LEN / 2, y, HOOK_Z],
                       quat=list(axis_angle_quat([0, 1, 0], np.pi / 2)),
                       rgba=[0.2, 0.2, 0.22, 1], contype=1, conaffinity=1, group=2)
        # a marker on top for each put place
        world.add_geom(name=f"put{num}_mark", type=cyl, size=[BOWL_R + 0.005, 0.001, 0],
                       pos=[RACK_CENTRE[0], y, RACK_TOP + 0.001], rgba=[0.8, 0.8, 0.8, 1],
                       contype=0, conaffinity=0, group=2)
    _add_glass(world, "glass", [GLASS_XY[0], GLASS_XY[1], TABLE_TOP], GLASS_RGBA)
    for i in range(N_OCCUPIERS):
        _add_glass(world, f"occupier{i}", [PARK_XY[i][0], PARK_XY[i][1], PARK_Z],
                   OCCUPIER_RGBA)
    world.add_camera(name=CAMERA, pos=[0.72, -0.47, 1.25], quat=[0, 0, 0, 1], fovy=42.0)
    return spec


class PickPlaceScene:
    """The compiled scene: a :class:`lfdbook.sim.baxter.Baxter` plus the glasses' qpos slots and a
    persistent offscreen renderer for the top camera."""

    def __init__(self):
        self.b = baxter.Baxter(scene_spec())
        m = self.b.model
        self.glass_adr = int(m.joint("glass_free").qposadr[0])
        self.occ_adr = [int(m.joint(f"occupier{i}_free").qposadr[0]) for i in range(N_OCCUPIERS)]
        self._renderer = None
        self._option = None

    # -- configuration -------------------------------------------------------------------
    def occupier_poses(self, occupied) -> np.ndarray:
        """``(N_OCCUPIERS, 7)`` occupier poses: on the ``occupied`` places in order, the rest
        parked."""
        occupied = tuple(occupied)
        for p in occupied:
            place_kind(p)
        if len(occupied) > N_OCCUPIERS or len(set(occupied)) != len(occupied):
            raise ValueError(f"occupied must list at most {N_OCCUPIERS} distinct places, "
                             f"got {occupied}")
        out = np.empty((N_OCCUPIERS, 7))
        for i in range(N_OCCUPIERS):
            out[i] = (place_pose(occupied[i]) if i < len(occupied)
                      else np.r_[PARK_XY[i][0], PARK_XY[i][1], PARK_Z, QUAT_UP])
        return out

    def full_qpos(self, q, gripper, glass_pose, occupied) -> np.ndarray:
        """``(T, nq)`` qpos for arm path ``q``, gripper, glass poses ``(T, 7)`` and the occupied
        places (one tuple for all frames, or one per frame)."""
        q = np.atleast_2d(np.asarray(q, float))
        glass_pose = np.atleast_2d(np.asarray(glass_pose, float))
        out = self.b.qpos_path(q, gripper)
        out[:, self.glass_adr:self.glass_adr + 7] = glass_pose
        per_frame = len(occupied) == len(q) and all(isinstance(o, tuple | list)
                                                    for o in occupied)
        cache = {}
        for t in range(len(q)):
            occ = tuple(occupied[t]) if per_frame else tuple(occupied)
            if occ not in cache:
                cache[occ] = self.occupier_poses(occ)
            for i, adr in enumerate(self.occ_adr):
                out[t, adr:adr + 7] = cache[occ][i]
        return out

    # -- camera --------------------------------------------------------------------------
    def render(self, qpos, width: int = IMAGE_W, height: int = IMAGE_H,
               hide_groups=None) -> np.ndarray:
        """Top-camera images ``(T, H, W, 3)`` uint8 for qpos ``(T, nq)`` (or one ``(nq,)``);
        ``hide_groups`` defaults to the module's :data:`CAMERA_HIDE` at call time."""
        import mujoco

        if hide_groups is None:
            hide_groups = CAMERA_HIDE
        qpos = np.asarray(qpos, float)
        single = qpos.ndim == 1
        qpos = np.atleast_2d(qpos)
        m, d = self.b.model, self.b.data
        key = (width, height, tuple(hide_groups))
        if self._renderer is None or self._renderer[0] != key:
            if self._renderer is not None:
                self._renderer[1].close()
            option = mujoco.MjvOption()
            for g in hide_groups:
                option.geomgroup[int(g)] = 0
            option.sitegroup[:] = 0  # the gripper's marker sites are not part of the scene
            self._renderer = (key, mujoco.Renderer(m, height=height, width=width), option)
        _, renderer, option = self._renderer
        out = np.empty((len(qpos), height, width, 3), np.uint8)
        for t in range(len(qpos)):
            d.qpos[:] = qpos[t]
            mujoco.mj_kinematics(m, d)
            mujoco.mj_camlight(m, d)  # cameras and lights are placed here, not in kinematics
            renderer.update_scene(d, camera=CAMERA, scene_option=option)
            out[t] = renderer.render()
        return out[0] if single else out


@functools.lru_cache(maxsize=1)
def scene() -> PickPlaceScene:
    """The compiled scene, one per process (compiling takes about a second)."""
    return PickPlaceScene()


# ----------------------------------------------------------------------------- the grasp
#: A closing gripper grasps when its grip site is this close to a grasp point (m, rad).
GRASP_TOL_POS, GRASP_TOL_ROT = 0.02, np.deg2rad(25.0)
#: A released glass is on a place when it is this close to the place's pose (m, rad between
#: the glass axes: the glass is symmetric about its stem).
PLACE_TOL_POS, PLACE_TOL_ROT = 0.03, np.deg2rad(20.0)


def _check_pose(name: str, pose) -> np.ndarray:
    p = np.asarray(pose, dtype=float)
    if p.shape != (7,):
        raise ValueError(f"{name} must be a 7-D pose [x, y, z, qw, qx, qy, qz], got shape "
                         f"{p.shape}")
    if not np.isfinite(p).all():
        raise ValueError(f"{name} contains NaN or inf")
    if abs(np.linalg.norm(p[3:]) - 1.0) > 1e-3:
        raise ValueError(f"{name}'s quaternion must have unit length, got {np.linalg.norm(p[3:])}")
    return p


def grasp_point(glass_pose, grasp: str) -> np.ndarray:
    """World pose the grip site must reach to take the glass at ``grasp`` (``"rim"``/``"stem"``)."""
    if grasp not in GRASPS:
        raise ValueError(f"grasp must be 'rim' or 'stem', got {grasp!r}")
    return pose_mul(_check_pose("glass_pose", glass_pose), GRASPS[grasp])


def which_grasp(glass_pose, grip_pose) -> str | None:
    """The grasp (``"rim"``/``"stem"``) whose point the grip site is within tolerance of."""
    grip_pose = _check_pose("grip_pose", grip_pose)
    for g in GRASPS:
        target = grasp_point(glass_pose, g)
        if (np.linalg.norm(target[:3] - grip_pose[:3]) < GRASP_TOL_POS
                and baxter.quat_angle(target[3:], grip_pose[3:]) < GRASP_TOL_ROT):
            return g
    return None


#: How far above the rack top a demonstrator lets go of a glass it puts upside down (m), and
#: the highest release from which a glass upside down over the rack settles onto it.  Lowered
#: the last millimetres kinematically, a glass held a few millimetres off its demonstrated grip
#: would be pressed into the rack (where a real, compliant arm would give way or the glass slip
#: in the fingers); let go just above it, it drops onto the rack instead.
RELEASE_DROP, SETTLE_MAX = 0.015, 0.03


def settle(glass_pose) -> np.ndarray:
    """Where a released glass comes to rest: a glass upside down (its axis within
    :data:`PLACE_TOL_ROT` of straight down) over the rack top and at most :data:`SETTLE_MAX`
    above it drops onto it and comes to rest on its rim, level (by the shortest rotation that
    points its axis straight down, so its heading is kept); anything else stays where it was
    let go (a hung glass rests on its hook, a glass on the table on its foot)."""
    p = _check_pose("glass_pose", glass_pose).copy()
    axis = glass_axis(p)
    upside_down = axis[2] < -np.cos(PLACE_TOL_ROT)
    over = (abs(p[0] - RACK_CENTRE[0]) <= RACK_HALF[0]
            and abs(p[1] - RACK_CENTRE[1]) <= RACK_HALF[1])
    height = p[2] - (RACK_TOP + GLASS_H)
    if upside_down and over and 0.0 < height <= SETTLE_MAX:
        p[2] -= height
        turn = np.cross(axis, [0.0, 0.0, -1.0])
        s = float(np.linalg.norm(turn))
        if s > 1e-12:  # the shortest rotation that points the axis straight down
            r = axis_angle_quat(turn / s, float(np.arctan2(s, -axis[2])))
            p[3:] = quat_mul(r, p[3:])
            p[3:] /= np.linalg.norm(p[3:])
    return p


class GlassSim:
    """The kinematic grasp: the glass follows a closed gripper that took it, else stays put.

    ``step(grip_pose, gripper)`` takes the grip site's pose and the gripper opening (1 open,
    0 closed; below 0.5 counts as closed).  When the gripper closes within
    (:data:`GRASP_TOL_POS`, :data:`GRASP_TOL_ROT`) of the rim or the stem, the glass's pose in
    the gripper frame at that moment is kept and the glass moves with the gripper; when the
    gripper opens the glass comes to rest where it was released (:func:`settle`: upside down
    just above the rack, it drops onto it).
    """

    def __init__(self, glass_pose):
        self.pose = _check_pose("glass_pose", glass_pose).copy()
        self.offset = None
        self.grasp: str | None = None
        self.closed = False
        self.events: list[tuple[str, str | None]] = []

    def step(self, grip_pose, gripper: float) -> np.ndarray:
        grip_pose = _check_pose("grip_pose", grip_pose)
        if not np.isfinite(gripper):
            raise ValueError(f"gripper must be a finite number, got {gripper}")
        closed = float(gripper) < 0.5
        if closed and not self.closed:
            g = which_grasp(self.pose, grip_pose)
            if g is not None:
                self.offset = pose_mul(pose_inv(grip_pose), self.pose)
                self.grasp = g
            self.events.append(("close", g))
        elif not closed and self.closed:
            if self.offset is not None:
                self.events.append(("release", None))
                self.pose = settle(self.pose)
            self.offset = None
        self.closed = closed
        if self.offset is not None:
            self.pose = pose_mul(grip_pose, self.offset)
        return self.pose.copy()

    @property
    def held(self) -> bool:
        return self.offset is not None


def glass_axis(pose) -> np.ndarray:
    return quat_rotate(np.asarray(pose, float)[..., 3:], [0.0, 0.0, 1.0])


def placement(glass_pose) -> str | None:
    """The place whose pose the glass is within (:data:`PLACE_TOL_POS`, :data:`PLACE_TOL_ROT`)
    of, or ``None``."""
    glass_pose = _check_pose("glass_pose", glass_pose)
    for p in PLACES:
        target = place_pose(p)
        ang = np.arccos(np.clip(glass_axis(glass_pose) @ glass_axis(target), -1.0, 1.0))
        if np.linalg.norm(glass_pose[:3] - target[:3]) < PLACE_TOL_POS and ang < PLACE_TOL_ROT:
            return p
    return None


def placement_success(glass_pose, released: bool, target: str, occupied) -> bool:
    """The glass was let go on ``target`` and ``target`` was free."""
    place_kind(target)
    return bool(released) and placement(glass_pose) == target and target not in tuple(occupied)


# ----------------------------------------------------------------------------- penetrations
#: Penetration (m) that still counts as touching: resting contacts (a foot on the table, a rim on
#: the rack) have distance 0 up to round-off, and the fingers' closing (modelled kinematically)
#: may press a little into what they touch.  Anything deeper is a collision.
CONTACT_TOL = 0.003
#: What a run may not pass through: the table, the rack, the hooks and the occupier glasses.
SCENE_GEOMS = ("table", "rack", "hook1", "hook2")


def _glass_geoms(name: str) -> tuple[str, ...]:
    return tuple(f"{name}_{part}" for part in ("foot", "stem", "bowl"))


def penetrations(ep) -> dict:
    """MuJoCo's own contacts along an episode (one ``mj_forward`` per frame; nothing moves by
    itself): the deepest penetration per frame ``(T,)`` of

    * ``"arm"``: the right arm's and gripper's collision geoms into the table, the rack, the
      hooks or an occupier glass;
    * ``"glass"``: the glass (foot, stem, bowl) into the table, the rack, the hooks or an
      occupier glass.  One contact is intended and left out: the hook of the hang place the
      glass is on or being hung on enters its bowl (the bowl is modelled as a solid cylinder; a
      real one is hollow and hangs by its rim on the hook).

    Returns ``{"arm": (T,), "glass": (T,), "max": float, "worst": {kind: {"depth", "step",
    "pair"}}}`` (the deepest pair of each kind over the episode; pair ``None`` when nothing
    penetrates).  The fingers touching
    the held glass are not counted (the grasp is kinematic).
    """
    import mujoco

    s = scene()
    m, d = s.b.model, s.b.data
    arm = set(s.b.arm_geoms.tolist())
    glass = {m.geom(n).id for n in _glass_geoms("glass")}
    bowl = m.geom("glass_bowl").id
    fixed = {m.geom(n).id for n in SCENE_GEOMS}
    occ_all = {m.geom(n).id for i in range(N_OCCUPIERS) for n in _glass_geoms(f"occupier{i}")}
    hooks = {num: m.geom(f"hook{num}").id for num in PLACE_Y}
    qpos = ep.qpos()
    n = len(qpos)
    out = {"arm": np.zeros(n), "glass": np.zeros(n)}
    worst = {"arm": (0.0, -1, None), "glass": (0.0, -1, None)}
    for t in range(n):
        d.qpos[:] = qpos[t]
        mujoco.mj_forward(m, d)
        # the hook whose hang place the glass is at (x, y within 3 cm of it) is the intended one
        gx, gy = d.geom_xpos[bowl][:2]
        ok_hook = {hooks[num] for num, y in PLACE_Y.items()
                   if abs(gy - y) < 0.05 and abs(gx - (RACK_FACE_X - BOWL_R)) < 0.06}
        for c in d.contact[: d.ncon]:
            g1, g2 = int(c.geom1), int(c.geom2)
            depth = -float(c.dist)
            if depth <= 0:
                continue
            for a, b in ((g1, g2), (g2, g1)):
                if a in arm and (b in fixed or b in occ_all):
                    kind = "arm"
                elif a in glass and (b in fixed or b in occ_all):
                    if a == bowl and b in ok_hook:
                        continue
                    kind = "glass"
                else:
                    continue
                out[kind][t] = max(out[kind][t], depth)
                if depth > worst[kind][0]:
                    worst[kind] = (depth, t, (m.geom(a).name, m.geom(b).name))
    out["max"] = float(max(out["arm"].max(initial=0.0), out["glass"].max(initial=0.0)))
    out["worst"] = {k: {"depth": float(v[0]), "step": int(v[1]), "pair": v[2]}
                    for k, v in worst.items()}
    return out


# ----------------------------------------------------------------------------- demonstrations
#: Steps per demonstration and its duration (s).
N_STEPS = 100
DURATION = 10.0
#: Where every run starts: the gripper pointing down above the table.
HOME = np.r_[0.50, -0.55, 0.05, QUAT_DOWN]


def _min_jerk(s):
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


def _offset_back(pose, d: float) -> np.ndarray:
    """The pose moved by ``d`` metres back along the tool's approach axis (its -z)."""
    return pose_mul(pose, np.r_[0.0, 0.0, -d, QUAT_UP])


def keyframes(scenario: int, glass_pose, rng: np.random.Generator | None = None):
    """Times, grip-site poses and gripper openings of a scripted demonstration's via points.

    The demonstrator's variation (when ``rng`` is given): start position +-1.5 cm, via-point
    timing +-0.015, approach distance +-1 cm, pre-grasp point off the approach line by
    +-:data:`PRE_JITTER` (half that in z), lift height +-2 cm, carry and pre-place offsets
    +-1 cm.
    """
    sc = SCENARIOS[check_scenario(scenario)]
    glass_pose = _check_pose("glass_pose", glass_pose)
    u = (lambda a, n=None: rng.uniform(-a, a, n)) if rng is not None else (
        lambda a, n=None: np.zeros(n) if n else 0.0)
    home = HOME.copy()
    home[:3] += u(0.015, 3)
    grasp = grasp_point(glass_pose, sc.grasp)
    pre = _offset_back(grasp, APPROACH + u(0.01))
    # the pre-grasp point is off the approach line by up to PRE_JITTER: without it the pose
    # near the grasp is a perfect stand-in for the glass position in every demonstration, and a
    # network can follow its own pose instead of looking where the glass is
    pre[:3] += u(PRE_JITTER, 3) * [1.0, 1.0, 0.5]
    lift = grasp.copy()
    lift[2] += 0.12 + u(0.02)
    release = place_pose(sc.place)
    if place_kind(sc.place) == "put":  # let go just above the rack (see RELEASE_DROP)
        release[2] += RELEASE_DROP
    place = pose_mul(release, GRASPS[sc.grasp])
    preplace = place.copy()
    if place_kind(sc.place) == "hang":
        preplace[:3] += [-0.03 + u(0.01), u(0.01), 0.05 + u(0.01)]
    else:
        preplace[:3] += [u(0.01), u(0.01), 0.06 + u(0.01)]
    # the carry via point: the glass in front of the rack (x = CARRY_X) at the target's y,
    # for a put turned half-way over (90 degrees about x), the grip above lift and pre-place
    glass_mid = np.r_[CARRY_X + u(0.01), preplace[1] + u(0.01), 0.0,
                      axis_angle_quat([1, 0, 0], np.pi / 2) if sc.grasp == "stem" else QUAT_UP]
    mid = pose_mul(glass_mid, GRASPS[sc.grasp])
    mid[2] = max(lift[2], preplace[2]) + 0.03
    retreat = _offset_back(place, APPROACH)
    times = np.array([0.0, 0.20, 0.31, 0.37, 0.45, 0.60, 0.73, 0.81, 0.87, 1.0])
    times[1:-1] += u(0.015, len(times) - 2)
    poses = np.stack([home, pre, grasp, grasp, lift, mid, preplace, place, place, retreat])
    grip = np.array([1, 1, 1, 0, 0, 0, 0, 0, 1, 1], float)
    return times, poses, grip


def interpolate(times, poses, grip, n_steps: int = N_STEPS):
    """Minimum-jerk positions, slerped orientations and gripper between via points, sampled at
    ``n_steps`` evenly spaced times in [0, 1]; returns ``(t, poses (T, 7), gripper (T,))``."""
    t = np.linspace(0.0, 1.0, n_steps)
    out = np.empty((n_steps, 7))
    g = np.empty(n_steps)
    seg = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
    for i in range(n_steps):
        k = seg[i]
        s = _min_jerk((t[i] - times[k]) / (times[k + 1] - times[k]))
        out[i, :3] = (1 - s) * poses[k, :3] + s * poses[k + 1, :3]
        out[i, 3:] = slerp(poses[k, 3:], poses[k + 1, 3:], s)
        g[i] = (1 - s) * grip[k] + s * grip[k + 1]
    out[:, 3:] = baxter.quat_normalise(out[:, 3:])
    return t, out, g


@dataclass
class Episode:
    """One executed run: arm joints, grip-site poses, gripper, glass poses, the occupied places
    at every step, and the outcome."""

    scenario: int
    t: np.ndarray
    q: np.ndarray
    pose: np.ndarray
    gripper: np.ndarray
    glass: np.ndarray
    occupied: list
    target: str
    grasp: str | None
    final_place: str | None
    success: bool
    ik_error: float = 0.0
    experts: np.ndarray | None = None
    gates: np.ndarray | None = None
    scenarios: np.ndarray | None = None
    info: dict = field(default_factory=dict)

    def qpos(self) -> np.ndarray:
        return scene().full_qpos(self.q, self.gripper, self.glass, self.occupied)


def glass_start(xy=None) -> np.ndarray:
    x, y = GLASS_XY if xy is None else np.asarray(xy, float)
    return np.r_[x, y, TABLE_TOP, QUAT_UP]


def random_glass_xy(rng: np.random.Generator) -> np.ndarray:
    return np.asarray(GLASS_XY) + rng.uniform(-GLASS_JITTER, GLASS_JITTER, 2)


def home_q() -> np.ndarray:
    """Joints of :data:`HOME` (cached)."""
    return _home_q().copy()


@functools.lru_cache(maxsize=1)
def _home_q() -> np.ndarray:
    q, _, _ = scene().b.ik(HOME, baxter.Q_READY, iters=400)
    return q


def demonstrate(scenario: int, rng: np.random.Generator | None = None, glass_xy=None,
                n_steps: int = N_STEPS) -> Episode:
    """A scripted demonstration of ``scenario`` executed through IK, the glass simulated.

    ``rng`` adds the demonstrator's variation (see :func:`keyframes`); ``glass_xy`` defaults to
    a random position (with ``rng``) or the nominal one.
    """
    scenario = check_scenario(scenario)
    if isinstance(n_steps, bool) or not isinstance(n_steps, int) or n_steps < 20:
        raise ValueError(f"n_steps must be an integer >= 20, got {n_steps!r}")
    if glass_xy is None and rng is not None:
        glass_xy = random_glass_xy(rng)
    g0 = glass_start(glass_xy)
    times, kp, kg = keyframes(scenario, g0, rng)
    t, poses, grip = interpolate(times, kp, kg, n_steps)
    b = scene().b
    ik = b.ik_path(poses, home_q())
    reached = b.fk_many(ik.q)
    sim = GlassSim(g0)
    glass = np.stack([sim.step(reached[i], grip[i]) for i in range(n_steps)])
    sc = SCENARIOS[scenario]
    final = placement(glass[-1])
    placed = placement_success(glass[-1], not sim.held, sc.place, sc.occupied)
    ep = Episode(scenario, t, ik.q, reached, grip, glass, [sc.occupied] * n_steps, sc.place,
                 sim.grasp, final, placed, float(max(ik.position_error.max(), 0.0)),
                 info={"glass_xy": g0[:2].tolist(),
                       "rot_error": float(ik.orientation_error.max()), "placed": placed})
    _judge_contacts(ep)
    return ep


def _judge_contacts(ep: Episode) -> None:
    """Record :func:`penetrations` in ``ep.info`` and fail ``ep`` beyond :data:`CONTACT_TOL`."""
    pen = penetrations(ep)
    ep.info["penetration_mm"] = 1000.0 * pen["max"]
    ep.info["penetration_worst"] = pen["worst"]
    ep.info["collision_free"] = pen["max"] <= CONTACT_TOL
    ep.success = bool(ep.success and ep.info["collision_free"])


# ----------------------------------------------------------------------------- camera features
class PCAFeatures:
    """Image -> feature vector: principal components of rendered top-camera images, per tile.

    The stand-in for the thesis' MobileNet-v2 features (whose pretrained weights cannot be
    downloaded here).  The image is cut into a grid of ``tiles`` (rows, columns) and each tile
    gets its own PCA, fitted on the training demonstrations' images (pixels scaled to [0, 1]);
    the features are the tiles' ``n_components / n_tiles`` leading coordinates side by side.
    Tiling keeps small, local changes (an occupied place on the rack) from being outweighed by
    the large ones elsewhere (the moving glass), much as a convolutional feature map keeps
    where things are.  Seeded (randomised SVD): the same images and seed give the same features.
    """

    def __init__(self, n_components: int = 16, seed: int = 0, tiles=(1, 1), regions=None):
        if isinstance(n_components, bool) or not isinstance(n_components, int) or \
                n_components < 1:
            raise ValueError(f"n_components must be a positive integer, got {n_components!r}")
        tiles = tuple(int(v) for v in tiles)
        if len(tiles) != 2 or min(tiles) < 1:
            raise ValueError(f"tiles must be (rows, columns) >= 1, got {tiles}")
        if regions is not None:
            regions = tuple(tuple(int(v) for v in r) for r in regions)
            if not regions or any(len(r) != 4 or r[0] < 0 or r[2] < 0 or r[1] <= r[0]
                                  or r[3] <= r[2] for r in regions):
                raise ValueError(f"regions must be (row0, row1, col0, col1) boxes, got {regions}")
        self.regions = regions
        n_tiles = len(regions) if regions is not None else tiles[0] * tiles[1]
        if n_components % n_tiles:
            raise ValueError(f"n_components ({n_components}) must be a multiple of the number "
                             f"of tiles ({n_tiles})")
        self.n_components = n_components
        self.tiles = tiles
        self.seed = int(seed)
        self.shape = None
        self.means: list | None = None
        self.components: list | None = None
        self.explained = None

    @staticmethod
    def _images(images) -> np.ndarray:
        a = np.asarray(images)
        if a.ndim == 3:
            a = a[None]
        if a.ndim != 4 or a.shape[-1] != 3:
            raise ValueError(f"images must have shape (N, H, W, 3) or (H, W, 3), got {a.shape}")
        return a

    @property
    def n_tiles(self) -> int:
        return len(self.regions) if self.regions is not None else self.tiles[0] * self.tiles[1]

    def _tiles(self, a: np.ndarray) -> list[np.ndarray]:
        if self.regions is not None:
            if any(r[1] > a.shape[1] or r[3] > a.shape[2] for r in self.regions):
                raise ValueError(f"regions {self.regions} do not fit images {a.shape[1:3]}")
            return [a[:, r0:r1, c0:c1].reshape(len(a), -1).astype(np.float32) / 255.0
                    for r0, r1, c0, c1 in self.regions]
        rows = np.array_split(np.arange(a.shape[1]), self.tiles[0])
        cols = np.array_split(np.arange(a.shape[2]), self.tiles[1])
        return [a[:, r[0]:r[-1] + 1, c[0]:c[-1] + 1].reshape(len(a), -1).astype(np.float32)
                / 255.0 for r in rows for c in cols]

    def fit(self, images) -> PCAFeatures:
        import torch

        a = self._images(images)
        per = self.n_components // self.n_tiles
        if len(a) <= per:
            raise ValueError(f"PCA needs more than {per} images, got {len(a)}")
        self.shape = a.shape[1:]
        self.means, self.components, explained = [], [], []
        torch.manual_seed(self.seed)
        tiles = self._tiles(a)
        total = float(sum(((x - x.mean(axis=0)) ** 2).sum() for x in tiles))
        for x in tiles:
            mean = x.mean(axis=0)
            xc = torch.from_numpy(x - mean)
            _, s, v = torch.svd_lowrank(xc, q=per + 8, niter=6)
            comp = v[:, :per].T.numpy()
            # a fixed sign per component: its largest-magnitude pixel weight is positive
            sign = np.sign(comp[np.arange(per), np.abs(comp).argmax(axis=1)])
            self.means.append(mean)
            self.components.append(comp * sign[:, None])
            explained.append((s[:per].numpy() ** 2) / total)  # of all tiles' variance
        self.explained = np.concatenate(explained)
        return self

    def transform(self, images) -> np.ndarray:
        if self.components is None:
            raise RuntimeError("PCAFeatures.transform called before fit")
        a = self._images(images)
        if a.shape[1:] != self.shape:
            raise ValueError(f"images have shape {a.shape[1:]}, the PCA was fitted on "
                             f"{self.shape}")
        out = np.concatenate([(x - m) @ c.T for x, m, c in
                              zip(self._tiles(a), self.means, self.components, strict=True)],
                             axis=1)
        return out[0] if np.ndim(images) == 3 else out


# ----------------------------------------------------------------------------- the dataset
CACHE_DIR = paths.CACHE_DIR / "baxter_pick_place"


@dataclass
class PickPlaceData:
    """The demonstrations, their images, the fitted features and ``SM(t)`` per step."""

    episodes: list
    images: np.ndarray  # (n_demos, T, H', W', 3) uint8 feature views (camera_view)
    features: PCAFeatures
    sm: np.ndarray  # (n_demos, T, F + 8)
    labels: np.ndarray  # (n_demos,) scenario index
    wall_s: float

    @property
    def n_features(self) -> int:
        return self.features.n_components

    def demos(self):
        from lfdbook.data.demonstrations import Demonstrations

        return Demonstrations(self.sm, t=self.episodes[0].t, labels=self.labels)


def sm_vector(features, pose, gripper) -> np.ndarray:
    """``SM = [features, pose (7), gripper (1)]`` for one step or ``(T, .)`` steps."""
    f, p = np.atleast_2d(features), np.atleast_2d(pose)
    g = np.atleast_1d(np.asarray(gripper, float)).reshape(-1, 1)
    out = np.concatenate([f, p, g], axis=1)
    return out[0] if np.ndim(features) == 1 else out


def episode_images(ep: Episode) -> np.ndarray:
    """The feature view (:func:`camera_view`) of the top camera at every step of ``ep``."""
    return camera_view(scene().render(ep.qpos()))


def stratified_glass_xy(n: int, rng: np.random.Generator) -> np.ndarray:
    """``(n, 2)`` glass start positions that cover the square of random offsets: the 3 x 3 grid
    of its corners, edge midpoints and centre (each moved by up to 10 % of the half-width, in
    a random order) for the first nine, uniform after that."""
    grid = np.array([(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1)], float)
    grid = grid[rng.permutation(9)] * 0.9 * GLASS_JITTER
    grid += rng.uniform(-0.1 * GLASS_JITTER, 0.1 * GLASS_JITTER, grid.shape)
    extra = rng.uniform(-GLASS_JITTER, GLASS_JITTER, (max(n - 9, 0), 2))
    return np.asarray(GLASS_XY) + np.concatenate([grid, extra])[:n]


def pick_place_dataset(n_per_scenario: int = 10, n_steps: int = N_STEPS, n_components: int = 16,
                       data_seed: int = 0, *, tiles=(1, 1), regions="crops",
                       cache_dir=CACHE_DIR) -> PickPlaceData:
    """``n_per_scenario`` demonstrations of each scenario (randomised glass position and
    demonstrator variation), every one checked to succeed, their top-camera images, the PCA
    features fitted on them and ``SM(t)`` (the images are cached on disk under ``cache_dir``,
    keyed by a hash of every demonstration's full ``qpos``, the image size, the hidden geom
    groups, the camera and the crops).  ``regions="crops"`` (default) fits one PCA on the
    glass crop and one on the rack crop (:func:`view_regions`); ``None`` uses ``tiles``
    of the whole view."""
    if isinstance(n_per_scenario, bool) or not isinstance(n_per_scenario, int) or \
            n_per_scenario < 1:
        raise ValueError(f"n_per_scenario must be a positive integer, got {n_per_scenario!r}")
    from lfdbook.cache import data_digest, train_or_load

    start = time.perf_counter()
    rng = np.random.default_rng(data_seed)
    xy = [stratified_glass_xy(n_per_scenario, rng) for _ in SCENARIOS]
    episodes = [demonstrate(sc, rng, glass_xy=xy[sc][i], n_steps=n_steps)
                for i in range(n_per_scenario) for sc in range(len(SCENARIOS))]
    failed = [i for i, ep in enumerate(episodes) if not ep.success]
    if failed:
        raise RuntimeError(f"scripted demonstrations {failed} did not place the glass or "
                           f"collided")
    qpos = np.stack([ep.qpos() for ep in episodes])
    spec = {"qpos": data_digest(qpos),
            "size": [IMAGE_W, IMAGE_H], "hide": [int(g) for g in CAMERA_HIDE],
            "camera": CAMERA, "crops": [list(CROP_GLASS), list(CROP_RACK)]}
    images = train_or_load(
        "images", spec, lambda: np.stack([episode_images(ep) for ep in episodes]),
        save=lambda folder, im: np.savez_compressed(folder / "images.npz", images=im),
        load=lambda folder: np.load(folder / "images.npz")["images"],
        sources=["lfdbook.chapters.baxter_pick_place"], cache_dir=cache_dir)
    feats = PCAFeatures(n_components, seed=data_seed, tiles=tiles,
                        regions=view_regions() if regions == "crops" else regions)
    feats.fit(images.reshape(-1, *images.shape[2:]))
    sm = np.stack([sm_vector(feats.transform(images[i]), ep.pose, ep.gripper)
                   for i, ep in enumerate(episodes)])
    labels = np.array([ep.scenario for ep in episodes])
    return PickPlaceData(episodes, images, feats, sm, labels, time.perf_counter() - start)


# ----------------------------------------------------------------------------- CNEP
N_EXPERTS = 4


PHASES = ("linear", "linear+pe")
#: Size of the positional encoding of the step index (``phase="linear+pe"``).
PE_SIZE = 16
#: What the experts get as task parameters gamma besides the latent: nothing (``"none"``, the
#: thesis' CNEP) or the glass-crop features of the run's first camera frame (``"glass"``: where
#: the glass stood when the run began; see :func:`train_cnep`).
GAMMAS = ("none", "glass")
#: The training recipe the notebook uses (see :func:`train_cnep` and notebook 04d for why).
RECIPE = {"phase": "linear+pe", "n_max": 5, "feature_gain": 3.0, "gamma": "glass",
          "restarts": 3}
#: Candidate ``c`` of a training seed ``s`` (``restarts`` > 1) starts from seed
#: ``s + RESTART_STRIDE * c`` (modulo 2**32): candidate 0 is the seed itself.
RESTART_STRIDE = 1000
#: A candidate is kept when its gate's :func:`lfdbook.models.cnep.gate_information` on the
#: demonstrations reaches this after the check iterations.
MIN_GATE_INFORMATION = 0.95


def build_cnep(d_y: int, width: int = 128, seed: int = 0, phase: str = "linear",
               n_steps: int = N_STEPS, d_gamma: int = 0, gamma_to_encoder: bool = True):
    """CNEP with :data:`N_EXPERTS` experts and the author's loss coefficients (rescaled for K).

    ``phase="linear"`` gives the experts the time ``t`` as the thesis' CNEP does;
    ``"linear+pe"`` adds Chapter 5's positional encoding of the step index.
    """
    from lfdbook.models.cnep import CNEP
    from lfdbook.models.phases import LinearAndPositional, step_index_scale
    from lfdbook.seeding import seed_everything

    check_choice("phase", phase, PHASES)
    seed_everything(seed)
    ph = None if phase == "linear" else LinearAndPositional(PE_SIZE, step_index_scale(n_steps))
    return CNEP(d_y=d_y, d_gamma=d_gamma, n_experts=N_EXPERTS, encoder_widths=(width, width),
                latent_dim=width, decoder_widths=(width, width), phase=ph,
                gamma_to_encoder=gamma_to_encoder)


@dataclass
class TrainedCNEP:
    model: object
    normaliser: object
    n_features: int
    wall_s: float
    seed: int
    n_iters: int
    features: PCAFeatures | None = None  # the features it was trained on (run_online checks)
    gamma: str = "none"  # see GAMMAS
    gamma_norm: object = None  # Normaliser of the gamma features (gamma="glass")
    #: With ``restarts`` > 1: ``{"candidates": [{"seed", "information"}...], "chosen": seed,
    #: "check_iters": n}`` (see :func:`train_cnep`); ``None`` without restarts.
    selection: dict | None = None

    def context(self, first_features) -> np.ndarray | None:
        """The normalised task parameters for a run whose first frame has ``first_features``
        (``(F,)`` or ``(N, F)``), or ``None`` for a network without them."""
        if self.gamma == "none":
            return None
        f = np.asarray(first_features, float)
        if f.shape[-1] != self.n_features:
            raise ValueError(f"first_features must end in {self.n_features} features, got "
                             f"{f.shape}")
        return self.gamma_norm.transform(f[..., :glass_feature_count(self.n_features)])


def glass_feature_count(n_features: int) -> int:
    """How many of the ``n_features`` crop features describe the glass crop (the first half:
    :func:`view_regions` puts the glass crop first)."""
    return n_features // 2


def first_frame_context(data: PickPlaceData) -> np.ndarray:
    """``(n_demos, F_glass)``: the glass-crop features of every demonstration's first frame."""
    return data.sm[:, 0, :glass_feature_count(data.n_features)]


def _number_or_pair(name: str, value, meaning: str, *, allow_zero: bool = False):
    """``value`` (one finite number > 0, or >= 0 with ``allow_zero``, or a pair of them) as a
    pair of floats; ``meaning`` names the pair's two entries in the error message."""
    from lfdbook.validation import check_positive_float

    pair = tuple(value) if isinstance(value, list | tuple) else (value, value)
    if len(pair) != 2:
        raise ValueError(f"{name} must be a number or a pair of them {meaning}, got {value!r}")
    return tuple(check_positive_float(name, v, allow_zero=allow_zero) for v in pair)


def train_cnep(data: PickPlaceData, *, n_iters: int, seed: int = 0, width: int = 128,
               batch_size: int = 32, n_max: int = 1, m_max: int = 10, lr: float = 1e-3,
               phase: str = "linear", feature_gain=1.0, gamma: str = "none",
               gamma_to_encoder: bool = True, pose_noise=0.0, restarts: int = 1,
               check_iters: int | None = None, cache_dir=CACHE_DIR) -> TrainedCNEP:
    """Train (or load from ``cache_dir``) a CNEP on ``data``'s normalised ``SM(t)``.

    Each training sample conditions on ``1..n_max`` observations (default one: the controller
    conditions on the current step only) and predicts ``1..m_max`` targets.  ``phase`` is the
    time input (:func:`build_cnep`).  ``feature_gain`` multiplies the standardised image
    features, so that the scene weighs more than the pose in what the gate reads (in our
    development trials, at gain 1 the gate split a scenario by phase; notebook 04d, Exercise 3);
    a pair ``(glass, rack)`` scales the two crops' features separately.
    One draw of times
    per batch (``shared_times``), so that the gate splits a batch by what it sees rather than by
    when (see :func:`lfdbook.training.fit`).

    ``gamma="glass"`` also gives the encoder and the experts the (standardised) glass-crop
    features of the demonstration's first frame as task parameters: where the glass stood
    when the run began.  Through the latent alone (``"none"``) the experts learned each
    scenario's path but not where to grasp (notebook 04d); the gate still reads the current
    frame through ``SM(t)``, so the switching stays online.

    ``pose_noise`` (a std, or ``(position, quaternion)`` stds, on the normalised pose) adds
    Gaussian noise to the observed pose of every training sample but not to its targets
    (:func:`lfdbook.training.fit`'s ``obs_noise``): off in :data:`RECIPE`; notebook 04d,
    Exercise 6.

    ``restarts`` > 1 trains up to that many candidates, each from its own seed
    (:data:`RESTART_STRIDE`), for ``check_iters`` iterations (default ``n_iters // 8``) and
    continues the first whose gate splits the demonstrations cleanly
    (:func:`lfdbook.models.cnep.gate_information` at least :data:`MIN_GATE_INFORMATION`; no labels
    used), or the best of them, to ``n_iters``.  The continuation resumes the candidate's
    optimiser and sampler, so when candidate 0 is kept the network is the one trained without
    restarts.  The gate of a mixture of experts can settle early into a split that uses one
    expert for two scenarios and shares another scenario between two experts by phase; longer
    training did not undo it in our trials (notebook 04d).
    """
    import tempfile

    import torch

    from lfdbook.cache import data_digest, train_or_load
    from lfdbook.data.demonstrations import Demonstrations, Normaliser
    from lfdbook.models.cnep import gate_information
    from lfdbook.seeding import check_seed
    from lfdbook.training import (
        MODEL_FILE,
        cosine_schedule,
        fit,
        load_model,
        model_sources,
        save_checkpoint,
    )
    from lfdbook.validation import check_positive_float, check_positive_int

    if not isinstance(data, PickPlaceData):
        raise TypeError(f"data must be a PickPlaceData, got {type(data).__name__}")
    n_iters = check_positive_int("n_iters", n_iters)
    seed = check_seed(seed)
    width = check_positive_int("width", width)
    batch_size = check_positive_int("batch_size", batch_size)
    n_max = check_positive_int("n_max", n_max)
    m_max = check_positive_int("m_max", m_max)
    lr = check_positive_float("lr", lr)
    if phase not in PHASES:
        raise ValueError(f"phase must be one of {PHASES}, got {phase!r}")
    gains = _number_or_pair("feature_gain", feature_gain, "(glass crop, rack crop)")
    if gamma not in GAMMAS:
        raise ValueError(f"gamma must be one of {GAMMAS}, got {gamma!r}")
    pn = _number_or_pair("pose_noise", pose_noise, "(position, quaternion)", allow_zero=True)
    restarts = check_positive_int("restarts", restarts)
    check_iters = (max(1, n_iters // 8) if check_iters is None
                   else check_positive_int("check_iters", check_iters))
    if restarts > 1 and check_iters >= n_iters:
        raise ValueError(f"check_iters must be below n_iters ({n_iters}), got {check_iters}")
    norm = Normaliser.fit(data.sm)
    if gains != (1.0, 1.0):  # standardised features scaled up: they weigh more in the input
        scale = norm.scale.copy()
        n_glass = glass_feature_count(data.n_features)
        scale[:n_glass] /= gains[0]
        scale[n_glass:data.n_features] /= gains[1]
        norm = Normaliser(norm.mean, scale)
    context, gamma_norm = None, None
    if gamma == "glass":
        raw = first_frame_context(data)
        gamma_norm = Normaliser.fit(raw, min_scale=1e-6)
        context = gamma_norm.transform(raw)
    demos = Demonstrations(norm.transform(data.sm), t=data.episodes[0].t, labels=data.labels,
                           context=context)
    noise = None
    if max(pn) > 0:
        noise = np.zeros(data.sm.shape[-1])  # on the normalised pose: position, quaternion
        noise[data.n_features:data.n_features + 3] = pn[0]
        noise[data.n_features + 3:data.n_features + 7] = pn[1]
    spec = {"demos": data_digest(demos.Y, demos.t, demos.context, demos.labels),
            "iters": n_iters, "seed": seed, "width": width, "bs": batch_size, "n_max": n_max,
            "m_max": m_max, "lr": lr, "phase": phase, "pe": PE_SIZE if phase != "linear" else 0,
            "gain": list(gains), "experts": N_EXPERTS, "schedule": "cosine",
            "shared_times": True, "gamma": gamma, "gamma_to_encoder": bool(gamma_to_encoder),
            "pose_noise": list(pn), "restarts": restarts,
            "check_iters": check_iters if restarts > 1 else None,
            "min_information": MIN_GATE_INFORMATION, "stride": RESTART_STRIDE}
    selection = None

    def run(model, s, **kw):
        fit(model, demos, None, n_iters=n_iters, batch_size=batch_size, n_max=n_max,
            m_max=m_max, lr=lr, seed=s, shared_times=True, lr_schedule=cosine_schedule(),
            progress=False, obs_noise=noise, **kw)

    def candidate(s):
        return build_cnep(demos.d_y, width, s, phase, demos.n_steps, demos.d_gamma,
                          gamma_to_encoder)

    def train():
        nonlocal selection
        torch.set_num_threads(1)
        if restarts == 1:
            model = candidate(seed)
            run(model, seed)
            return model
        found = []
        with tempfile.TemporaryDirectory() as tmp:
            for c in range(restarts):
                s = (seed + RESTART_STRIDE * c) % 2**32
                model = candidate(s)
                run(model, s, checkpoint=Path(tmp) / f"c{c}", callback_every=check_iters,
                    callback=lambda i, m, h: i >= check_iters)
                probe = TrainedCNEP(model.eval(), norm, data.n_features, 0.0, s, check_iters,
                                    data.features, gamma, gamma_norm)
                found.append({"seed": s, "information": gate_information(
                    gate_on_demos(probe, data))})
                if found[-1]["information"] >= MIN_GATE_INFORMATION:
                    break
            # the loop stops at the first that passes, so it is also the highest score
            best = int(np.argmax([f["information"] for f in found]))
            s = found[best]["seed"]
            model = candidate(s)
            run(model, s, checkpoint=Path(tmp) / f"c{best}", resume=True)
        selection = {"candidates": found, "chosen": s, "check_iters": check_iters}
        return model

    def save(folder, product):  # the checkpoint and the restarts' selection record
        save_checkpoint(folder / MODEL_FILE, product[0])
        if product[1] is not None:
            (folder / "selection.json").write_text(json.dumps(product[1]))

    def load(folder):
        record = folder / "selection.json"
        return (load_model(folder / MODEL_FILE),
                json.loads(record.read_text()) if record.exists() else None)

    def build():
        model = train()  # sets selection when it restarts
        return model, selection

    start = time.perf_counter()
    model, selection = train_or_load("cnep", spec, build, save=save, load=load,
                                     sources=model_sources(train), cache_dir=cache_dir)
    return TrainedCNEP(model.eval(), norm, data.n_features, time.perf_counter() - start, seed,
                       n_iters, data.features, gamma, gamma_norm, selection)


def gate_on_demos(net: TrainedCNEP, data: PickPlaceData, stride: int = 1) -> np.ndarray:
    """Gate probabilities ``(n_demos, T', K)`` conditioned on each single step of each
    training demonstration (every ``stride``-th step), as the controller sees them."""
    import torch

    y = net.normaliser.transform(data.sm)[:, ::stride]
    t = data.episodes[0].t[::stride]
    n, m, d = y.shape
    with torch.no_grad():
        obs_y = torch.tensor(y.reshape(n * m, 1, d), dtype=torch.float32)
        obs_t = torch.tensor(np.tile(t, n).reshape(-1, 1, 1), dtype=torch.float32)
        mask = torch.ones(n * m, 1, dtype=torch.bool)
        ctx = net.context(data.sm[:, 0, :net.n_features])
        g = None if ctx is None else torch.tensor(np.repeat(ctx, m, axis=0)[:, None],
                                                  dtype=torch.float32)
        r = net.model.encode(obs_t, obs_y, mask, g)
        gate = torch.softmax(net.model.gate(r), dim=-1).numpy()
    return gate.reshape(n, m, -1)


def expert_map(net: TrainedCNEP, data: PickPlaceData) -> dict:
    """Which expert answers each scenario: the majority of the gate's argmax over every step of
    its training demonstrations.  Returns ``{"expert_of": [k per scenario], "share": [...],
    "one_to_one": bool, "counts": (4, K) array}``."""
    arg = gate_on_demos(net, data).argmax(axis=-1)
    counts = np.zeros((len(SCENARIOS), N_EXPERTS), int)
    for sc in range(len(SCENARIOS)):
        counts[sc] = np.bincount(arg[data.labels == sc].ravel(), minlength=N_EXPERTS)
    expert_of = counts.argmax(axis=1)
    share = counts.max(axis=1) / counts.sum(axis=1)
    return {"expert_of": expert_of.tolist(), "share": share.tolist(),
            "one_to_one": len(set(expert_of.tolist())) == len(SCENARIOS), "counts": counts}


# ----------------------------------------------------------------------------- online control
#: Largest commanded motion per control step (a rate limit, as a real arm's controller has).
#: Above the demonstrations' largest step (about 85 mm and 16 degrees per 0.1 s; the notebook
#: prints and checks it), so that the limit only acts on jumps after a switch.
MAX_STEP_POS, MAX_STEP_ROT = 0.10, np.deg2rad(20.0)


def _limit_step(current, target) -> np.ndarray:
    out = target.copy()
    d = target[:3] - current[:3]
    n = np.linalg.norm(d)
    if n > MAX_STEP_POS:
        out[:3] = current[:3] + d * (MAX_STEP_POS / n)
    ang = float(baxter.quat_angle(current[3:], target[3:]))
    if ang > MAX_STEP_ROT:
        out[3:] = slerp(current[3:], target[3:], MAX_STEP_ROT / ang)
    return out


def check_schedule(schedule, n_steps: int) -> list[tuple[int, int]]:
    """``[(step, scenario), ...]``: the first at step 0, steps increasing, scenarios valid."""
    if not isinstance(schedule, list | tuple) or not schedule:
        raise ValueError("schedule must be a non-empty list of (step, scenario) pairs")
    out = []
    for item in schedule:
        if not isinstance(item, list | tuple) or len(item) != 2:
            raise ValueError(f"schedule entries are (step, scenario) pairs, got {item!r}")
        step, sc = item
        if isinstance(step, bool) or not isinstance(step, int | np.integer):
            raise TypeError(f"schedule step must be an integer, got {step!r}")
        out.append((int(step), check_scenario(sc)))
    steps = [s for s, _ in out]
    if steps[0] != 0 or any(b <= a for a, b in zip(steps[:-1], steps[1:], strict=False)) or \
            steps[-1] >= n_steps:
        raise ValueError(f"schedule steps must start at 0, increase and stay below {n_steps}, "
                         f"got {steps}")
    return out


def run_online(net: TrainedCNEP, features: PCAFeatures, schedule, glass_xy=None,
               n_steps: int = N_STEPS) -> Episode:
    """The CNEP as an online controller, with the scene changed at the scheduled steps.

    At each control step ``k`` the top camera is rendered (scene as scheduled, glass where it
    is), its features, the current grip-site pose and the gripper form the observation
    ``SM(t_k)``; the CNEP, conditioned on that one observation, predicts ``SM(t_{k+1})``; its
    pose is executed through IK (after the rate limit :data:`MAX_STEP_POS`,
    :data:`MAX_STEP_ROT`) and its gripper value commands the gripper.  The argmax expert and the
    gate are recorded at every step.  Success: the glass ends released on the last scheduled
    scenario's target place, that place was free (in the scene) when the glass was let go, and
    no penetration exceeded :data:`CONTACT_TOL` (:func:`penetrations`).  ``features`` must be
    the PCA the network was trained on.
    """
    import torch

    schedule = check_schedule(schedule, n_steps)
    check_instance("net", net, TrainedCNEP, "a TrainedCNEP")
    if not isinstance(features, PCAFeatures) or features.components is None:
        raise TypeError("features must be a fitted PCAFeatures")
    if features.n_components != net.n_features or (
            net.features is not None and not all(
                np.array_equal(a, b) for a, b in zip(features.components,
                                                     net.features.components, strict=True))):
        raise ValueError("features are not the PCA the network was trained on "
                         f"({features.n_components} components, the network expects "
                         f"{net.n_features})")
    if glass_xy is not None:
        glass_xy = np.asarray(glass_xy, float)
        if glass_xy.shape != (2,) or not np.isfinite(glass_xy).all():
            raise ValueError(f"glass_xy must be two finite numbers (x, y), got {glass_xy}")
    s = scene()
    b = s.b
    t = np.linspace(0.0, 1.0, n_steps)
    scen = np.empty(n_steps, int)
    for step, sc in schedule:
        scen[step:] = sc
    g0 = glass_start(glass_xy)
    sim = GlassSim(g0)
    q = home_q()
    pose = b.fk(q)
    grip = 1.0
    qs, poses, grips, glasses, experts, gates, held = [], [], [], [], [], [], []
    f = net.n_features
    model, norm = net.model, net.normaliser
    for k in range(n_steps):
        glass = sim.step(pose, grip)
        held.append(sim.held)
        occ = SCENARIOS[scen[k]].occupied
        qs.append(q)
        poses.append(pose)
        grips.append(grip)
        glasses.append(glass)
        img = camera_view(s.render(s.full_qpos(q[None], [grip], glass[None], occ)[0]))
        feat = features.transform(img)
        if k == 0:  # gamma="glass": where the glass stands in the first frame
            ctx = net.context(feat)
            ctx = None if ctx is None else torch.tensor(ctx, dtype=torch.float32).reshape(1, 1, -1)
        obs = norm.transform(sm_vector(feat, pose, grip))
        with torch.no_grad():
            obs_y = torch.tensor(obs, dtype=torch.float32).reshape(1, 1, -1)
            obs_t = torch.full((1, 1, 1), float(t[k]))
            q_t = torch.full((1, 1, 1), float(t[min(k + 1, n_steps - 1)]))
            mean, _, gate = model(obs_t, obs_y, torch.ones(1, 1, dtype=torch.bool), q_t,
                                  ctx, ctx)
            e = int(gate.argmax(dim=1)[0])
            pred = norm.inverse(mean[0, e, 0].numpy().astype(float))
        experts.append(e)
        gates.append(gate[0].numpy().astype(float))
        if k == n_steps - 1:
            break
        target = pred[f:f + 7].copy()
        target[3:] /= np.linalg.norm(target[3:])
        if target[3:] @ pose[3:] < 0:
            target[3:] = -target[3:]
        target = _limit_step(pose, target)
        q = b.ik_path(target[None], q, first_iters=80).q[0]
        pose = b.fk(q)
        pose[3:] = pose[3:] if pose[3:] @ poses[-1][3:] >= 0 else -pose[3:]
        grip = float(np.clip(pred[-1], 0.0, 1.0))
    final = SCENARIOS[scen[-1]]
    glass_end = glasses[-1]
    # the place must be free when the glass is let go (the last step it was held, + 1)
    rel = [k for k in range(1, len(held)) if held[k - 1] and not held[k]]
    occ_at_release = SCENARIOS[scen[rel[-1]]].occupied if rel else final.occupied
    placed = placement_success(glass_end, not sim.held, final.place, occ_at_release)
    ep = Episode(int(scen[-1]), t, np.array(qs), np.array(poses), np.array(grips),
                 np.array(glasses), [SCENARIOS[c].occupied for c in scen], final.place,
                 sim.grasp, placement(glass_end), placed, experts=np.array(experts),
                 gates=np.array(gates), scenarios=scen,
                 info={"glass_xy": g0[:2].tolist(), "events": sim.events, "placed": placed,
                       "release_step": rel[-1] if rel else None,
                       "close_step": next((k for k, g in enumerate(grips) if g < 0.5), None)})
    _judge_contacts(ep)
    return ep


# ----------------------------------------------------------------------------- switching runs
#: Scenario sequences for runs with two changes: the second change comes after the grasp, so
#: the last two scenarios share their grasp (rim: 0 and 2; stem: 1 and 3).
SWITCH_SEQUENCES = ((1, 0, 2), (3, 0, 2), (1, 2, 0), (3, 2, 0),
                    (0, 1, 3), (2, 1, 3), (0, 3, 1), (2, 3, 1))


def random_switch_schedule(rng: np.random.Generator, n_steps: int = N_STEPS):
    """A random sequence from :data:`SWITCH_SEQUENCES` and change steps: the first change
    between 8 % and 20 % of the run (before the grasp), the second between 52 % and 62 %
    (after the grasp and the lift)."""
    seq = SWITCH_SEQUENCES[int(rng.integers(len(SWITCH_SEQUENCES)))]
    k1 = int(round(rng.uniform(0.08, 0.20) * (n_steps - 1)))
    k2 = int(round(rng.uniform(0.52, 0.62) * (n_steps - 1)))
    return [(0, seq[0]), (k1, seq[1]), (k2, seq[2])]


#: After a change, the new scenario's expert must win the gate in at least this share of the
#: steps from its first win to the next change (or the end) for the change to count as followed.
HOLD_SHARE = 0.9


def switch_latencies(ep: Episode, expert_of) -> list[int | None]:
    """Per scene change: the steps from the change until the argmax expert is the new
    scenario's expert **and then holds** (it wins in at least :data:`HOLD_SHARE` of the steps
    up to the next change or the end).  ``None`` when that never happens, and also when the old
    and the new scenario map to the same expert (then nothing shows that the gate switched).
    The gate has no memory, so the latency is the number of frames after the change that the
    gate still reads as the old scene."""
    if ep.scenarios is None or ep.experts is None:
        raise ValueError("ep is not an online run (no scenarios/experts recorded)")
    expert_of = [int(e) for e in expert_of]
    if len(expert_of) != len(SCENARIOS):
        raise ValueError(f"expert_of must name one expert per scenario, got {expert_of}")
    changes = [k for k in range(1, len(ep.scenarios)) if ep.scenarios[k] != ep.scenarios[k - 1]]
    out: list[int | None] = []
    for i, k in enumerate(changes):
        end = changes[i + 1] if i + 1 < len(changes) else len(ep.scenarios)
        want = expert_of[int(ep.scenarios[k])]
        if want == expert_of[int(ep.scenarios[k - 1])]:
            out.append(None)
            continue
        hit = (np.asarray(ep.experts[k:end]) == want)
        lat = None
        for j in np.flatnonzero(hit):
            if hit[j:].mean() >= HOLD_SHARE:
                lat = int(j)
                break
        out.append(lat)
    return out


def expert_segments(experts) -> list[tuple[int, int]]:
    """Run-length of an expert sequence: ``[(expert, n_steps), ...]``."""
    out: list[tuple[int, int]] = []
    for e in np.asarray(experts).tolist():
        if out and out[-1][0] == e:
            out[-1] = (e, out[-1][1] + 1)
        else:
            out.append((e, 1))
    return out


# ----------------------------------------------------------------------------- run analysis
def closing_error(ep: Episode, grasp: str) -> tuple[float, float, float]:
    """How far from the glass the gripper closed, in millimetres.

    Parameters
    ----------
    ep : Episode
        An online run (:func:`run_online`): its ``info`` holds ``"glass_xy"`` and
        ``"close_step"`` (the first step with the gripper closed, ``None`` if it never closed).
    grasp : {"rim", "stem"}
        The grasp the run's scenario teaches.

    Returns
    -------
    to_true, to_nominal, blind : float
        The distance from the grip site at the closing step to the grasp point of the glass
        where it stands and to that of a glass at the nominal spot (both NaN when the gripper
        never closed), and the distance between the two grasp points (the error of a blind
        controller that closes at the nominal one).

    Raises
    ------
    TypeError
        If ``ep`` is not an :class:`Episode`.
    ValueError
        If ``ep`` is not an online run or ``grasp`` is unknown.
    """
    check_instance("ep", ep, Episode, "an Episode")
    if "glass_xy" not in ep.info or "close_step" not in ep.info:
        raise ValueError("ep is not an online run (no glass_xy/close_step recorded)")
    true = grasp_point(glass_start(ep.info["glass_xy"]), grasp)
    nominal = grasp_point(glass_start(), grasp)
    blind = 1000 * np.linalg.norm(nominal[:3] - true[:3])
    k = ep.info["close_step"]
    if k is None:
        return np.nan, np.nan, blind
    return (1000 * np.linalg.norm(ep.pose[k, :3] - true[:3]),
            1000 * np.linalg.norm(ep.pose[k, :3] - nominal[:3]), blind)


def failure_cause(ep: Episode) -> str:
    """Why a run failed, in a few words.

    Parameters
    ----------
    ep : Episode
        A judged run (demonstration or online run).

    Returns
    -------
    str
        ``"success"``, ``"no grasp"``, ``"<glass|arm> into <occupier|hook|geom>"`` for the
        deepest penetration beyond :data:`CONTACT_TOL`, ``"not on the target"`` or ``"other"``.

    Raises
    ------
    TypeError
        If ``ep`` is not an :class:`Episode`.
    ValueError
        If ``ep`` failed on a contact but carries no ``"penetration_worst"`` record.
    """
    check_instance("ep", ep, Episode, "an Episode")
    if ep.success:
        return "success"
    if ep.grasp is None:
        return "no grasp"
    if not ep.info["collision_free"]:
        if "penetration_worst" not in ep.info:
            raise ValueError("ep has no penetration_worst record (see penetrations)")
        w = max(ep.info["penetration_worst"].values(), key=lambda v: v["depth"])
        who = "glass" if w["pair"][0].startswith("glass") else "arm"
        other = next((n for n in ("occupier", "hook") if w["pair"][1].startswith(n)),
                     w["pair"][1])
        return f"{who} into {other}"
    if ep.final_place != ep.target:
        return "not on the target"
    return "other"


def release_tilt(ep: Episode) -> float | None:
    """The tilt of the held glass against its target place when the gripper opens.

    Parameters
    ----------
    ep : Episode
        A run whose gripper closes (value below 0.5) and opens again.

    Returns
    -------
    float or None
        Degrees between the glass's axis at the last step before the gripper opens again and
        the axis of the place :attr:`Episode.target`; ``None`` when the gripper never closed
        and opened.

    Raises
    ------
    TypeError
        If ``ep`` is not an :class:`Episode`.
    """
    check_instance("ep", ep, Episode, "an Episode")
    shut = np.flatnonzero(ep.gripper < 0.5)
    if not len(shut):
        return None
    opened = np.flatnonzero(ep.gripper[shut[0]:] >= 0.5)
    if not len(opened):
        return None
    g = ep.glass[shut[0] + opened[0] - 1]
    cos = glass_axis(g) @ glass_axis(place_pose(ep.target))
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


def one_step_prediction(net: TrainedCNEP, sm, t0: float, t1: float, first) -> np.ndarray:
    """The argmax expert's prediction of ``SM(t1)`` from one observation ``SM(t0) = sm``.

    Parameters
    ----------
    net : TrainedCNEP
        The trained network (:func:`train_cnep`).
    sm : array_like, shape (D,)
        The observation (:func:`sm_vector`), in the original units.
    t0, t1 : float
        The observation's time and the query time.
    first : array_like, shape (F,)
        The camera features of the run's first frame (for the task parameters, see
        :meth:`TrainedCNEP.context`).

    Returns
    -------
    numpy.ndarray, shape (D,)
        The prediction in the original units.

    Raises
    ------
    TypeError
        If ``net`` is not a :class:`TrainedCNEP`.
    ValueError
        If ``first`` has the wrong number of features.
    """
    import torch

    check_instance("net", net, TrainedCNEP, "a TrainedCNEP")
    y = torch.tensor(net.normaliser.transform(sm), dtype=torch.float32).reshape(1, 1, -1)
    ctx = net.context(first)
    g = None if ctx is None else torch.tensor(ctx, dtype=torch.float32).reshape(1, 1, -1)
    with torch.no_grad():
        mean, _, gate = net.model(torch.full((1, 1, 1), float(t0)), y,
                                  torch.ones(1, 1, dtype=torch.bool),
                                  torch.full((1, 1, 1), float(t1)), g, g)
    e = int(gate.argmax(dim=1)[0])
    return net.normaliser.inverse(mean[0, e, 0].numpy().astype(float))


def switched_and_placed(run: dict) -> bool:
    """Whether a switching run followed every scene change and placed the glass.

    Parameters
    ----------
    run : dict
        ``{"episode": Episode, "latency": [int | None, ...], ...}`` (the latencies from
        :func:`switch_latencies`).

    Returns
    -------
    bool

    Raises
    ------
    TypeError
        If ``run`` is not a dict.
    ValueError
        If it lacks ``"episode"`` or ``"latency"``.
    """
    check_instance("run", run, dict, "a dict")
    if "episode" not in run or "latency" not in run:
        raise ValueError(f"run must hold 'episode' and 'latency', got keys {sorted(run)}")
    return run["episode"].success and all(x is not None for x in run["latency"])


def result_rows(single: dict, switch_runs: list, close_err, one_to_one, seeds, *,
                dt: float, claim: bool) -> list:
    """The saved results of the pick-and-place chapter.

    Parameters
    ----------
    single : dict
        ``{scenario: [Episode, ...]}``: the single-scenario runs, ``len(seeds)`` equal blocks
        per scenario, seed after seed.
    switch_runs : list of dict
        ``{"seed", "episode", "latency"}`` per switching run.
    close_err : array_like, shape (N, 3)
        :func:`closing_error` of every single run.
    one_to_one : sequence of bool
        Per seed: whether its expert map is one-to-one (:func:`expert_map`).
    seeds : sequence of int
        The training seeds, in the order of the blocks of ``single``.
    dt : float
        Seconds per control step.
    claim : bool
        Whether the chapter's claim held.

    Returns
    -------
    list of lfdbook.results.ResultRow
        Switching success (mean ± std over seeds), latency (statistic ``bound``: the upper
        bound ``(mean latency in frames + 1) * dt`` of the mean latency; no row when no change
        was followed), share of followed changes (``rate``), success per scenario (mean ± std
        over seeds), closing errors (``median`` with its interquartile range over the runs;
        CNEP's over the runs that closed, and the blind baseline's), the expert maps and the
        claim.

    Raises
    ------
    ValueError
        If ``seeds`` is empty, a scenario's runs do not split into one block per seed, or
        ``close_err`` is not ``(N, 3)``.
    """
    from lfdbook.results import ResultRow

    seeds = list(seeds)
    if not seeds:
        raise ValueError("seeds must not be empty")
    close_err = np.asarray(close_err, dtype=float)
    if close_err.ndim != 2 or close_err.shape[1] != 3:
        raise ValueError(f"close_err must have shape (N, 3), got {close_err.shape}")
    for k, v in single.items():
        if not v or len(v) % len(seeds):
            raise ValueError(f"single[{k}] must hold one equal block of runs per seed "
                             f"({len(seeds)}), got {len(v)} runs")
    switched = [lat for r in switch_runs for lat in r["latency"]]
    ok_switch = [lat is not None for lat in switched]
    lat_steps = np.array([lat for lat in switched if lat is not None], float)
    closed = close_err[np.isfinite(close_err[:, 0])]
    rows = []
    per_seed_switch = [float(np.mean([r["episode"].success and None not in r["latency"]
                                      for r in switch_runs if r["seed"] == sd])) for sd in seeds]
    rows.append(ResultRow.over_seeds("CNEP-4", "switching_runs", "success_rate",
                                     per_seed_switch))
    if len(lat_steps):
        rows.append(ResultRow("CNEP-4", "switching_runs", "switch_latency_s",
                              float((lat_steps.mean() + 1) * dt), 0.0, len(lat_steps),
                              statistic="bound", spread_kind="none"))
    rows.append(ResultRow("CNEP-4", "switching_runs", "switched_fraction",
                          float(np.mean(ok_switch)), 0.0, len(ok_switch), statistic="rate"))
    for k in range(len(SCENARIOS)):
        n1 = len(single[k]) // len(seeds)
        rows.append(ResultRow.over_seeds(
            "CNEP-4", f"scenario_{k}", "success_rate",
            [float(np.mean([ep.success for ep in single[k][i * n1:(i + 1) * n1]]))
             for i in range(len(seeds))]))
    def median_row(method, errors):
        q1, med, q3 = np.percentile(errors, [25, 50, 75])
        return ResultRow(method, "single_runs", "closing_error_mm", float(med), float(q3 - q1),
                         len(errors), statistic="median", spread_kind="iqr")

    if len(closed):
        rows.append(median_row("CNEP-4", closed[:, 0]))
    rows.append(median_row("blind (nominal grasp point)", close_err[:, 2]))
    rows.append(ResultRow.over_seeds("CNEP-4", "expert_map", "one_to_one",
                                     [float(x) for x in one_to_one]))
    rows.append(ResultRow("CNEP-4", "pick_and_place", "claim", float(claim), 0.0, 1,
                          statistic="claim"))
    return rows
