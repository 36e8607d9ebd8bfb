"""The A* + Elastic Bands baseline (thesis Section 3.3.4): grid, A*, band, controller."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lfdbook.nav.planners import (
    AStarElasticBandsController,
    ElasticBand,
    NoPathError,
    OccupancyGrid,
    astar,
    path_length,
)

R_ROBOT = 0.3
R_PED = 0.3
ARENA = (0.0, 10.0, 0.0, 10.0)
NO_PEDS = np.zeros((0, 2))


# ---------------------------------------------------------------------------------------------
# a kinematic check loop and a random scene generator
# ---------------------------------------------------------------------------------------------

def _segment_distance(a: np.ndarray, b: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """Distance from each centre to the segment a-b."""
    ab = b - a
    t = np.clip(((centres - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return np.linalg.norm(centres - (a + t[:, None] * ab), axis=1)


def run_episode(controller, start, goal, peds, *, dt=0.1, max_time=None, tol=0.1,
                obstacles=NO_PEDS, obstacle_radius=0.0):
    """Integrate ``pos += cmd * dt`` with static pedestrians.

    Returns ``(reached, min_gap, time)`` where ``min_gap`` is the smallest distance between the
    robot disc and any pedestrian/obstacle disc over the continuous (piecewise linear) motion.
    """
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    peds = np.asarray(peds, float).reshape(-1, 2)
    if max_time is None:
        max_time = 3.0 * np.linalg.norm(goal - start) / controller.max_speed + 10.0
    centres = np.vstack([peds, np.asarray(obstacles, float).reshape(-1, 2)])
    reach = np.r_[np.full(len(peds), R_ROBOT + R_PED),
                  np.full(len(centres) - len(peds), R_ROBOT + obstacle_radius)]
    controller.reset()
    pos, vel = start.copy(), np.zeros(2)
    min_gap = np.inf
    zero_vel = np.zeros_like(peds)
    for step in range(int(round(max_time / dt))):
        cmd = controller(pos, vel, goal, peds, zero_vel)
        assert cmd.shape == (2,) and np.linalg.norm(cmd) <= controller.max_speed + 1e-9
        new = pos + cmd * dt
        if len(centres):
            min_gap = min(min_gap, float(np.min(_segment_distance(pos, new, centres) - reach)))
        pos, vel = new, cmd
        if np.linalg.norm(pos - goal) < tol:
            return True, min_gap, (step + 1) * dt
    return False, min_gap, max_time


def random_scene(rng: np.random.Generator):
    """A 10 m x 10 m arena, start and goal >= 5 m apart, 1-6 static pedestrians kept off them."""
    while True:
        start, goal = rng.uniform(0.5, 9.5, size=(2, 2))
        if np.linalg.norm(goal - start) >= 5.0:
            break
    n = int(rng.integers(1, 7))
    peds = []
    while len(peds) < n:
        p = rng.uniform(0.5, 9.5, size=2)
        if min(np.linalg.norm(p - start), np.linalg.norm(p - goal)) >= R_ROBOT + R_PED + 0.2:
            peds.append(p)
    return start, goal, np.array(peds)


def success_rate(n_scenes: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    ctrl = AStarElasticBandsController(ARENA, robot_radius=R_ROBOT, ped_radius=R_PED)
    outcomes = []
    for _ in range(n_scenes):
        start, goal, peds = random_scene(rng)
        reached, gap, _ = run_episode(ctrl, start, goal, peds)
        outcomes.append(reached and gap >= 0.0)
    return float(np.mean(outcomes)), outcomes


# ---------------------------------------------------------------------------------------------
# occupancy grid
# ---------------------------------------------------------------------------------------------

def test_grid_rasterises_a_circle():
    # Cell centres sit at 0.05 + 0.1 k; around (0.5, 0.5) their offsets are +-0.05, +-0.15, ...
    # Radius 0.2 covers offsets (0.05, 0.05) and (0.05, 0.15): 4 + 8 = 12 cells.
    g = OccupancyGrid.from_circles((0, 1, 0, 1), 0.1, [[0.5, 0.5]], [0.2])
    assert g.shape == (10, 10)
    assert g.occupied.sum() == 12
    assert g.occupied[4, 4] and g.occupied[5, 6] and g.occupied[3, 5]
    assert not g.occupied[3, 3] and not g.occupied[6, 6]
    # Inflating by 0.1 (radius 0.3) adds offsets (0.05, 0.25), (0.15, 0.15), (0.15, 0.25):
    # 8 cells per quadrant.
    g = OccupancyGrid.from_circles((0, 1, 0, 1), 0.1, [[0.5, 0.5]], [0.2], 0.1)
    assert g.occupied.sum() == 32
    assert not g.is_free((0.5, 0.5)) and g.is_free((0.95, 0.95))
    assert not g.is_free((1.5, 0.5))                     # outside the grid is never free
    np.testing.assert_array_equal(g.is_free([[0.5, 0.5], [0.05, 0.05]]), [False, True])


def test_grid_matches_brute_force_and_round_trips():
    rng = np.random.default_rng(3)
    centres, radii = rng.uniform(0, 4, size=(7, 2)), rng.uniform(0.1, 0.6, size=7)
    g = OccupancyGrid.from_circles((0, 4, 0, 3), 0.25, centres, radii, 0.15)
    want = np.zeros(g.shape, dtype=bool)
    for i in range(g.shape[0]):
        for j in range(g.shape[1]):
            c = g.cell_to_world((i, j))
            want[i, j] = np.any(np.linalg.norm(centres - c, axis=1) <= radii + 0.15)
    np.testing.assert_array_equal(g.occupied, want)
    ij = np.array([[0, 0], [15, 11], [3, 7]])
    np.testing.assert_array_equal(g.world_to_cell(g.cell_to_world(ij)), ij)
    np.testing.assert_array_equal(g.world_to_cell((4.0, 3.0)), (15, 11))  # far edge: last cell
    empty = OccupancyGrid.from_circles((0, 1, 0, 1), 0.1, np.zeros((0, 2)), [])
    assert not empty.occupied.any()
    walls = OccupancyGrid.from_circles((0, 1, 0, 1), 0.1, np.zeros((0, 2)), [], border=0.1)
    assert walls.occupied.sum() == 100 - 64


# ---------------------------------------------------------------------------------------------
# A*
# ---------------------------------------------------------------------------------------------

def test_astar_straight_and_octile_lengths():
    g = OccupancyGrid((0, 10, 0, 2), 0.5)
    p = astar(g, (0.25, 0.25), (4.75, 0.25))
    np.testing.assert_allclose(p, [[0.25, 0.25], [4.75, 0.25]])
    assert path_length(p) == pytest.approx(4.5)
    # 6 cells along x, 2 along y: 2 diagonal + 4 straight moves of a 0.5 m grid.
    raw = astar(g, (0.25, 0.25), (3.25, 1.25), shorten=False)
    assert path_length(raw) == pytest.approx(2 * 0.5 * math.sqrt(2) + 4 * 0.5)
    assert len(raw) == 7
    short = astar(g, (0.25, 0.25), (3.25, 1.25))
    assert path_length(short) == pytest.approx(math.sqrt(10))
    four = astar(g, (0.25, 0.25), (3.25, 1.25), connectivity=4, shorten=False)
    assert path_length(four) == pytest.approx(0.5 * 8)
    # Off-centre end points are kept exactly.
    p = astar(g, (0.1, 0.3), (9.9, 1.6))
    np.testing.assert_allclose(p[[0, -1]], [[0.1, 0.3], [9.9, 1.6]])
    same = astar(g, (0.1, 0.1), (0.2, 0.3))
    np.testing.assert_allclose(same, [[0.1, 0.1], [0.2, 0.3]])


def test_astar_goes_around_a_wall():
    wall = np.array([[5.0, y] for y in np.arange(0.0, 7.01, 0.25)])
    g = OccupancyGrid.from_circles(ARENA, 0.1, wall, 0.3, R_ROBOT + 0.2)
    p = astar(g, (2, 2), (8, 2))
    assert p[:, 1].max() > 7.0 + 0.3 + R_ROBOT                  # over the top of the wall
    assert all(g.segment_is_free(a, b) for a, b in zip(p[:-1], p[1:], strict=True))
    assert path_length(p) > 2 * (7.8 - 2.0)
    # The same wall with a 1.6 m gap: through the gap rather than around.
    gap = wall[np.abs(wall[:, 1] - 3.0) > 0.8]
    g = OccupancyGrid.from_circles(ARENA, 0.1, gap, 0.3, R_ROBOT + 0.05)
    p = astar(g, (2, 2), (8, 2))
    assert p[:, 1].max() < 4.0 and path_length(p) < 6.5


def test_astar_no_path_and_snapping():
    ang = np.linspace(0, 2 * np.pi, 30, endpoint=False)
    ring = np.c_[7 + 1.5 * np.cos(ang), 7 + 1.5 * np.sin(ang)]
    g = OccupancyGrid.from_circles(ARENA, 0.1, ring, 0.3, R_ROBOT)
    with pytest.raises(NoPathError, match="no collision-free"):
        astar(g, (2, 2), (7, 7))
    assert issubclass(NoPathError, RuntimeError)
    g = OccupancyGrid.from_circles(ARENA, 0.1, [[3.0, 2.0]], 0.3, 0.5)
    with pytest.raises(ValueError, match="start_xy.*occupied"):
        astar(g, (3.1, 2.0), (8, 8))
    with pytest.raises(ValueError, match="goal_xy.*snap_radius"):
        astar(g, (8, 8), (3.0, 2.0), snap_radius=0.3)
    p = astar(g, (3.1, 2.0), (8, 8), snap_radius=1.0)
    np.testing.assert_allclose(p[0], (3.1, 2.0))
    assert g.is_free(p[1]) and np.linalg.norm(p[1] - (3.0, 2.0)) < 0.8 + 0.15


# ---------------------------------------------------------------------------------------------
# elastic band
# ---------------------------------------------------------------------------------------------

def test_band_keeps_clearance_from_a_nearby_obstacle():
    path = np.array([[0.0, 0.0], [10.0, 0.0]])
    obstacle = np.array([[5.0, 0.8]])                 # 0.2 m of clearance from the straight path
    band = ElasticBand(path, obstacle, [R_PED], robot_radius=R_ROBOT, iterations=0)
    assert band.valid and band.clearance.min() == pytest.approx(0.2, abs=1e-9)
    band = ElasticBand(path, obstacle, [R_PED], robot_radius=R_ROBOT, iterations=60)
    assert band.valid and band.clearance.min() > 0.5
    np.testing.assert_allclose(band.bubbles[[0, -1]], path)           # end points stay put
    assert band.bubbles[:, 1].min() < -0.2                             # bent away (downwards)
    # A pedestrian steps towards the band: it keeps away again, still a valid chain.
    assert band.update([[5.0, 0.2]], [R_PED], iterations=60)
    assert band.clearance.min() > 0.3
    r = band.radii
    gaps = np.linalg.norm(np.diff(band.bubbles, axis=0), axis=1)
    assert np.all(gaps <= r[:-1] + r[1:])


def test_band_shortens_a_zigzag():
    x = np.linspace(0, 10, 11)
    zigzag = np.c_[x, np.where(np.arange(11) % 2 == 1, 1.0, 0.0)]
    band = ElasticBand(zigzag, NO_PEDS, [], iterations=0)
    assert band.length == pytest.approx(path_length(zigzag))
    assert band.update(NO_PEDS, [], iterations=60)
    assert band.length < 10.1 < path_length(zigzag) - 4


def test_band_detects_blocking_and_follows_the_robot():
    path = np.array([[0.0, 0.0], [10.0, 0.0]])
    band = ElasticBand(path, NO_PEDS, [], iterations=5)
    assert not band.update([[5.0, 0.0]], [R_PED], iterations=0)      # a pedestrian on the band
    band = ElasticBand(path, NO_PEDS, [], iterations=5)
    band.update(NO_PEDS, [], start=(4.0, 0.1), iterations=0)
    b = band.bubbles
    np.testing.assert_allclose(b[0], (4.0, 0.1))
    assert np.all(b[1:, 0] > 4.0)                                      # passed bubbles dropped
    np.testing.assert_allclose(band.point_at(100.0), (10.0, 0.0))


# ---------------------------------------------------------------------------------------------
# controller
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize(("start", "goal", "peds"), [
    ((1.0, 5.0), (9.0, 5.0), []),                                            # empty arena
    ((1.0, 5.0), (9.0, 5.0), [(5.0, 5.0)]),                                  # head-on
    ((1.0, 5.0), (9.0, 5.0), [(5.0, 4.6), (5.0, 5.4), (7.0, 5.0)]),          # pair and single
    ((1.0, 1.0), (9.0, 9.0), [(3.0, 3.0), (5.0, 5.0), (7.0, 7.0), (6.0, 5.0)]),
    ((2.0, 5.0), (8.0, 5.0), [(5.0, y) for y in (3.4, 4.0, 4.6, 5.2, 5.8, 6.4)]),  # a wall
    ((1.0, 5.0), (8.0, 5.0), [(8.0, 5.8), (8.8, 5.0), (8.0, 4.2)]),          # goal in a pocket
])
def test_controller_reaches_goal_in_hand_made_scenes(start, goal, peds):
    ctrl = AStarElasticBandsController(ARENA, robot_radius=R_ROBOT, ped_radius=R_PED)
    reached, gap, _ = run_episode(ctrl, start, goal, peds)
    assert reached
    assert gap >= 0.0


def test_controller_with_static_obstacles():
    obstacles = np.array([[5.0, 5.0]])
    ctrl = AStarElasticBandsController(ARENA, obstacle_centres=obstacles, obstacle_radii=[1.0])
    reached, gap, _ = run_episode(ctrl, (1.0, 5.2), (9.0, 4.8), NO_PEDS, obstacles=obstacles,
                                  obstacle_radius=1.0)
    assert reached and gap >= 0.0


def test_controller_waits_safely_when_the_goal_is_enclosed():
    ang = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    ring = np.c_[7 + 1.2 * np.cos(ang), 7 + 1.2 * np.sin(ang)]          # no gap for the robot
    ctrl = AStarElasticBandsController(ARENA, replan_every=20)
    reached, gap, _ = run_episode(ctrl, (2.0, 2.0), (7.0, 7.0), ring, max_time=6.0)
    assert not reached and gap >= 0.0
    assert ctrl.n_plans <= 2 * (60 // 20 + 1)          # failed plans are retried only periodically
    assert np.all(ctrl((2.0, 2.0), (0, 0), (7.0, 7.0), ring, np.zeros_like(ring)) == 0.0)


def test_controller_never_collides_in_dense_static_scenes():
    rng = np.random.default_rng(11)
    ctrl = AStarElasticBandsController(ARENA)
    for _ in range(4):
        start, goal, _ = random_scene(rng)
        peds = rng.uniform(0.5, 9.5, size=(60, 2))
        keep = np.minimum(np.linalg.norm(peds - start, axis=1),
                          np.linalg.norm(peds - goal, axis=1)) >= 0.8
        _, gap, _ = run_episode(ctrl, start, goal, peds[keep][:35], max_time=15.0)
        assert gap >= 0.0


def test_controller_avoids_a_head_on_walker():
    ctrl = AStarElasticBandsController(ARENA, prediction_time=0.5)
    pos, goal = np.array([1.0, 5.0]), np.array([9.0, 5.0])
    peds, vel = np.array([[8.0, 5.1]]), np.array([[-1.0, 0.0]])
    gaps, detour = [], 0.0
    for _ in range(200):
        cmd = ctrl(pos, np.zeros(2), goal, peds, vel)
        assert cmd.shape == (2,) and np.linalg.norm(cmd) <= ctrl.max_speed + 1e-9
        pos = pos + 0.1 * cmd
        peds = peds + 0.1 * vel
        gaps.append(float(np.min(np.linalg.norm(peds - pos, axis=1))) - R_ROBOT - R_PED)
        detour = max(detour, abs(pos[1] - 5.0))
        if np.linalg.norm(pos - goal) < 0.1:
            break
    assert np.linalg.norm(pos - goal) < 0.1
    assert min(gaps) > 0.2 and detour > 0.3          # it stepped aside, with room to spare
    assert ctrl.n_plans >= 2


def test_controller_success_rate_on_random_static_scenes():
    rate, _ = success_rate(200, seed=0)
    assert rate >= 0.95


# ---------------------------------------------------------------------------------------------
# bad inputs
# ---------------------------------------------------------------------------------------------

def _grid():
    return OccupancyGrid((0, 1, 0, 1), 0.1)


@pytest.mark.parametrize(("call", "exc", "name"), [
    (lambda: OccupancyGrid((0, 1, 0), 0.1), ValueError, "bounds"),
    (lambda: OccupancyGrid((1, 0, 0, 1), 0.1), ValueError, "bounds"),
    (lambda: OccupancyGrid((0, 1, 0, 1), 0.0), ValueError, "resolution"),
    (lambda: OccupancyGrid((0, 1, 0, 1), 0.1, np.zeros((3, 3), bool)), ValueError, "occupied"),
    (lambda: OccupancyGrid.from_circles((0, 1, 0, 1), 0.1, [1, 2], [0.1]), ValueError,
     "centres"),
    (lambda: OccupancyGrid.from_circles((0, 1, 0, 1), 0.1, [[1, 2]], [0.1, 0.2]), ValueError,
     "radii"),
    (lambda: OccupancyGrid.from_circles((0, 1, 0, 1), 0.1, [[1, 2]], [-0.1]), ValueError,
     "radii"),
    (lambda: OccupancyGrid.from_circles((0, 1, 0, 1), 0.1, [[1, 2]], [0.1], -1), ValueError,
     "inflation"),
    (lambda: OccupancyGrid.from_circles((0, 1, 0, 1), 0.1, "ab", [0.1]), TypeError, "centres"),
    (lambda: _grid().is_free([[np.nan, 0.0]]), ValueError, "xy"),
    (lambda: _grid().cell_to_world((0.5, 1)), ValueError, "ij"),
    (lambda: astar("grid", (0, 0), (1, 1)), TypeError, "grid"),
    (lambda: astar(_grid(), (0.1, 0.1, 0.1), (0.5, 0.5)), ValueError, "start_xy"),
    (lambda: astar(_grid(), (0.1, 0.1), (5.0, 0.5)), ValueError, "goal_xy"),
    (lambda: astar(_grid(), (0.1, 0.1), (0.5, 0.5), connectivity=6), ValueError, "connectivity"),
    (lambda: astar(_grid(), (0.1, 0.1), (0.5, 0.5), snap_radius=-1.0), ValueError,
     "snap_radius"),
    (lambda: ElasticBand([[0, 0]], NO_PEDS, []), ValueError, "path"),
    (lambda: ElasticBand([[0, 0], [1, 1]], [[0, 0]], [0.1, 0.2]), ValueError, "obstacle_radii"),
    (lambda: ElasticBand([[0, 0], [1, 1]], NO_PEDS, [], influence=0), ValueError, "influence"),
    (lambda: ElasticBand([[0, 0], [1, 1]], NO_PEDS, [], iterations=1.5), TypeError,
     "iterations"),
    (lambda: ElasticBand([[0, 0], [1, 1]], NO_PEDS, []).update(NO_PEDS, [], start=(1, 2, 3)),
     ValueError, "start"),
    (lambda: AStarElasticBandsController((0, 1, 0)), ValueError, "bounds"),
    (lambda: AStarElasticBandsController(ARENA, max_speed=-1), ValueError, "max_speed"),
    (lambda: AStarElasticBandsController(ARENA, replan_every=0), ValueError, "replan_every"),
    (lambda: AStarElasticBandsController(ARENA, obstacle_centres=[[1, 1]]), ValueError,
     "obstacle_radii"),
    (lambda: AStarElasticBandsController(ARENA)((1, 1, 1), (0, 0), (5, 5), NO_PEDS, NO_PEDS),
     ValueError, "robot_pos"),
    (lambda: AStarElasticBandsController(ARENA)((1, 1), (0, 0), (50, 5), NO_PEDS, NO_PEDS),
     ValueError, "goal"),
    (lambda: AStarElasticBandsController(ARENA)((1, 1), (0, 0), (5, 5), [[1, 2]], NO_PEDS),
     ValueError, "ped_vel"),
    (lambda: AStarElasticBandsController(ARENA)((1, 1), "v", (5, 5), NO_PEDS, NO_PEDS),
     TypeError, "robot_vel"),
])
def test_bad_inputs_name_the_argument(call, exc, name):
    with pytest.raises(exc, match=name):
        call()
