"""CNEP against CNMP around an obstacle on the simulated Baxter (thesis Section 4.4.5.1).

The thesis shows a Baxter two kinesthetic demonstrations that reach a button on the table,
one passing a box on its left and one on its right, from two slightly different starts.  A
CNMP and a CNEP are trained on them (once on the 7-D end-effector pose, once on the 7 joint
angles) and conditioned on a start half-way between the demonstrations' starts.  The CNMP
averages the two ways round and drives into the box; the CNEP's gate picks one expert, i.e.
one side, and passes (Figures 4.11 and 4.12).  This module rebuilds that experiment in MuJoCo
on :mod:`lfdbook.sim.baxter`:

* :func:`scene` -- Baxter, the table, a grey box (geom ``"obstacle"``) and a red button (geom
  ``"button"``) behind it;
* :func:`demonstrations` -- two scripted, smooth Cartesian paths (cubic splines through via
  points, the gripper pointing down and closed), executed through inverse kinematics and
  recorded as joints and as the forward kinematics of those joints;
* :func:`make_model` / :func:`train_model` -- the parameter-matched CNMP and CNEP (K = 2) of
  :mod:`lfdbook.chapters.cnep_benchmarks`, trained on the normalised demonstrations and cached on
  disk;
* :func:`rollout` -- condition on a start at t = 0, predict (CNEP: the argmax expert), pass
  the prediction through the PID via-point controller of :mod:`lfdbook.control.pid`, execute it
  (Cartesian: through IK; joint: directly) and measure it with MuJoCo's contacts;
* :func:`evaluate`, :func:`summarise`, :func:`claim_holds` -- the collision, reach and press
  rates over many starts (Wilson intervals, :func:`lfdbook.evaluation.stats.wilson_interval`), the
  paired exact McNemar test of CNEP against CNMP (:func:`lfdbook.evaluation.stats.mcnemar_exact`)
  and the expert-by-side table of each CNEP (:func:`expert_side_table`).

The arm is replayed kinematically (see :mod:`lfdbook.sim.baxter`), so a collision is a property of
the commanded motion: MuJoCo's collision detection between the arm's collision geoms and the
box decides it, frame by frame.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lfdbook import paths
from lfdbook.seeding import check_seed
from lfdbook.sim import baxter
from lfdbook.validation import check_choice, check_instance, check_positive_int

#: Where trained networks are cached (a build product, never committed).
CACHE_DIR = paths.CACHE_DIR / "baxter_obstacle"

# -- the scene -------------------------------------------------------------------------------------
#: The box: centre (x, y) on the table and half sizes (x, y, z); its top is 22 cm above the table.
BOX_CENTRE = (0.66, -0.45)
BOX_HALF = (0.05, 0.07, 0.11)
#: The button: a short cylinder on the table behind the box (centre x, y; radius; half height).
BUTTON_CENTRE = (0.82, -0.45)
BUTTON_RADIUS = 0.035
BUTTON_HALF_HEIGHT = 0.015
BUTTON_TOP = baxter.TABLE_TOP + 2 * BUTTON_HALF_HEIGHT
#: How far a press pushes the finger tips into the button's top (its travel).
BUTTON_TRAVEL = 0.008
#: Grip-site height at the end of a press: the closed finger tips reach about 13.5 mm below
#: the grip site.
PRESS_Z = BUTTON_TOP + 0.0135 - BUTTON_TRAVEL
#: The gripper is closed throughout (a closed gripper presses; open fingers would straddle it).
GRIPPER = 0.0
#: Geoms an executed path must not touch.
OBSTACLE = "obstacle"
TABLE = "table"

# -- the demonstrations ----------------------------------------------------------------------------
N_STEPS = 200
SIDES = ("left", "right")  # +y and -y of the box, as the robot faces the table
#: The two starts differ by 4 cm in y (the thesis' starts differ slightly, too).
START_X, START_Z, START_HALF_GAP = 0.47, -0.06, 0.02
#: Via-point times and, per via point, (x, lateral offset from the box's y (sign = side), z).
#: The press is reached at the last via time and held until t = 1.
VIA_T = (0.0, 0.27, 0.46, 0.64, 0.78, 0.92)
VIA_XYZ = ((START_X, START_HALF_GAP, START_Z), (0.56, 0.20, -0.08), (0.67, 0.24, -0.08),
           (0.79, 0.16, -0.09), (BUTTON_CENTRE[0], 0.0, -0.12),
           (BUTTON_CENTRE[0], 0.0, PRESS_Z))
#: Spaces a network can be trained in, and the methods compared.
SPACES = ("cartesian", "joint")
METHODS = ("CNMP", "CNEP")
#: A grip site within this distance (m) of the press target at the end has reached the button
#: (the button's radius is 3.5 cm).
REACH_TOLERANCE = 0.03
#: A press is a contact with the button in the last frames of a path.
PRESS_FRAMES = 20


def scene_spec():
    """``MjSpec``: :func:`lfdbook.sim.baxter.base_spec` plus the box and the button (group 2)."""
    import mujoco

    spec = baxter.base_spec()
    world = spec.worldbody
    hx, hy, hz = BOX_HALF
    world.add_geom(name=OBSTACLE, type=mujoco.mjtGeom.mjGEOM_BOX, size=[hx, hy, hz],
                   pos=[BOX_CENTRE[0], BOX_CENTRE[1], baxter.TABLE_TOP + hz],
                   rgba=[0.55, 0.57, 0.62, 1], contype=1, conaffinity=1, group=2)
    world.add_geom(name="button", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                   size=[BUTTON_RADIUS, BUTTON_HALF_HEIGHT, 0],
                   pos=[BUTTON_CENTRE[0], BUTTON_CENTRE[1],
                        baxter.TABLE_TOP + BUTTON_HALF_HEIGHT],
                   rgba=[0.85, 0.12, 0.1, 1], contype=1, conaffinity=1, group=2)
    return spec


@functools.lru_cache(maxsize=1)
def scene() -> baxter.Baxter:
    """The compiled obstacle scene (one per process; compiling takes about a second)."""
    return baxter.Baxter(scene_spec())


def press_target() -> np.ndarray:
    """Where the grip site ends a press: above the button's centre at :data:`PRESS_Z`."""
    return np.array([BUTTON_CENTRE[0], BUTTON_CENTRE[1], PRESS_Z])


