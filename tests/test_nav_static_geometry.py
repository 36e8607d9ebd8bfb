"""Walls: every controller keeps clear of the world's static geometry (notebook 03f).

A corridor 1.6 m wide (the robot is 0.5 m wide) with a person walking towards the robot; the
SFM, A* + Elastic Bands and the pipeline each drive it and must not touch a wall.  The pipeline
runs once with stand-in modules that cannot see walls (a local controller that drifts sideways,
so only the reach test can save it) and once with the smoke-trained modules of notebook 03e.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from lfdbook.chapters import static_geometry as sg
from lfdbook.nav import scenarios
from lfdbook.nav.arbiter import Hysteresis
from lfdbook.nav.baselines import AStarElasticBands
from lfdbook.nav.geometry import push_clear, segment_offsets, static_clearance
from lfdbook.nav.pipeline import NavigationPipeline, path_is_clear, static_via_points, via_points
from lfdbook.nav.planners import ElasticBand, OccupancyGrid
from lfdbook.nav.sfm import SFMController
from lfdbook.nav.world import Scenario, SocialNavEnv, rollout

HALF = 0.8
WALLS = np.array([[-HALF, -7.5, HALF, -7.5], [HALF, -7.5, HALF, 7.5], [HALF, 7.5, -HALF, 7.5],
                  [-HALF, 7.5, -HALF, -7.5]])


def corridor(walker=True):
    peds = np.array([[0.2, 3.0]]) if walker else np.zeros((0, 2))
    goals = np.array([[0.2, -7.0]]) if walker else np.zeros((0, 2))
    n = len(peds)
    return Scenario(start=[0.0, -6.5], goal=[0.0, 6.5], ped_pos=peds, ped_goals=goals,
                    ped_static=np.zeros(n, bool), ped_speed=np.full(n, 1.0), walls=WALLS,
                    bounds=scenarios.CORRIDOR_BOUNDS)


class Swerve:
    """A global plan that bends 1.2 m to the right half-way: through the corridor's wall."""

    def plan(self, start, goal, ped_pos):
        t = np.linspace(0.0, 1.0, 40)[:, None]
        line = start + (goal - start) * t
        line[:, 0] += 1.2 * np.sin(np.pi * t[:, 0])
        return SimpleNamespace(mean=line, std=None)


class Drift:
    """A local controller that heads for its via point but drifts right at 0.4 m/s: it cannot
    see walls, like the local CNP."""

    max_speed = 1.0

    def set_goal(self, xy):
        self.goal = np.asarray(xy, float)

    def features(self, obs):
        return np.r_[self.goal - obs[:2], obs[8:10], obs[12]].astype(float)

    def velocity(self, row):
        v = row[:2] / max(float(np.hypot(*row[:2])), 1e-9) * 0.6
        return v + np.array([0.4, 0.0])


class NeverFlags:
    threshold = 1.0

    def score(self, row):
        return 0.0


def standin_pipeline(env, static_reach):
    return NavigationPipeline(Swerve(), Drift(), detector=NeverFlags(),
                              fallback=SFMController.for_env(env),
                              hysteresis=Hysteresis(1.0, 0.5, 10), static_reach=static_reach,
                              robot_radius=env.robot_radius)


# -- geometry -------------------------------------------------------------------------------

def test_static_clearance_and_push_clear_hand_cases():
    clr, kind = static_clearance([[0.0, 0.0], [0.0, 2.0]], obstacles=[[1.0, 0.0, 0.5]],
                                 walls=[[-1.0, -1.0, -1.0, 1.0]], radius=0.25)
    np.testing.assert_allclose(clr, [0.25, np.hypot(1.0, 1.0) - 0.25])
    assert list(kind) == ["obstacle", "wall"]
    assert static_clearance([[0.0, 0.0]])[0][0] == np.inf
    d, dist = segment_offsets([[0.5, 2.0]], [[0.0, 0.0, 1.0, 0.0]])
    np.testing.assert_allclose(d[0, 0], [0.0, 2.0])
    np.testing.assert_allclose(dist, [[2.0]])
    moved, ok = push_clear([[0.9, 0.0], [-0.95, 0.5], [3.0, 3.0]], obstacles=[[1.0, 0.0, 0.5]],
                           walls=[[-1.0, -1.0, -1.0, 1.0]], clearance=0.45)
    np.testing.assert_allclose(moved, [[0.05, 0.0], [-0.55, 0.5], [3.0, 3.0]], atol=1e-9)
    assert ok.all()
    # a gap narrower than twice the clearance cannot be freed, and says so
    _, ok = push_clear([[0.0, 0.0]], walls=[[-0.3, -1, -0.3, 1], [0.3, -1, 0.3, 1]],
                       clearance=0.45)
    assert not ok[0]
    with pytest.raises(ValueError, match="walls"):
        static_clearance([[0.0, 0.0]], walls=[[0.0, 1.0]])


