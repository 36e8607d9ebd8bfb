"""Social-navigation metrics and significance tests against hand-computed values.

Every expected number below comes from arithmetic on a small trajectory written out in the test,
not from running the implementation.  Boundary tests use dyadic numbers (0.25, 0.5, 1.0) so the
distances are exact in floating point.
"""

import math

import numpy as np
import pytest
from scipy import stats

from lfdbook.evaluation.stats import two_proportion_z_test, welch_t_test
from lfdbook.nav import metrics as M


def line_x(xs, y=0.0):
    """Robot positions (x_k, y) for the given x values."""
    xs = np.asarray(xs, dtype=float)
    return np.stack([xs, np.full_like(xs, y)], axis=1)


def static_peds(points, T):
    """Pedestrians standing still at ``points`` (shape (P, 2)) for T steps."""
    return np.broadcast_to(np.asarray(points, dtype=float), (T, len(points), 2)).copy()


NO_PEDS = np.zeros((5, 0, 2))
STILL = np.tile([[2.0, 3.0]], (5, 1))  # standing still at (2, 3) for 5 samples


# ------------------------------------------------------------------ path length and timing


def test_path_length_right_angle():
    # (0,0) -> (3,0) -> (3,4) in unit steps: 3 + 4 = 7 m; straight distance 5 m.
    path = np.array([[0, 0], [1, 0], [2, 0], [3, 0], [3, 1], [3, 2], [3, 3], [3, 4]], float)
    assert M.path_length(path) == pytest.approx(7.0)
    assert M.path_length_ratio(path, [0, 0], [3, 4]) == pytest.approx(1.4)


def test_path_length_diagonal_steps():
    # two steps of (3, 4): 5 + 5 = 10 m
    assert M.path_length([[0, 0], [3, 4], [6, 8]]) == pytest.approx(10.0)


def test_time_to_goal_constant_speed():
    # 1 m/s along x, dt = 0.1: x_k = 0.1 k.  Goal (2, 0), radius 0.55 -> first d_k = 2 - 0.1k < 0.55
    # is k = 15 (d = 0.5), so 1.5 s.
    robot = line_x(0.1 * np.arange(21))
    assert M.time_to_goal(robot, [2, 0], 0.1, 0.55) == pytest.approx(1.5)
    assert M.reached_goal(robot, [2, 0], 0.55)


def test_time_to_goal_boundary_is_not_reached():
    # x_k = 0.25 k, goal at x = 4, radius 1: d_12 = 1.0 exactly (not reached), d_13 = 0.75.
    robot = line_x(0.25 * np.arange(17))
    assert M.time_to_goal(robot, [4, 0], 0.25, 1.0) == pytest.approx(13 * 0.25)
    # a goal 1 m beyond the last sample is only touched on the boundary: never reached
    assert math.isnan(M.time_to_goal(robot, [5, 0], 0.25, 1.0))
    assert not M.reached_goal(robot, [5, 0], 1.0)


def test_standing_still():
    assert M.path_length(STILL) == 0.0
    assert M.path_length_ratio(STILL, [2, 3], [5, 7]) == 0.0
    assert M.average_acceleration(STILL, 0.1) == 0.0
    assert M.signed_average_acceleration(STILL, 0.1) == 0.0
    assert M.average_jerk(STILL, 0.1) == 0.0
    assert math.isnan(M.time_to_goal(STILL, [5, 7], 0.1, 0.3))
    assert not M.reached_goal(STILL, [5, 7], 0.3)
    # starting inside the goal radius: reached at t = 0
    assert M.time_to_goal(STILL, [2.1, 3.0], 0.1, 0.3) == 0.0
    # ADE of a robot that never leaves start: the reference stays at start too
    assert M.ade_to_straight_line(STILL, [2, 3], [5, 7]) == 0.0


# ------------------------------------------------------------------ smoothness


