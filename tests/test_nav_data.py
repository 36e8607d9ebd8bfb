"""Navigation data: test suites, SFM demonstrations, global/local datasets, SCAND-like set, CSV.

Thesis Section 3.3 (suites), Sections 3.2.1-3.2.2 (datasets) and Appendix A (demonstrations).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from lfdbook.data.demonstrations import Demonstrations
from lfdbook.nav.demonstrations import (
    NavEpisodes,
    from_global_frame,
    global_context,
    global_context_layout,
    global_dataset,
    local_dataset,
    local_features_from_observation,
    local_layout,
    simulate_sfm_demonstrations,
    to_global_frame,
)
from lfdbook.nav.metrics import closest_distance
from lfdbook.nav.scand import (
    egocentric,
    load_scand_csv,
    rotate_episodes,
    save_scand_csv,
    scand_like_set,
    set_traits,
    trajectory_traits,
)
from lfdbook.nav.scenarios import (
    DATA_DIR,
    SUITE_FILES,
    SUITE_GENERATORS,
    Suite,
    book_suite,
    build_all_suites,
    cluttered_suite,
    crossing_suite,
    crowd_suite,
    load_suite,
    path_crossings,
    random_static_suite,
    regenerate_suite,
    save_suite,
    table_3_1_suite,
)
from lfdbook.nav.sfm import SFMController
from lfdbook.nav.world import Scenario, SocialNavEnv, rollout


@pytest.fixture(scope="module")
def sfm30() -> NavEpisodes:
    return simulate_sfm_demonstrations(30, seed=0)


@pytest.fixture(scope="module")
def scand30() -> NavEpisodes:
    return scand_like_set(30, seed=0)


# -- suites -------------------------------------------------------------------------------------

@pytest.mark.parametrize(("make", "count"), [
    (lambda s: random_static_suite(seed=s), 1000),
    (lambda s: table_3_1_suite(s), 25),
    (lambda s: cluttered_suite(seed=s), 50),
    (lambda s: crowd_suite(s), 50),
    (lambda s: crossing_suite("vertical", s), 20),
    (lambda s: crossing_suite("horizontal", s), 20),
])
def test_suites_are_seeded_and_have_the_right_counts(make, count, tmp_path):
    a, b, c = make(0), make(0), make(1)
    assert isinstance(a, Suite) and len(a) == count
    assert all(isinstance(s, Scenario) for s in a)
    pa, pb, pc = (save_suite(tmp_path / f"{k}.json", s) for k, s in zip("abc", (a, b, c),
                                                                          strict=True))
    assert pa.read_bytes() == pb.read_bytes()
    assert pa.read_bytes() != pc.read_bytes()
    head = json.loads(pa.read_text())
    assert head["format_version"] == 1 and head["seed"] == 0 and head["n"] == count
    assert head["generator"] == a.generator


def test_save_load_round_trip_and_regenerate(tmp_path):
    suite = crowd_suite(3, n=5)
    loaded = load_suite(save_suite(tmp_path / "crowd.json", suite))
    assert loaded == suite and loaded.generator == "crowd_suite" and loaded.seed == 3
    assert loaded.params == json.loads(json.dumps(suite.params))
    assert regenerate_suite(loaded) == suite
    # a plain list needs the generator given explicitly
    plain = save_suite(tmp_path / "plain.json", list(suite), generator="mine", params={"seed": 9})
    again = load_suite(plain)
    assert again == suite and again.generator == "mine" and again.seed == 9


def test_saved_suites_regenerate_byte_for_byte(tmp_path):
    written = build_all_suites(tmp_path)
    assert set(written) == set(SUITE_FILES)
    total = 0
    for name, path in written.items():
        saved = DATA_DIR / name
        assert saved.read_bytes() == path.read_bytes(), name
        total += saved.stat().st_size
    assert total < 2_000_000
    assert book_suite("table_3_1.json") == table_3_1_suite(0)


def test_suite_contents_follow_their_definitions():
    rand = random_static_suite(n=200, seed=0)
    assert all(s.ped_static.all() and 1 <= s.num_peds <= 5 for s in rand)
    t31 = table_3_1_suite(0)
    assert all(s.num_peds == 1 and s.ped_static.all() for s in t31)
    assert all(np.linalg.norm(s.goal - s.start) == pytest.approx(13.0) for s in t31)
    clutter = cluttered_suite(seed=0)
    for s in clutter:
        assert 8 <= s.num_peds <= 14 and s.ped_static.all()
        d = np.linalg.norm(s.ped_pos[:, None] - s.ped_pos[None], axis=-1)
        assert d[np.triu_indices(s.num_peds, 1)].min() >= 1.0 - 2e-3
    assert np.mean([s.num_peds for s in clutter]) > 8
    crowd = crowd_suite(0)
    assert all(6 <= s.num_peds <= 10 and not s.ped_static.any() for s in crowd)
    assert all(np.isfinite(path_crossings(s)).all() for s in crowd)


@pytest.mark.parametrize("direction", ["vertical", "horizontal"])
def test_crossing_suites_really_cross_the_robot_path(direction):
    suite = crossing_suite(direction, 0)
    heading = np.array([s.ped_goals[0] - s.ped_pos[0] for s in suite])
    heading /= np.linalg.norm(heading, axis=1, keepdims=True)
    if direction == "vertical":   # towards the robot, within 15 degrees of head-on
        assert np.all(heading[:, 1] <= -math.cos(math.radians(15)) + 1e-3)
    else:                         # across, within 20 degrees, from both sides
        assert np.all(np.abs(heading[:, 0]) >= math.cos(math.radians(20)) - 1e-3)
        assert (heading[:, 0] > 0).any() and (heading[:, 0] < 0).any()
    cross = np.array([path_crossings(s)[0] for s in suite])
    assert np.isfinite(cross).all()                       # the segments intersect ...
    assert np.all(np.abs(cross[:, 1] - cross[:, 2]) <= 1.0 + 0.02)  # ... at the same time
    # A robot driving straight at 0.6 m/s past a pedestrian who ignores it comes close to them.
    env = SocialNavEnv(peds_react_to_robot=False)

    def straight(obs, info):  # the corridor task heads +y
        return np.array([0.0, 0.6])

    for sc in suite[:8]:
        ep = rollout(env, straight, sc, max_steps=250)
        assert closest_distance(ep.robot, ep.peds) < 1.0


def test_suite_bad_inputs(tmp_path):
    with pytest.raises(ValueError, match="direction"):
        crossing_suite("diagonal")
    with pytest.raises(ValueError, match="n must be"):
        random_static_suite(n=0)
    with pytest.raises(TypeError, match="seed"):
        table_3_1_suite(seed=1.5)
    with pytest.raises(TypeError, match="Scenario"):
        save_suite(tmp_path / "x.json", [1, 2])
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "something else"}')
    with pytest.raises(ValueError, match="not a lfdbook.nav.suite"):
        load_suite(bad)
    bad.write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        load_suite(bad)
    with pytest.raises(ValueError, match="unknown suite"):
        book_suite("nope.json")
    assert set(SUITE_GENERATORS) >= {g for g, _ in SUITE_FILES.values()}


# -- simulated demonstrations -------------------------------------------------------------------

def test_sfm_demonstrations_succeed_and_are_deterministic(sfm30):
    assert len(sfm30) == 30 and sfm30.source == "sfm-simulation"
    for tr, sc in zip(sfm30, sfm30.scenarios, strict=True):
        assert np.linalg.norm(tr.robot[-1] - sc.goal) < 0.3            # reached the goal
        assert closest_distance(tr.robot, tr.peds) >= 0.43              # never touched anyone
        assert 1 <= sc.num_peds <= 5
    info = sfm30.info
    assert info["n_attempts"] == 30 + info["n_discarded"]
    assert info["single_pedestrian"] + info["several_pedestrians"] == 30
    assert 0 < info["with_walking_pedestrians"] < 30
    prefix = simulate_sfm_demonstrations(8, seed=0)                     # same seed: a prefix
    for a, b in zip(prefix, sfm30, strict=False):
        np.testing.assert_array_equal(a.robot, b.robot)
        np.testing.assert_array_equal(a.peds, b.peds)
    other = simulate_sfm_demonstrations(3, seed=1)
    assert not np.array_equal(other[0].robot[:50], sfm30[0].robot[:50])


def test_failed_runs_are_replaced_deterministically():
    kwargs = {"env_kwargs": {"max_steps": 160}}                        # 16 s: many time out
    a = simulate_sfm_demonstrations(6, seed=2, **kwargs)
    b = simulate_sfm_demonstrations(6, seed=2, **kwargs)
    assert a.info["n_discarded"] > 0 and a.info["discarded_timeout"] > 0
    assert a.info["n_discarded"] == b.info["n_discarded"]
    assert len(a) == 6 and all(len(r) <= 161 for r in a.robot)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x.robot, y.robot)
    with pytest.raises(RuntimeError, match="succeeded"):
        simulate_sfm_demonstrations(3, seed=0, env_kwargs={"max_steps": 20}, max_attempts=5)
    with pytest.raises(ValueError, match="n must be"):
        simulate_sfm_demonstrations(0)


def test_nav_episodes_save_load_and_subset(sfm30, tmp_path):
    small = sfm30.subset([0, 2, 5])
    assert small.clip_ids == ["0", "2", "5"] and len(small) == 3
    back = NavEpisodes.load(small.save(tmp_path / "demos.npz"))
    assert back.scenarios == small.scenarios and back.info == small.info
    for name in ("robot", "robot_vel", "peds", "ped_vel", "ped_static"):
        for x, y in zip(getattr(back, name), getattr(small, name), strict=True):
            np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(back.goal, small.goal)
    with pytest.raises(ValueError, match="robot_vel"):
        NavEpisodes(robot=[np.zeros((3, 2))], robot_vel=[], peds=[np.zeros((3, 0, 2))],
                    ped_vel=[np.zeros((3, 0, 2))], dt=0.1, start=[[0, 0]], goal=[[1, 0]])


# -- global dataset -----------------------------------------------------------------------------

def test_global_dataset_shapes_frames_and_padding(sfm30):
    demos = global_dataset(sfm30, n_steps=60, k_peds=3)
    assert isinstance(demos, Demonstrations)
    assert demos.Y.shape == (30, 60, 2) and demos.context.shape == (30, 4 + 3 * 3)
    np.testing.assert_allclose(demos.t, np.linspace(0, 1, 60))
    np.testing.assert_allclose(demos.Y[:, 0], 0.0, atol=1e-12)          # starts at the origin
    ends = demos.Y[:, -1] + sfm30.start
    assert np.all(np.linalg.norm(ends - sfm30.goal, axis=1) < 0.3)      # ends at the goal
    layout = global_context_layout(3)
    slots = demos.context[:, layout["peds"]].reshape(30, 3, 3)
    np.testing.assert_array_equal(slots[..., 2].sum(axis=1), np.minimum(sfm30.num_peds, 3))
    assert np.all(slots[slots[..., 2] == 0] == 0)                       # padding is zero
    np.testing.assert_allclose(demos.context[:, layout["goal"]], sfm30.goal - sfm30.start)
    # nearest to the start-goal segment first
    i = int(np.argmax(sfm30.num_peds))
    tr = sfm30[i]
    seg = tr.goal - tr.start
    s = np.clip((tr.peds[0] - tr.start) @ seg / (seg @ seg), 0, 1)
    dist = np.linalg.norm(tr.peds[0] - (tr.start + s[:, None] * seg), axis=1)
    np.testing.assert_allclose(slots[i, 0, :2], tr.peds[0][np.argmin(dist)] - tr.start)

    ego = global_dataset(sfm30, n_steps=20, frame="egocentric", include_ped_velocity=True)
    assert ego.context.shape == (30, 4 + 5 * 5)
    goal_ego = ego.context[:, 2:4]
    np.testing.assert_allclose(goal_ego[:, 1], 0.0, atol=1e-9)
    np.testing.assert_allclose(goal_ego[:, 0], np.linalg.norm(sfm30.goal - sfm30.start, axis=1))
    world = from_global_frame(ego.Y[4], sfm30.start[4], sfm30.goal[4], "egocentric")
    np.testing.assert_allclose(world, global_dataset(sfm30, 20, frame="world").Y[4], atol=1e-9)
    v = to_global_frame([1.0, 0.0], [0, 0], [0, 2], "egocentric", vectors=True)
    np.testing.assert_allclose(v, [0.0, -1.0], atol=1e-12)


def test_global_context_bad_inputs():
    with pytest.raises(ValueError, match="frame"):
        global_context([0, 0], [1, 0], [[0.5, 0.5]], frame="map")
    with pytest.raises(ValueError, match="k_peds"):
        global_context([0, 0], [1, 0], [[0.5, 0.5]], k_peds=0)
    with pytest.raises(ValueError, match="start and goal coincide"):
        to_global_frame([1, 1], [0, 0], [0, 0], "egocentric")
    with pytest.raises(TypeError, match="episodes"):
        global_dataset([1, 2, 3])
    empty = global_context([0, 0], [1, 0], np.zeros((0, 2)), k_peds=2)
    np.testing.assert_array_equal(empty, [0, 0, 1, 0, 0, 0, 0, 0, 0, 0])


# -- local dataset ------------------------------------------------------------------------------

def test_local_dataset_layout_targets_and_padding(sfm30):
    data = local_dataset(sfm30, k_peds=2)
    n_rows = int(np.sum(sfm30.lengths - 1))
    assert data.X.shape == (n_rows, 2 + 2 * 5) and data.Y.shape == (n_rows, 2)
    assert data.layout == local_layout(2) and "goal - robot" in data.describe()
    first = data.episode == 0
    tr = sfm30[0]
    np.testing.assert_allclose(data.Y[first], np.diff(tr.robot, axis=0) / tr.dt)
    np.testing.assert_allclose(data.Y[first], tr.robot_vel[1:], atol=1e-12)  # the world's v
    np.testing.assert_allclose(data.X[first, :2], tr.goal - tr.robot[:-1])
    parts = data.split_x()
    masks = parts["peds"][..., 4]
    np.testing.assert_array_equal(masks.sum(axis=1),
                                  np.minimum(sfm30.num_peds[data.episode], 2))
    assert np.all(parts["peds"][masks == 0] == 0)
    d = np.linalg.norm(parts["peds"][..., :2], axis=-1)
    both = masks.sum(axis=1) == 2
    assert np.all(d[both, 0] <= d[both, 1])                             # nearest first

    no_vel = local_dataset(sfm30, k_peds=1, include_ped_velocity=False)
    assert no_vel.X.shape[1] == 2 + 3
    via = local_dataset(sfm30.subset([0]), goal_horizon=2.0)
    np.testing.assert_allclose(via.X[0, :2], tr.robot[20] - tr.robot[0])
    np.testing.assert_allclose(via.X[-1, :2], tr.robot[-1] - tr.robot[-2])
    blind = local_dataset(sfm30, sensor_range=0.01)
    assert np.all(blind.X[:, 2:] == 0)


def test_local_rows_match_the_world_observation():
    env = SocialNavEnv()
    ctrl = SFMController.for_env(env)
    scenario = crossing_suite("horizontal", 0, n=1)[0]
    obs, info = env.reset(options={"scenario": scenario})
    observations = [obs]
    for _ in range(60):
        obs, _, term, trunc, info = env.step(ctrl(obs, info))
        observations.append(obs)
        if term or trunc:
            break
    episode = rollout(env, ctrl, scenario, max_steps=60)
    data = local_dataset([episode], k_peds=1)
    rows = local_features_from_observation(np.stack(observations[:-1]), k_peds=1)
    np.testing.assert_allclose(rows, data.X, atol=1e-5)  # float32 observations


def test_local_demonstrations_for_the_cnp(sfm30):
    data = local_dataset(sfm30, k_peds=1)
    demos = data.to_demonstrations(n_steps=40)
    assert isinstance(demos, Demonstrations)
    assert demos.Y.shape == (30, 40, 2) and demos.context.shape == (30, 40, 7)
    rows = np.flatnonzero(data.episode == 3)
    idx = rows[np.rint(np.linspace(0, 1, 40) * (len(rows) - 1)).astype(int)]
    np.testing.assert_array_equal(demos.context[3], data.X[idx])
    np.testing.assert_array_equal(demos.Y[3], data.Y[idx])
    assert set(np.unique(demos.context[..., 6])) <= {0.0, 1.0}
    with pytest.raises(ValueError, match="k_peds"):
        local_features_from_observation(np.zeros(33), k_peds=6)


# -- SCAND-like set -----------------------------------------------------------------------------

def test_scand_like_set_is_deterministic_egocentric_and_labelled(scand30):
    assert len(scand30) == 30 and scand30.info["synthetic"] is True
    assert scand30.source == "scand-like-synthetic"
    again = scand_like_set(30, seed=0)
    for a, b in zip(scand30, again, strict=True):
        np.testing.assert_array_equal(a.robot, b.robot)
        np.testing.assert_array_equal(a.peds, b.peds)
    assert not np.array_equal(scand_like_set(1, seed=1)[0].robot[:20], scand30[0].robot[:20])
    for tr in scand30:
        np.testing.assert_allclose(tr.robot[0], 0.0, atol=1e-12)       # origin at the start
        assert tr.robot[10, 0] > 0.3 and abs(tr.robot[10, 1]) < 1e-9   # heading +x
        assert tr.peds.shape[1] == 1 and closest_distance(tr.robot, tr.peds) > 0.43
        np.testing.assert_array_equal(tr.start, tr.robot[0])
        np.testing.assert_array_equal(tr.goal, tr.robot[-1])


def test_scand_like_rotation_augmentation(scand30):
    aug = scand_like_set(30, seed=0, augment_rotations=3)
    assert len(aug) == 120 and aug.clip_ids[:4] == ["0", "0/rot90", "0/rot180", "0/rot270"]
    np.testing.assert_allclose(aug[0].robot, scand30[0].robot)
    rot90 = aug[1].robot
    np.testing.assert_allclose(rot90, scand30[0].robot @ np.array([[0, 1], [-1, 0]]),
                               atol=1e-9)
    turned = rotate_episodes(scand30.subset([0]), 90.0)
    np.testing.assert_allclose(turned[0].robot, rot90, atol=1e-9)
    np.testing.assert_allclose(turned[0].peds, aug[1].peds, atol=1e-9)
    np.testing.assert_allclose(turned[0].robot_vel, aug[1].robot_vel, atol=1e-9)
    custom = scand_like_set(2, seed=0, augment_rotations=[45.0])
    assert custom.clip_ids == ["0", "0/rot45", "1", "1/rot45"]
    assert custom.info["rotation_deg"] == [0.0, 45.0, 0.0, 45.0]
    with pytest.raises(TypeError, match="augment_rotations"):
        scand_like_set(2, augment_rotations="four")


def test_egocentric_frame():
    t = np.arange(30) * 0.1
    robot = np.stack([5 + 0.5 * t, 2 + 0.5 * t], axis=-1)           # heading 45 degrees
    peds = robot[:, None, :] + [[0.0, 1.0]]
    r, p = egocentric(robot, peds)
    np.testing.assert_allclose(r[:, 1], 0.0, atol=1e-12)
    np.testing.assert_allclose(r[:, 0], np.hypot(0.5 * t, 0.5 * t))
    np.testing.assert_allclose(p[0, 0], [math.sqrt(0.5), math.sqrt(0.5)])
    with pytest.raises(ValueError, match="heading"):
        egocentric(np.zeros((5, 2)), np.zeros((5, 1, 2)))


def test_trajectory_traits_definitions():
    dt = 0.1
    t = np.arange(101) * dt
    straight = np.stack([t, np.zeros_like(t)], axis=-1)                 # 1 m/s, no one near
    far = np.full((101, 1, 2), 100.0)
    tr = trajectory_traits(straight, far, dt)
    assert tr["speed_changes"] == 0 and math.isnan(tr["mean_speed_near"])
    assert tr["mean_speed_far"] == pytest.approx(1.0)
    assert tr["path_length_ratio"] == pytest.approx(1.0)
    assert math.isnan(tr["divergence_onset_distance"])
    # slow down, speed up, slow down again: two changes of direction of the speed
    speed = 1.0 - 0.5 * np.sin(np.linspace(0, 2 * np.pi, 100)) ** 2
    x = np.concatenate([[0.0], np.cumsum(speed * dt)])
    wobbly = np.stack([x, np.zeros_like(x)], axis=-1)
    assert trajectory_traits(wobbly, far, dt, accel_threshold=0.05)["speed_changes"] == 3
    assert trajectory_traits(wobbly, far, dt, accel_threshold=5.0)["speed_changes"] == 0
    # a person at the side: near steps; a lateral step 3 m before them marks the onset
    ped = np.broadcast_to([[5.0, 1.0]], (101, 1, 2))
    side = straight.copy()
    side[20:, 1] = np.minimum(0.5, (t[20:] - t[20]) * 0.5)
    tr = trajectory_traits(side, ped, dt, near_radius=2.0, divergence_threshold=0.2,
                           start=[0, 0], goal=[10, 0])
    assert tr["near_fraction"] > 0 and tr["max_lateral_deviation"] == pytest.approx(0.5)
    onset = np.flatnonzero(np.abs(side[:, 1]) > 0.2)[0]
    assert tr["divergence_onset_distance"] == pytest.approx(
        float(np.linalg.norm(side[onset] - [5.0, 1.0])))
    with pytest.raises(ValueError, match="robot"):
        trajectory_traits(np.zeros((2, 2)), np.zeros((2, 0, 2)), dt)
    with pytest.raises(ValueError, match="near_radius"):
        trajectory_traits(straight, far, dt, near_radius=-1.0)


def test_scand_like_traits_follow_the_thesis_against_sfm(sfm30, scand30):
    """Thesis Section 3.3.3: the demonstrators drive slower around people and change speed
    less often than the SFM controller; the divergence of the SCAND-like driver starts earlier.

    Measured (near_radius 2 m, 30 vs 30, seed 0; seeds 0-4 in brackets): speed near people
    SFM 0.42 vs SCAND-like 0.33 m/s [differences 0.06-0.10]; near/far speed ratio 0.96 vs 0.56
    [0.2-0.4]; speed changes 3.2 vs 0.9 [1.6-2.3]; divergence onset at 1.6 vs 4.5 m [2.1-3.7].
    The margins below sit under the smallest difference seen over the five seeds.
    """
    sfm, human = set_traits(sfm30, near_radius=2.0), set_traits(scand30, near_radius=2.0)

    def mean(traits, key):
        return float(np.nanmean(traits[key]))

    assert mean(human, "mean_speed_near") < mean(sfm, "mean_speed_near") - 0.05
    assert mean(human, "near_far_speed_ratio") < mean(sfm, "near_far_speed_ratio") - 0.15
    assert mean(human, "speed_changes") < mean(sfm, "speed_changes") - 1.0
    assert mean(human, "divergence_onset_distance") > mean(sfm, "divergence_onset_distance") + 1.0
    assert mean(human, "mean_speed_near") < mean(human, "mean_speed_far")


# -- CSV ----------------------------------------------------------------------------------------

def test_scand_csv_round_trip(tmp_path, sfm30):
    clips = scand_like_set(3, seed=4, augment_rotations=1)
    back = load_scand_csv(save_scand_csv(tmp_path / "clips.csv", clips))
    assert back.clip_ids == clips.clip_ids and back.dt == pytest.approx(clips.dt, abs=1e-12)
    for name in ("robot", "robot_vel", "peds", "ped_vel"):
        for x, y in zip(getattr(back, name), getattr(clips, name), strict=True):
            np.testing.assert_allclose(x, y, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(back.goal, clips.goal)
    demos = sfm30.subset([0, 1])
    back = load_scand_csv(save_scand_csv(tmp_path / "sfm.csv", demos))
    for x, y in zip(back.peds, demos.peds, strict=True):
        np.testing.assert_array_equal(x, y)
    assert global_dataset(back, n_steps=10).Y.shape == (2, 10, 2)


def _write(path, rows, header="clip_id,t,agent,x,y"):
    path.write_text(header + "\n" + "\n".join(rows) + ("\n" if rows else ""))
    return path


GOOD = ["a,0.0,robot,0,0", "a,0.1,robot,0.1,0", "a,0.2,robot,0.2,0",
        "a,0.0,ped_0,3,1", "a,0.1,ped_0,3,1", "a,0.2,ped_0,3,1"]


@pytest.mark.parametrize(("rows", "header", "match"), [
    (GOOD, "clip_id,t,agent,x", "missing column"),
    (GOOD[:1] + ["a,0.05,robot,0.1,0", "a,0.02,robot,0.2,0"], None, "not strictly increasing"),
    (["a,0.0,robot,0,0", "a,0.1,robot,nan,0", "a,0.2,robot,0.2,0"], None, "NaN"),
    (["a,0.0,robot,0,0", "a,0.1,robot,zero,0", "a,0.2,robot,0.2,0"], None, "not a number"),
    (["a,0.0,robot,0,0", "a,0.1,robot,0.1"], None, "no value in column 'y'"),
    (GOOD + ["a,0.0,dog,1,1"], None, "unknown agent"),
    (["b,0.0,ped_0,0,0"], None, "no 'robot' track"),
    (GOOD[:3] + ["a,0.0,ped_0,3,1", "a,0.1,ped_0,3,1"], None, "robot's time stamps"),
    (["a,0.0,robot,0,0", "a,0.1,robot,0.1,0", "a,0.3,robot,0.2,0"], None, "evenly spaced"),
    (GOOD + ["b,0.0,robot,0,0", "b,0.2,robot,0.1,0", "b,0.4,robot,0.2,0"], None,
     "different time steps"),
    ([], None, "no data rows"),
])
def test_bad_scand_csv_raises(tmp_path, rows, header, match):
    path = _write(tmp_path / "bad.csv", rows, header or "clip_id,t,agent,x,y")
    with pytest.raises(ValueError, match=match):
        load_scand_csv(path)


def test_scand_csv_resampling_and_extra_columns(tmp_path):
    rows = ["a,10.0,robot,0,0,x", "a,10.1,robot,0.1,0,x", "a,10.35,robot,0.35,0,x",
            "a,10.4,robot,0.4,0,x", "a,9.0,ped_1,3,1,x", "a,11.0,ped_1,1,1,x"]
    path = _write(tmp_path / "uneven.csv", rows, "clip_id,t,agent,x,y,note")
    clip = load_scand_csv(path, dt=0.1)
    np.testing.assert_allclose(clip.robot[0][:, 0], [0.0, 0.1, 0.2, 0.3, 0.4], atol=1e-9)
    np.testing.assert_allclose(clip.peds[0][:, 0, 0], [2.0, 1.9, 1.8, 1.7, 1.6], atol=1e-9)
    short = _write(tmp_path / "short.csv", rows[:4] + ["a,10.2,ped_0,1,1", "a,10.4,ped_0,1,1"])
    with pytest.raises(ValueError, match="covers"):
        load_scand_csv(short, dt=0.1)
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    with pytest.raises(ValueError, match="empty file"):
        load_scand_csv(empty)
