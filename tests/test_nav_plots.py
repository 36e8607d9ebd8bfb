"""Figures and the 3-D replay of navigation episodes (lfdbook.nav.plots, lfdbook.nav.view3d)."""

from __future__ import annotations

import re

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pytest
import umsgpack
from matplotlib.collections import LineCollection
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Rectangle

from lfdbook.nav.metrics import (
    HALL_ZONES,
    THESIS_ZONES,
    nearest_pedestrian_distance,
    zone_intrusions,
)
from lfdbook.nav.plots import (
    compare_paths,
    intrusion_intervals,
    plot_distance_to_people,
    plot_episode,
    plot_episodes,
)
from lfdbook.nav.sfm import SFMController
from lfdbook.nav.view3d import episode_scene, frame_indices, scene_origin
from lfdbook.nav.world import Scenario, ScenarioConfig, SocialNavEnv, rollout

# Off-centre bounds, so that the 3-D scene's shift to the arena centre is exercised.
SCENARIO = Scenario(start=(-3.0, 0.5), goal=(5.0, 0.5),
                    ped_pos=[(0.0, 0.9), (4.0, 0.8)],  # one standing, one walking at the robot
                    ped_goals=[(0.0, 0.9), (-4.0, 0.8)], ped_speed=[0.0, 1.0],
                    obstacles=[(2.5, -1.5, 0.4)], walls=[(-4.0, -3.0, 6.0, -3.0)],
                    bounds=((-4.0, -3.5), (6.0, 4.5)))
#: zones wide enough that the cautious SFM robot enters both (it keeps > 1 m from people)
WIDE_ZONES = (1.3, 1.8)


def _straight(obs, info):
    """Heads for the goal and ignores everybody."""
    d = info["goal"] - info["robot_pos"]
    return d / max(float(np.linalg.norm(d)), 1e-9)


@pytest.fixture(scope="module")
def episode():
    env = SocialNavEnv(max_steps=250)
    return rollout(env, SFMController.for_env(env), SCENARIO, seed=0)


@pytest.fixture(scope="module")
def straight_episode():
    return rollout(SocialNavEnv(max_steps=250, peds_react_to_robot=False), _straight, SCENARIO)


@pytest.fixture(autouse=True)
def _no_figure_left_open():
    before = set(plt.get_fignums())
    yield
    leaked = set(plt.get_fignums()) - before
    plt.close("all")
    assert not leaked, f"figures left open: {leaked}"


def _by_gid(ax, gid, kind=None):
    found = [a for a in ax.get_children() if a.get_gid() == gid]
    if kind is not None:
        assert all(isinstance(a, kind) for a in found), [type(a) for a in found]
    return found


# ---------------------------------------------------------------------------------------------
# plots
# ---------------------------------------------------------------------------------------------

def test_the_recorded_episode_is_what_the_tests_assume(episode, straight_episode):
    assert episode.success and not episode.collision
    assert episode.scenario.ped_static.tolist() == [True, False]
    assert straight_episode.collision  # the straight-line robot walks into the pedestrian


def test_plot_episode_draws_world_people_and_the_whole_path(episode):
    ax = plot_episode(episode)
    fig = ax.figure
    T, P = episode.robot.shape[0], episode.peds.shape[1]
    discs = _by_gid(ax, "pedestrian", Circle)
    assert len(discs) == P
    for disc, q in zip(discs, episode.peds[0], strict=True):
        assert disc.center == pytest.approx(tuple(q))
        assert disc.radius == pytest.approx(episode.ped_radius)
    (path,) = _by_gid(ax, "robot_path", Line2D)
    np.testing.assert_allclose(path.get_xydata(), episode.robot)
    assert path.get_xydata().shape == (T, 2)
    (coloured,) = _by_gid(ax, "robot_path_colour", LineCollection)
    assert len(coloured.get_segments()) == T - 1
    np.testing.assert_allclose(coloured.get_array(),
                               (episode.times[:-1] + episode.times[1:]) / 2)
    (ped_path,) = _by_gid(ax, "ped_path", LineCollection)  # the walker only
    assert len(ped_path.get_segments()) == T - 1
    alphas = ped_path.get_colors()[:, 3]
    assert alphas[0] < alphas[-1]  # faded by time
    (ticks,) = _by_gid(ax, "ped_ticks", Line2D)
    assert len(ticks.get_xdata()) == len(range(0, T, 10))  # one per second at dt = 0.1
    assert len(_by_gid(ax, "obstacle", Circle)) == 1
    assert len(_by_gid(ax, "wall", Line2D)) == 1
    assert len(_by_gid(ax, "bounds", Rectangle)) == 1
    (goal_circle,) = _by_gid(ax, "goal_radius", Circle)
    assert goal_circle.radius == pytest.approx(episode.goal_radius)
    assert _by_gid(ax, "start") and _by_gid(ax, "goal") and _by_gid(ax, "robot_end")
    assert not _by_gid(ax, "zone_intimate") and not _by_gid(ax, "zone_personal")
    assert ax.get_title().startswith("success in")
    assert len(fig.axes) == 2 and fig.axes[1].get_ylabel() == "time [s]"  # the colour bar
    fig.canvas.draw()  # the whole figure renders
    plt.close(fig)