def test_constant_velocity_has_zero_acceleration_and_jerk():
    robot = line_x(0.1 * np.arange(11))  # 1 m/s
    assert M.average_acceleration(robot, 0.1) == pytest.approx(0.0, abs=1e-9)
    assert M.signed_average_acceleration(robot, 0.1) == pytest.approx(0.0, abs=1e-9)
    assert M.average_jerk(robot, 0.1) == pytest.approx(0.0, abs=1e-6)


def test_constant_acceleration():
    # x = a t^2 / 2 with a = 2 m/s^2, dt = 0.1: the second difference is a dt^2, so AA = 2 exactly;
    # the speed rises, so the signed mean is +2 as well; jerk 0.
    dt, a = 0.1, 2.0
    t = dt * np.arange(12)
    robot = line_x(0.5 * a * t**2)
    assert M.average_acceleration(robot, dt) == pytest.approx(2.0)
    assert M.signed_average_acceleration(robot, dt) == pytest.approx(2.0)
    assert M.average_jerk(robot, dt) == pytest.approx(0.0, abs=1e-6)


def test_deceleration_is_negative_only_in_the_signed_version():
    # positions 0, 0.3, 0.5, 0.6 with dt = 1: speeds 0.3, 0.2, 0.1 -> each step -0.1 m/s^2
    robot = line_x([0.0, 0.3, 0.5, 0.6])
    assert M.average_acceleration(robot, 1.0) == pytest.approx(0.1)
    assert M.signed_average_acceleration(robot, 1.0) == pytest.approx(-0.1)


def test_stop_and_go_signed_vs_magnitude():
    # dt = 0.1, x = 0, .1, .2, .2, .2, .3, .4 -> speeds 1, 1, 0, 0, 1, 1 m/s.
    # magnitudes of the speed changes / dt: 0, 10, 0, 10, 0 -> AA = 20 / 5 = 4 m/s^2.
    # signed changes: 0, -10, 0, +10, 0 -> mean 0 (telescopes to (1 - 1) / (5 * 0.1)).
    robot = line_x([0.0, 0.1, 0.2, 0.2, 0.2, 0.3, 0.4])
    assert M.average_acceleration(robot, 0.1) == pytest.approx(4.0)
    assert M.signed_average_acceleration(robot, 0.1) == pytest.approx(0.0, abs=1e-9)


def test_turn_at_constant_speed_counts_in_magnitude_but_not_signed():
    # 1 m/s along x then 1 m/s along y, dt = 1: velocity change (-1, 1), |.| = sqrt(2), once over
    # 3 accelerations; speed never changes, so the signed mean is 0.
    robot = np.array([[0, 0], [1, 0], [2, 0], [2, 1], [2, 2]], float)
    assert M.average_acceleration(robot, 1.0) == pytest.approx(math.sqrt(2) / 3)
    assert M.signed_average_acceleration(robot, 1.0) == pytest.approx(0.0)


def test_jerk_of_a_cubic():
    # p(t) = c t^3 u, u = (0.6, 0.8): the third difference is 6 c dt^3, so the jerk is 6 c = 3.
    dt, c = 0.1, 0.5
    t = dt * np.arange(10)
    robot = (c * t**3)[:, None] * np.array([0.6, 0.8])
    assert M.average_jerk(robot, dt) == pytest.approx(3.0, rel=1e-6)


def test_acceleration_divides_by_dt():
    # the same positions at twice the sample period: accelerations 4x smaller
    robot = line_x([0.0, 0.1, 0.2, 0.2, 0.2, 0.3, 0.4])
    assert M.average_acceleration(robot, 0.2) == pytest.approx(1.0)


# ------------------------------------------------------------------ displacement errors


def test_ade_right_angle():
    # (0,0), (1,0), (1,1), start (0,0), goal (1,1): arc fractions 0, 1/2, 1 -> reference points
    # (0,0), (.5,.5), (1,1); errors 0, sqrt(0.5), 0 -> ADE = sqrt(0.5) / 3.
    robot = [[0, 0], [1, 0], [1, 1]]
    assert M.ade_to_straight_line(robot, [0, 0], [1, 1]) == pytest.approx(math.sqrt(0.5) / 3)