def draw_table_top(ax) -> None:
    """Draw the box, the button and the table's extent in a top view.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes to draw in (x forward, y to the robot's left, equal aspect).

    Raises
    ------
    TypeError
        If ``ax`` is not a matplotlib ``Axes``.
    """
    from matplotlib.axes import Axes
    from matplotlib.patches import Circle, Rectangle

    check_instance("ax", ax, Axes, "a matplotlib Axes")
    hx, hy, _ = BOX_HALF
    ax.add_patch(Rectangle((BOX_CENTRE[0] - hx, BOX_CENTRE[1] - hy), 2 * hx, 2 * hy,
                           color="0.55", alpha=0.8, label="box"))
    ax.add_patch(Circle(BUTTON_CENTRE, BUTTON_RADIUS, color="crimson", alpha=0.7,
                        label="button"))
    ax.set_xlim(0.42, 0.9)
    ax.set_ylim(-0.78, -0.12)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def via_points(side: str) -> tuple[np.ndarray, np.ndarray]:
    """The via-point times ``(P,)`` and grip-site positions ``(P, 3)`` of one demonstration."""
    s = 1.0 if check_choice("side", side, SIDES) == "left" else -1.0
    xyz = np.array(VIA_XYZ, float)
    pos = np.c_[xyz[:, 0], BOX_CENTRE[1] + s * xyz[:, 1], xyz[:, 2]]
    return np.array(VIA_T), pos


def cartesian_path(side: str, n_steps: int = N_STEPS) -> np.ndarray:
    """``(n_steps, 7)`` poses of one scripted demonstration (position spline, gripper down).

    A clamped cubic spline through :func:`via_points` (twice continuously differentiable, at
    rest at both ends), then the press held from the last via time to t = 1.
    """
    from scipy.interpolate import CubicSpline

    n_steps = check_positive_int("n_steps", n_steps, minimum=10)
    vt, vp = via_points(side)
    t = np.minimum(np.linspace(0.0, 1.0, n_steps), vt[-1])
    pos = CubicSpline(vt, vp, bc_type="clamped")(t)
    return np.c_[pos, np.tile(baxter.QUAT_DOWN, (n_steps, 1))]


