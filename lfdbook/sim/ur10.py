"""A simulated UR10 that opens a bottle in MuJoCo (the set-up of thesis Section 5.3.3).

The thesis ran a real UR10 with a three-finger gripper on a thermos.  This module builds the
same scene in MuJoCo from files that are installed with the Python environment (nothing is
downloaded):

* the **UR10** is the URDF of ``example-robot-data`` (its STL collision meshes serve as visuals,
  since MuJoCo cannot read the ``.dae`` visual meshes), with six stiff position actuators and
  gravity compensation;
* a **three-finger gripper** on the tool flange: three fingers on radial slide joints with
  high-friction pads, driven by one command ``u`` in [0, 1] (0 open, 1 closed);
* a **table** and a **thermos** whose cap is a separate body on a hinge about the bottle axis.
  The hinge has dry friction and damping, so the cap keeps its angle when it is let go, and it
  turns only when the closed fingers drag it round by contact friction (there are no welds).

The thermos is placed from the forward kinematics of a fixed grasp configuration
(:data:`Q_GRASP`), so that the wrist-3 axis and the cap axis coincide; no inverse kinematics is
needed at run time.

:func:`demonstrate` is a scripted expert (approach, close, then ``c`` times: twist wrist 3 by
``A``, open, turn back, close) that records the 7-D target trajectory (six joint targets and the
gripper command) resampled to ``n_steps``, and the cap angle.  :func:`execute` plays any such
``(n_steps, 7)`` target trajectory (a model's output, de-normalised) from the same start and
returns the cap angle and the joint positions for animation.
"""

from __future__ import annotations

import functools
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lfdbook.validation import check_positive_int

__all__ = [
    "ARM_JOINTS", "CAP_JOINT", "CYCLE_S", "FINGER_JOINTS", "PAD_FRICTION", "Q_GRASP", "Q_PREGRASP",
    "TIMESTEP", "DemoParams", "Indices", "Rollout", "cap_position", "demonstrate", "execute",
    "gripper_to_finger", "indices", "load_model", "model_xml", "periodic_targets", "render_image",
    "sample_params", "tool_pose", "ur_description_dir",
]

#: The arm joints of the URDF, base to tool; the actuators have the same order.
ARM_JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
              "wrist_2_joint", "wrist_3_joint")
#: The three finger joints (radial slides) of the gripper.
FINGER_JOINTS = ("finger_0", "finger_1", "finger_2")
#: The cap's hinge about the bottle axis.
CAP_JOINT = "cap_hinge"

#: Grasp configuration: wrist-3 axis vertical (shoulder lift + elbow + wrist 1 = -pi/2,
#: wrist 2 = -pi/2), the gripper pointing straight down 0.75 m in front of the base.
Q_GRASP = np.array([0.05, -1.40, 1.74, -np.pi / 2 + 1.40 - 1.74, -np.pi / 2, 0.0])
#: Pre-grasp configuration: the same tool orientation 12 cm above the grasp (solved once
#: offline with least squares on the forward kinematics and rounded).
Q_PREGRASP = np.array([0.05, -1.446, 1.5774, -np.pi / 2 + 1.446 - 1.5774, -np.pi / 2, 0.0])

#: Physics time step (s) and control settings.
TIMESTEP = 0.002
ARM_KP = 4000.0
#: Per-joint damping of the position servos and rotor armature (big joints, then wrists).
ARM_KV = np.array([150.0, 150.0, 150.0, 30.0, 30.0, 30.0])
ARM_ARMATURE = np.array([0.5, 0.5, 0.5, 0.05, 0.05, 0.05])
FINGER_KP, FINGER_KV = 800.0, 8.0

#: Cap and fingers (m): the pads' inner faces sit ``FINGER_OPEN_RADIUS`` from the axis when
#: open; a closed command (u = 1) targets ``FINGER_CLOSED_RADIUS``, inside the cap, so the
#: fingers squeeze it with about FINGER_KP * (CAP_RADIUS - FINGER_CLOSED_RADIUS) newtons each.
CAP_RADIUS, CAP_HALF_HEIGHT = 0.03, 0.02
FINGER_OPEN_RADIUS, FINGER_CLOSED_RADIUS = 0.055, 0.018
BOTTLE_RADIUS = 0.045
PAD_FRICTION = 2.0
CAP_FRICTIONLOSS, CAP_DAMPING = 0.05, 0.02

