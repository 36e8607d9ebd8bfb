"""An animated 3-D replay of a navigation episode: one offline meshcat page (thesis Section 3).

:func:`episode_scene` turns a recorded :class:`~lfdbook.nav.world.Episode` into a
:class:`~lfdbook.sim.meshcat_scene.MeshcatScene`, the serverless exporter the book uses for its
MuJoCo scenes: the page carries meshcat's viewer script and the packed scene, fetches nothing, and
shows inline in a notebook (``scene`` as the last expression of a cell, or ``scene.iframe()``).

Scene layout (meshcat paths under ``/meshcat``)
    ``nav/floor`` a thin box the size of the arena, just below meshcat's 0.5 m grid (which stays
    visible as a scale); ``nav/obstacles/o<k>`` 1 m cylinders; ``nav/walls/w<k>`` 0.6 m boxes
    along the wall segments; ``nav/goal`` a translucent disc of the goal radius, ``nav/start``
    a small one; ``nav/path`` the robot's whole path as a line on the floor;
    ``nav/peds/p<i>/body`` pedestrians as 1.7 m capsules (or cylinders), orange when walking,
    grey when standing, with ``nav/peds/p<i>/nose`` showing where a walker heads;
    ``nav/robot/body`` a 0.4 m cylinder of the robot radius and ``nav/robot/heading`` a yellow
    bar pointing along its velocity.

Coordinates
    The world is shifted so that the centre of the scenario's ``bounds`` is the origin (meshcat's
    orbit camera always looks at the origin): scene ``(x, y)`` = episode ``(x, y)`` minus
    :func:`scene_origin`.  ``z`` is up; agents stand on ``z = 0``.

Animation
    The robot (``nav/robot``) and every walking pedestrian (``nav/peds/p<i>``) get one track:
    position and heading (yaw from the velocity; held while slower than 5 cm/s) at the samples
    of :func:`frame_indices`, at most ``max_frames`` of them.  Played at ``1 / (stride dt)``
    frames per second the replay runs in real time (the last, shorter step excepted); three.js
    interpolates between frames.  Standing pedestrians and the scenery are placed once.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from lfdbook.nav.world import Episode, check_episode
from lfdbook.sim.meshcat_scene import MeshcatScene, capsule_mesh

__all__ = [
    "DEFAULT_MAX_FRAMES",
    "PED_HEIGHT",
    "ROBOT_HEIGHT",
    "episode_scene",
    "frame_indices",
    "scene_origin",
]

#: Frame cap of :func:`episode_scene` (a 30 s episode at dt = 0.1 s gives 151 frames).
DEFAULT_MAX_FRAMES = 300
#: Height of a pedestrian [m] and of the robot body [m].
PED_HEIGHT = 1.7
ROBOT_HEIGHT = 0.4

# Colours as 0xRRGGBB, those of lfdbook.nav.plots.
_ROBOT = 0x1F77B4
_HEADING = 0xFFD400
_PED = 0xFF7F0E
_STATIC_PED = 0x9C9188
_NOSE = 0x5A3A1A
_OBSTACLE = 0x8C8C8C
_WALL = 0x5F5A55
_FLOOR = 0xE6E6E6
_GOAL = 0x2CA02C
_PATH = 0x1F77B4

_WALL_HEIGHT = 0.6  # low enough to see over from the default camera
_OBSTACLE_HEIGHT = 1.0
_MIN_HEADING_SPEED = 0.05  # m/s: below this the heading is held


# ---------------------------------------------------------------------------------------------
# small helpers
# ---------------------------------------------------------------------------------------------

def _material(color: int, opacity: float = 1.0):
    from meshcat.geometry import MeshPhongMaterial

    return MeshPhongMaterial(color=color, opacity=opacity, transparent=opacity < 1.0)


def _pose(x: float = 0.0, y: float = 0.0, z: float = 0.0, yaw: float = 0.0,
          y_to_z: bool = False) -> np.ndarray:
    """4x4 pose: translation, yaw about z, and optionally meshcat's y-axis primitives turned up."""
    c, s = math.cos(yaw), math.sin(yaw)
    t = np.eye(4)
    t[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    if y_to_z:  # meshcat's Cylinder runs along y; +90 deg about x turns it along z
        t[:3, :3] = t[:3, :3] @ np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    t[:3, 3] = (x, y, z)
    return t


def _yaw_quaternions(yaw: np.ndarray) -> np.ndarray:
    """(F,) yaw angles -> (F, 4) quaternions (x, y, z, w) about z."""
    half = 0.5 * np.asarray(yaw, float)
    q = np.zeros((half.shape[0], 4))
    q[:, 2], q[:, 3] = np.sin(half), np.cos(half)
    return q


def _headings(vel: np.ndarray, fallback: float) -> np.ndarray:
    """(T, 2) velocities -> (T,) unwrapped yaw, held while the speed is below 5 cm/s."""
    speed = np.hypot(vel[:, 0], vel[:, 1])
    moving = speed > _MIN_HEADING_SPEED
    yaw = np.arctan2(vel[:, 1], vel[:, 0])
    if not moving.any():
        return np.full(vel.shape[0], fallback)
    # index of the last moving sample at or before t (the first moving one before it starts)
    last = np.where(moving, np.arange(vel.shape[0]), -1)
    last = np.maximum.accumulate(last)
    last[last < 0] = int(np.argmax(moving))
    return np.unwrap(yaw[last])


def _check_max_frames(max_frames) -> int:
    if (isinstance(max_frames, bool) or not isinstance(max_frames, numbers.Integral)
            or max_frames < 2):
        raise ValueError(f"max_frames must be an integer >= 2, got {max_frames!r}")
    return int(max_frames)



# ---------------------------------------------------------------------------------------------
# public API
# ---------------------------------------------------------------------------------------------

def frame_indices(num_samples: int, max_frames: int = DEFAULT_MAX_FRAMES) -> np.ndarray:
    """The samples an animation keeps: every ``stride``-th one, and always the last.

    ``stride = ceil((num_samples - 1) / (max_frames - 1))`` (1 when everything fits), so there
    are at most ``max_frames`` indices, evenly spaced but for the last step.

    Parameters
    ----------
    num_samples : int
        ``T``, samples in the episode (>= 1).
    max_frames : int
        Frame cap (>= 2).

    Returns
    -------
    numpy.ndarray of int
        Increasing indices starting at 0 and ending at ``T - 1``.
    """
    if (isinstance(num_samples, bool) or not isinstance(num_samples, numbers.Integral)
            or num_samples < 1):
        raise ValueError(f"num_samples must be a positive integer, got {num_samples!r}")
    max_frames = _check_max_frames(max_frames)
    n = int(num_samples)
    stride = max(1, math.ceil((n - 1) / (max_frames - 1)))
    idx = np.arange(0, n, stride)
    if idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    return idx


def scene_origin(episode: Episode) -> np.ndarray:
    """World point (2,) placed at the scene origin: the centre of the scenario's bounds."""
    return np.asarray(check_episode("episode", episode).scenario.bounds, float).mean(axis=0)


def episode_scene(episode: Episode, *, fps: float | None = None, title: str | None = None,
                  max_frames: int = DEFAULT_MAX_FRAMES, ped_shape: str = "capsule",
                  show_path: bool = True, camera_position=None,
                  loop: bool = True) -> MeshcatScene:
    """An animated meshcat scene of a recorded episode (see the module docstring for its parts).

    Parameters
    ----------
    episode : Episode
        From :func:`lfdbook.nav.world.rollout`.
    fps : float, optional
        Playback rate in frames per second; default ``1 / (stride * dt)``, real time.
    title : str, optional
        Page title; default ``"social navigation: <outcome>"``.
    max_frames : int
        Most animation frames (>= 2); longer episodes are subsampled (:func:`frame_indices`).
        Each animated agent costs about 130 bytes of page per frame.
    ped_shape : {"capsule", "cylinder"}
        How pedestrians are drawn.
    show_path : bool
        Draw the robot's whole path as a line on the floor.
    camera_position : array_like of 3 floats, optional
        Camera in scene coordinates (it looks at the origin, the arena centre); default: in
        front of the arena's lower edge, looking down at about 40 degrees.
    loop : bool
        Replay over and over.

    Returns
    -------
    MeshcatScene
        ``scene.n_frames`` frames; show it inline, or ``scene.save("episode.html")``.

    Raises
    ------
    TypeError
        ``episode`` is not an Episode.
    ValueError
        Bad ``max_frames``, ``ped_shape`` or ``fps``.
    """
    from meshcat import geometry as g

    episode = check_episode("episode", episode)
    max_frames = _check_max_frames(max_frames)
    if ped_shape not in ("capsule", "cylinder"):
        raise ValueError(f"ped_shape must be 'capsule' or 'cylinder', got {ped_shape!r}")
    if fps is not None:
        if isinstance(fps, bool) or not isinstance(fps, numbers.Real) or not (
                math.isfinite(fps) and fps > 0):
            raise ValueError(f"fps must be a positive number or None, got {fps!r}")
        fps = float(fps)
    sc = episode.scenario
    origin = scene_origin(episode)
    (x0, y0), (x1, y1) = np.asarray(sc.bounds, float) - origin
    width, depth = x1 - x0, y1 - y0
    scene = MeshcatScene(title=_title(episode, title))

    # scenery
    margin = 0.5
    scene.add_object("nav/floor", g.Box([width + 2 * margin, depth + 2 * margin, 0.02]),
                     _material(_FLOOR), _pose((x0 + x1) / 2, (y0 + y1) / 2, -0.02))
    for k, (cx, cy, r) in enumerate(sc.obstacles):
        scene.add_object(f"nav/obstacles/o{k}", g.Cylinder(_OBSTACLE_HEIGHT, float(r)),
                         _material(_OBSTACLE),
                         _pose(cx - origin[0], cy - origin[1], _OBSTACLE_HEIGHT / 2, y_to_z=True))
    for k, (wx0, wy0, wx1, wy1) in enumerate(sc.walls):
        length = max(math.hypot(wx1 - wx0, wy1 - wy0), 0.1)
        scene.add_object(f"nav/walls/w{k}", g.Box([length, 0.1, _WALL_HEIGHT]),
                         _material(_WALL),
                         _pose((wx0 + wx1) / 2 - origin[0], (wy0 + wy1) / 2 - origin[1],
                               _WALL_HEIGHT / 2,
                               yaw=math.atan2(wy1 - wy0, wx1 - wx0)))
    gx, gy = episode.goal - origin
    scene.add_object("nav/goal", g.Cylinder(0.01, episode.goal_radius), _material(_GOAL, 0.45),
                     _pose(gx, gy, 0.005, y_to_z=True))
    sx, sy = episode.robot[0] - origin
    scene.add_object("nav/start", g.Cylinder(0.01, 0.12), _material(_ROBOT, 0.45),
                     _pose(sx, sy, 0.005, y_to_z=True))
    if show_path and episode.robot.shape[0] > 1:
        pts = np.column_stack([episode.robot - origin,
                               np.full(episode.robot.shape[0], 0.012)]).T.astype(np.float32)
        scene.add_object("nav/path", g.Line(g.PointsGeometry(pts),
                                            g.LineBasicMaterial(color=_PATH)), None)

    idx = frame_indices(episode.robot.shape[0], max_frames)
    stride = int(idx[1] - idx[0]) if idx.shape[0] > 1 else 1
    tracks = {}

    # pedestrians
    r_ped = episode.ped_radius
    if ped_shape == "capsule":
        def ped_body():
            return g.TriangularMeshGeometry(*capsule_mesh(r_ped, PED_HEIGHT / 2 - r_ped,
                                                          n_around=16, n_cap=4))
        body_pose = _pose(z=PED_HEIGHT / 2)
    else:
        def ped_body():
            return g.Cylinder(PED_HEIGHT, r_ped)
        body_pose = _pose(z=PED_HEIGHT / 2, y_to_z=True)
    for i in range(episode.peds.shape[1]):
        xy = episode.peds[:, i] - origin
        name = f"nav/peds/p{i}"
        if sc.ped_static[i]:
            scene.add_object(f"{name}/body", ped_body(), _material(_STATIC_PED),
                             _pose(xy[0, 0], xy[0, 1]) @ body_pose)
            continue
        scene.add_object(f"{name}/body", ped_body(), _material(_PED), body_pose)
        scene.add_object(f"{name}/nose", g.Sphere(0.06), _material(_NOSE),
                         _pose(r_ped, 0.0, PED_HEIGHT - 0.15))
        to_goal = sc.ped_goals[i] - sc.ped_pos[i]
        yaw = _headings(episode.ped_vel[:, i], math.atan2(to_goal[1], to_goal[0]))
        tracks[name] = (np.column_stack([xy[idx], np.zeros(idx.shape[0])]),
                        _yaw_quaternions(yaw[idx]))

    # robot
    r_rob = episode.robot_radius
    scene.add_object("nav/robot/body", g.Cylinder(ROBOT_HEIGHT, r_rob), _material(_ROBOT),
                     _pose(z=ROBOT_HEIGHT / 2, y_to_z=True))
    scene.add_object("nav/robot/heading", g.Box([0.7 * r_rob, 0.08, 0.04]), _material(_HEADING),
                     _pose(0.55 * r_rob, 0.0, ROBOT_HEIGHT + 0.02))
    to_goal = episode.goal - episode.robot[0]
    yaw = _headings(episode.robot_vel, math.atan2(to_goal[1], to_goal[0]))
    xy = episode.robot - origin
    tracks["nav/robot"] = (np.column_stack([xy[idx], np.zeros(idx.shape[0])]),
                           _yaw_quaternions(yaw[idx]))

    extent = max(width, depth)
    camera = (0.0, -0.72 * extent, 0.5 * extent) if camera_position is None else camera_position
    scene.set_camera(camera)
    scene.set_animation(tracks, fps=1.0 / (stride * episode.dt) if fps is None else fps,
                        loop=bool(loop))
    return scene


def _title(episode: Episode, title) -> str:
    return f"social navigation: {episode.outcome}" if title is None else str(title)