@dataclass(frozen=True)
class ObstacleDemos:
    """The two demonstrations: times ``(T,)``, joints and poses ``(2, T, 7)``, IK errors."""

    t: np.ndarray
    joints: np.ndarray
    poses: np.ndarray
    ik_position_error: np.ndarray  # (2,) largest per demonstration, m
    sides: tuple[str, ...] = SIDES

    def space(self, space: str) -> np.ndarray:
        """``(2, T, 7)`` values of ``space`` (``"cartesian"``: poses, ``"joint"``: joints)."""
        return self.poses if check_choice("space", space, SPACES) == "cartesian" else self.joints

    @property
    def starts(self) -> np.ndarray:
        """``(2, 3)`` start positions of the grip site."""
        return self.poses[:, 0, :3]

    @property
    def midpoint(self) -> np.ndarray:
        """``(3,)`` the point half-way between the two starts."""
        return self.starts.mean(axis=0)


@functools.lru_cache(maxsize=2)
def demonstrations(n_steps: int = N_STEPS) -> ObstacleDemos:
    """Both demonstrations executed through IK (seeded from :data:`lfdbook.sim.baxter.Q_READY`).

    The joints are what the IK returned; the poses are their forward kinematics, so the two
    recordings describe one and the same motion, as on the real robot.
    """
    b = scene()
    joints, poses, errs = [], [], []
    for side in SIDES:
        path = cartesian_path(side, n_steps)
        q0, _, _ = b.ik(path[0])
        res = b.ik_path(path, q0)
        joints.append(res.q)
        poses.append(b.fk_many(res.q, reference=baxter.QUAT_DOWN))
        errs.append(float(res.position_error.max()))
    return ObstacleDemos(np.linspace(0.0, 1.0, n_steps), np.stack(joints), np.stack(poses),
                         np.array(errs))


def align_quaternions(poses, reference=baxter.QUAT_DOWN) -> np.ndarray:
    """Poses ``(7,)`` or ``(T, 7)`` with each quaternion's sign chosen to agree with
    ``reference`` (q and -q are the same rotation; a network must see one of them).

    Forward kinematics does this itself (``Baxter.fk(q, reference=...)``); this is for poses
    computed otherwise, e.g. an average of demonstrations."""
    p = np.array(poses, dtype=float)
    flat = p.reshape(-1, 7)
    flip = flat[:, 3:] @ np.asarray(reference, float) < 0
    flat[flip, 3:] *= -1
    return flat.reshape(p.shape)


# -- measuring an executed path --------------------------------------------------------------------
def clearance(q, geom: str = OBSTACLE) -> np.ndarray:
    """Per frame of a joint path ``q`` ``(T, 7)``: the signed distance (m) between the arm's
    collision geoms and ``geom``, from ``mujoco.mj_geomDistance`` (negative: penetration).

    Distances above 0.5 m are reported as 0.5.
    """
    import mujoco

    b = scene()
    m, d = b.model, b.data
    target = int(b.geom_ids([geom])[0])
    arm = [int(g) for g in b.arm_geoms
           if (m.geom_contype[g] & m.geom_conaffinity[target])
           or (m.geom_contype[target] & m.geom_conaffinity[g])]
    full = b.qpos_path(q, GRIPPER)
    out = np.empty(len(full))
    for t in range(len(full)):
        d.qpos[:] = full[t]
        mujoco.mj_kinematics(m, d)
        out[t] = min(mujoco.mj_geomDistance(m, d, g, target, 0.5, None) for g in arm)
    return out


def measure(q) -> dict:
    """What an executed joint path ``q`` ``(T, 7)`` did: contacts with the box and the table
    (MuJoCo's collision detection), the box clearance, the distance to the press target at
    the end (``reached``: within :data:`REACH_TOLERANCE`) and whether the gripper touched the
    button in the last :data:`PRESS_FRAMES` frames (``pressed``)."""
    b = scene()
    q = np.asarray(q, float)
    box = b.contacts(q, [OBSTACLE], GRIPPER)
    table = b.contacts(q, [TABLE], GRIPPER)
    path = b.fk_many(q)[:, :3]
    dist = float(np.linalg.norm(path[-1] - press_target()))
    pressed = bool((b.contacts(q[-PRESS_FRAMES:], ["button"], GRIPPER) > 0).any())
    hit = np.flatnonzero(box > 0)
    return {"collided": bool(hit.size), "collision_frames": int(hit.size),
            "first_collision": int(hit[0]) if hit.size else -1,
            "max_penetration": float(box.max()), "table_contact": bool((table > 0).any()),
            "table_penetration": float(table.max()),
            "min_clearance": float(clearance(q).min()), "button_distance": dist,
            "reached": dist < REACH_TOLERANCE, "pressed": pressed, "side": side_of(path),
            "path": path}


