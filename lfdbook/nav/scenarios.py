"""Seeded test suites for the navigation experiments of thesis Section 3.3, saved as JSON.

Every suite is a function of a seed that returns a :class:`Suite` (a ``list`` of
:class:`lfdbook.nav.world.Scenario` that also remembers its generator and arguments), so an
experiment can say exactly which tasks it ran.  :func:`build_all_suites` writes the book's copies
to ``data/nav/*.json``; regenerating them gives byte-identical files.

What the thesis says, and what this module chooses where it says nothing
-------------------------------------------------------------------------
``random_static_suite`` (Section 3.3.1, Figure 3.9)
    "1000 randomly generated environments" with new start, goal and pedestrian positions; the
    global controller's configuration holds pedestrian *positions* only (Section 3.2.1.1) and the
    pedestrians of Figure 3.7 are dots, so they stand still.  Ours: the world's own generator
    (:func:`lfdbook.nav.world.random_scenario`, the distribution the demonstrations come from)
    with 1 to 5 pedestrians, all standing.
``table_3_1_suite`` (Section 3.3.3, Table 3.1)
    "25 simulated tests"; the SFM row's path length of 13.18 m with an ADE of 0.43 m implies
    tasks of about 13 m; Section 3.3.2 says the local controllers learned from scenes with one
    standing pedestrian.  Ours: 25 tasks from (0, -6.5) to (0, 6.5), one standing pedestrian in
    the middle of the way (y uniform in [-3, 3] m) and off the line by at most 1 m (x uniform in
    [-1, 1] m).
``cluttered_suite`` (Section 3.3.5, Figures 3.14 and 3.15)
    50 tests with pedestrians at random places in a cluttered area, some of them too cluttered
    to get through cleanly.  Ours: the same 13 m task with 8 to 14 standing pedestrians uniform
    in a 5 m x 9 m box around the path, at least 1 m apart centre to centre (so a robot of 0.5 m
    diameter fits between any two, in principle), at least 1.5 m from the start and 2 m from the
    goal.  Many more pedestrians than the demonstrations' 1 to 5: the point of the test.
``crowd_suite`` (Section 3.3.2, Figure 3.12; Section 3.3.4, Figure 3.13)
    The robot passes "through several pedestrians" and, for Figure 3.13, pedestrians are
    "randomly distributed" in that environment; no count is given.  Ours: 50 tasks (the 13 m
    task), 6 to 10 walking pedestrians (0.6-1.2 m/s), each heading in a random direction at
    least 45 degrees away from the robot's and timed to reach a random point of the robot's path
    (20-80 % of the way) when a robot at 0.6 m/s would, give or take 1.5 s.
``crossing_suite`` (Section 3.3.2, Figures 3.10 and 3.11)
    One walking pedestrian: "vertical" (Figure 3.10: the pedestrian walks along the robot's axis,
    the robot's goal at the top) or "horizontal" (Figure 3.11: the pedestrian walks across, is
    first on the robot's left and then on its right).  Ours: 20 tasks each (the 13 m task); the
    vertical pedestrian comes towards the robot within 15 degrees of head-on, the horizontal one
    crosses within 20 degrees of perpendicular, from the left or the right; the pedestrian's
    straight path intersects the robot's start-goal segment at a point the robot (at 0.6 m/s, the
    SFM controller's speed) and the pedestrian reach within 1 s of each other, and the pedestrian
    walks on 3-5 m past it.  :func:`path_crossings` checks this.

All coordinates are rounded to the millimetre and speeds to 1 mm/s, which keeps the JSON small
and exact.  The corridor suites (all but the random one) share the task (0, -6.5) -> (0, 6.5),
heading +y as in the thesis' figures, drawn in the 16 m x 16 m box ``CORRIDOR_BOUNDS``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from lfdbook import paths
from lfdbook.jsonfile import read_versioned, write_versioned
from lfdbook.nav.geometry import static_clearance
from lfdbook.nav.sfm import ROBOT_SFM
from lfdbook.nav.world import Scenario, ScenarioConfig, random_scenario
from lfdbook.seeding import check_seed
from lfdbook.validation import check_positive_float, check_positive_int

__all__ = [
    "CORRIDOR_BOUNDS",
    "CORRIDOR_GOAL",
    "CORRIDOR_START",
    "DOORWAY_BOUNDS",
    "L_HALLWAY_BOUNDS",
    "NOMINAL_ROBOT_SPEED",
    "SUITE_FILES",
    "SUITE_FORMAT",
    "SUITE_FORMAT_VERSION",
    "SUITE_GENERATORS",
    "Suite",
    "DATA_DIR",
    "WALL_MARGIN",
    "book_suite",
    "build_all_suites",
    "check_wall_suite",
    "cluttered_suite",
    "corridor_suite",
    "crossing_suite",
    "crowd_suite",
    "doorway_suite",
    "l_hallway_suite",
    "load_suite",
    "path_crossings",
    "random_static_suite",
    "regenerate_suite",
    "save_suite",
    "table_3_1_suite",
]

SUITE_FORMAT = "lfdbook.nav.suite"
SUITE_FORMAT_VERSION = 1

#: The 13 m task of the corridor suites (heading +y, the goal "at the top" as in Figure 3.10).
CORRIDOR_START = (0.0, -6.5)
CORRIDOR_GOAL = (0.0, 6.5)
CORRIDOR_BOUNDS = ((-8.0, -8.0), (8.0, 8.0))
#: The robot speed the suites time their encounters with: the SFM controller's desired speed.
NOMINAL_ROBOT_SPEED = ROBOT_SFM.desired_speed
_PED_RADIUS = 0.18
_DECIMALS = 3


class Suite(list):
    """A list of :class:`~lfdbook.nav.world.Scenario` that knows how it was generated.

    Attributes
    ----------
    generator
        Name of the suite function (a key of :data:`SUITE_GENERATORS`), or ``None``.
    params
        Its keyword arguments, seed included (JSON-able).
    """

    def __init__(self, scenarios: Iterable[Scenario] = (), generator: str | None = None,
                 params: dict | None = None):
        super().__init__(scenarios)
        self.generator = generator
        self.params = dict(params or {})

    @property
    def seed(self) -> int | None:
        """The generator's seed, when known."""
        return self.params.get("seed")

    def __repr__(self) -> str:
        return f"Suite({self.generator}, {self.params}, {len(self)} scenarios)"