#: The periodic part of a demonstration: one cycle lasts ``CYCLE_S`` seconds; the twist angle
#: is ``TWIST_RAD`` (about 57 degrees) up to the per-demonstration variation.
CYCLE_S = 2.0
TWIST_RAD = 1.0
#: Share of a cycle spent twisting (closed), opening, turning back and closing.
CYCLE_SPLIT = (0.45, 0.1, 0.35, 0.1)

_PACKAGE_ROOT = "cmeel.prefix/share/example-robot-data/robots/ur_description"


def ur_description_dir() -> Path:
    """The ``ur_description`` folder that the ``example-robot-data`` package installs.

    Raises
    ------
    FileNotFoundError
        If the package is not installed in this environment.
    """
    for entry in sys.path:
        candidate = Path(entry or ".") / _PACKAGE_ROOT
        if (candidate / "urdf" / "ur10_robot.urdf").is_file():
            return candidate.resolve()
    raise FileNotFoundError(
        "the UR10 model comes from the Python package `example-robot-data` (its files live under "
        f"site-packages/{_PACKAGE_ROOT}); install it with the environment (make test / make book "
        "set up .venv from environment.lock)")


def _urdf_text() -> str:
    root = ur_description_dir()
    text = (root / "urdf" / "ur10_robot.urdf").read_text()
    text = re.sub(r"<visual>.*?</visual>", "", text, flags=re.S)  # .dae: MuJoCo cannot read it
    text = re.sub(r"<gazebo>.*?</gazebo>", "", text, flags=re.S)
    text = text.replace("package://example-robot-data/robots/ur_description/", f"{root}/")
    compiler = ('<mujoco><compiler discardvisual="false" fusestatic="false" '
                'balanceinertia="true" strippath="false"/></mujoco>')
    return re.sub(r"(<robot[^>]*>)", r"\1" + compiler, text, count=1)


def _arm_and_gripper_spec():
    """MjSpec of the UR10 with actuators and gripper (no bottle yet)."""
    import mujoco

    spec = mujoco.MjSpec.from_string(_urdf_text())
    spec.modelname = "ur10_bottle"
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    # the arm meshes are drawn but never collide: only finger pads touch the cap
    for geom in spec.geoms:
        geom.contype, geom.conaffinity = 0, 0
        geom.rgba = [0.72, 0.75, 0.8, 1.0]
    for j, name in enumerate(ARM_JOINTS):
        joint = spec.joint(name)
        joint.armature = float(ARM_ARMATURE[j])
        joint.damping = [2.0, 0.0, 0.0]
    for body in spec.bodies:
        if body.name != "world":
            body.gravcomp = 1.0  # the real UR10 controller compensates gravity too
    for j, name in enumerate(ARM_JOINTS):
        spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT,
                          dyntype=mujoco.mjtDyn.mjDYN_NONE,
                          gaintype=mujoco.mjtGain.mjGAIN_FIXED,
                          biastype=mujoco.mjtBias.mjBIAS_AFFINE,
                          gainprm=[ARM_KP] + [0] * 9,
                          biasprm=[0, -ARM_KP, -float(ARM_KV[j])] + [0] * 7,
                          ctrllimited=True, ctrlrange=[-2 * np.pi, 2 * np.pi],
                          forcelimited=True, forcerange=[-330, 330])
    _add_gripper(spec)
    return spec


