"""The Social Force Model (Helbing & Molnár 1995), vectorised over agents with numpy.

Thesis Section 3 uses the Social Force Model (SFM) twice: as the demonstrator that produced the
1500 simulated training trajectories (Appendix A.2) and as the Hand-Crafted Reactive Controller
that takes over when the Failure Prediction Module flags an extrapolation (Section 3.2.4).  The
pedestrians of the simulated world (:mod:`lfdbook.nav.world`) are moved by the same model.

Every agent ``i`` (unit mass) feels

* a **driving force** that relaxes its velocity towards the desired velocity
  ``v0 * e_i`` within the relaxation time ``tau`` (``e_i`` points at the agent's goal; ``v0``
  ramps down to zero inside ``arrival_radius`` so agents stop at their goals);
* a **repulsion** from every other agent ``j``: ``A * exp((r_i + r_j - d_ij) / B) * n_ij`` with
  ``d_ij`` the centre distance, ``n_ij`` the unit vector from ``j`` to ``i``, strength ``A`` and
  range ``B`` (the circular form of the exponential potential most SFM codes use), weighted by a
  field-of-view factor ``lambda + (1 - lambda) * (1 + cos(phi_ij)) / 2`` (1 for an agent straight
  ahead, ``lambda`` for one straight behind; ``phi_ij`` is measured from the desired direction);
* a repulsion of the same exponential shape from static circular obstacles and wall segments,
  measured from their surfaces.

The velocity after an Euler step is capped at ``max_speed``.  Two optional extras (both off for
the pedestrians by default, both on for the robot controller) make the robot usable against a
pedestrian walking straight at it, where the classic model only pushes the robot backwards:

* ``anticipation_time``: the repulsion uses the *predicted closest-approach distance* within that
  horizon under constant velocities, instead of the current distance (the collision-prediction
  idea of Zanlungo, Ikeda & Kanda 2011), so the robot starts to evade early;
* ``side_bias``: a fraction of the repulsion from agents ahead is turned 90 degrees to the agent's
  right (a keep-right convention), which breaks the left/right symmetry of a head-on encounter.

Values from thesis Table B.1: relaxation time 2.3 s, force strength 6.40, force range 0.25 m and
maximum velocity 2.5 m/s.  Every other number below is this book's choice and says so.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, fields

import numpy as np

from lfdbook.nav.metrics import DEFAULT_PED_RADIUS, DEFAULT_ROBOT_RADIUS
from lfdbook.validation import as_array, check_instance, check_positive_float

__all__ = [
    "PEDESTRIAN_SFM",
    "ROBOT_SFM",
    "SELF_PAD",
    "SFMController",
    "SFMParams",
    "cap_speed",
    "check_obstacles",
    "check_walls",
    "driving_acceleration",
    "obstacle_repulsion",
    "pair_fallback",
    "pair_repulsion",
    "sfm_step",
    "social_forces",
]

#: Distances below this count as "the two centres coincide" (the direction is then undefined).
_EPS = 1e-9
#: Added to the self-pair distance so an agent never repels itself (exp(-huge) == 0).
SELF_PAD = 1e9


@dataclass(frozen=True)
class SFMParams:
    """Parameters of the Social Force Model (thesis Table B.1 and this book's extras).

    Parameters
    ----------
    relaxation_time
        ``tau`` [s]: how quickly the velocity relaxes towards the desired one.  **Table B.1: 2.3.**
    strength
        ``A`` [m/s^2, force per unit mass]: agent-agent repulsion at contact.  **Table B.1: 6.40.**
    range
        ``B`` [m]: decay length of the agent-agent repulsion.  **Table B.1: 0.25.**
    max_speed
        Speed cap [m/s] applied after every step.  **Table B.1: 2.5** ("Maximum Velocity").
    desired_speed
        ``v0`` [m/s], ours: 1.0 for pedestrians (a slow walk); the robot uses 0.6 (see
        :data:`ROBOT_SFM`).  The world may override it per pedestrian.
    radius
        Agent radius [m], ours: 0.18 (a pedestrian's torso).
    anisotropy
        ``lambda`` in [0, 1], ours: 0.5.  Weight of interactions straight behind the agent
        (1 = isotropic, the same weight all round).
    obstacle_strength, obstacle_range
        ``A`` and ``B`` of the obstacle and wall repulsion, ours: the Table B.1 values reused.
    arrival_radius
        [m], ours: 0.5.  The desired speed falls linearly to zero inside this distance of the
        goal, so pedestrians stop at their goals instead of orbiting them.
    anticipation_time
        [s], ours: 0 (classic model).  Horizon of the closest-approach prediction; 0 uses the
        current distance.
    side_bias
        Ours: 0 (classic model).  Fraction of the repulsion from agents ahead that is rotated to
        the agent's right.
    """

    relaxation_time: float = 2.3
    strength: float = 6.40
    range: float = 0.25
    max_speed: float = 2.5
    desired_speed: float = 1.0
    radius: float = DEFAULT_PED_RADIUS
    anisotropy: float = 0.5
    obstacle_strength: float = 6.40
    obstacle_range: float = 0.25
    arrival_radius: float = 0.5
    anticipation_time: float = 0.0
    side_bias: float = 0.0

    def __post_init__(self):
        for name in ("relaxation_time", "strength", "range", "max_speed", "radius",
                     "obstacle_strength", "obstacle_range", "arrival_radius"):
            check_positive_float(name, getattr(self, name))
        for name in ("desired_speed", "anticipation_time", "side_bias"):
            check_positive_float(name, getattr(self, name), allow_zero=True)
        check_positive_float("anisotropy", self.anisotropy, allow_zero=True)
        if self.anisotropy > 1:
            raise ValueError(f"anisotropy must lie in [0, 1], got {self.anisotropy}")
        for f in fields(self):  # store plain floats (numpy scalars would leak into to_dict)
            object.__setattr__(self, f.name, float(getattr(self, f.name)))

    def to_dict(self) -> dict[str, float]:
        """The parameters as a JSON-able dict."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_dict(cls, data: dict) -> SFMParams:
        """Inverse of :meth:`to_dict`; unknown keys raise ``ValueError``."""
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"params has unknown keys {sorted(unknown)}; known: {sorted(known)}")
        return cls(**data)


#: Pedestrians: the classic model with the Table B.1 values.
PEDESTRIAN_SFM = SFMParams()
#: The robot's reactive controller (thesis Section 3.2.4).  Ours: desired speed 0.6 m/s, which
#: reproduces the thesis' Table 3.1 SFM row roughly (13.18 m path in 22.83 s, i.e. about
#: 0.58 m/s on average); the Robotino-sized radius 0.25 m; a 1.5 s anticipation horizon and
#: side bias 0.5 so a pedestrian walking straight at the robot is passed on the right.
ROBOT_SFM = SFMParams(desired_speed=0.6, radius=DEFAULT_ROBOT_RADIUS, anticipation_time=1.5,
                      side_bias=0.5)


# ---------------------------------------------------------------------------------------------
# the force kernel, shared with the world's pedestrian step (no validation: the callers,
# sfm_step, social_forces, SFMController and lfdbook.nav.world, validate once)
# ---------------------------------------------------------------------------------------------

def driving_acceleration(pos, vel, goals, desired_speed, p: SFMParams):
    """Driving acceleration and the unit desired directions ``e`` (zero at the goal)."""
    to_goal = goals - pos
    gdist = np.hypot(to_goal[:, 0], to_goal[:, 1])
    e = to_goal / np.maximum(gdist, _EPS)[:, None]
    speed = desired_speed * np.minimum(1.0, gdist / p.arrival_radius)
    acc = e * speed[:, None]
    acc -= vel
    acc *= 1.0 / p.relaxation_time
    return acc, e


def pair_repulsion(pos, vel, e, src_pos, src_vel, radius_sum, self_pad, fallback,
                    p: SFMParams) -> np.ndarray:
    """Summed agent-agent repulsion (N, 2) from sources (S, 2); pairs are (N, S), no loops.

    ``self_pad`` (N, S) is :data:`SELF_PAD` where a source is the agent itself, else 0.
    ``fallback`` (N, S, 2) gives the push direction for coinciding centres.  The x and y
    components are kept as separate (N, S) arrays: fewer, cheaper numpy calls per step.
    """
    dx = pos[:, 0, None] - src_pos[None, :, 0]
    dy = pos[:, 1, None] - src_pos[None, :, 1]
    dist = np.hypot(dx, dy)
    dist += self_pad
    coincide = dist < _EPS
    any_coincide = bool(coincide.any())
    if any_coincide:  # unit fallback directions; the magnitude below still sees distance 0
        dx = np.where(coincide, fallback[..., 0], dx)
        dy = np.where(coincide, fallback[..., 1], dy)
        nx = np.where(coincide, dx, dx / np.where(coincide, 1.0, dist))
        ny = np.where(coincide, dy, dy / np.where(coincide, 1.0, dist))
    else:
        nx, ny = dx / dist, dy / dist
    if p.anticipation_time > 0.0:
        # Closest approach of the relative motion within the horizon (constant velocities).
        wx = vel[:, 0, None] - src_vel[None, :, 0]
        wy = vel[:, 1, None] - src_vel[None, :, 1]
        t_star = -(dx * wx + dy * wy) / (wx * wx + wy * wy + _EPS)
        np.clip(t_star, 0.0, p.anticipation_time, out=t_star)
        dist_eff = np.hypot(dx + wx * t_star, dy + wy * t_star)
        dist_eff += self_pad
    else:
        dist_eff = dist
    if any_coincide:
        dist_eff = np.where(coincide, 0.0, dist_eff)
    mag = np.exp((radius_sum - dist_eff) * (1.0 / p.range))
    mag *= p.strength
    # cos(phi) = -n . e: +1 when the source lies straight ahead along the desired direction.
    n_dot_e = nx * e[:, 0, None] + ny * e[:, 1, None]
    if p.anisotropy < 1.0:
        half = 0.5 * (1.0 - p.anisotropy)  # weight = lambda + half * (1 + cos(phi))
        mag *= (p.anisotropy + half) - half * n_dot_e
    fx, fy = nx * mag, ny * mag
    if p.side_bias > 0.0:
        side = mag * (-p.side_bias * np.minimum(n_dot_e, 0.0))
        # n rotated by +90 degrees points to the agent's right when the source is ahead.
        fx -= ny * side
        fy += nx * side
    out = np.empty_like(pos)
    out[:, 0] = fx.sum(axis=1)
    out[:, 1] = fy.sum(axis=1)
    return out


def obstacle_repulsion(pos, radius, obstacles, walls, p: SFMParams) -> np.ndarray:
    """Repulsion (N, 2) from circles ``obstacles`` (K, 3) and segments ``walls`` (W, 4)."""
    acc = np.zeros_like(pos)
    inv_b = 1.0 / p.obstacle_range
    if obstacles.shape[0]:
        d = pos[:, None, :] - obstacles[None, :, :2]
        dist = np.sqrt(np.einsum("ijk,ijk->ij", d, d))
        gap = dist - obstacles[None, :, 2] - radius[:, None]
        safe = np.maximum(dist, _EPS)
        # At the exact centre push along +x (any fixed direction avoids NaN).
        d[..., 0] = np.where(dist < _EPS, 1.0, d[..., 0])
        mag = p.obstacle_strength * np.exp(-gap * inv_b) / np.where(dist < _EPS, 1.0, safe)
        acc += np.einsum("ijk,ij->ik", d, mag)
    if walls.shape[0]:
        a, b = walls[:, :2], walls[:, 2:]
        ab = b - a
        len2 = np.maximum(np.einsum("jk,jk->j", ab, ab), _EPS)
        ap = pos[:, None, :] - a[None, :, :]
        s = np.clip(np.einsum("ijk,jk->ij", ap, ab) / len2, 0.0, 1.0)
        d = ap - s[:, :, None] * ab[None, :, :]
        dist = np.sqrt(np.einsum("ijk,ijk->ij", d, d))
        gap = dist - radius[:, None]
        on_wall = dist < _EPS
        if on_wall.any():  # centre on the wall: push along the segment's left normal
            normal = np.stack([-ab[:, 1], ab[:, 0]], axis=-1) / np.sqrt(len2)[:, None]
            d[on_wall] = np.broadcast_to(normal[None], d.shape)[on_wall]
            dist = np.where(on_wall, 1.0, dist)
        mag = p.obstacle_strength * np.exp(-gap * inv_b) / dist
        acc += np.einsum("ijk,ij->ik", d, mag)
    return acc


def cap_speed(vel: np.ndarray, max_speed: float) -> np.ndarray:
    """Scale rows of ``vel`` in place so no speed exceeds ``max_speed``."""
    speed = np.hypot(vel[:, 0], vel[:, 1])
    vel *= (max_speed / np.maximum(speed, max_speed))[:, None]
    return vel


# ---------------------------------------------------------------------------------------------
# public API
# ---------------------------------------------------------------------------------------------

_EMPTY_OBST = np.zeros((0, 3))
_EMPTY_WALLS = np.zeros((0, 4))


def _check_radius(name: str, radius, n: int, default: float) -> np.ndarray:
    if radius is None:
        return np.full(n, default)
    if isinstance(radius, numbers.Real) and not isinstance(radius, bool):
        return np.full(n, check_positive_float(name, radius))
    arr = as_array(name, radius, ndim=1, allow_empty=True)
    if arr.shape != (n,):
        raise ValueError(f"{name} must be a number or have shape ({n},), got {arr.shape}")
    if np.any(arr <= 0):
        raise ValueError(f"{name} must be > 0")
    return arr


def _as_rows(name: str, x, width: int) -> np.ndarray:
    """``None`` or an array (K, width) -> float array (K, width); K may be 0."""
    if x is None or np.size(x) == 0:
        if x is not None:
            as_array(name, x, ndim=(1, 2), allow_empty=True)  # still rejects non-numbers
        return np.zeros((0, width))
    return as_array(name, x, ndim=2, last_dim=width)


def check_obstacles(obstacles) -> np.ndarray:
    """Validate circular obstacles: ``None`` or an array (K, 3) of ``[cx, cy, radius]``."""
    arr = _as_rows("obstacles", obstacles, 3)
    if np.any(arr[:, 2] <= 0):
        raise ValueError("obstacles radii (column 2) must be > 0")
    return arr


def check_walls(walls) -> np.ndarray:
    """Validate wall segments: ``None`` or an array (W, 4) of ``[x0, y0, x1, y1]``."""
    return _as_rows("walls", walls, 4)


def social_forces(pos, vel, goals, params: SFMParams = PEDESTRIAN_SFM, *, others_pos=None,
                  others_vel=None, radius=None, others_radius=None, desired_speed=None,
                  obstacles=None, walls=None) -> np.ndarray:
    """Total social force (acceleration, unit mass) on each of ``N`` agents (thesis Section 3).

    Parameters
    ----------
    pos, vel, goals
        Arrays (N, 2): positions [m], velocities [m/s] and goals [m] of the agents that are
        moved.  They also repel each other (no self-interaction).
    params
        :class:`SFMParams`; defaults to :data:`PEDESTRIAN_SFM` (thesis Table B.1).
    others_pos, others_vel
        Optional arrays (M, 2): further agents that repel the ``N`` agents but are not moved
        (e.g. the robot seen by the pedestrians).  ``others_vel`` defaults to zeros.
    radius, others_radius
        Radii [m]: numbers or arrays (N,) and (M,); default ``params.radius``.
    desired_speed
        Number or array (N,); default ``params.desired_speed``.
    obstacles
        Optional array (K, 3) of circles ``[cx, cy, radius]``.
    walls
        Optional array (W, 4) of segments ``[x0, y0, x1, y1]`` (axis-aligned or not).

    Returns
    -------
    numpy.ndarray
        (N, 2) accelerations [m/s^2].  Coinciding centres do not produce NaN: two agents of the
        moved set push apart along +x / -x (by index order), an agent on top of an external
        agent backs away from its goal direction.
    """
    params = check_instance("params", params, SFMParams, "an SFMParams")
    pos = as_array("pos", pos, ndim=2, last_dim=2, allow_empty=True)
    n = pos.shape[0]
    vel = as_array("vel", vel, ndim=2, last_dim=2, allow_empty=True)
    goals = as_array("goals", goals, ndim=2, last_dim=2, allow_empty=True)
    for name, arr in (("vel", vel), ("goals", goals)):
        if arr.shape != pos.shape:
            raise ValueError(f"{name} must have the shape of pos {pos.shape}, got {arr.shape}")
    others_pos = _as_rows("others_pos", others_pos, 2)
    m = others_pos.shape[0]
    if others_vel is None:
        others_vel = np.zeros_like(others_pos)
    else:
        others_vel = _as_rows("others_vel", others_vel, 2)
        if others_vel.shape != others_pos.shape:
            raise ValueError(f"others_vel must have the shape of others_pos {others_pos.shape}, "
                             f"got {others_vel.shape}")
    radius = _check_radius("radius", radius, n, params.radius)
    others_radius = _check_radius("others_radius", others_radius, m, params.radius)
    if desired_speed is None:
        desired_speed = params.desired_speed
    if isinstance(desired_speed, numbers.Real) and not isinstance(desired_speed, bool):
        speed = np.full(n, check_positive_float("desired_speed", desired_speed, allow_zero=True))
    else:
        speed = as_array("desired_speed", desired_speed, ndim=1, allow_empty=True)
        if speed.shape != (n,) or np.any(speed < 0):
            raise ValueError(f"desired_speed must be >= 0 with shape ({n},), got {speed.shape}")
    obstacles = check_obstacles(obstacles)
    walls = check_walls(walls)
    if n == 0:
        return np.zeros((0, 2))
    src_pos = np.concatenate([pos, others_pos])
    src_vel = np.concatenate([vel, others_vel])
    radius_sum = radius[:, None] + np.concatenate([radius, others_radius])[None, :]
    self_pad = np.zeros((n, n + m))
    self_pad[:, :n] = np.eye(n) * SELF_PAD
    acc, e = driving_acceleration(pos, vel, goals, speed, params)
    fallback = pair_fallback(n, n + m, e)
    acc += pair_repulsion(pos, vel, e, src_pos, src_vel, radius_sum, self_pad, fallback, params)
    if obstacles.shape[0] or walls.shape[0]:
        acc += obstacle_repulsion(pos, radius, obstacles, walls, params)
    return acc


def pair_fallback(n: int, s: int, e: np.ndarray) -> np.ndarray:
    """Push directions (n, s, 2) for coinciding centres; sources ``0..n-1`` are the agents.

    Agent ``i`` on top of agent ``j`` is pushed along +x if ``i < j`` and -x otherwise (so the
    pair separates); on top of an external source it backs away from its desired direction ``e``
    (or along +x when it has none).
    """
    fb = np.zeros((n, s, 2))
    idx = np.arange(n)
    fb[:, :n, 0] = np.where(idx[:, None] < idx[None, :], 1.0, -1.0)
    if s > n:
        back = -e.copy()
        back[np.einsum("ij,ij->i", e, e) < 0.5, :] = (1.0, 0.0)
        fb[:, n:, :] = back[:, None, :]
    return fb


def sfm_step(pos, vel, goals, params: SFMParams = PEDESTRIAN_SFM, dt: float = 0.1, **kwargs
             ) -> tuple[np.ndarray, np.ndarray]:
    """One semi-implicit Euler step of the SFM: ``v += a dt`` (capped), then ``x += v dt``.

    Parameters
    ----------
    pos, vel, goals, params
        As in :func:`social_forces`.
    dt
        Step [s], > 0.
    **kwargs
        Passed to :func:`social_forces` (``others_pos``, ``obstacles``, ``walls``, ...).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        New positions and velocities, each (N, 2); speeds are at most ``params.max_speed``.
    """
    dt = check_positive_float("dt", dt)
    acc = social_forces(pos, vel, goals, params, **kwargs)
    new_vel = cap_speed(np.asarray(vel, dtype=np.float64) + acc * dt, params.max_speed)
    return np.asarray(pos, dtype=np.float64) + new_vel * dt, new_vel


class SFMController:
    """The Hand-Crafted Reactive Controller of thesis Section 3.2.4: the SFM drives the robot.

    The robot is one SFM agent that feels its goal, the pedestrians, obstacles and walls; its
    acceleration is clipped to ``max_accel`` and the commanded velocity to ``max_speed`` (the
    smaller of the robot's limit and the model's ``params.max_speed``), so the command is always
    feasible for :class:`lfdbook.nav.world.SocialNavEnv`.

    Parameters
    ----------
    params
        Defaults to :data:`ROBOT_SFM`.
    max_speed, max_accel
        Robot limits [m/s], [m/s^2]; the world's defaults are 1.0 and 1.5.
    dt
        Control period [s].
    robot_radius, ped_radius
        [m]; default 0.25 and 0.18 (the world's defaults).
    """

    def __init__(self, params: SFMParams = ROBOT_SFM, *, max_speed: float = 1.0,
                 max_accel: float = 1.5, dt: float = 0.1,
                 robot_radius: float = DEFAULT_ROBOT_RADIUS,
                 ped_radius: float = DEFAULT_PED_RADIUS):
        self.params = check_instance("params", params, SFMParams, "an SFMParams")
        self.max_speed = min(check_positive_float("max_speed", max_speed), params.max_speed)
        self.max_accel = check_positive_float("max_accel", max_accel)
        self.dt = check_positive_float("dt", dt)
        self.robot_radius = check_positive_float("robot_radius", robot_radius)
        self.ped_radius = check_positive_float("ped_radius", ped_radius)
        self._pad = np.zeros((1, 0))

    @classmethod
    def for_env(cls, env, params: SFMParams = ROBOT_SFM) -> SFMController:
        """A controller with the limits, radii and ``dt`` of a :class:`SocialNavEnv`."""
        env = getattr(env, "unwrapped", env)
        return cls(params, max_speed=env.max_speed, max_accel=env.max_accel, dt=env.dt,
                   robot_radius=env.robot_radius, ped_radius=env.ped_radius)

    def command(self, robot_pos, robot_vel, goal, ped_pos=None, ped_vel=None, *,
                obstacles=None, walls=None) -> np.ndarray:
        """Velocity command (2,) for the robot.

        Parameters
        ----------
        robot_pos, robot_vel, goal
            Arrays (2,).
        ped_pos, ped_vel
            Arrays (P, 2) (P may be 0); ``ped_vel`` defaults to zeros (static pedestrians).
        obstacles, walls
            As in :func:`social_forces`.
        """
        robot_pos = as_array("robot_pos", robot_pos, ndim=1, last_dim=2)
        robot_vel = as_array("robot_vel", robot_vel, ndim=1, last_dim=2)
        goal = as_array("goal", goal, ndim=1, last_dim=2)
        acc = social_forces(robot_pos[None], robot_vel[None], goal[None], self.params,
                            others_pos=ped_pos, others_vel=ped_vel, radius=self.robot_radius,
                            others_radius=self.ped_radius, obstacles=obstacles, walls=walls)[0]
        return self._limit(robot_vel, acc)

    def _limit(self, robot_vel: np.ndarray, acc: np.ndarray) -> np.ndarray:
        a = float(np.hypot(acc[0], acc[1]))
        if a > self.max_accel:
            acc = acc * (self.max_accel / a)
        cmd = robot_vel + acc * self.dt
        s = float(np.hypot(cmd[0], cmd[1]))
        if s > self.max_speed:
            cmd = cmd * (self.max_speed / s)
        return cmd

    def __call__(self, obs, info) -> np.ndarray:
        """Controller protocol of :func:`lfdbook.nav.world.rollout`: ``(obs, info) -> action``.

        Reads the full state from ``info`` (see :class:`lfdbook.nav.world.SocialNavEnv`).
        """
        p = self.params
        robot_pos, robot_vel = info["robot_pos"], info["robot_vel"]
        ped_pos, ped_vel = info["ped_pos"], info["ped_vel"]
        # The state in info is already validated by the world: skip the checks (hot loop).
        num = ped_pos.shape[0]
        pos, vel = robot_pos[None], robot_vel[None]
        acc, e = driving_acceleration(pos, vel, info["goal"][None], p.desired_speed, p)
        if num:
            if self._pad.shape[1] != num:
                self._pad = np.zeros((1, num))
            radius_sum = self.robot_radius + self.ped_radius
            fb = np.broadcast_to(-e[:, None, :] if e.any() else np.array([[[1.0, 0.0]]]),
                                 (1, num, 2))
            acc += pair_repulsion(pos, vel, e, ped_pos, ped_vel, radius_sum, self._pad, fb, p)
        obstacles, walls = info.get("obstacles", _EMPTY_OBST), info.get("walls", _EMPTY_WALLS)
        if obstacles.shape[0] or walls.shape[0]:
            acc += obstacle_repulsion(pos, np.array([self.robot_radius]), obstacles, walls, p)
        return self._limit(robot_vel, acc[0]).astype(np.float32)