def _round(x) -> np.ndarray:
    return np.round(np.asarray(x, dtype=np.float64), _DECIMALS) + 0.0  # no negative zeros


def _make(start, goal, ped_pos, ped_goals, static, speed, bounds, walls=None) -> Scenario:
    num = len(ped_pos)
    return Scenario(start=_round(start), goal=_round(goal),
                    ped_pos=_round(np.reshape(ped_pos, (num, 2))),
                    ped_goals=_round(np.reshape(ped_goals, (num, 2))),
                    ped_static=np.asarray(static, bool).reshape(num),
                    ped_speed=_round(np.reshape(speed, num)), bounds=np.asarray(bounds, float),
                    walls=None if walls is None else _round(np.reshape(walls, (-1, 4))))


def _rng(seed) -> np.random.Generator:
    return np.random.default_rng(check_seed(seed))


def _rotate(v: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def _inside(p, bounds, margin) -> bool:
    b = np.asarray(bounds)
    return bool(np.all(p >= b[0] + margin) and np.all(p <= b[1] - margin))


# ---------------------------------------------------------------------------------------------
# the suites
# ---------------------------------------------------------------------------------------------

def random_static_suite(n: int = 1000, seed: int = 0, *, min_peds: int = 1, max_peds: int = 5
                        ) -> Suite:
    """Random tasks among standing pedestrians (thesis Section 3.3.1, Figure 3.9).

    Parameters
    ----------
    n
        Number of tasks; the thesis used 1000.
    seed
        Seed of the stream the tasks are drawn from, one after the other.
    min_peds, max_peds
        Pedestrians per task, uniform in this range (ours: 1 to 5, as the demonstrations).

    Returns
    -------
    Suite
        Tasks of :class:`~lfdbook.nav.world.ScenarioConfig`'s default arena (12 m x 12 m, start
        and goal at least 6 m apart); the pedestrians stand near the start-goal line.
    """
    n = check_positive_int("n", n)
    config = ScenarioConfig(min_peds=check_positive_int("min_peds", min_peds),
                            max_peds=check_positive_int("max_peds", max_peds, minimum=min_peds),
                            p_static=1.0)
    rng = _rng(seed)
    out = []
    for _ in range(n):
        sc = random_scenario(rng, config, ped_radius=_PED_RADIUS)
        out.append(_make(sc.start, sc.goal, sc.ped_pos, sc.ped_goals, sc.ped_static,
                         sc.ped_speed, sc.bounds))
    return Suite(out, "random_static_suite",
                 {"n": n, "seed": seed, "min_peds": min_peds, "max_peds": max_peds})


def table_3_1_suite(seed: int = 0, *, n: int = 25, max_offset: float = 1.0) -> Suite:
    """The local-controller comparison tests of thesis Section 3.3.3 (Table 3.1).

    Parameters
    ----------
    seed
        Seed of the pedestrian placements.
    n
        Number of tests; the thesis ran 25.
    max_offset
        The pedestrian stands off the robot's straight line by up to this much [m], either side.

    Returns
    -------
    Suite
        The 13 m corridor task, one standing pedestrian per test (see the module docstring).
    """
    n = check_positive_int("n", n)
    max_offset = check_positive_float("max_offset", max_offset, allow_zero=True)
    rng = _rng(seed)
    out = []
    for _ in range(n):
        ped = np.array([rng.uniform(-max_offset, max_offset), rng.uniform(-3.0, 3.0)])
        out.append(_make(CORRIDOR_START, CORRIDOR_GOAL, [ped], [ped], [True], [0.0],
                         CORRIDOR_BOUNDS))
    return Suite(out, "table_3_1_suite", {"seed": seed, "n": n, "max_offset": max_offset})


def cluttered_suite(n: int = 50, seed: int = 0, *, min_peds: int = 8, max_peds: int = 14,
                    min_separation: float = 1.0) -> Suite:
    """Cluttered scenes for the failure-prediction ablation (thesis Section 3.3.5, Fig. 3.15).

    Parameters
    ----------
    n
        Number of tests; the thesis ran 50.
    seed
        Seed.
    min_peds, max_peds
        Standing pedestrians per test, uniform in this range (ours: 8 to 14).
    min_separation
        Smallest centre distance between two pedestrians [m] (ours: 1.0).

    Returns
    -------
    Suite
        The 13 m corridor task; pedestrians uniform in ``[-2.5, 2.5] x [-4.5, 4.5]`` m, at least
        1.5 m from the start and 2 m from the goal.  A pedestrian that finds no free place in
        200 draws is left out (rare; the count is then smaller).
    """
    n = check_positive_int("n", n)
    min_peds = check_positive_int("min_peds", min_peds)
    max_peds = check_positive_int("max_peds", max_peds, minimum=min_peds)
    sep = check_positive_float("min_separation", min_separation)
    rng = _rng(seed)
    start, goal = np.array(CORRIDOR_START), np.array(CORRIDOR_GOAL)
    out = []
    for _ in range(n):
        count = int(rng.integers(min_peds, max_peds + 1))
        peds: list[np.ndarray] = []
        for _ in range(count):
            for _ in range(200):
                p = rng.uniform((-2.5, -4.5), (2.5, 4.5))
                if (np.linalg.norm(p - start) >= 1.5 and np.linalg.norm(p - goal) >= 2.0
                        and all(np.linalg.norm(p - q) >= sep for q in peds)):
                    peds.append(p)
                    break
        m = len(peds)
        out.append(_make(start, goal, peds, peds, np.ones(m, bool), np.zeros(m),
                         CORRIDOR_BOUNDS))
    return Suite(out, "cluttered_suite", {"n": n, "seed": seed, "min_peds": min_peds,
                                          "max_peds": max_peds, "min_separation": sep})


def _walker(rng, fraction_range, heading, speed_range, jitter, walk_on, bounds, placed,
            max_tries=500):
    """Place one pedestrian whose straight walk meets the corridor robot's straight run.

    ``heading(rng)`` draws the walking direction; returns ``(start, goal, speed)`` or ``None``.
    """
    start, goal = np.array(CORRIDOR_START), np.array(CORRIDOR_GOAL)
    path = goal - start
    for _ in range(max_tries):
        f = rng.uniform(*fraction_range)
        crossing = start + f * path
        direction = heading(rng)
        speed = rng.uniform(*speed_range)
        t_meet = f * np.linalg.norm(path) / NOMINAL_ROBOT_SPEED + rng.uniform(-jitter, jitter)
        p0 = crossing - direction * speed * t_meet
        p1 = crossing + direction * rng.uniform(*walk_on)
        if (t_meet > 0 and _inside(p0, bounds, 0.5) and _inside(p1, bounds, 0.5)
                and np.linalg.norm(p0 - start) >= 2.0 and np.linalg.norm(p0 - goal) >= 1.0
                and np.linalg.norm(p1 - goal) >= 2.0
                and all(np.linalg.norm(p0 - q) >= 2 * _PED_RADIUS + 0.2 for q in placed)):
            return p0, p1, speed
    return None


def crowd_suite(seed: int = 0, *, n: int = 50, min_peds: int = 6, max_peds: int = 10,
                ped_speed_range: tuple[float, float] = (0.6, 1.2)) -> Suite:
    """A crowd of walking pedestrians around the robot's path (thesis Figures 3.12 and 3.13).

    Parameters
    ----------
    seed
        Seed.
    n
        Number of tasks (ours: 50; the thesis gives no count).
    min_peds, max_peds
        Walking pedestrians per task, uniform in this range (ours: 6 to 10).
    ped_speed_range
        Walking speeds [m/s], uniform.

    Returns
    -------
    Suite
        The 13 m corridor task; each pedestrian heads at least 45 degrees away from the robot's
        direction and is timed to meet the robot's path (module docstring).  A pedestrian that
        cannot be placed inside ``CORRIDOR_BOUNDS`` in 500 draws is left out.
    """
    n = check_positive_int("n", n)
    min_peds = check_positive_int("min_peds", min_peds)
    max_peds = check_positive_int("max_peds", max_peds, minimum=min_peds)
    lo, hi = (check_positive_float("ped_speed_range", v) for v in ped_speed_range)
    rng = _rng(seed)
    up = np.array([0.0, 1.0])

    def heading(r):
        return _rotate(up, r.uniform(math.radians(45), math.radians(315)))

    out = []
    for _ in range(n):
        pos, goals, speeds = [], [], []
        for _ in range(int(rng.integers(min_peds, max_peds + 1))):
            placed = _walker(rng, (0.2, 0.8), heading, (lo, hi), 1.5, (3.0, 6.0),
                             CORRIDOR_BOUNDS, pos)
            if placed is not None:
                pos.append(placed[0])
                goals.append(placed[1])
                speeds.append(placed[2])
        m = len(pos)
        out.append(_make(CORRIDOR_START, CORRIDOR_GOAL, pos, goals, np.zeros(m, bool), speeds,
                         CORRIDOR_BOUNDS))
    return Suite(out, "crowd_suite", {"seed": seed, "n": n, "min_peds": min_peds,
                                      "max_peds": max_peds, "ped_speed_range": [lo, hi]})


def crossing_suite(direction: str = "vertical", seed: int = 0, *, n: int = 20,
                   ped_speed_range: tuple[float, float] = (0.6, 1.2)) -> Suite:
    """One pedestrian crossing the robot's path (thesis Figures 3.10 and 3.11).

    Parameters
    ----------
    direction
        ``"vertical"``: the pedestrian walks towards the robot along its axis, within 15 degrees
        of head-on (Figure 3.10); ``"horizontal"``: across the path, within 20 degrees of
        perpendicular, from the left or the right (Figure 3.11).
    seed
        Seed.
    n
        Number of tasks (ours: 20).
    ped_speed_range
        Walking speed [m/s], uniform.

    Returns
    -------
    Suite
        The 13 m corridor task.  The pedestrian's straight walk crosses the robot's start-goal
        segment where a robot at 0.6 m/s arrives within 1 s of the pedestrian
        (:func:`path_crossings`), then goes on 3-5 m.  Where the crossing may lie follows from
        fitting the pedestrian's start inside ``CORRIDOR_BOUNDS``: a head-on walker that must
        cover the robot's travel time comes from beyond the goal, so vertical crossings happen
        in the first half of the path.
    """
    if direction not in ("vertical", "horizontal"):
        raise ValueError(f"direction must be 'vertical' or 'horizontal', got {direction!r}")
    n = check_positive_int("n", n)
    lo, hi = (check_positive_float("ped_speed_range", v) for v in ped_speed_range)
    rng = _rng(seed)
    if direction == "vertical":
        def heading(r):
            return _rotate(np.array([0.0, -1.0]), r.uniform(-1.0, 1.0) * math.radians(15))
        fractions = (0.2, 0.6)
    else:
        def heading(r):
            side = 1.0 if r.random() < 0.5 else -1.0
            return _rotate(np.array([side, 0.0]), r.uniform(-1.0, 1.0) * math.radians(20))
        fractions = (0.2, 0.7)
    out = []
    while len(out) < n:
        placed = _walker(rng, fractions, heading, (lo, hi), 1.0, (3.0, 5.0), CORRIDOR_BOUNDS,
                         [])
        if placed is None:  # pragma: no cover - only for speed ranges that cannot fit
            raise ValueError(f"cannot fit a {direction} crossing with ped_speed_range "
                             f"{ped_speed_range} in the corridor")
        out.append(_make(CORRIDOR_START, CORRIDOR_GOAL, [placed[0]], [placed[1]], [False],
                         [placed[2]], CORRIDOR_BOUNDS))
    return Suite(out, "crossing_suite", {"direction": direction, "seed": seed, "n": n,
                                         "ped_speed_range": [lo, hi]})


def path_crossings(scenario: Scenario, robot_speed: float = NOMINAL_ROBOT_SPEED
                   ) -> np.ndarray:
    """Where each walking pedestrian's straight walk crosses the robot's straight run.

    Parameters
    ----------
    scenario
        A task.
    robot_speed
        Speed [m/s] of the idealised robot that drives the start-goal segment from ``t = 0``.

    Returns
    -------
    numpy.ndarray, shape (P, 3)
        Per pedestrian: the fraction of the robot's segment where the pedestrian's segment
        (``ped_pos`` -> ``ped_goals``) crosses it, the robot's arrival time there and the
        pedestrian's (at its ``ped_speed``) [s]; ``nan`` rows for standing pedestrians and
        paths that do not cross.
    """
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario must be a Scenario, got {type(scenario).__name__}")
    robot_speed = check_positive_float("robot_speed", robot_speed)
    a, b = scenario.start, scenario.goal
    out = np.full((scenario.num_peds, 3), np.nan)
    r = b - a
    for i in range(scenario.num_peds):
        if scenario.ped_static[i]:
            continue
        p, q = scenario.ped_pos[i], scenario.ped_goals[i]
        s = q - p
        denom = r[0] * s[1] - r[1] * s[0]
        if abs(denom) < 1e-12:
            continue
        d = p - a
        u = (d[0] * s[1] - d[1] * s[0]) / denom   # along the robot's segment
        w = (d[0] * r[1] - d[1] * r[0]) / denom   # along the pedestrian's
        if 0.0 <= u <= 1.0 and 0.0 <= w <= 1.0:
            out[i] = (u, u * np.linalg.norm(r) / robot_speed,
                      w * np.linalg.norm(s) / scenario.ped_speed[i])
    return out


# ---------------------------------------------------------------------------------------------
# suites with walls (this book's own: the thesis' scenes have none)
# ---------------------------------------------------------------------------------------------

#: Nothing of a suite with walls may stand closer to a wall than this [m]: the robot's start and
#: goal keep its radius plus this, pedestrians theirs plus this.
WALL_MARGIN = 0.15
_ROBOT_RADIUS = 0.25


def _box(x0, y0, x1, y1) -> list[list[float]]:
    """The four walls of the rectangle ``[x0, x1] x [y0, y1]``."""
    return [[x0, y0, x1, y0], [x1, y0, x1, y1], [x1, y1, x0, y1], [x0, y1, x0, y0]]


def _clear_of_walls(points, walls, radius) -> bool:
    clr, _ = static_clearance(np.reshape(points, (-1, 2)), walls=np.asarray(walls, float),
                              radius=radius)
    return bool(np.all(clr >= WALL_MARGIN - 1e-9))


def _apart(p, placed, distance) -> bool:
    return all(np.linalg.norm(p - q) >= distance for q in placed)


def _rooms_and_corridor(half: float, length: float, room_half: float, room_depth: float
                        ) -> list[list[float]]:
    """Walls of a corridor ``|x| <= half``, ``|y| <= length / 2`` joining two rooms
    ``|x| <= room_half`` of depth ``room_depth`` at its ends."""
    end, outer = length / 2, length / 2 + room_depth
    walls = [[-half, -end, -half, end], [half, -end, half, end]]
    for sign in (-1.0, 1.0):
        y0, y1 = sign * end, sign * outer
        walls += [[-room_half, y0, -half, y0], [half, y0, room_half, y0],
                  [-room_half, y0, -room_half, y1], [room_half, y0, room_half, y1],
                  [-room_half, y1, room_half, y1]]
    return walls


def corridor_suite(seed: int = 0, *, n: int = 36, widths: tuple[float, ...] = (1.6, 2.2, 3.0),
                   length: float = 9.0) -> Suite:
    """A corridor between two rooms with oncoming, overtaken and standing people (ours).

    Parameters
    ----------
    seed
        Seed.
    n
        Number of tasks; task ``i`` has width ``widths[i % len(widths)]``.
    widths
        Corridor widths [m], wall to wall (ours: 1.6, 2.2 and 3.0 m; the robot is 0.5 m wide).
    length
        Corridor length [m] along y, centred on the origin; rooms 7 m wide and 3 m deep at
        both ends.

    Returns
    -------
    Suite
        The 13 m task (0, -6.5) -> (0, 6.5): from the lower room through the corridor to the
        upper one.  Per task: 1 or 2 *oncoming* walkers (from y in [0, 4] m in the corridor,
        anywhere across it but 0.4 m from the walls, to a far corner of the lower room, 0.6-1.2
        m/s), 0 or 1 *overtaken* walker (from y in [-3.5, -1.5] m to a far corner of the upper
        room, 0.25-0.4 m/s, slower than the robot's 0.6 m/s) and 0 to 2 *standing* people
        against a corridor wall (their surface 15-30 cm from it) at y in [-3.5, 3.5] m.
        Everybody starts at least 0.8 m from everybody else; the walkers leave the corridor
        along its walls (they walk straight at their goals and the walls push them off).  The
        rooms let the robot and the people get round each other at the ends: in a dead end
        the SFM robot and a walker heading for the robot's start stand each other off.
    """
    n = check_positive_int("n", n)
    widths = tuple(check_positive_float("widths", w) for w in widths)
    if not widths or min(widths) < 2 * (_ROBOT_RADIUS + WALL_MARGIN) + 2 * _PED_RADIUS + 0.3:
        raise ValueError(f"widths must be non-empty and at least 1.4 m, got {widths}")
    length = check_positive_float("length", length)
    start, goal = np.array(CORRIDOR_START), np.array(CORRIDOR_GOAL)
    if not 2 * 3.6 <= length <= 2 * (goal[1] - _ROBOT_RADIUS - WALL_MARGIN):
        raise ValueError(f"length must lie in [7.2, 12.2] m, got {length}")
    room_half, depth = 3.5, 7.5 - length / 2
    rng = _rng(seed)
    out = []
    for i in range(n):
        w = widths[i % len(widths)]
        half = w / 2
        walls = _rooms_and_corridor(half, length, room_half, depth)
        lane = half - 0.4
        corner = room_half - 0.5
        pos, goals, static, speeds = [], [], [], []

        def place(p, q, is_static, v, lists=(pos, goals, static, speeds)):
            for target, value in zip(lists, (p, q, is_static, v), strict=True):
                target.append(value)

        for _ in range(int(rng.integers(1, 3))):          # oncoming
            for _ in range(200):
                p = np.array([rng.uniform(-lane, lane), rng.uniform(0.0, 4.0)])
                if _apart(p, pos, 0.8):
                    side = 1.0 if rng.random() < 0.5 else -1.0
                    place(p, np.array([side * corner, -7.0]), False, rng.uniform(0.6, 1.2))
                    break
        if rng.random() < 0.5:                             # overtaken
            for _ in range(200):
                p = np.array([rng.uniform(-lane, lane), rng.uniform(-3.5, -1.5)])
                if _apart(p, pos, 0.8):
                    side = 1.0 if rng.random() < 0.5 else -1.0
                    place(p, np.array([side * corner, 7.0]), False, rng.uniform(0.25, 0.4))
                    break
        for _ in range(int(rng.integers(0, 3))):          # standing against a wall
            for _ in range(200):
                side = 1.0 if rng.random() < 0.5 else -1.0
                p = np.array([side * (half - _PED_RADIUS - rng.uniform(WALL_MARGIN, 0.3)),
                              rng.uniform(-3.5, 3.5)])
                if _apart(p, pos, 0.8):
                    place(p, p, True, 0.0)
                    break
        out.append(_make(start, goal, pos, goals, static, speeds, CORRIDOR_BOUNDS, walls))
    return Suite(out, "corridor_suite", {"seed": seed, "n": n, "widths": list(widths),
                                         "length": length})


#: The arena of the doorway and L-hallway suites.
DOORWAY_BOUNDS = ((-5.0, -6.0), (5.0, 6.0))
L_HALLWAY_BOUNDS = ((-4.0, -9.0), (8.0, 5.0))


def doorway_suite(seed: int = 0, *, n: int = 30,
                  door_width_range: tuple[float, float] = (1.2, 1.6)) -> Suite:
    """Two rooms joined by a door; the robot goes from one to the other (walls: ours).

    Parameters
    ----------
    seed
        Seed.
    n
        Number of tasks (ours: 30).
    door_width_range
        Door widths [m], uniform (ours: 1.2-1.6 m; the robot is 0.5 m wide).

    Returns
    -------
    Suite
        Rooms ``[-4, 4] x [-5, 0]`` and ``[-4, 4] x [0, 5]`` m, the dividing wall at y = 0 with
        a door centred at x uniform in [-2.5, 2.5] m.  The robot starts in the lower room (x in
        [-3, 3], y in [-4, -2] m) and its goal is in the upper one (x in [-3, 3], y in [2, 4]
        m).  One walker comes through the door the other way (from 1.5-4 m above it to 2-4 m
        below it, within 0.2 m of the door's axis, 0.5-1.0 m/s), and 0 to 2 people stand in
        the rooms, at least 1.2 m from the door, 1.5 m from the start and 2 m from the goal.
    """
    n = check_positive_int("n", n)
    lo, hi = (check_positive_float("door_width_range", v) for v in door_width_range)
    if hi < lo or lo < 2 * (_ROBOT_RADIUS + WALL_MARGIN) + 0.3:
        raise ValueError(f"door_width_range must be (low, high) with low >= 1.1 m, got "
                         f"{door_width_range}")
    rng = _rng(seed)
    out = []
    for _ in range(n):
        dx, dw = rng.uniform(-2.5, 2.5), rng.uniform(lo, hi)
        walls = _box(-4.0, -5.0, 4.0, 5.0) + [[-4.0, 0.0, dx - dw / 2, 0.0],
                                                [dx + dw / 2, 0.0, 4.0, 0.0]]
        start = np.array([rng.uniform(-3.0, 3.0), rng.uniform(-4.0, -2.0)])
        goal = np.array([rng.uniform(-3.0, 3.0), rng.uniform(2.0, 4.0)])
        door = np.array([dx, 0.0])
        p0 = np.array([dx + rng.uniform(-0.2, 0.2), rng.uniform(1.5, 4.0)])
        p1 = np.array([dx + rng.uniform(-0.2, 0.2), -rng.uniform(2.0, 4.0)])
        pos, goals, static, speeds = [p0], [p1], [False], [rng.uniform(0.5, 1.0)]
        for _ in range(int(rng.integers(0, 3))):
            for _ in range(200):
                p = np.array([rng.uniform(-3.5, 3.5), rng.uniform(-4.5, 4.5)])
                if (abs(p[1]) > _PED_RADIUS + WALL_MARGIN and _apart(p, [door], 1.2)
                        and _apart(p, [start], 1.5) and _apart(p, [goal], 2.0)
                        and _apart(p, pos, 0.8) and _apart(p, goals, 0.8)):
                    pos.append(p)
                    goals.append(p)
                    static.append(True)
                    speeds.append(0.0)
                    break
        out.append(_make(start, goal, pos, goals, static, speeds, DOORWAY_BOUNDS, walls))
    return Suite(out, "doorway_suite", {"seed": seed, "n": n,
                                        "door_width_range": [lo, hi]})


def l_hallway_suite(seed: int = 0, *, n: int = 30, widths: tuple[float, ...] = (1.8, 2.4)
                    ) -> Suite:
    """An L-shaped hallway from a room: up one leg, round the corner, along the other (ours).

    Parameters
    ----------
    seed
        Seed.
    n
        Number of tasks; task ``i`` has width ``widths[i % len(widths)]``.
    widths
        Hallway widths [m] (ours: 1.8 and 2.4 m).

    Returns
    -------
    Suite
        A room ``[-3, 3] x [-8, -5]`` m; from it the vertical leg ``|x| <= w/2`` up to the
        corner, centred on (0, 3) m; the horizontal leg ``|y - 3| <= w/2``, x up to 7 m (a dead
        end).  The robot goes from (0, -6.5) in the room to (6, 3): about 15 m round the inner
        corner (w/2, 3 - w/2).  People: one walker coming down the vertical leg (from y in
        [-1, 2] m to a far corner of the room, 0.6-1.2 m/s), with probability 1/2 one walking
        from x in [3.5, 5.5] m along the horizontal leg to the outer corner (where they stay),
        and with probability 1/2 one standing against a wall of either leg.
    """
    n = check_positive_int("n", n)
    widths = tuple(check_positive_float("widths", w) for w in widths)
    if not widths or min(widths) < 1.4:
        raise ValueError(f"widths must be non-empty and at least 1.4 m, got {widths}")
    rng = _rng(seed)
    start, goal = np.array([0.0, -6.5]), np.array([6.0, 3.0])
    out = []
    for i in range(n):
        w = widths[i % len(widths)]
        h = w / 2
        walls = [[-h, -5.0, -h, 3.0 + h], [-h, 3.0 + h, 7.0, 3.0 + h],
                 [7.0, 3.0 + h, 7.0, 3.0 - h], [7.0, 3.0 - h, h, 3.0 - h], [h, 3.0 - h, h, -5.0],
                 [h, -5.0, 3.0, -5.0], [3.0, -5.0, 3.0, -8.0], [3.0, -8.0, -3.0, -8.0],
                 [-3.0, -8.0, -3.0, -5.0], [-3.0, -5.0, -h, -5.0]]
        lane = h - 0.4
        p0 = np.array([rng.uniform(-lane, lane), rng.uniform(-1.0, 2.0)])
        pos = [p0]
        side = 1.0 if rng.random() < 0.5 else -1.0
        goals = [np.array([side * 2.5, -7.5])]
        static, speeds = [False], [rng.uniform(0.6, 1.2)]
        if rng.random() < 0.5:
            p = np.array([rng.uniform(3.5, 5.5), 3.0 + rng.uniform(-lane, lane)])
            pos.append(p)
            goals.append(np.array([-h + 0.4, 3.0 + h - 0.4]))
            static.append(False)
            speeds.append(rng.uniform(0.6, 1.2))
        if rng.random() < 0.5:
            for _ in range(200):
                side = 1.0 if rng.random() < 0.5 else -1.0
                off = side * (h - _PED_RADIUS - rng.uniform(WALL_MARGIN, 0.3))
                if rng.random() < 0.6:   # vertical leg
                    p = np.array([off, rng.uniform(-3.5, 1.0)])
                else:                    # horizontal leg
                    p = np.array([rng.uniform(1.5 + h, 4.5), 3.0 + off])
                if _apart(p, pos + goals, 0.8) and _apart(p, [start, goal], 2.0):
                    pos.append(p)
                    goals.append(p)
                    static.append(True)
                    speeds.append(0.0)
                    break
        out.append(_make(start, goal, pos, goals, static, speeds, L_HALLWAY_BOUNDS, walls))
    return Suite(out, "l_hallway_suite", {"seed": seed, "n": n, "widths": list(widths)})


def check_wall_suite(suite) -> None:
    """Raise ``ValueError`` if a task of a suite with walls is not feasible.

    Every task must have walls; its start and goal must keep the robot's radius (0.25 m) plus
    :data:`WALL_MARGIN` from every wall, every pedestrian's start and goal its radius (0.18 m)
    plus the margin, and the segments of the robot's way must be free: the book checks the last
    with an A* search on the walls (``tests/test_nav_static_geometry.py``).
    """
    for i, sc in enumerate(suite):
        if not isinstance(sc, Scenario):
            raise TypeError(f"suite[{i}] must be a Scenario, got {type(sc).__name__}")
        if sc.walls.shape[0] == 0:
            raise ValueError(f"suite[{i}] has no walls")
        if not _clear_of_walls(np.stack([sc.start, sc.goal]), sc.walls, _ROBOT_RADIUS):
            raise ValueError(f"suite[{i}]: start or goal within {_ROBOT_RADIUS + WALL_MARGIN} m "
                             "of a wall")
        peds = np.concatenate([sc.ped_pos, sc.ped_goals])
        if peds.size and not _clear_of_walls(peds, sc.walls, _PED_RADIUS):
            raise ValueError(f"suite[{i}]: a pedestrian within {_PED_RADIUS + WALL_MARGIN} m of "
                             "a wall")


# ---------------------------------------------------------------------------------------------
# saving and loading
# ---------------------------------------------------------------------------------------------

#: Suite functions by name, for :func:`regenerate_suite` and :func:`load_suite`.
SUITE_GENERATORS: dict[str, Callable[..., Suite]] = {
    "random_static_suite": random_static_suite,
    "table_3_1_suite": table_3_1_suite,
    "cluttered_suite": cluttered_suite,
    "crowd_suite": crowd_suite,
    "crossing_suite": crossing_suite,
    "corridor_suite": corridor_suite,
    "doorway_suite": doorway_suite,
    "l_hallway_suite": l_hallway_suite,
}

#: The book's saved suites: file name -> (generator, keyword arguments).
SUITE_FILES: dict[str, tuple[str, dict]] = {
    "random_static_1000.json": ("random_static_suite", {"n": 1000, "seed": 0}),
    "table_3_1.json": ("table_3_1_suite", {"seed": 0}),
    "cluttered_50.json": ("cluttered_suite", {"n": 50, "seed": 0}),
    "crowd_50.json": ("crowd_suite", {"seed": 0}),
    "crossing_vertical.json": ("crossing_suite", {"direction": "vertical", "seed": 0}),
    "crossing_horizontal.json": ("crossing_suite", {"direction": "horizontal", "seed": 0}),
    "corridor_36.json": ("corridor_suite", {"seed": 0}),
    "doorway_30.json": ("doorway_suite", {"seed": 0}),
    "l_hallway_30.json": ("l_hallway_suite", {"seed": 0}),
}


def save_suite(path: str | Path, scenarios: Iterable[Scenario], *,
               generator: str | None = None, params: dict | None = None) -> Path:
    """Write a suite as JSON: a header and one ``Scenario.to_dict()`` per line.

    Parameters
    ----------
    path
        Target file (parent folders are created).
    scenarios
        The tasks; a :class:`Suite` supplies ``generator`` and ``params`` itself.
    generator, params
        Override or supply the generator's name and arguments (seed included).

    The header holds ``format`` (:data:`SUITE_FORMAT`), ``format_version``, ``generator``,
    ``seed``, ``params`` and ``n``.
    """
    scenarios = list(scenarios) if not isinstance(scenarios, list) else scenarios
    if not all(isinstance(s, Scenario) for s in scenarios):
        raise TypeError("scenarios must hold lfdbook.nav.world.Scenario objects")
    generator = generator if generator is not None else getattr(scenarios, "generator", None)
    params = dict(params if params is not None else getattr(scenarios, "params", {}))
    body = {"generator": generator, "seed": params.get("seed"), "params": params,
            "n": len(scenarios), "scenarios": [s.to_dict() for s in scenarios]}
    return write_versioned(path, SUITE_FORMAT, SUITE_FORMAT_VERSION, body, sort_keys=True,
                           rows="scenarios")


def load_suite(path: str | Path) -> Suite:
    """Read a suite written by :func:`save_suite` (``ValueError`` for anything else,
    ``FileNotFoundError`` if there is no file)."""
    path = Path(path)
    data = read_versioned(path, SUITE_FORMAT, SUITE_FORMAT_VERSION)
    scenarios = [Scenario.from_dict(s) for s in data.get("scenarios", [])]
    if len(scenarios) != data.get("n"):
        raise ValueError(f"{path}: header says {data.get('n')} scenarios, file has "
                         f"{len(scenarios)}")
    return Suite(scenarios, data.get("generator"), data.get("params"))


def regenerate_suite(suite: Suite) -> Suite:
    """Run a suite's generator again with its stored arguments (e.g. after :func:`load_suite`)."""
    if suite.generator not in SUITE_GENERATORS:
        raise ValueError(f"unknown suite generator {suite.generator!r}; known: "
                         f"{sorted(SUITE_GENERATORS)}")
    params = {k: tuple(v) if isinstance(v, list) else v for k, v in suite.params.items()}
    return SUITE_GENERATORS[suite.generator](**params)


#: Where the book keeps its saved suites (``data/nav`` of the repository).
DATA_DIR = paths.DATA_DIR / "nav"


def book_suite(name: str) -> Suite:
    """One of the book's suites by file name (:data:`SUITE_FILES`), e.g. ``"table_3_1.json"``.

    Read from :data:`DATA_DIR` when the file is there, generated otherwise (same tasks).
    """
    if name not in SUITE_FILES:
        raise ValueError(f"unknown suite {name!r}; known: {sorted(SUITE_FILES)}")
    path = DATA_DIR / name
    if path.is_file():
        return load_suite(path)
    generator, kwargs = SUITE_FILES[name]
    return SUITE_GENERATORS[generator](**kwargs)


def build_all_suites(out_dir: str | Path) -> dict[str, Path]:
    """Generate and save the book's suites (:data:`SUITE_FILES`) into ``out_dir``.

    The book's copies live in ``data/nav/``; ``build_all_suites("data/nav")`` regenerates them
    byte for byte.
    """
    out_dir = Path(out_dir)
    written = {}
    for name, (generator, kwargs) in SUITE_FILES.items():
        written[name] = save_suite(out_dir / name, SUITE_GENERATORS[generator](**kwargs))
    return written