def test_ade_uses_path_fraction_not_time():
    # on the line from (0,0) to (1,0) at uneven speed: progress along the path equals the
    # position, so ADE = 0.  (A time-indexed line 0, 1/3, 2/3, 1 would give (0+.233+.467+0)/4.)
    robot = line_x([0.0, 0.1, 0.2, 1.0])
    assert M.ade_to_straight_line(robot, [0, 0], [1, 0]) == pytest.approx(0.0, abs=1e-12)
    # with a pause on the way as well
    robot = line_x([0.0, 0.5, 0.5, 0.5, 1.0])
    assert M.ade_to_straight_line(robot, [0, 0], [1, 0]) == pytest.approx(0.0, abs=1e-12)


def test_ade_parallel_offset_and_short_run():
    # parallel 1 m away for the whole run: ADE 1
    robot = line_x([0, 1, 2, 3, 4], y=1.0)
    assert M.ade_to_straight_line(robot, [0, 0], [4, 0]) == pytest.approx(1.0)
    # stops at x = 2 of a 4 m line: fractions 0, .5, 1 -> reference 0, 2, 4; errors 0, 1, 2
    robot = line_x([0, 1, 2])
    assert M.ade_to_straight_line(robot, [0, 0], [4, 0]) == pytest.approx(1.0)


def test_ade_to_reference():
    robot = line_x([0, 1, 2])
    reference = robot + np.array([3.0, 4.0])
    assert M.ade_to_reference(robot, reference) == pytest.approx(5.0)
    # errors 0, 1, 2 -> mean 1
    assert M.ade_to_reference(robot, line_x([0, 2, 4])) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="reference must have the same shape"):
        M.ade_to_reference(robot, line_x([0, 1]))


# ------------------------------------------------------------------ distances to pedestrians


def test_closest_distance_and_no_pedestrians():
    robot = line_x([0, 1, 2, 3])
    peds = static_peds([[2.0, 1.5], [10.0, 0.0]], 4)  # nearest approach 1.5 at x = 2
    assert M.closest_distance(robot, peds) == pytest.approx(1.5)
    np.testing.assert_allclose(M.nearest_pedestrian_distance(robot, peds),
                               [2.5, math.hypot(1, 1.5), 1.5, math.hypot(1, 1.5)])
    empty = np.zeros((4, 0, 2))
    assert M.closest_distance(robot, empty) == math.inf
    assert M.zone_intrusions(robot, empty, 1.0, 0.1) == (0, 0.0)
    assert M.collisions(robot, empty, 0.3, 0.3) == 0


def test_zone_crossings_counted_as_rising_edges():
    # pedestrian at the origin, robot on the x axis: d = 2, .8, 2, .9, 2 -> personal zone (1 m)
    # entered twice, 2 samples inside -> 0.2 s with dt = 0.1; intimate zone (0.5 m) never.
    robot = line_x([2.0, 0.8, 2.0, 0.9, 2.0])
    peds = static_peds([[0.0, 0.0], [50.0, 50.0]], 5)
    count, duration = M.zone_intrusions(robot, peds, 1.0, 0.1)
    assert count == 2
    assert duration == pytest.approx(0.2)
    assert M.zone_intrusions(robot, peds, 0.5, 0.1) == (0, 0.0)


def test_zone_boundary_is_not_an_intrusion():
    robot = line_x([2.0, 1.0, 0.5, 1.0, 2.0])  # exactly on both radii at some samples
    peds = static_peds([[0.0, 0.0]], 5)
    assert M.zone_intrusions(robot, peds, 1.0, 0.25) == (1, 0.25)  # only d = 0.5 is inside
    assert M.zone_intrusions(robot, peds, 0.5, 0.25) == (0, 0.0)


def test_intrusion_in_progress_at_start_counts_once():
    # d = .5, .5, 2, .5 with R = 1: entries at t = 0 and t = 3; 3 samples inside
    robot = line_x([0.5, 0.5, 2.0, 0.5])
    peds = static_peds([[0.0, 0.0]], 4)
    count, duration = M.zone_intrusions(robot, peds, 1.0, 0.5)
    assert count == 2
    assert duration == pytest.approx(1.5)