def side_of(path) -> str:
    """Which way a grip-site path ``(T, >=2)`` passes the box: ``"left"`` (+y), ``"right"``
    (-y) or ``"through"``, from its mean y over the frames where x lies within the box."""
    p = np.asarray(path, float)
    if p.ndim != 2 or p.shape[1] < 2:
        raise ValueError(f"path must have shape (T, 2 or more), got {p.shape}")
    inside = np.abs(p[:, 0] - BOX_CENTRE[0]) <= BOX_HALF[0]
    if not inside.any():
        return "through" if abs(p[:, 1].mean() - BOX_CENTRE[1]) <= BOX_HALF[1] else (
            "left" if p[:, 1].mean() > BOX_CENTRE[1] else "right")
    dy = float(p[inside, 1].mean() - BOX_CENTRE[1])
    if dy > BOX_HALF[1]:
        return "left"
    if dy < -BOX_HALF[1]:
        return "right"
    return "through"


# -- the networks ----------------------------------------------------------------------------------
#: Per-dimension normalisation floors: positions (m), quaternion entries, joints (rad).  The
#: quaternion stays "down" to within IK error (~1e-4): dividing by that spread would turn IK
#: noise into unit-variance targets, so such nearly constant columns keep a floor scale.
SCALE_FLOOR = {"cartesian": np.array([0.01] * 3 + [0.05] * 4), "joint": np.full(7, 0.02)}
#: The author's synthetic recipe (batch 32, up to 10 observations and 10 targets), with Adam
#: at 1e-3 instead of 3e-4 and a cosine decay of the learning rate to 5 % of it (two
#: demonstrations are learned in a few thousand iterations that way).
RECIPE = {"batch_size": 32, "n_max": 10, "m_max": 10, "lr": 1e-3}
#: Where the cosine learning-rate decay ends, as a fraction of ``RECIPE["lr"]``.
LR_FINAL_FRACTION = 0.05
N_EXPERTS = 2


def normaliser(space: str, demos: ObstacleDemos | None = None):
    """The per-dimension :class:`~lfdbook.data.demonstrations.Normaliser`
    of ``space`` (see SCALE_FLOOR)."""
    from lfdbook.data.demonstrations import Normaliser

    demos = demonstrations() if demos is None else demos
    flat = demos.space(space).reshape(-1, 7)
    return Normaliser(flat.mean(axis=0), np.maximum(flat.std(axis=0), SCALE_FLOOR[space]))


def training_set(space: str, demos: ObstacleDemos | None = None):
    """The two demonstrations of ``space``, normalised, as
    :class:`~lfdbook.data.demonstrations.Demonstrations`."""
    from lfdbook.data.demonstrations import Demonstrations

    demos = demonstrations() if demos is None else demos
    norm = normaliser(space, demos)
    return Demonstrations(norm.transform(demos.space(space)), demos.t, labels=np.array([0, 1]))


def matched_cnmp_width(d_y: int = 7, n_steps: int = N_STEPS) -> int:
    """Query-network width of a CNMP with as many parameters as the K = 2 CNEP.

    A one-hidden-layer query network of width ``h`` on ``D`` inputs with ``2 d_y`` outputs has
    ``(D + 1 + 2 d_y) h + 2 d_y`` parameters; ``h`` matches the CNEP's gate plus experts.
    """
    from lfdbook.chapters import common
    from lfdbook.models.sizing import n_params, one_layer_width

    cnep = make_model("CNEP", d_y=d_y, n_steps=n_steps)
    rest = n_params(cnep.gate) + n_params(cnep.experts)
    return one_layer_width(rest, common.LATENT_DIM + common.PE_DIM, 2 * d_y)


