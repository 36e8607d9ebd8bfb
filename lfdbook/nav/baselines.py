"""The classical controllers of thesis Section 3.3 in the world's controller protocol.

:func:`lfdbook.nav.world.rollout` calls a controller as ``controller(obs, info) -> action``
and calls its ``reset()`` after each ``env.reset``.  The SFM controller
(:class:`lfdbook.nav.sfm.SFMController`) already speaks that protocol; the A* + Elastic Bands
planner (:class:`lfdbook.nav.planners.AStarElasticBandsController`) is written against plain
arrays, and needs the arena, the static obstacles and the walls of each new scenario, so
:class:`AStarElasticBands` rebuilds it on every ``reset()`` from the world's current scenario.
"""

from __future__ import annotations

import numpy as np

from lfdbook.nav.planners import AStarElasticBandsController
from lfdbook.nav.world import SocialNavEnv

__all__ = ["AStarElasticBands"]


class AStarElasticBands:
    """A* on an occupancy grid (pedestrians inflated) followed by an Elastic Band, for ``env``.

    Parameters
    ----------
    env
        The :class:`SocialNavEnv` (raw or wrapped) the controller will drive; its radii, speed
        limit, arena, static obstacles and wall segments are read at every ``reset()`` (the
        walls go into the A* grid, grown by the robot radius plus ``inflation``, and into the
        band's clearance and repulsion).
    **planner_kw
        Passed to :class:`AStarElasticBandsController` (e.g. ``resolution``, ``inflation``).
    """

    def __init__(self, env, **planner_kw):
        base = getattr(env, "unwrapped", env)
        if not isinstance(base, SocialNavEnv):
            raise TypeError(f"env must be a SocialNavEnv (or wrap one), got {type(base).__name__}")
        self.env = base
        self.planner_kw = planner_kw
        self.planner: AStarElasticBandsController | None = None

    def reset(self) -> None:
        sc = self.env.scenario
        (xmin, ymin), (xmax, ymax) = np.asarray(sc.bounds, float)
        obstacles = np.asarray(sc.obstacles, float).reshape(-1, 3)
        kw = dict(robot_radius=self.env.robot_radius, ped_radius=self.env.ped_radius,
                  max_speed=self.env.max_speed)
        kw.update(self.planner_kw)
        self.planner = AStarElasticBandsController(
            (xmin, xmax, ymin, ymax), obstacle_centres=obstacles[:, :2],
            obstacle_radii=obstacles[:, 2], walls=sc.walls, **kw)

    def __call__(self, obs, info) -> np.ndarray:
        if self.planner is None:
            self.reset()
        cmd = self.planner(info["robot_pos"], info["robot_vel"], info["goal"], info["ped_pos"],
                           info["ped_vel"])
        return np.asarray(cmd, dtype=np.float32)