@pytest.mark.parametrize("zones", [THESIS_ZONES, HALL_ZONES])
def test_zone_circles_at_the_requested_times(episode, zones):
    at = [0, 40, -1]
    ax = plot_episode(episode, zones=zones, show_zones_at=at)
    P = episode.peds.shape[1]
    T = episode.robot.shape[0]
    want = [episode.peds[t, i] for t in (0, 40, T - 1) for i in range(P)]
    for gid, radius in (("zone_intimate", zones[0]), ("zone_personal", zones[1])):
        circles = _by_gid(ax, gid, Circle)
        assert len(circles) == len(at) * P
        assert all(c.radius == pytest.approx(radius) for c in circles)
        np.testing.assert_allclose([c.center for c in circles], want)
    assert len(_by_gid(ax, "robot_at_t", Circle)) == len(at)
    plt.close(ax.figure)


def test_zone_circles_at_the_closest_approach(episode):
    ax = plot_episode(episode, show_zones_at="closest", legend=False, colorbar=False)
    t = int(np.argmin(nearest_pedestrian_distance(episode.robot, episode.peds)))
    (robot_disc,) = _by_gid(ax, "robot_at_t", Circle)
    assert robot_disc.center == pytest.approx(tuple(episode.robot[t]))
    assert len(_by_gid(ax, "zone_personal")) == episode.peds.shape[1]
    assert len(ax.figure.axes) == 1 and ax.get_legend() is None
    plt.close(ax.figure)


def test_path_colour_options(episode):
    ax = plot_episode(episode, time_colour=False)
    assert not _by_gid(ax, "robot_path_colour")
    (path,) = _by_gid(ax, "robot_path", Line2D)
    assert path.get_xydata().shape == episode.robot.shape
    plt.close(ax.figure)
    ax = plot_episode(episode, speed_colour=True)
    (coloured,) = _by_gid(ax, "robot_path_colour", LineCollection)
    speed = np.linalg.norm(episode.robot_vel, axis=1)
    np.testing.assert_allclose(coloured.get_array(), (speed[:-1] + speed[1:]) / 2)
    assert ax.figure.axes[1].get_ylabel() == "speed [m/s]"
    plt.close(ax.figure)


def test_plots_draw_on_a_given_axes_without_new_figures(episode):
    fig, axes = plt.subplots(1, 2)
    before = plt.get_fignums()
    assert plot_episode(episode, axes[0], colorbar=False) is axes[0]
    assert plot_distance_to_people(episode, axes[1]) is axes[1]
    assert plt.get_fignums() == before
    plt.close(fig)


def _spans(ax, gid):
    spans = _by_gid(ax, gid, Rectangle)
    return sorted((s.get_x(), s.get_x() + s.get_width()) for s in spans)


@pytest.mark.parametrize("zones", [THESIS_ZONES, WIDE_ZONES])
def test_intrusion_spans_are_the_intervals_with_d_below_the_radius(episode, zones):
    ax = plot_distance_to_people(episode, zones=zones)
    d = nearest_pedestrian_distance(episode.robot, episode.peds)
    (curve,) = _by_gid(ax, "d_t", Line2D)
    np.testing.assert_allclose(curve.get_ydata(), d)
    np.testing.assert_allclose(curve.get_xdata(), episode.times)
    dt = episode.dt
    for name, radius in (("intimate", zones[0]), ("personal", zones[1])):
        spans = _spans(ax, f"intrusion_{name}")
        stats = zone_intrusions(episode.robot, episode.peds, radius, dt)
        assert len(spans) == stats.count
        assert sum(b - a for a, b in spans) == pytest.approx(stats.duration)
        covered = np.zeros(len(d), bool)
        for a, b in spans:
            covered[round(a / dt):round(b / dt)] = True
        np.testing.assert_array_equal(covered, d < radius)
        np.testing.assert_allclose(np.reshape(spans, (-1, 2)),
                                   np.reshape(intrusion_intervals(d, radius, dt), (-1, 2)))
    if zones == WIDE_ZONES:  # the case must not be vacuous
        assert _spans(ax, "intrusion_intimate") and _spans(ax, "intrusion_personal")
    plt.close(ax.figure)