def make_model(method: str, *, d_y: int = 7, n_steps: int = N_STEPS):
    """The CNMP or CNEP of Chapter 4's synthetic sizes (:mod:`lfdbook.chapters.cnep_benchmarks`):
    one hidden layer of 128 in the encoder and in each expert, latent 128, the positional phase;
    the CNMP's query network is widened to the CNEP's parameter count."""
    from lfdbook.chapters import common
    from lfdbook.models.cnep import CNEP
    from lfdbook.models.cnp import CNMP

    d_y = check_positive_int("d_y", d_y)
    if method == "CNEP":
        return CNEP(d_y=d_y, n_experts=N_EXPERTS, encoder_widths=common.ENCODER_WIDTHS,
                    latent_dim=common.LATENT_DIM, decoder_widths=common.EXPERT_WIDTHS,
                    phase=common.phase_for(n_steps))
    if method == "CNMP":
        return CNMP(d_y=d_y, encoder_widths=common.ENCODER_WIDTHS, latent_dim=common.LATENT_DIM,
                    decoder_widths=(matched_cnmp_width(d_y, n_steps),),
                    phase=common.phase_for(n_steps))
    raise ValueError(f"method must be one of {METHODS}, got {method!r}")


def training_spec(method: str, space: str, *, n_iters: int, seed: int = 0,
                  demos: ObstacleDemos | None = None) -> dict:
    """Everything that changes the weights :func:`train_model` produces (its cache key): the
    data (scene, via points, the digest of the recorded joints' and poses' bytes), the
    normalisation floors, the network's configuration (sizes, phase, expert count, CNEP's loss
    weights), the recipe, the schedule, the iterations and the seed."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    check_choice("space", space, SPACES)
    n_iters = check_positive_int("n_iters", n_iters)
    seed = check_seed(seed)
    demos = demonstrations() if demos is None else demos
    n_steps = len(demos.t)
    from lfdbook.cache import data_digest

    return {"method": method, "space": space, "n_iters": n_iters,
            "seed": seed, "recipe": RECIPE, "schedule": {"cosine": LR_FINAL_FRACTION},
            "model": make_model(method, n_steps=n_steps).config(),
            "scale_floor": SCALE_FLOOR[space].tolist(), "via_t": VIA_T, "via_xyz": VIA_XYZ,
            "box": [BOX_CENTRE, BOX_HALF], "n_steps": n_steps,
            "demos": data_digest(demos.t, demos.joints, demos.poses)}


def train_model(method: str, space: str, *, n_iters: int, seed: int = 0,
                cache_dir: str | Path | None = CACHE_DIR):
    """Train (or load from the cache) ``method`` on the demonstrations of ``space``.

    CNEP draws one set of context times per batch (its gate must then split the batch by the
    values, see :func:`lfdbook.training.fit`), CNMP one per sample; both train with
    :data:`RECIPE`, keep no validation set (there are two demonstrations) and are cached under
    :func:`training_spec` and this module's source (:func:`lfdbook.training.cached_model`).
    """
    from lfdbook.seeding import seed_everything
    from lfdbook.training import cached_model, cosine_schedule, fit

    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    check_choice("space", space, SPACES)
    n_iters = check_positive_int("n_iters", n_iters)
    seed = check_seed(seed)
    demos = demonstrations()
    spec = training_spec(method, space, n_iters=n_iters, seed=seed, demos=demos)

    def train():
        data = training_set(space, demos)
        seed_everything(seed)
        model = make_model(method, n_steps=data.n_steps)
        fit(model, data, None, n_iters=n_iters, seed=seed, shared_times=method == "CNEP",
            lr_schedule=cosine_schedule(LR_FINAL_FRACTION), progress=False, **RECIPE)
        return model

    return cached_model(f"{space}-{method}-s{seed}-{n_iters}", spec, train,
                        sources=["lfdbook.chapters.baxter_obstacle"], cache_dir=cache_dir)


def _train_worker(args) -> None:
    method, space, n_iters, seed, cache_dir = args
    train_model(method, space, n_iters=n_iters, seed=seed, cache_dir=cache_dir)


def train_models(seeds, *, n_iters: int, processes: int = 1,
                 cache_dir: str | Path | None = CACHE_DIR) -> dict:
    """Every (method, space, seed) network, ``{(method, space, seed): model}``.

    With ``processes > 1`` (and a cache) the trainings run in one-thread worker processes
    (:func:`lfdbook.runner.run_jobs`) first and are then loaded from the cache, so a result
    never depends on ``processes``.
    """
    from lfdbook.runner import run_jobs

    seeds = [check_seed(s) for s in seeds]
    if not seeds:
        raise ValueError("seeds is empty")
    processes = check_positive_int("processes", processes)
    jobs = [(m, s, n_iters, seed, None if cache_dir is None else str(cache_dir))
            for seed in seeds for s in SPACES for m in METHODS]
    if processes > 1 and cache_dir is not None:
        run_jobs(_train_worker, jobs, processes=processes, desc="trainings", progress=False)
    return {(m, s, seed): train_model(m, s, n_iters=n_iters, seed=seed, cache_dir=cache_dir)
            for m, s, _, seed, _ in jobs}


#: Budgets per profile: iterations per network, training seeds (quick and smoke use the
#: notebook's SEED), conditioning starts.  ``smoke`` only runs every cell.
PROFILES = {
    "smoke": {"n_iters": 60, "seeds": None, "n_starts": 3, "processes": 1},
    "quick": {"n_iters": 6000, "seeds": None, "n_starts": 20, "processes": 2},
    "full": {"n_iters": 12000, "seeds": (0, 1, 2), "n_starts": 20, "processes": 2},
}


def profile_settings(profile: str, seed: int = 0) -> dict:
    """A copy of :data:`PROFILES` for ``profile`` with its training seeds filled in."""
    from lfdbook.profiles import get_profile

    cfg = dict(PROFILES[get_profile(profile).name])
    if cfg["seeds"] is None:
        cfg["seeds"] = (check_seed(seed),)
    return cfg


# -- one rollout -----------------------------------------------------------------------------------
#: The PID via-point controller's settings: the correction fades over 20 of the 200 steps.
PID = {"decay_steps": 20, "kp": 20.0}


def conditioning_starts(n: int, seed: int = 0, *, radius: float = 0.01,
                        demos: ObstacleDemos | None = None) -> np.ndarray:
    """``(n, 3)`` start positions: the demonstrations' midpoint plus seeded offsets drawn
    uniformly from a cube of half-width ``radius`` metres (half the start gap or less)."""
    n = check_positive_int("n", n)
    radius = float(radius)
    if not 0.0 <= radius <= START_HALF_GAP:
        raise ValueError(f"radius must lie in [0, {START_HALF_GAP}] m, got {radius}")
    demos = demonstrations() if demos is None else demos
    rng = np.random.default_rng(check_seed(seed))
    return demos.midpoint + rng.uniform(-radius, radius, size=(n, 3))


def start_state(position, demos: ObstacleDemos | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The arm at a start ``position`` ``(3,)`` with the gripper down: ``(joints, pose)``.

    The joints come from IK seeded with the mean of the demonstrations' first joints; the pose
    is their forward kinematics (how the demonstrations were recorded), its quaternion sign
    that of the demonstrations.
    """
    p = np.asarray(position, float)
    if p.shape != (3,) or not np.isfinite(p).all():
        raise ValueError(f"position must be 3 finite numbers, got {np.shape(position)}")
    demos = demonstrations() if demos is None else demos
    b = scene()
    q, _, _ = b.ik(np.r_[p, baxter.QUAT_DOWN], demos.joints[:, 0].mean(axis=0))
    return q, b.fk(q, reference=baxter.QUAT_DOWN)