def _add_gripper(spec) -> None:
    import mujoco

    wrist3 = spec.body("wrist_3_link")
    # gripper frame: z along wrist 3's axis (its y axis), origin on the tool flange
    frame = wrist3.add_body(name="gripper", pos=[0, 0.0922, 0], quat=[0.7071068, -0.7071068, 0, 0],
                            gravcomp=1.0)
    frame.add_geom(name="palm", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.05, 0.02, 0],
                   pos=[0, 0, 0.02], rgba=[0.2, 0.2, 0.22, 1], contype=0, conaffinity=0,
                   mass=0.4)
    for k in range(3):
        phi = 2 * np.pi * k / 3
        radial = np.array([np.cos(phi), np.sin(phi), 0.0])
        # the finger body sits at the open radius; its slide axis points at the axis
        finger = frame.add_body(name=f"finger_body_{k}", pos=list(radial * FINGER_OPEN_RADIUS),
                                gravcomp=1.0)
        finger.add_joint(name=FINGER_JOINTS[k], type=mujoco.mjtJoint.mjJNT_SLIDE,
                         axis=list(-radial), range=[0, FINGER_OPEN_RADIUS], limited=True,
                         damping=[1.0, 0.0, 0.0], armature=0.01)
        finger.add_geom(name=f"finger_link_{k}", type=mujoco.mjtGeom.mjGEOM_BOX,
                        size=[0.006, 0.008, 0.03], pos=list(radial * 0.008 + [0, 0, 0.07]),
                        quat=_quat_z(phi), rgba=[0.25, 0.25, 0.28, 1], contype=0,
                        conaffinity=0, mass=0.05)
        finger.add_geom(name=f"pad_{k}", type=mujoco.mjtGeom.mjGEOM_BOX,
                        size=[0.003, 0.009, 0.018], pos=list(radial * 0.003 + [0, 0, 0.08]),
                        quat=_quat_z(phi), rgba=[0.85, 0.35, 0.1, 1], contype=2,
                        conaffinity=0, condim=4, friction=[PAD_FRICTION, 0.02, 0.001],
                        mass=0.01)
        spec.add_actuator(name=f"finger_act_{k}", target=FINGER_JOINTS[k],
                          trntype=mujoco.mjtTrn.mjTRN_JOINT,
                          gaintype=mujoco.mjtGain.mjGAIN_FIXED,
                          biastype=mujoco.mjtBias.mjBIAS_AFFINE,
                          gainprm=[FINGER_KP] + [0] * 9,
                          biasprm=[0, -FINGER_KP, -FINGER_KV] + [0] * 7,
                          ctrllimited=True, ctrlrange=[0, FINGER_OPEN_RADIUS],
                          forcelimited=True, forcerange=[-40, 40])


def _quat_z(angle: float) -> list[float]:
    return [float(np.cos(angle / 2)), 0.0, 0.0, float(np.sin(angle / 2))]


def _grasp_point(spec) -> tuple[np.ndarray, np.ndarray]:
    """World position of the pad centres' axis point and the tool axis at :data:`Q_GRASP`."""
    import mujoco

    model = spec.compile()
    data = mujoco.MjData(model)
    data.qpos[:6] = Q_GRASP
    mujoco.mj_kinematics(model, data)
    gid = model.body("gripper").id
    rot = data.xmat[gid].reshape(3, 3)
    return data.xpos[gid] + rot @ np.array([0, 0, 0.08]), rot[:, 2].copy()