def test_handover_between_pedestrians_is_one_intrusion():
    # inside ped A's zone, then straight into ped B's: d_t (nearest) stays below 1 m
    robot = line_x([-3.0, 0.0, 1.0, 2.0, 5.0])
    peds = static_peds([[0.0, 0.5], [2.0, 0.5]], 5)  # d = 3.04, .5, 1.118.., .5, 3.04
    # at x = 1 both are sqrt(1 + .25) = 1.118 > 1 -> out: two entries
    assert M.zone_intrusions(robot, peds, 1.0, 1.0).count == 2
    # with a 1.2 m zone x = 1 is inside as well: one continuous intrusion
    assert M.zone_intrusions(robot, peds, 1.2, 1.0) == (1, 3.0)


def test_moving_pedestrian():
    # robot still at origin; pedestrian walks along y = 0.25 from x = -2 to 2 in 1 m steps:
    # d = hypot(x, .25) -> only x = 0 (d = .25) is inside 0.5 m
    robot = np.zeros((5, 2))
    peds = np.stack([np.arange(-2.0, 3.0), np.full(5, 0.25)], axis=1)[:, None, :]
    assert M.zone_intrusions(robot, peds, 0.5, 0.1) == (1, pytest.approx(0.1))
    assert M.closest_distance(robot, peds) == pytest.approx(0.25)


def test_collisions_rising_edges_and_boundary():
    # r_robot + r_ped = 0.25 + 0.25 = 0.5 m.  d = 1, .4, .4, 1, .45, 1 -> 2 collisions
    peds = static_peds([[0.0, 0.0]], 6)
    robot = line_x([1.0, 0.4, 0.4, 1.0, 0.45, 1.0])
    assert M.collisions(robot, peds, 0.25, 0.25) == 2
    # touching exactly (d = 0.5) is not a collision
    assert M.collisions(line_x([1.0, 0.5, 1.0, 0.5, 1.0, 1.0]), peds, 0.25, 0.25) == 0
    # radii are subtracted: the same path with small bodies never collides
    assert M.collisions(robot, peds, 0.1, 0.1) == 0
    # a collision already happening at t = 0 counts once
    assert M.collisions(line_x([0.1, 0.1, 1.0, 1.0, 1.0, 1.0]), peds, 0.25, 0.25) == 1


# ------------------------------------------------------------------ episodes


def _episode(ped_y=0.75):
    # 1 m/s along x from 0 to 4, dt = 0.25 (17 samples); pedestrian standing at (2, ped_y).
    robot = line_x(0.25 * np.arange(17))
    peds = static_peds([[2.0, ped_y]], 17)
    return robot, peds


def test_episode_metrics_hand_computed():
    robot, peds = _episode()
    m = M.episode_metrics(robot, peds, 0.25, [0, 0], [4, 0], goal_radius=0.3, r_robot=0.3,
                          r_ped=0.3)
    d = m.as_dict()
    assert tuple(d) == M.METRIC_KEYS
    # personal zone 1 m: (x - 2)^2 + 0.5625 < 1 <=> |x - 2| < 0.661 -> x in {1.5, ..., 2.5}: 5
    # samples, one entry; intimate 0.5 m < 0.75 never.  Goal: 4 - 0.25 k < 0.3 -> k = 15 -> 3.75 s.
    expected = {"success": True, "collisions": 0, "path_length": 4.0, "path_length_ratio": 1.0,
                "time_to_goal": 3.75, "avg_acceleration": 0.0, "signed_avg_acceleration": 0.0,
                "avg_jerk": 0.0, "ade": 0.0, "closest_distance": 0.75, "izic": 0, "pzic": 1,
                "intimate_duration": 0.0, "personal_duration": 1.25}
    for key, value in expected.items():
        assert d[key] == pytest.approx(value, abs=1e-9), key
    # Hall's radii: intimate 0.45 (never), personal 1.2: |x - 2| < 0.937 -> 1.25 .. 2.75: 7 samples
    hall = M.episode_metrics(robot, peds, 0.25, [0, 0], [4, 0], zones=M.HALL_ZONES)
    assert (hall.izic, hall.pzic) == (0, 1)
    assert hall.personal_duration == pytest.approx(1.75)