def test_grid_and_band_know_the_walls():
    grid = OccupancyGrid.from_circles((-2, 2, -2, 2), 0.1, np.zeros((0, 2)), np.zeros(0), 0.45,
                                      walls=[[0.0, -2.0, 0.0, 1.0]])
    assert not grid.is_free([0.3, 0.0]) and grid.is_free([0.6, 0.0])
    assert grid.is_free([0.0, 1.6]) and not grid.is_free([0.0, 1.3])
    straight = np.array([[-1.0, 0.0], [1.0, 0.0]])
    band = ElasticBand(straight, np.zeros((0, 2)), np.zeros(0), robot_radius=0.25,
                       walls=[[-2.0, 0.3, 2.0, 0.3]], iterations=30)
    assert band.bubbles[1:-1, 1].max() < 0.0          # pushed away from the wall above
    free = ElasticBand(straight, np.zeros((0, 2)), np.zeros(0), robot_radius=0.25)
    assert np.isinf(free.clearance).all()


def test_via_points_stay_clear_and_route_round_a_corner():
    sc = scenarios.book_suite("l_hallway_30.json")[0]
    straight = np.linspace(sc.start, sc.goal, 30)    # through the inner corner
    assert not path_is_clear(straight, sc.obstacles, sc.walls, 0.25)
    vias, routed = static_via_points(straight, 1.5, sc.goal, sc.obstacles, sc.walls, 0.25, 0.2)
    assert routed
    assert static_clearance(vias[:-1], sc.obstacles, sc.walls)[0].min() >= 0.45 - 1e-6
    assert path_is_clear(np.vstack([sc.start, vias]), sc.obstacles, sc.walls, 0.25)
    np.testing.assert_array_equal(vias[-1], sc.goal)
    # no walls: the plain via points, untouched
    vias, routed = static_via_points(straight, 1.5, sc.goal, np.zeros((0, 3)), np.zeros((0, 4)),
                                     0.25, 0.2)
    assert not routed
    np.testing.assert_array_equal(vias, via_points(straight, 1.5, goal=sc.goal))


def test_wall_suites_are_feasible():
    for name in sg.SUITES.values():
        suite = scenarios.book_suite(name)
        assert len(suite) >= 30
        scenarios.check_wall_suite(suite)
        for sc in suite:   # the static map has a way through with the robot's radius + 0.2 m
            vias, _ = static_via_points(np.vstack([sc.start, sc.goal]), 1.5, sc.goal,
                                        sc.obstacles, sc.walls, 0.25, 0.2)
            assert path_is_clear(np.vstack([sc.start, vias]), sc.obstacles, sc.walls, 0.25)
    with pytest.raises(ValueError, match="no walls"):
        scenarios.check_wall_suite(scenarios.book_suite("table_3_1.json")[:2])


# -- the controllers in a corridor with an oncoming walker -----------------------------------

def _drive(make):
    env = SocialNavEnv()
    controller = make(env)
    episode = rollout(env, controller, corridor())
    assert episode.collision_with != "wall", f"wall collision: {episode.outcome}"
    return episode, controller


@pytest.mark.parametrize("params", ["robot", "walls"])
def test_sfm_keeps_off_the_corridor_walls(params):
    make = (SFMController.for_env if params == "robot"
            else lambda env: sg.make_controller("SFM", env))
    episode, _ = _drive(make)
    assert sg.episode_row(episode)["static_clearance"] > 0.0


def test_astar_elastic_bands_plans_inside_the_corridor():
    episode, controller = _drive(AStarElasticBands)
    assert episode.success, episode.outcome
    assert controller.planner.walls.shape == (4, 4)
    assert sg.episode_row(episode)["static_clearance"] > 0.05


def test_reach_test_saves_a_wall_blind_pipeline():
    env = SocialNavEnv()
    blind = rollout(env, standin_pipeline(env, None), corridor(walker=False))
    assert blind.collision_with == "wall"           # the stand-ins alone hit the wall
    episode, pipe = _drive(lambda e: standin_pipeline(e, sg.STATIC_REACH))
    assert any(pipe.log.near_static) and pipe.log.fallback_fraction > 0.1
    assert not episode.collision, episode.outcome


def test_trained_pipeline_with_failure_prediction_keeps_off_the_walls():
    modules = sg.pipeline_modules("smoke", 0)
    episode, pipe = _drive(lambda env: sg.make_controller("RND + reach", env, modules))
    assert not episode.collision, episode.outcome
    row = sg.episode_row(episode, pipe.log)
    assert row["static_clearance"] > 0.0 and 0.0 <= row["reach_fraction"] <= 1.0


def test_bad_input():
    env = SocialNavEnv()
    with pytest.raises(ValueError, match="static_reach"):
        NavigationPipeline(Swerve(), Drift(), static_reach=0.4)
    with pytest.raises(ValueError, match="static_reach"):
        standin_pipeline(env, -1.0)
    with pytest.raises(ValueError, match="method"):
        sg.make_controller("nope", env)
    with pytest.raises(ValueError, match="modules"):
        sg.make_controller("RND", env)
    with pytest.raises(ValueError, match="widths"):
        scenarios.corridor_suite(widths=(1.0,))
    with pytest.raises(ValueError, match="door_width_range"):
        scenarios.doorway_suite(door_width_range=(0.8, 1.0))