@functools.lru_cache(maxsize=1)
def model_xml() -> str:
    """The full scene as MJCF text (cached): arm, gripper, table, thermos and cap."""
    import mujoco

    spec = _arm_and_gripper_spec()
    centre, axis = _grasp_point(spec)
    down = np.array([0.0, 0.0, -1.0])
    if not np.allclose(axis, down, atol=1e-6):
        raise RuntimeError(f"the grasp configuration does not point down: tool axis {axis}")
    world = spec.worldbody
    world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2, 2, 0.05],
                   pos=[0, 0, -0.75], rgba=[0.9, 0.9, 0.88, 1], contype=0, conaffinity=0)
    world.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.7, 0.55, 0.375],
                   pos=[0.45, 0.1, -0.375], rgba=[0.55, 0.4, 0.28, 1], contype=0,
                   conaffinity=0)
    world.add_light(pos=[0.5, -0.5, 2.0], dir=[0, 0.2, -1], diffuse=[0.8, 0.8, 0.8])
    cap_z = centre[2]
    bottle_top = cap_z - CAP_HALF_HEIGHT
    bottle = world.add_body(name="bottle", pos=[centre[0], centre[1], 0.0])
    bottle.add_geom(name="bottle_body", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                    size=[BOTTLE_RADIUS, bottle_top / 2, 0], pos=[0, 0, bottle_top / 2],
                    rgba=[0.15, 0.35, 0.6, 1], contype=0, conaffinity=0)
    cap = bottle.add_body(name="cap", pos=[0, 0, cap_z])
    # the hinge axis points down like the tool axis: the cap angle grows with wrist 3
    cap.add_joint(name=CAP_JOINT, type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, -1],
                  frictionloss=CAP_FRICTIONLOSS, damping=[CAP_DAMPING, 0.0, 0.0], armature=0.0005)
    cap.add_geom(name="cap_geom", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                 size=[CAP_RADIUS, CAP_HALF_HEIGHT, 0], rgba=[0.85, 0.85, 0.2, 1], contype=0,
                 conaffinity=2, condim=4, friction=[PAD_FRICTION, 0.02, 0.001], mass=0.05)
    # a stripe on the cap makes its rotation visible
    cap.add_geom(name="cap_mark", type=mujoco.mjtGeom.mjGEOM_BOX,
                 size=[CAP_RADIUS * 0.9, 0.004, 0.002], pos=[0, 0, CAP_HALF_HEIGHT],
                 rgba=[0.8, 0.1, 0.1, 1], contype=0, conaffinity=0, mass=0.001)
    return spec.to_xml()


def load_model():
    """A fresh ``mujoco.MjModel`` of the scene (compiled from the cached :func:`model_xml`)."""
    import mujoco

    return mujoco.MjModel.from_xml_string(model_xml())


@functools.lru_cache(maxsize=1)
def _shared_model():
    return load_model()


@dataclass(frozen=True)
class Indices:
    """Addresses of the arm, finger and cap joints in ``qpos`` / ``ctrl``."""

    arm_qpos: np.ndarray
    finger_qpos: np.ndarray
    cap_qpos: int
    arm_ctrl: np.ndarray
    finger_ctrl: np.ndarray


def indices(model) -> Indices:
    """:class:`Indices` of ``model`` (from names, so the order in the file does not matter)."""
    def jq(name):
        return int(model.jnt_qposadr[model.joint(name).id])

    return Indices(np.array([jq(n) for n in ARM_JOINTS]), np.array([jq(n) for n in FINGER_JOINTS]),
                   jq(CAP_JOINT), np.array([model.actuator(n).id for n in ARM_JOINTS]),
                   np.array([model.actuator(f"finger_act_{k}").id for k in range(3)]))


def gripper_to_finger(u) -> np.ndarray:
    """Finger slide target (m) for a gripper command ``u`` (0 open, 1 closed; clipped)."""
    u = np.clip(np.asarray(u, float), 0.0, 1.0)
    return u * (FINGER_OPEN_RADIUS - FINGER_CLOSED_RADIUS)


def tool_pose(q) -> tuple[np.ndarray, np.ndarray]:
    """Forward kinematics: gripper pad centre (3,) and tool axis (3,) for arm joints ``q``."""
    import mujoco

    q = np.asarray(q, float)
    if q.shape != (6,) or not np.all(np.isfinite(q)):
        raise ValueError(f"q must be 6 finite joint angles, got shape {q.shape}")
    model = _shared_model()
    data = mujoco.MjData(model)
    data.qpos[indices(model).arm_qpos] = q
    mujoco.mj_kinematics(model, data)
    gid = model.body("gripper").id
    rot = data.xmat[gid].reshape(3, 3)
    return data.xpos[gid] + rot @ np.array([0, 0, 0.08]), rot[:, 2].copy()


def cap_position() -> np.ndarray:
    """World position of the cap centre."""
    import mujoco

    model = _shared_model()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    return data.xpos[model.body("cap").id].copy()


# -- smooth target profiles ------------------------------------------------------------------