def test_episode_success_rules():
    robot, peds = _episode()
    kw = {"goal_radius": 0.3, "r_robot": 0.3, "r_ped": 0.3}
    assert M.episode_metrics(robot, peds, 0.25, [0, 0], [4, 0], time_limit=3.75, **kw).success
    late = M.episode_metrics(robot, peds, 0.25, [0, 0], [4, 0], time_limit=3.5, **kw)
    assert not late.success and late.time_to_goal == pytest.approx(3.75)
    # pedestrian 0.5 m from the path, bodies 0.6 m: x = 2 +- 0.25 -> d = .559, .5, .559 < .6
    robot, peds = _episode(ped_y=0.5)
    hit = M.episode_metrics(robot, peds, 0.25, [0, 0], [4, 0], **kw)
    assert hit.collisions == 1 and not hit.success
    # never reaches a goal 10 m away
    far = M.episode_metrics(robot, peds[:, :0], 0.25, [0, 0], [10, 0], **kw)
    assert not far.success and math.isnan(far.time_to_goal)
    assert far.closest_distance == math.inf and far.path_length_ratio == pytest.approx(0.4)


def _row(success, ttg, cd, pzic):
    return {"success": success, "time_to_goal": ttg, "closest_distance": cd, "pzic": pzic}


def test_aggregate():
    rows = [_row(True, 10.0, 1.0, 0), _row(True, 20.0, 2.0, 2), _row(False, 5.0, 3.0, 4),
            _row(False, math.nan, math.inf, 6)]
    s = M.aggregate(rows)
    assert (s.n_episodes, s.n_success, s.success_rate) == (4, 2, 0.5)
    # time to goal over the two successful runs only (the failed 5 s run is excluded)
    assert s["time_to_goal"].mean == pytest.approx(15.0)
    assert s["time_to_goal"].std == pytest.approx(math.sqrt(50.0))  # sample std of 10, 20
    assert s["time_to_goal"].n == 2
    # closest distance: the pedestrian-free run (inf) is left out -> mean of 1, 2, 3
    assert (s["closest_distance"].mean, s["closest_distance"].n) == (pytest.approx(2.0), 3)
    # per-episode mean of counts 0, 2, 4, 6 = 3; sample variance (9+1+1+9)/3
    assert s["pzic"].mean == pytest.approx(3.0)
    assert s["pzic"].std == pytest.approx(math.sqrt(20 / 3))
    assert M.aggregate(rows, ddof=0)["pzic"].std == pytest.approx(math.sqrt(5.0))
    flat = s.as_dict()
    assert flat["success_rate"] == 0.5 and flat["pzic_mean"] == pytest.approx(3.0)
    assert str(s["time_to_goal"]) == "15.00 ± 7.07"


def test_aggregate_episode_metrics_objects_and_no_success():
    robot, peds = _episode()
    ok = M.episode_metrics(robot, peds, 0.25, [0, 0], [4, 0])
    fail = M.episode_metrics(robot, peds, 0.25, [0, 0], [4, 0], time_limit=1.0)
    s = M.aggregate([ok, fail])
    assert s.success_rate == 0.5
    assert s["time_to_goal"].n == 1 and math.isnan(s["time_to_goal"].std)
    none = M.aggregate([fail])
    assert none.success_rate == 0.0 and math.isnan(none["time_to_goal"].mean)


# ------------------------------------------------------------------ bad inputs