def test_intrusion_intervals_by_hand():
    d = np.array([2.0, 0.4, 0.3, 2.0, 0.1, np.inf])
    assert intrusion_intervals(d, 0.5, 0.5) == [(0.5, 1.5), (2.0, 2.5)]
    assert intrusion_intervals(np.full(3, np.inf), 1.0, 0.1) == []
    assert intrusion_intervals([0.1, 0.1], 1.0, 1.0) == [(0.0, 2.0)]


def test_distance_plot_without_pedestrians():
    env = SocialNavEnv(max_steps=20)
    ep = rollout(env, SFMController.for_env(env), Scenario(start=(0, 0), goal=(3, 0)))
    ax = plot_distance_to_people(ep)
    assert not _by_gid(ax, "d_t") and not _by_gid(ax, "intrusion_personal")
    assert any(t.get_text() == "no pedestrians" for t in ax.texts)
    plt.close(ax.figure)
    ax = plot_episode(ep, show_zones_at="closest")
    assert not _by_gid(ax, "zone_personal") and not _by_gid(ax, "pedestrian")
    plt.close(ax.figure)


def test_plot_episodes_grid(episode, straight_episode):
    fig = plot_episodes([episode, straight_episode, episode], ncols=2)
    assert len(fig.axes) == 4 and [a.get_visible() for a in fig.axes] == [True] * 3 + [False]
    assert fig.axes[1].get_title().startswith("#1: collision")
    assert all(a.get_legend() is None for a in fig.axes)  # small panels: no legend, no colour bar
    plt.close(fig)
    fig = plot_episodes({"SFM": episode, "straight": straight_episode}, time_colour=False)
    assert [a.get_title().split(":")[0] for a in fig.axes] == ["SFM", "straight"]
    assert not _by_gid(fig.axes[0], "robot_path_colour")
    plt.close(fig)


def test_compare_paths(episode, straight_episode):
    ax = compare_paths({"SFM": episode, "straight": straight_episode})
    paths = _by_gid(ax, "robot_path", Line2D)
    assert [p.get_label().split(" ")[0] for p in paths] == ["SFM", "straight"]
    np.testing.assert_allclose(paths[1].get_xydata(), straight_episode.robot)
    assert paths[0].get_color() != paths[1].get_color()
    assert len(_by_gid(ax, "pedestrian", Circle)) == episode.peds.shape[1]  # drawn once
    assert len(_by_gid(ax, "ped_path")) == 2  # the walker, once per method
    ends = _by_gid(ax, "robot_end", Circle)
    assert ends[1].get_edgecolor()[:3] == pytest.approx(matplotlib.colors.to_rgb("#d62728"))
    plt.close(ax.figure)


def test_compare_paths_needs_one_scenario(episode):
    env = SocialNavEnv(max_steps=30)
    other = rollout(env, _straight, Scenario(start=(0, 0), goal=(3, 0)))
    with pytest.raises(ValueError, match="same scenario.*'B'.*'A'"):
        compare_paths({"A": episode, "B": other})
    with pytest.raises(ValueError, match="episodes_by_method is empty"):
        compare_paths({})
    with pytest.raises(TypeError, match="episodes_by_method must be a dict"):
        compare_paths([episode])
    with pytest.raises(TypeError, match=r"episodes_by_method\['B'\] must be an"):
        compare_paths({"A": episode, "B": "B"})