def _smoothstep(x):
    """Min-jerk ramp 0 -> 1 on x in [0, 1] (clipped outside)."""
    x = np.clip(x, 0.0, 1.0)
    return x ** 3 * (10 - 15 * x + 6 * x ** 2)


@dataclass(frozen=True)
class DemoParams:
    """What one demonstration varies: cycles, twist angle, wrist-3 start, twist share."""

    n_cycles: int
    twist: float
    wrist3_start: float
    twist_share: float

    @property
    def duration(self) -> float:
        return self.n_cycles * CYCLE_S


def sample_params(n_cycles: int, rng: np.random.Generator) -> DemoParams:
    """Per-demonstration variation: twist +-4 %, wrist-3 start +-0.05 rad, twist share +-0.03."""
    return DemoParams(int(n_cycles), TWIST_RAD * rng.uniform(0.96, 1.04),
                      rng.uniform(-0.05, 0.05), CYCLE_SPLIT[0] + rng.uniform(-0.03, 0.03))


def periodic_targets(params: DemoParams, times) -> np.ndarray:
    """Target ``(len(times), 7)``: joints (wrist 3 twisting) and gripper, at ``times`` (s).

    Each cycle: twist by ``params.twist`` (closed), open, turn back (open), close; min-jerk
    ramps; the other joints stay at :data:`Q_GRASP`.
    """
    times = np.asarray(times, float)
    share = params.twist_share
    rest = 1.0 - share
    # the remaining phases keep CYCLE_SPLIT's proportions
    s_open, s_back, s_close = np.array(CYCLE_SPLIT[1:]) / np.sum(CYCLE_SPLIT[1:]) * rest
    u = np.clip(times / CYCLE_S, 0.0, params.n_cycles)
    phase = u - np.minimum(np.floor(u), params.n_cycles - 1)  # in [0, 1], 1 only at the end
    b1, b2, b3 = share, share + s_open, share + s_open + s_back
    twist = np.where(phase < b2, _smoothstep(phase / share),
                     1.0 - _smoothstep((phase - b2) / s_back))
    grip = np.where(phase < b1, 1.0,
                    np.where(phase < b2, 1.0 - _smoothstep((phase - b1) / s_open),
                             np.where(phase < b3, 0.0, _smoothstep((phase - b3) / s_close))))
    out = np.tile(np.r_[Q_GRASP, 1.0], (len(times), 1))
    out[:, 0:5] = Q_GRASP[:5]
    out[:, 5] = params.wrist3_start + params.twist * twist
    out[:, 6] = grip
    return out


# -- simulation ------------------------------------------------------------------------------

APPROACH_S, SETTLE_S, CLOSE_S = 1.0, 0.2, 0.4


def _set_ctrl(data, idx, q, u):
    data.ctrl[idx.arm_ctrl] = q
    data.ctrl[idx.finger_ctrl] = gripper_to_finger(u)


def _grasp(model, data, idx, q_start, u_start) -> None:
    """From the pre-grasp pose: descend to ``q_start`` (open), settle, close to ``u_start``."""
    import mujoco

    q_pre = Q_PREGRASP.copy()
    q_pre[5] = q_start[5]
    data.qpos[idx.arm_qpos] = q_pre
    _set_ctrl(data, idx, q_pre, 0.0)
    mujoco.mj_forward(model, data)
    n_app = int(round(APPROACH_S / TIMESTEP))
    for k in range(n_app):
        s = _smoothstep((k + 1) / n_app)
        _set_ctrl(data, idx, q_pre + s * (q_start - q_pre), 0.0)
        mujoco.mj_step(model, data)
    for _ in range(int(round(SETTLE_S / TIMESTEP))):
        mujoco.mj_step(model, data)
    n_close = int(round(CLOSE_S / TIMESTEP))
    for k in range(n_close):
        _set_ctrl(data, idx, q_start, u_start * _smoothstep((k + 1) / n_close))
        mujoco.mj_step(model, data)
    for _ in range(int(round(SETTLE_S / TIMESTEP))):
        mujoco.mj_step(model, data)