BAD = [
    ("robot of wrong rank", lambda: M.path_length([0.0, 1.0, 2.0]), ValueError,
     "robot must have 2 dimensions"),
    ("robot with 3 columns", lambda: M.path_length(np.zeros((4, 3))), ValueError,
     "robot must have size 2"),
    ("NaN in robot", lambda: M.path_length([[0, 0], [np.nan, 1]]), ValueError,
     "robot contains NaN"),
    ("NaN in peds", lambda: M.closest_distance(np.zeros((2, 2)), [[[np.nan, 0]], [[0, 0]]]),
     ValueError, "peds contains NaN"),
    ("text robot", lambda: M.path_length([["a", "b"], ["c", "d"]]), TypeError,
     "robot must be a numeric array"),
    ("peds of wrong rank", lambda: M.closest_distance(np.zeros((5, 2)), np.zeros((5, 2))),
     ValueError, "peds must have 3 dimensions"),
    ("mismatched T", lambda: M.zone_intrusions(np.zeros((5, 2)), np.zeros((4, 1, 2)), 1.0, 0.1),
     ValueError, "peds must have the same number of time steps"),
    ("dt = 0", lambda: M.average_acceleration(np.zeros((5, 2)), 0.0), ValueError, "dt must be"),
    ("dt < 0", lambda: M.time_to_goal(np.zeros((5, 2)), [1, 1], -0.1), ValueError, "dt must be"),
    ("zone radius 0", lambda: M.zone_intrusions(np.zeros((5, 2)), NO_PEDS, 0.0, 0.1), ValueError,
     "radius must be"),
    ("negative robot radius", lambda: M.collisions(np.zeros((5, 2)), NO_PEDS, -0.3, 0.3),
     ValueError, "r_robot must be"),
    ("goal radius 0", lambda: M.reached_goal(np.zeros((5, 2)), [1, 1], 0.0), ValueError,
     "goal_radius must be"),
    ("intimate >= personal",
     lambda: M.episode_metrics(STILL, NO_PEDS, 0.1, [0, 0], [1, 1], zones=(1.2, 0.45)),
     ValueError, "intimate radius"),
    ("zones not a pair",
     lambda: M.episode_metrics(STILL, NO_PEDS, 0.1, [0, 0], [1, 1], zones=0.5),
     TypeError, "zones must be a pair"),
    ("time_limit 0",
     lambda: M.episode_metrics(STILL, NO_PEDS, 0.1, [0, 0], [1, 1], time_limit=0),
     ValueError, "time_limit must be"),
    ("start == goal", lambda: M.path_length_ratio(STILL, [1, 1], [1, 1]), ValueError,
     "start and goal must differ"),
    ("goal of wrong size", lambda: M.time_to_goal(STILL, [1, 1, 1], 0.1), ValueError,
     "goal must have size 2"),
    ("T < 2 for path length", lambda: M.path_length([[0.0, 0.0]]), ValueError,
     "at least 2 time steps"),
    ("T < 3 for acceleration", lambda: M.average_acceleration([[0, 0], [1, 0]], 0.1), ValueError,
     "at least 3 time steps"),
    ("T < 3 for signed acceleration",
     lambda: M.signed_average_acceleration([[0, 0], [1, 0]], 0.1), ValueError,
     "at least 3 time steps"),
    ("T < 4 for jerk", lambda: M.average_jerk(np.zeros((3, 2)), 0.1), ValueError,
     "at least 4 time steps"),
    ("T < 4 for an episode",
     lambda: M.episode_metrics(np.zeros((3, 2)), np.zeros((3, 0, 2)), 0.1, [0, 0], [1, 1]),
     ValueError, "at least 4 time steps"),
    ("empty robot", lambda: M.path_length(np.zeros((0, 2))), ValueError, "robot is empty"),
    ("aggregate nothing", lambda: M.aggregate([]), ValueError, "episodes is empty"),
    ("aggregate without success", lambda: M.aggregate([{"pzic": 1}]), ValueError,
     "no 'success' key"),
    ("aggregate mismatched keys",
     lambda: M.aggregate([_row(True, 1.0, 1.0, 0), {"success": True}]), ValueError,
     r"episodes\[1\] has keys"),
    ("welch with one value", lambda: welch_t_test([1.0], [1.0, 2.0]), ValueError,
     "a needs at least 2 values"),
    ("welch NaN", lambda: welch_t_test([1.0, 2.0], [1.0, np.nan]), ValueError,
     "b contains NaN"),
    ("z-test successes > n", lambda: two_proportion_z_test(51, 50, 20, 50), ValueError,
     "successes_a .* cannot exceed n_a"),
    ("z-test n = 0", lambda: two_proportion_z_test(0, 0, 20, 50), ValueError,
     "n_a must be at least 1"),
    ("z-test negative", lambda: two_proportion_z_test(1, 50, -1, 50), ValueError,
     "successes_b must be at least 0"),
    ("z-test float count", lambda: two_proportion_z_test(1.5, 50, 1, 50), TypeError,
     "successes_a must be an integer"),
]


