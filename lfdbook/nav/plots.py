"""Matplotlib figures of recorded navigation episodes (thesis Section 3, Figures 3.6-3.9).

Every function draws on an ``ax`` it is given, or on a new figure made with
``matplotlib.pyplot.subplots`` when ``ax`` is ``None`` (so that a notebook shows it), and returns
what it drew on; nothing relies on pyplot's "current axes".  In scripts and tests close the
figure when done (``plt.close(ax.figure)``).

The artists carry a ``gid`` so that they can be found again (``artist.get_gid()``):

==========================  ================================================================
gid                         artist
==========================  ================================================================
``"bounds"``                the arena rectangle
``"obstacle"``, ``"wall"``  one circle per static obstacle, one line per wall segment
``"pedestrian"``            one disc per pedestrian: where a static one stands, where a
                            walking one starts
``"ped_path"``              a walking pedestrian's path, fading from light (start) to dark
``"ped_ticks"``             a walking pedestrian's position every second
``"robot_path"``            the robot's path, a line through all ``T`` samples
``"robot_path_colour"``     the same path as segments coloured by time (or speed)
``"robot_ticks"``           the robot's position every second
``"start"``, ``"goal"``     start and goal markers; ``"goal_radius"`` the goal circle
``"robot_end"``             the robot disc at the last sample (red edge after a collision)
``"zone_intimate"``,        the intimate and personal zone circles around every pedestrian at
``"zone_personal"``         each time of ``show_zones_at``; ``"ped_at_t"`` and ``"robot_at_t"``
                            the discs of the agents at those times
``"intrusion_intimate"``,   in :func:`plot_distance_to_people`: one span per stay inside the
``"intrusion_personal"``    zone (``d_t < radius``)
==========================  ================================================================
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence

import matplotlib as mpl
import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.colors import Normalize, to_rgba
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Rectangle

from lfdbook.nav.metrics import THESIS_ZONES, check_zones, nearest_pedestrian_distance
from lfdbook.nav.world import Episode, check_episode
from lfdbook.validation import check_bool, check_positive_float

__all__ = [
    "METHOD_COLOURS",
    "PED_COLOUR",
    "ROBOT_COLOUR",
    "STATIC_PED_COLOUR",
    "compare_paths",
    "intrusion_intervals",
    "plot_distance_to_people",
    "plot_episode",
    "plot_episodes",
]

#: Colours shared with :mod:`lfdbook.nav.view3d`.
ROBOT_COLOUR = "#1f77b4"
PED_COLOUR = "#ff7f0e"
STATIC_PED_COLOUR = "#9c9188"
#: Default colours of :func:`compare_paths` (tab10 without the pedestrians' orange and grey).
METHOD_COLOURS = ("#1f77b4", "#9467bd", "#17becf", "#8c564b", "#e377c2", "#bcbd22", "#000000",
                  "#d62728")
_OBSTACLE_COLOUR = "0.55"
_WALL_COLOUR = "0.25"
_GOAL_COLOUR = "#2ca02c"
_INTIMATE_COLOUR = "#d62728"
_PERSONAL_COLOUR = "#ff9f1c"


# ---------------------------------------------------------------------------------------------
# input checking
# ---------------------------------------------------------------------------------------------

def _check_ax(ax, **subplots_kw) -> Axes:
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(**subplots_kw)
        return ax
    if not isinstance(ax, Axes):
        raise TypeError(f"ax must be a matplotlib Axes or None, got {type(ax).__name__}")
    return ax


def _time_indices(show_zones_at, episode: Episode, d: np.ndarray) -> list[int]:
    """``show_zones_at`` -> sorted unique sample indices in ``[0, T)``."""
    n = episode.robot.shape[0]
    if show_zones_at is None:
        return []
    if isinstance(show_zones_at, str):
        if show_zones_at != "closest":
            raise ValueError(f"show_zones_at must be None, 'closest', a sample index or a "
                             f"sequence of indices, got {show_zones_at!r}")
        if not np.isfinite(d).any():
            return []  # no pedestrians: nothing to draw
        return [int(np.argmin(d))]
    items = ([show_zones_at] if isinstance(show_zones_at, numbers.Integral | np.integer)
             else show_zones_at)
    try:
        items = list(items)
    except TypeError as exc:
        raise TypeError(f"show_zones_at must be None, 'closest', a sample index or a sequence "
                        f"of indices, got {show_zones_at!r}") from exc
    out = []
    for i in items:
        if isinstance(i, bool | np.bool_) or not isinstance(i, numbers.Integral | np.integer):
            raise TypeError(f"show_zones_at must hold integer sample indices, got {i!r}")
        if not -n <= int(i) < n:
            raise ValueError(f"show_zones_at index {int(i)} is out of range for an episode of "
                             f"{n} samples")
        out.append(int(i) % n)
    return sorted(set(out))


# ---------------------------------------------------------------------------------------------
# pieces
# ---------------------------------------------------------------------------------------------

def _ticks_every_second(dt: float) -> int:
    return max(1, int(round(1.0 / dt)))



def _segments(xy: np.ndarray) -> np.ndarray:
    return np.stack([xy[:-1], xy[1:]], axis=1)


def _draw_world(ax: Axes, episode: Episode) -> None:
    """Arena, obstacles and walls."""
    sc = episode.scenario
    (x0, y0), (x1, y1) = sc.bounds
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ec="0.35", lw=1.0,
                           gid="bounds", zorder=0.5))
    for cx, cy, r in sc.obstacles:
        ax.add_patch(Circle((cx, cy), r, fc=_OBSTACLE_COLOUR, ec="0.25", lw=0.8,
                            gid="obstacle", zorder=1))
    for wx0, wy0, wx1, wy1 in sc.walls:
        ax.plot([wx0, wx1], [wy0, wy1], color=_WALL_COLOUR, lw=3, solid_capstyle="round",
                gid="wall", zorder=1)
    pad = 0.3
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def _draw_pedestrians(ax: Axes, episode: Episode, colour: str = PED_COLOUR, *,
                      linestyle: str = "-", discs: bool = True, paths: bool = True,
                      alpha: float = 1.0) -> None:
    """Static pedestrians as discs; walking ones as a disc at the start and a fading path."""
    static = episode.scenario.ped_static
    r = episode.ped_radius
    step = _ticks_every_second(episode.dt)
    n_t = episode.peds.shape[0]
    for i in range(episode.peds.shape[1]):
        xy = episode.peds[:, i]
        if static[i]:
            if discs:
                ax.add_patch(Circle(xy[0], r, fc=STATIC_PED_COLOUR, ec="0.3", lw=0.8,
                                    gid="pedestrian", zorder=2))
            continue
        if discs:
            ax.add_patch(Circle(xy[0], r, fc=to_rgba(colour, 0.35), ec=colour, lw=1.0,
                                gid="pedestrian", zorder=2))
        if not paths:
            continue
        if n_t > 1:
            fade = np.linspace(0.15, 0.9, n_t - 1) * alpha
            rgba = np.tile(to_rgba(colour), (n_t - 1, 1))
            rgba[:, 3] = fade
            ax.add_collection(LineCollection(_segments(xy), colors=rgba, linewidths=1.5,
                                             linestyles=linestyle, gid="ped_path", zorder=2))
        ax.plot(xy[::step, 0], xy[::step, 1], "o", ms=2.5, color=colour, alpha=0.6 * alpha,
                gid="ped_ticks", zorder=2)


def _draw_start_goal(ax: Axes, episode: Episode) -> None:
    start, goal = episode.robot[0], episode.goal
    ax.add_patch(Circle(goal, episode.goal_radius, fill=False, ec=_GOAL_COLOUR, ls="--",
                        lw=1.0, gid="goal_radius", zorder=3))
    ax.plot(*start, marker="o", ms=7, mfc="white", mec="k", ls="none", gid="start", zorder=5)
    ax.plot(*goal, marker="*", ms=13, mfc=_GOAL_COLOUR, mec="k", ls="none", gid="goal",
            zorder=5)


def _robot_end(ax: Axes, episode: Episode, colour: str = ROBOT_COLOUR) -> None:
    ax.add_patch(Circle(episode.robot[-1], episode.robot_radius, fc=to_rgba(colour, 0.3),
                        ec=_INTIMATE_COLOUR if episode.collision else colour,
                        lw=2.0 if episode.collision else 1.0, gid="robot_end", zorder=4))


def _legend_handles(episode: Episode, zones_shown: bool, path_colour) -> list:
    handles = [Line2D([], [], color=path_colour, lw=2.5, label="robot path"),
               Line2D([], [], marker="o", ms=9, mfc=to_rgba(ROBOT_COLOUR, 0.5),
                      mec=ROBOT_COLOUR, ls="none", label="robot"),
               Line2D([], [], marker="o", mfc="white", mec="k", ls="none", label="start"),
               Line2D([], [], marker="*", ms=11, mfc=_GOAL_COLOUR, mec="k", ls="none",
                      label="goal")]
    static = episode.scenario.ped_static
    if np.any(~static):
        handles.append(Line2D([], [], color=PED_COLOUR, marker="o", ms=5, lw=1.5,
                              label="walking pedestrian"))
    if np.any(static):
        handles.append(Patch(fc=STATIC_PED_COLOUR, ec="0.3", label="standing pedestrian"))
    if episode.scenario.obstacles.shape[0]:
        handles.append(Patch(fc=_OBSTACLE_COLOUR, ec="0.25", label="obstacle"))
    if zones_shown:
        handles += [Line2D([], [], color=_INTIMATE_COLOUR, ls="--", label="intimate zone"),
                    Line2D([], [], color=_PERSONAL_COLOUR, ls=":", label="personal zone")]
    return handles


def _legend_below(ax: Axes, handles=None, ncols: int = 3, pad: float = 0.12) -> None:
    kw = {} if handles is None else {"handles": handles}
    ax.legend(**kw, loc="upper center", bbox_to_anchor=(0.5, -pad), ncols=ncols,
              fontsize="small", frameon=False)


# ---------------------------------------------------------------------------------------------
# public figures
# ---------------------------------------------------------------------------------------------

def plot_episode(episode: Episode, ax: Axes | None = None, *, zones=THESIS_ZONES,
                 show_zones_at=None, time_colour: bool = True, speed_colour: bool = False,
                 colorbar: bool = True, legend: bool = True, title: str | None = None) -> Axes:
    """Top view of one episode: arena, people, the robot's path and the proxemic zones.

    Parameters
    ----------
    episode : Episode
        A recorded episode (:func:`lfdbook.nav.world.rollout`).
    ax : matplotlib.axes.Axes, optional
        Where to draw; a new figure when ``None``.
    zones : tuple of float
        ``(intimate, personal)`` zone radii in metres (:data:`~lfdbook.nav.metrics.THESIS_ZONES`
        by default, :data:`~lfdbook.nav.metrics.HALL_ZONES` for Hall's).
    show_zones_at : int, sequence of int or "closest", optional
        Sample indices at which to draw both zone circles around every pedestrian, together
        with the pedestrians' and the robot's discs at that time; ``"closest"`` is the sample
        of closest approach (smallest ``d_t``).  Negative indices count from the end.
    time_colour : bool
        Colour the robot's path by time (with a colour bar); otherwise one colour.
    speed_colour : bool
        Colour the robot's path by its speed instead of time.
    colorbar, legend : bool
        Add a colour bar for the path colour, and a legend.
    title : str, optional
        Axes title; by default the outcome (``"success in 12.3 s"``, ``"collision at ..."``,
        ``"time-out after ..."``).

    Returns
    -------
    matplotlib.axes.Axes
        The axes drawn on (artists tagged as in the module docstring).

    Raises
    ------
    TypeError
        ``episode`` is not an :class:`~lfdbook.nav.world.Episode`, ``ax`` is not an Axes, a
        flag is not a bool, ``show_zones_at`` holds non-integers.
    ValueError
        ``zones`` is not a pair of radii with intimate < personal; an index of
        ``show_zones_at`` is out of range.
    """
    episode = check_episode("episode", episode)
    intimate, personal = check_zones(zones)
    time_colour = check_bool("time_colour", time_colour)
    speed_colour = check_bool("speed_colour", speed_colour)
    colorbar = check_bool("colorbar", colorbar)
    legend = check_bool("legend", legend)
    d = nearest_pedestrian_distance(episode.robot, episode.peds)
    at = _time_indices(show_zones_at, episode, d)
    ax = _check_ax(ax, figsize=(6.4, 6.6), layout="constrained")

    _draw_world(ax, episode)
    _draw_pedestrians(ax, episode)
    _draw_start_goal(ax, episode)

    robot = episode.robot
    times = episode.times
    ax.plot(robot[:, 0], robot[:, 1], color=ROBOT_COLOUR if not (time_colour or speed_colour)
            else "0.35", lw=2.0 if not (time_colour or speed_colour) else 0.6,
            gid="robot_path", zorder=3)
    if (time_colour or speed_colour) and robot.shape[0] > 1:
        if speed_colour:
            value = np.linalg.norm(episode.robot_vel, axis=1)
            value = 0.5 * (value[:-1] + value[1:])
            norm, cmap, label = Normalize(0.0, max(float(value.max()), 1e-6)), "plasma", \
                "speed [m/s]"
        else:
            value = 0.5 * (times[:-1] + times[1:])
            norm, cmap, label = Normalize(0.0, max(float(times[-1]), 1e-6)), "viridis", \
                "time [s]"
        lc = LineCollection(_segments(robot), cmap=cmap, norm=norm, linewidths=2.5,
                            gid="robot_path_colour", zorder=3.5)
        lc.set_array(value)
        ax.add_collection(lc)
        if colorbar:
            ax.figure.colorbar(lc, ax=ax, label=label, shrink=0.7)
    step = _ticks_every_second(episode.dt)
    ax.plot(robot[::step, 0], robot[::step, 1], "o", ms=2.0, color="k", alpha=0.5,
            gid="robot_ticks", zorder=3.6)
    _robot_end(ax, episode)

    for t in at:
        for q, is_static in zip(episode.peds[t], episode.scenario.ped_static, strict=True):
            ax.add_patch(Circle(q, personal, fill=False, ec=_PERSONAL_COLOUR, ls=":", lw=1.2,
                                gid="zone_personal", zorder=2.5))
            ax.add_patch(Circle(q, intimate, fill=False, ec=_INTIMATE_COLOUR, ls="--", lw=1.2,
                                gid="zone_intimate", zorder=2.5))
            face = STATIC_PED_COLOUR if is_static else PED_COLOUR
            ax.add_patch(Circle(q, episode.ped_radius, fc=to_rgba(face, 0.9), ec="k",
                                lw=0.6, gid="ped_at_t", zorder=2.6))
        ax.add_patch(Circle(robot[t], episode.robot_radius, fc=to_rgba(ROBOT_COLOUR, 0.8),
                            ec="k", lw=0.6, gid="robot_at_t", zorder=4))
        ax.annotate(f"t = {times[t]:.1f} s", robot[t], xytext=(6, 6),
                    textcoords="offset points", fontsize="small", zorder=6)

    if legend:
        path_colour = (ROBOT_COLOUR if not (time_colour or speed_colour)
                       else mpl.colormaps["plasma" if speed_colour else "viridis"](0.6))
        _legend_below(ax, _legend_handles(episode, bool(at), path_colour))
    ax.set_title(episode.outcome if title is None else str(title))
    return ax


def intrusion_intervals(distance, radius: float, dt: float) -> list[tuple[float, float]]:
    """The time intervals during which ``distance < radius``, one per stay inside the zone.

    Sample ``t`` inside the zone stands for ``[t dt, (t + 1) dt)``, so the intervals add up to
    the ``duration`` of :func:`lfdbook.nav.metrics.zone_intrusions` and there are as many as its
    ``count``.

    Parameters
    ----------
    distance : array_like, shape (T,)
        ``d_t`` (:func:`lfdbook.nav.metrics.nearest_pedestrian_distance`); ``inf`` is outside.
    radius, dt : float
        Zone radius [m] and sample period [s], both > 0.

    Returns
    -------
    list of (float, float)
        ``(start, end)`` times in seconds.
    """
    radius = check_positive_float("radius", radius)
    dt = check_positive_float("dt", dt)
    d = np.asarray(distance, dtype=np.float64)
    if d.ndim != 1 or np.isnan(d).any():
        raise ValueError(f"distance must be a 1-D array without NaN, got shape {d.shape}")
    inside = np.concatenate([[False], d < radius, [False]])
    edges = np.flatnonzero(np.diff(inside.astype(np.int8)))
    return [(float(a * dt), float(b * dt)) for a, b in zip(edges[::2], edges[1::2],
                                                           strict=True)]


def plot_distance_to_people(episode: Episode, ax: Axes | None = None, *, zones=THESIS_ZONES,
                            legend: bool = True) -> Axes:
    """``d_t``, the distance to the nearest pedestrian, over time, with the proxemic zones.

    The intimate and personal zones are horizontal bands; the times the robot spends inside
    them (``d_t < radius``, the IZIC/PZIC definition of :func:`lfdbook.nav.metrics.
    zone_intrusions`) are shaded, one span per stay (see :func:`intrusion_intervals`).  A
    dashed line marks contact (robot radius + pedestrian radius).

    Parameters
    ----------
    episode : Episode
        A recorded episode.
    ax : matplotlib.axes.Axes, optional
        Where to draw; a new figure when ``None``.
    zones : tuple of float
        ``(intimate, personal)`` radii in metres.
    legend : bool
        Add a legend.

    Returns
    -------
    matplotlib.axes.Axes
        Spans tagged ``"intrusion_intimate"`` / ``"intrusion_personal"``, the curve ``"d_t"``,
        the zone bands ``"band_intimate"`` / ``"band_personal"``, the line ``"contact"``.

    Raises
    ------
    TypeError, ValueError
        As :func:`plot_episode` for ``episode``, ``ax`` and ``zones``.
    """
    episode = check_episode("episode", episode)
    intimate, personal = check_zones(zones)
    legend = check_bool("legend", legend)
    ax = _check_ax(ax, figsize=(7, 3.4), layout="constrained")
    d = nearest_pedestrian_distance(episode.robot, episode.peds)
    t = episode.times
    t_end = float(t[-1]) if t[-1] > 0 else episode.dt

    ax.axhspan(0.0, intimate, color=_INTIMATE_COLOUR, alpha=0.08, lw=0, gid="band_intimate",
               label=f"intimate zone (< {intimate:g} m)")
    ax.axhspan(intimate, personal, color=_PERSONAL_COLOUR, alpha=0.10, lw=0,
               gid="band_personal", label=f"personal zone (< {personal:g} m)")
    for name, radius, colour in (("personal", personal, _PERSONAL_COLOUR),
                                 ("intimate", intimate, _INTIMATE_COLOUR)):
        for k, (a, b) in enumerate(intrusion_intervals(d, radius, episode.dt)):
            ax.axvspan(a, b, color=colour, alpha=0.25, lw=0, gid=f"intrusion_{name}",
                       label=f"inside the {name} zone" if k == 0 else None)
    contact = episode.robot_radius + episode.ped_radius
    ax.axhline(contact, color="k", ls="--", lw=0.8, gid="contact",
               label=f"contact ({contact:g} m)")
    if np.isfinite(d).any():
        ax.plot(t, d, color=ROBOT_COLOUR, lw=1.8, gid="d_t", label="$d_t$")
        top = max(float(np.nanmax(np.where(np.isfinite(d), d, np.nan))), personal) * 1.05
    else:
        ax.text(0.5, 0.5, "no pedestrians", transform=ax.transAxes, ha="center", va="center")
        top = personal * 1.5
    ax.set_xlim(0.0, t_end)
    ax.set_ylim(0.0, top)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("distance to nearest person [m]")
    ax.set_title(episode.outcome)
    if legend:
        _legend_below(ax, ncols=4, pad=0.25)
    return ax


def plot_episodes(episodes, ncols: int = 4, *, panel_size: float = 3.0,
                  titles: Sequence[str] | None = None, **kw):
    """A grid of small :func:`plot_episode` panels.

    Parameters
    ----------
    episodes : sequence of Episode or mapping of str to Episode
        At least one; a mapping's keys become the panel titles.
    ncols : int
        Panels per row (fewer when there are fewer episodes).
    panel_size : float
        Width and height of one panel in inches.
    titles : sequence of str, optional
        One per episode; default: the mapping keys, else ``"#i: outcome"``.
    **kw
        Passed to :func:`plot_episode` (``colorbar`` and ``legend`` default to False).

    Returns
    -------
    matplotlib.figure.Figure
        The figure; ``fig.axes`` holds the panels (unused ones hidden).
    """
    import matplotlib.pyplot as plt

    if isinstance(episodes, Mapping):
        names, episodes = [str(k) for k in episodes], list(episodes.values())
    elif isinstance(episodes, Episode) or not isinstance(episodes, Sequence):
        raise TypeError(f"episodes must be a sequence or a mapping of Episode, got "
                        f"{type(episodes).__name__}")
    else:
        names, episodes = None, list(episodes)
    if not episodes:
        raise ValueError("episodes is empty: give at least one Episode")
    for i, ep in enumerate(episodes):
        check_episode(f"episodes[{i}]", ep)
    if isinstance(ncols, bool) or not isinstance(ncols, numbers.Integral) or ncols < 1:
        raise ValueError(f"ncols must be a positive integer, got {ncols!r}")
    if not isinstance(panel_size, numbers.Real) or not panel_size > 0:
        raise ValueError(f"panel_size must be a positive number of inches, got {panel_size!r}")
    if titles is not None:
        titles = [str(s) for s in titles]
        if len(titles) != len(episodes):
            raise ValueError(f"titles must have one entry per episode ({len(episodes)}), got "
                             f"{len(titles)}")
    elif names is not None:
        titles = [f"{n}: {ep.outcome}" for n, ep in zip(names, episodes, strict=True)]
    else:
        titles = [f"#{i}: {ep.outcome}" for i, ep in enumerate(episodes)]
    for key in ("ax", "title"):
        if key in kw:
            raise TypeError(f"plot_episodes sets {key!r} itself; do not pass it")
    kw.setdefault("colorbar", False)
    kw.setdefault("legend", False)

    ncols = min(int(ncols), len(episodes))
    nrows = math.ceil(len(episodes) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(panel_size * ncols, panel_size * nrows),
                             squeeze=False, layout="constrained")
    flat = axes.ravel()
    for ax, ep, name in zip(flat, episodes, titles, strict=False):
        plot_episode(ep, ax, title=name, **kw)
        ax.title.set_fontsize("small")
        ax.tick_params(labelsize="x-small")
        ax.xaxis.label.set_fontsize("small")
        ax.yaxis.label.set_fontsize("small")
    for ax in flat[len(episodes):]:
        ax.set_visible(False)
    return fig


def compare_paths(episodes_by_method: Mapping[str, Episode], ax: Axes | None = None, *,
                  colours: Mapping[str, str] | None = None, legend: bool = True) -> Axes:
    """Several methods' robot paths on the same scenario, in one top view.

    The arena, obstacles and pedestrians' starting discs are drawn once; since pedestrians
    react to the robot, each method's pedestrian paths are drawn dotted in that method's colour.
    A circle marks where each robot ended (red edge after a collision).

    Parameters
    ----------
    episodes_by_method : mapping of str to Episode
        Method name -> episode; all on the same :class:`~lfdbook.nav.world.Scenario`.
    ax : matplotlib.axes.Axes, optional
        Where to draw; a new figure when ``None``.
    colours : mapping of str to colour, optional
        Per method; default: matplotlib's colour cycle.
    legend : bool
        Add a legend (method, outcome).

    Returns
    -------
    matplotlib.axes.Axes
        One ``"robot_path"`` line per method, labelled with its name.

    Raises
    ------
    TypeError
        Not a mapping, or a value is not an Episode.
    ValueError
        Empty, or the episodes ran different scenarios.
    """
    if not isinstance(episodes_by_method, Mapping):
        raise TypeError(f"episodes_by_method must be a dict of method name -> Episode, got "
                        f"{type(episodes_by_method).__name__}")
    if not episodes_by_method:
        raise ValueError("episodes_by_method is empty: give at least one method")
    items = [(str(k), check_episode(f"episodes_by_method[{k!r}]", v))
             for k, v in episodes_by_method.items()]
    first_name, first = items[0]
    for name, ep in items[1:]:
        if ep.scenario != first.scenario:
            raise ValueError(f"episodes_by_method must all run the same scenario: {name!r} "
                             f"differs from {first_name!r}")
    if colours is not None and not isinstance(colours, Mapping):
        raise TypeError(f"colours must be a dict of method name -> colour, got "
                        f"{type(colours).__name__}")
    legend = check_bool("legend", legend)
    ax = _check_ax(ax, figsize=(6, 6.6), layout="constrained")
    _draw_world(ax, first)
    _draw_start_goal(ax, first)
    _draw_pedestrians(ax, first, paths=False)
    for k, (name, ep) in enumerate(items):
        colour = (colours or {}).get(name, METHOD_COLOURS[k % len(METHOD_COLOURS)])
        _draw_pedestrians(ax, ep, colour, linestyle=":", discs=False, alpha=0.7)
        ax.plot(ep.robot[:, 0], ep.robot[:, 1], color=colour, lw=2.0, gid="robot_path",
                label=f"{name} ({ep.outcome})", zorder=3)
        _robot_end(ax, ep, colour)
    ax.set_title("paths by method")
    if legend:
        _legend_below(ax, ncols=2)
    return ax