@dataclass
class Rollout:
    """One simulated run of the periodic part.

    ``times (n_steps,)`` in seconds, ``targets (n_steps, 7)``, ``cap_angle (n_steps,)`` (rad,
    relative to the start, positive = the twist direction), ``wrist3 (n_steps,)`` measured,
    and ``qpos (n_frames, nq)`` sampled at ``fps`` for animation (approach included).
    """

    times: np.ndarray
    targets: np.ndarray
    cap_angle: np.ndarray
    wrist3: np.ndarray
    qpos: np.ndarray
    fps: float

    @property
    def total_turn(self) -> float:
        return float(self.cap_angle[-1])


def _simulate(target_fn, duration: float, q_start, u_start, n_steps: int, fps: float) -> Rollout:
    import mujoco

    model = _shared_model()
    data = mujoco.MjData(model)
    idx = indices(model)
    frame_every = max(1, int(round(1.0 / (fps * TIMESTEP))))
    frames = []

    _grasp(model, data, idx, np.asarray(q_start, float), float(u_start))
    n_sim = int(round(duration / TIMESTEP))
    sim_t = np.arange(n_sim + 1) * TIMESTEP
    targets_sim = target_fn(sim_t)
    cap = np.empty(n_sim + 1)
    w3 = np.empty(n_sim + 1)
    cap0 = data.qpos[idx.cap_qpos]
    w3_adr = idx.arm_qpos[5]
    cap[0], w3[0] = 0.0, data.qpos[w3_adr]
    frames.append(data.qpos.copy())
    for k in range(n_sim):
        _set_ctrl(data, idx, targets_sim[k + 1, :6], targets_sim[k + 1, 6])
        mujoco.mj_step(model, data)
        cap[k + 1] = data.qpos[idx.cap_qpos] - cap0
        w3[k + 1] = data.qpos[w3_adr]
        if (k + 1) % frame_every == 0:
            frames.append(data.qpos.copy())
    times = np.linspace(0.0, duration, n_steps)
    return Rollout(times, target_fn(times), np.interp(times, sim_t, cap),
                   np.interp(times, sim_t, w3), np.array(frames),
                   1.0 / (frame_every * TIMESTEP))


def demonstrate(n_cycles: int, rng: np.random.Generator | None = None, *, n_steps: int = 400,
                fps: float = 25.0, params: DemoParams | None = None) -> Rollout:
    """One scripted bottle-opening demonstration with ``n_cycles`` twists (3..6 in the thesis).

    The expert descends from the pre-grasp pose onto the cap, closes the gripper, and then
    ``n_cycles`` times twists wrist 3 by about :data:`TWIST_RAD`, opens, turns back and closes
    again; the other joints hold :data:`Q_GRASP`.  Targets are driven at the physics rate from
    their closed-form min-jerk profiles and recorded, with the cap angle, at ``n_steps``
    evenly spaced times of the periodic part (the approach is cropped, as the thesis cropped its
    recordings to the turning).

    Parameters
    ----------
    n_cycles
        Number of twist cycles (1 to 10).
    rng
        Draws the per-demonstration variation (:func:`sample_params`); ``None`` for none.
    n_steps
        Samples of the recorded trajectory.
    fps
        Frame rate of ``qpos`` for animation.
    params
        Give the variation explicitly instead of drawing it.
    """
    if isinstance(n_cycles, bool) or not isinstance(n_cycles, int | np.integer):
        raise TypeError(f"n_cycles must be an integer, got {type(n_cycles).__name__}")
    if not 1 <= n_cycles <= 10:
        raise ValueError(f"n_cycles must lie in 1..10, got {n_cycles}")
    n_steps = check_positive_int("n_steps", n_steps, minimum=2)
    if params is None:
        params = (sample_params(n_cycles, rng) if rng is not None
                  else DemoParams(int(n_cycles), TWIST_RAD, 0.0, CYCLE_SPLIT[0]))
    elif params.n_cycles != n_cycles:
        raise ValueError(f"params.n_cycles={params.n_cycles} differs from n_cycles={n_cycles}")
    start = periodic_targets(params, [0.0])[0]
    return _simulate(lambda t: periodic_targets(params, t), params.duration, start[:6],
                     start[6], n_steps, fps)