@pytest.mark.parametrize(("call", "exc", "match"), [c[1:] for c in BAD],
                         ids=[c[0] for c in BAD])
def test_bad_inputs(call, exc, match):
    with pytest.raises(exc, match=match):
        call()


# ------------------------------------------------------------------ statistics


def test_welch_matches_scipy_and_hand_effect_size():
    a, b = np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 6.0])
    r = welch_t_test(a, b)
    ref = stats.ttest_ind(a, b, equal_var=False)
    assert r.statistic == pytest.approx(ref.statistic)
    assert r.pvalue == pytest.approx(ref.pvalue)
    # by hand: both variances 1, t = (2 - 5) / sqrt(1/3 + 1/3) = -3.674, df = 4
    assert r.statistic == pytest.approx(-3.0 / math.sqrt(2 / 3))
    assert r.df == pytest.approx(4.0)
    # pooled sd 1 -> d = -3; Hedges' correction 1 - 3 / (4 * 6 - 9) = 0.8 -> g = -2.4
    assert r.cohen_d == pytest.approx(-3.0)
    assert r.hedges_g == pytest.approx(-2.4)
    assert (r.mean_a, r.mean_b) == (2.0, 5.0)
    assert r.significant(0.05) and not r.significant(0.001)


def test_welch_unequal_variances_against_scipy():
    rng = np.random.default_rng(0)
    a, b = rng.normal(0.0, 1.0, 20), rng.normal(0.5, 3.0, 35)
    r = welch_t_test(a, b)
    ref = stats.ttest_ind(a, b, equal_var=False)
    assert (r.statistic, r.pvalue, r.df) == pytest.approx((ref.statistic, ref.pvalue, ref.df))
    # Welch differs from Student's t-test here, so the wrong variant would be caught
    assert r.pvalue != pytest.approx(stats.ttest_ind(a, b).pvalue, rel=1e-3)


def test_two_proportion_z_hand_computed():
    # 30/50 vs 20/50: pooled 0.5, se = sqrt(.25 * (2/50)) = 0.1, z = 0.2 / 0.1 = 2
    r = two_proportion_z_test(30, 50, 20, 50)
    assert r.z == pytest.approx(2.0)
    assert r.pvalue == pytest.approx(2 * stats.norm.sf(2.0))
    assert r.pvalue == pytest.approx(0.0455, abs=1e-4)
    assert (r.p_a, r.p_b, r.difference, r.pooled) == pytest.approx((0.6, 0.4, 0.2, 0.5))
    assert r.significant()
    swapped = two_proportion_z_test(20, 50, 30, 50)
    assert swapped.z == pytest.approx(-2.0) and swapped.pvalue == pytest.approx(r.pvalue)


def test_two_proportion_z_degenerate_and_numpy_ints():
    r = two_proportion_z_test(0, 25, 0, 25)  # e.g. no collisions in either method
    assert math.isnan(r.z) and math.isnan(r.pvalue) and not r.significant()
    assert r.difference == 0.0
    r = two_proportion_z_test(np.int64(30), np.int64(50), 20, 50)
    assert r.z == pytest.approx(2.0)