def predict(model, space: str, start_value, demos: ObstacleDemos | None = None) -> dict:
    """Condition ``model`` on ``start_value`` (7 values of ``space``) at t = 0 and predict the
    whole trajectory (de-normalised); a CNEP answers with its argmax expert."""
    from lfdbook.models.cnep import CNEP

    demos = demonstrations() if demos is None else demos
    norm = normaliser(space, demos)
    y0 = np.asarray(start_value, float)
    if y0.shape != (7,):
        raise ValueError(f"start_value must have 7 entries, got shape {y0.shape}")
    pred = model.predict(np.zeros(1), norm.transform(y0)[None], demos.t)
    out = {"mean": norm.inverse(pred.mean)}
    if isinstance(model, CNEP):
        out["gate"] = np.asarray(pred.gate)
        out["expert"] = int(pred.expert)
    return out


def rollout(model, space: str, start_position, demos: ObstacleDemos | None = None) -> dict:
    """One conditioned, controlled and executed trajectory from ``start_position`` ``(3,)``.

    The prediction goes through :func:`lfdbook.control.pid.pid_via_points` with the start as its via
    point at t = 0 (and the robot starting there); a Cartesian one is then turned into joints
    by IK from the start joints.  Returns :func:`measure`'s dict plus ``joints`` (T, 7),
    ``prediction``, ``ik_error`` (the largest IK position error along the executed Cartesian
    path, m; NaN in joint space) and, for a CNEP, ``gate`` and ``expert``.
    """
    from lfdbook.control.pid import pid_via_points

    demos = demonstrations() if demos is None else demos
    check_choice("space", space, SPACES)
    q0, pose0 = start_state(start_position, demos)
    y0 = pose0 if space == "cartesian" else q0
    pred = predict(model, space, y0, demos)
    traj = pid_via_points(pred["mean"], demos.t, [0.0], y0[None], x0=y0, **PID)
    if space == "cartesian":
        traj[:, 3:] = baxter.quat_normalise(traj[:, 3:])
        ik = scene().ik_path(traj, q0)
        joints, ik_error = ik.q, float(ik.position_error.max())
    else:
        b = scene()
        joints, ik_error = np.clip(traj, b.lower, b.upper), float("nan")  # no IK in joint space
    out = measure(joints)
    out.update(joints=joints, prediction=pred["mean"], start=np.asarray(start_position, float),
               ik_error=ik_error)
    for key in ("gate", "expert"):
        if key in pred:
            out[key] = pred[key]
    return out