@pytest.mark.parametrize("call,exc,match", [
    (lambda ep: plot_episode("episode.npz"), TypeError, "episode must be an .*Episode.*str"),
    (lambda ep: plot_episode(ep, zones=(1.0, 0.5)), ValueError, "zones.*intimate radius"),
    (lambda ep: plot_episode(ep, zones=0.5), TypeError, "zones must be a pair"),
    (lambda ep: plot_episode(ep, zones=(-1, 1)), ValueError, r"zones\[0\]"),
    (lambda ep: plot_episode(ep, show_zones_at=10_000), ValueError, "show_zones_at index"),
    (lambda ep: plot_episode(ep, show_zones_at=[1.5]), TypeError, "show_zones_at must hold"),
    (lambda ep: plot_episode(ep, show_zones_at="nearest"), ValueError, "show_zones_at"),
    (lambda ep: plot_episode(ep, ax="left"), TypeError, "ax must be a matplotlib Axes"),
    (lambda ep: plot_episode(ep, time_colour="yes"), TypeError, "time_colour"),
    (lambda ep: plot_distance_to_people(ep.robot), TypeError, "episode must be an"),
    (lambda ep: plot_distance_to_people(ep, zones=(1, 1)), ValueError, "zones"),
    (lambda ep: plot_episodes([]), ValueError, "episodes is empty"),
    (lambda ep: plot_episodes(ep), TypeError, "episodes must be a sequence"),
    (lambda ep: plot_episodes([ep, None]), TypeError, r"episodes\[1\] must be an"),
    (lambda ep: plot_episodes([ep], ncols=0), ValueError, "ncols"),
    (lambda ep: plot_episodes([ep], titles=["a", "b"]), ValueError, "titles"),
    (lambda ep: plot_episodes([ep], ax=None), TypeError, "'ax'"),
    (lambda ep: intrusion_intervals([0.1], 0.0, 0.1), ValueError, "radius"),
    (lambda ep: episode_scene({"robot": ep.robot}), TypeError, "episode must be an .*dict"),
    (lambda ep: episode_scene(ep, max_frames=1), ValueError, "max_frames"),
    (lambda ep: episode_scene(ep, ped_shape="sphere"), ValueError, "ped_shape"),
    (lambda ep: episode_scene(ep, fps=0), ValueError, "fps"),
    (lambda ep: frame_indices(0), ValueError, "num_samples"),
])
def test_bad_input_names_the_argument(episode, call, exc, match):
    with pytest.raises(exc, match=match):
        call(episode)


# ---------------------------------------------------------------------------------------------
# 3-D scene
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("n,cap", [(1, 300), (5, 300), (300, 300), (301, 300), (601, 300),
                                   (251, 50), (1000, 2), (17, 4)])
def test_frame_indices(n, cap):
    idx = frame_indices(n, cap)
    assert len(idx) <= cap and idx[0] == 0 and idx[-1] == n - 1
    steps = np.diff(idx)
    if len(steps):
        assert np.all(steps[:-1] == steps[0]) and 0 < steps[-1] <= steps[0]
    if n <= cap:
        np.testing.assert_array_equal(idx, np.arange(n))


def _commands(scene):
    return [umsgpack.unpackb(b) for b in scene.command_bytes()]


def _track(anim, name):
    return np.array([k["value"] for k in next(t for t in anim["clip"]["tracks"]
                                              if t["name"] == name)["keys"]])