#: Admissible target ranges for :func:`execute`: joints within +-pi/2 (wrist 3: +-pi) of the
#: grasp configuration, the gripper command in [-0.5, 1.5] (clipped to [0, 1]).
JOINT_TOLERANCE = np.array([np.pi / 2] * 5 + [np.pi])


def execute(trajectory, duration: float, *, fps: float = 25.0) -> Rollout:
    """Play a ``(n_steps, 7)`` target trajectory (6 joint targets in rad, gripper command).

    The robot grasps the cap exactly as in :func:`demonstrate`, at the trajectory's first row,
    then follows the rows (linearly interpolated to the physics rate) over ``duration``
    seconds.  Returns a :class:`Rollout` with the cap angle.

    Raises
    ------
    TypeError
        If ``trajectory`` is not numeric.
    ValueError
        On a wrong shape, NaN/inf, joint targets far from the workspace, or a bad duration.
    """
    try:
        traj = np.asarray(trajectory, dtype=float)
    except (TypeError, ValueError):
        raise TypeError("trajectory must be a numeric (n_steps, 7) array") from None
    if traj.ndim != 2 or traj.shape[1] != 7 or traj.shape[0] < 2:
        raise ValueError(f"trajectory must have shape (n_steps >= 2, 7), got {traj.shape}")
    if not np.all(np.isfinite(traj)):
        raise ValueError("trajectory contains NaN or infinite values")
    far = np.abs(traj[:, :6] - Q_GRASP) > JOINT_TOLERANCE
    if far.any():
        j = int(np.argwhere(far)[0, 1])
        raise ValueError(f"trajectory column {j} ({ARM_JOINTS[j]}) leaves the range "
                         f"Q_GRASP +- {JOINT_TOLERANCE[j]:.2f} rad")
    if np.any(traj[:, 6] < -0.5) or np.any(traj[:, 6] > 1.5):
        raise ValueError("trajectory column 6 (gripper command) must lie in [-0.5, 1.5]")
    if isinstance(duration, bool) or not isinstance(duration, int | float | np.floating):
        raise TypeError(f"duration must be a number of seconds, got {type(duration).__name__}")
    if not 0.1 <= duration <= 60.0:
        raise ValueError(f"duration must lie in [0.1, 60] s, got {duration}")
    grid = np.linspace(0.0, float(duration), len(traj))

    def target_fn(t):
        return np.stack([np.interp(t, grid, traj[:, j]) for j in range(7)], axis=1)

    return _simulate(target_fn, float(duration), traj[0, :6], traj[0, 6], len(traj), fps)


def render_image(qpos=None, *, width: int = 640, height: int = 480, camera=None) -> np.ndarray:
    """An offscreen RGB image ``(height, width, 3)`` of the scene (``MUJOCO_GL=egl`` headless).

    ``camera`` is ``(lookat (3,), distance, azimuth, elevation)``; ``qpos`` a pose (default:
    the grasp configuration with the gripper open).
    """
    import mujoco

    from lfdbook import headless  # noqa: F401  (sets MUJOCO_GL before the renderer starts)

    model = _shared_model()
    data = mujoco.MjData(model)
    idx = indices(model)
    if qpos is None:
        data.qpos[idx.arm_qpos] = Q_GRASP
    else:
        qpos = np.asarray(qpos, float)
        if qpos.shape != (model.nq,):
            raise ValueError(f"qpos must have shape ({model.nq},), got {qpos.shape}")
        data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    default = (cap_position() * [0.6, 0.6, 1.0] + [0, 0, 0.1], 1.9, 135.0, -20.0)
    lookat, distance, azimuth, elevation = camera or default
    cam = mujoco.MjvCamera()
    cam.lookat[:] = lookat
    cam.distance, cam.azimuth, cam.elevation = distance, azimuth, elevation
    with mujoco.Renderer(model, height, width) as renderer:
        renderer.update_scene(data, cam)
        return renderer.render().copy()