def evaluate(model, method: str, space: str, starts, *, seed: int = 0) -> list[dict]:
    """:func:`rollout` from every start ``(n, 3)``; each result is tagged with the method,
    space, training seed and start index.  ``method`` must name ``model``'s class."""
    from lfdbook.models.cnep import CNEP
    from lfdbook.models.cnp import CNMP

    classes = {"CNEP": CNEP, "CNMP": CNMP}
    if method not in classes:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if not isinstance(model, classes[method]):
        raise TypeError(f"method {method!r} needs a {classes[method].__name__} model, got "
                        f"{type(model).__name__}")
    check_choice("space", space, SPACES)
    starts = np.asarray(starts, float)
    if starts.ndim != 2 or starts.shape[1] != 3 or len(starts) == 0:
        raise ValueError(f"starts must have shape (n, 3), got {starts.shape}")
    runs = []
    for i, s in enumerate(starts):
        r = rollout(model, space, s)
        r.update(method=method, space=space, seed=int(seed), start_index=i)
        runs.append(r)
    return runs


# -- statistics ------------------------------------------------------------------------------------
#: The claim's thresholds: CNEP collision-free in at least FREE_RATE of the runs (pooled over
#: seeds and starts), pressing the button in at least PRESS_RATE of them, and CNMP colliding
#: more often with a one-sided exact McNemar p below ALPHA, in each space.
FREE_RATE, PRESS_RATE, ALPHA = 0.95, 0.90, 0.05


def _group_summary(group) -> dict:
    from lfdbook.evaluation.stats import wilson_interval

    seeds = sorted({r["seed"] for r in group})

    def per_seed(key):
        return [float(np.mean([r[key] for r in group if r["seed"] == s])) for s in seeds]

    hits = np.array([r["collided"] for r in group])
    sides = [r["side"] for r in group]
    ik = [r["ik_error"] for r in group if np.isfinite(r.get("ik_error", np.nan))]
    out = {"n": len(group), "seeds": seeds, "collisions": int(hits.sum()),
           "rate": float(hits.mean()), "wilson": wilson_interval(int(hits.sum()), len(hits)),
           "per_seed_rate": per_seed("collided"),
           "max_penetration": float(max(r["max_penetration"] for r in group)),
           "worst_clearance": float(min(r["min_clearance"] for r in group)),
           "table_contacts": int(sum(r["table_contact"] for r in group)),
           "button_distance": float(np.mean([r["button_distance"] for r in group])),
           "per_seed_button_distance": per_seed("button_distance"),
           "reached": int(sum(r["reached"] for r in group)),
           "per_seed_reached": per_seed("reached"),
           "pressed": int(sum(r["pressed"] for r in group)),
           "per_seed_pressed": per_seed("pressed"),
           "per_seed_left": [float(np.mean([r["side"] == "left" for r in group
                                            if r["seed"] == s])) for s in seeds],
           "sides": {s: sides.count(s) for s in ("left", "right", "through")},
           "max_ik_error": float(max(ik)) if ik else float("nan")}
    return out