def test_scene_animates_each_moving_agent_along_the_episode(episode):
    cap = 50
    scene = episode_scene(episode, max_frames=cap)
    cmds = _commands(scene)
    (anim_cmd,) = [c for c in cmds if c["type"] == "set_animation"]
    anims = {a["path"]: a for a in anim_cmd["animations"]}
    # the robot and the one walker; the standing pedestrian is placed once
    assert sorted(anims) == ["/meshcat/nav/peds/p1", "/meshcat/nav/robot"]
    idx = frame_indices(episode.robot.shape[0], cap)
    origin = scene_origin(episode)
    np.testing.assert_allclose(origin, [1.0, 0.5])
    stride = idx[1] - idx[0]
    for path, xy in (("/meshcat/nav/robot", episode.robot),
                     ("/meshcat/nav/peds/p1", episode.peds[:, 1])):
        anim = anims[path]
        pos, quat = _track(anim, ".position"), _track(anim, ".quaternion")
        assert len(pos) == len(idx) <= cap and scene.n_frames == len(idx)
        np.testing.assert_allclose(pos[:, :2], xy[idx] - origin, atol=1e-9)
        np.testing.assert_allclose(pos[:, 2], 0.0)
        np.testing.assert_allclose(np.linalg.norm(quat, axis=1), 1.0)
        assert anim["clip"]["fps"] == pytest.approx(1.0 / (stride * episode.dt))  # real time
    # the robot's heading follows its velocity
    quat = _track(anims["/meshcat/nav/robot"], ".quaternion")
    yaw = 2 * np.arctan2(quat[:, 2], quat[:, 3])
    vel = episode.robot_vel[idx]
    fast = np.linalg.norm(vel, axis=1) > 0.1
    np.testing.assert_allclose(np.cos(yaw[fast]), vel[fast, 0] / np.linalg.norm(vel[fast], axis=1),
                               atol=1e-9)
    np.testing.assert_allclose(np.sin(yaw[fast]), vel[fast, 1] / np.linalg.norm(vel[fast], axis=1),
                               atol=1e-9)
    # the standing pedestrian sits where it stands, greyer than the walker
    objects = {c["path"]: c for c in cmds if c["type"] == "set_object"}
    poses = {c["path"]: np.array(c["matrix"]).reshape(4, 4).T for c in cmds
             if c["type"] == "set_transform"}
    static_pose = poses["/meshcat/nav/peds/p0/body"]
    np.testing.assert_allclose(static_pose[:2, 3], episode.peds[0, 0] - origin)
    colour = {p: o["object"]["materials"][0]["color"] for p, o in objects.items()}
    assert colour["/meshcat/nav/peds/p0/body"] != colour["/meshcat/nav/peds/p1/body"]
    for part in ("floor", "goal", "start", "path", "obstacles/o0", "walls/w0", "robot/body",
                 "robot/heading", "peds/p1/nose"):
        assert f"/meshcat/nav/{part}" in objects, part
    goal = objects["/meshcat/nav/goal"]["object"]
    assert goal["materials"][0]["transparent"] is True
    assert goal["geometries"][0]["radiusTop"] == pytest.approx(episode.goal_radius)
    np.testing.assert_allclose(poses["/meshcat/nav/goal"][:2, 3], episode.goal - origin)


def test_scene_options(episode):
    scene = episode_scene(episode, fps=25, ped_shape="cylinder", show_path=False, loop=False,
                          title="replay")
    cmds = _commands(scene)
    objects = {c["path"]: c["object"] for c in cmds if c["type"] == "set_object"}
    assert objects["/meshcat/nav/peds/p1/body"]["geometries"][0]["type"] == "CylinderGeometry"
    assert "/meshcat/nav/path" not in objects
    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    assert anim["animations"][0]["clip"]["fps"] == 25 and anim["options"]["repetitions"] == 1
    assert scene.title == "replay"
    # robot alone, nothing else in the world: still one track
    env = SocialNavEnv(max_steps=30)
    lone = rollout(env, _straight, Scenario(start=(0, 0), goal=(3, 0)))
    (anim,) = [c for c in _commands(episode_scene(lone)) if c["type"] == "set_animation"]
    assert [a["path"] for a in anim["animations"]] == ["/meshcat/nav/robot"]


def test_html_is_self_contained_and_small(episode):
    page = episode_scene(episode).to_html()
    assert "MeshCat.Viewer" in page and "handle_command_bytearray" in page
    assert not re.search(r"<script[^>]+src=|<link[^>]+href=|<img[^>]+src=", page)
    assert "https://" not in page
    # the viewer script names the XHTML namespace, which is not a fetch; nothing else
    assert set(re.findall(r"http://[^\s\"')]+", page)) <= {"http://www.w3.org/1999/xhtml"}
    assert "http" not in page.split("var commands")[1]
    assert episode_scene(episode)._repr_html_().startswith('<iframe class="lfdbook-meshcat"')


def test_typical_episode_page_size():
    """A 30 s episode with 5 walkers: the scene adds < 250 kB to the ~850 kB viewer script."""
    # seed 0: the SFM robot is still on its way after 30 s
    env = SocialNavEnv(scenario_config=ScenarioConfig(min_peds=5, max_peds=5, p_static=0.0),
                       max_steps=300)
    ep = rollout(env, SFMController.for_env(env), seed=0)
    assert ep.robot.shape == (301, 2) and ep.peds.shape[1] == 5
    scene = episode_scene(ep)
    assert scene.n_frames == 151
    page = scene.to_html()
    assert len(page.split("var commands")[1]) < 250_000
    assert len(page) < 1_150_000