def summarise(runs) -> dict:
    """Per (method, space): counts, rates (pooled and per seed), the Wilson interval of the
    pooled collision rate, the worst clearance, reach and press counts, sides and the largest
    IK error; per space the exact one-sided McNemar test, paired over (seed, start), of
    "CNMP collides more often than CNEP".

    The Wilson interval and the McNemar test treat the runs as independent; they come from a
    few trained networks on shared starts, so both are conditional on those networks.
    """
    from lfdbook.evaluation.stats import mcnemar_exact

    runs = list(runs)
    if not runs:
        raise ValueError("runs is empty")
    out: dict = {"groups": {}, "tests": {}}
    for space in SPACES:
        for method in METHODS:
            group = [r for r in runs if r["method"] == method and r["space"] == space]
            if group:
                out["groups"][(method, space)] = _group_summary(group)
        if ("CNEP", space) in out["groups"] and ("CNMP", space) in out["groups"]:
            pairs: dict = {}
            for r in runs:
                if r["space"] == space:
                    pairs.setdefault((r["seed"], r["start_index"]), {})[r["method"]] = (
                        r["collided"])
            both = [v for v in pairs.values() if "CNEP" in v and "CNMP" in v]
            mc = mcnemar_exact([v["CNMP"] for v in both], [v["CNEP"] for v in both],
                               alternative="greater")
            out["tests"][space] = {"mcnemar": {"cnmp_only": mc.a_only, "cnep_only": mc.b_only,
                                               "n_pairs": mc.n, "p": mc.pvalue}}
    return out


def claim_holds(summary: dict, *, free_rate: float = FREE_RATE, press_rate: float = PRESS_RATE,
                alpha: float = ALPHA, spaces=SPACES) -> bool:
    """The thesis' claim, measured: in each of ``spaces`` (both by default) CNEP is
    collision-free in at least ``free_rate`` of the runs, presses the button in at least
    ``press_rate`` of them (a CNEP that avoids the box by never getting to the button does not
    count), and CNMP collides significantly more often (McNemar p < alpha).  Rates are pooled
    over seeds and starts."""
    spaces = tuple(spaces)
    unknown = set(spaces) - set(SPACES)
    if not spaces or unknown:
        raise ValueError(f"spaces must be a non-empty selection of {SPACES}, got {spaces!r}")
    for space in spaces:
        g = summary["groups"].get(("CNEP", space))
        test = summary["tests"].get(space)
        if g is None or test is None:
            return False
        if (1.0 - g["rate"] < free_rate or g["pressed"] / g["n"] < press_rate
                or test["mcnemar"]["p"] >= alpha):
            return False
    return True


def expert_side_table(runs) -> dict:
    """Per (space, seed) of the CNEP runs: a ``(N_EXPERTS, 3)`` count table, rows the argmax
    expert, columns the side passed (``"left"``, ``"right"``, ``"through"``)."""
    cols = ("left", "right", "through")
    out: dict = {}
    for r in runs:
        if r["method"] != "CNEP":
            continue
        table = out.setdefault((r["space"], r["seed"]), np.zeros((N_EXPERTS, 3), int))
        table[r["expert"], cols.index(r["side"])] += 1
    return out


def one_expert_per_side(table) -> bool:
    """Whether a :func:`expert_side_table` table pairs experts and sides one to one: every
    expert is used, never passes through the box, always passes the same side, and no two
    experts share a side."""
    t = np.asarray(table)
    if t.ndim != 2 or t.shape[1] != 3:
        raise ValueError(f"table must have shape (K, 3), got {t.shape}")
    if (t[:, 2] > 0).any() or (t.sum(axis=1) == 0).any():
        return False
    sides = [(row > 0).nonzero()[0] for row in t[:, :2]]
    return all(len(x) == 1 for x in sides) and len({int(x[0]) for x in sides}) == len(sides)


def timed(fn, *args, **kwargs):
    """``(result, seconds)`` of ``fn(*args, **kwargs)``."""
    start = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - start
