"""The thesis' target numbers and claims, one :class:`Target` per reported value.

The reproduction report (:mod:`lfdbook.book.report`) matches each target with a row of
``results/<experiment>.json`` by ``(method, dataset, metric)``.  Chapters must write their rows
with exactly these keys.

Metric keys (the thesis' label in brackets, and what was really computed, see the book's notes):

``nearest_demo_mad``
    [Tables 4.1-4.3 "MSE"] mean absolute deviation between the generated trajectory and the
    training demonstration nearest to the conditioning points.
``whole_trajectory_error``
    [Table 5.1 "MSE"] error over the whole reconstructed trajectory, observed points included.
``ade``, ``path_length``, ``time_to_goal``, ``avg_acceleration``, ``pzic``, ``izic``,
``collisions``
    Navigation metrics as defined in ``lfdbook``'s navigation metrics module (Table 3.1, 3.2).
``max_nail_depth``
    Adroit Hammer: how far the nail is driven (m).
``claim``
    A qualitative statement of the thesis; ``mean`` is 1.0 when our run supports it, else 0.0.

Each target says which statistic the thesis' number is (``statistic``, one of
:data:`lfdbook.results.STATISTICS`; Table 3.2's counts are totals over the 50 tests) and which
statistic of ours estimates it (``ours_statistic``, the same unless given); the report compares
only rows whose ``statistic`` is that one and marks the others "not comparable".
``thesis_spread`` says what the thesis' "±" is where the thesis says so (``"tests"``: the spread
over the test queries, Tables 4.1-4.3 and 5.1), else ``None``.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Target:
    """One number (or claim) the thesis reports."""

    experiment: str  # results file stem, e.g. "table_4_1"
    source: str  # where in the thesis, e.g. "Table 4.1"
    method: str
    dataset: str
    metric: str
    thesis: float | str  # the value, or the claim in words
    thesis_std: float | None = None
    rel_tol: float = 0.25  # |ours - thesis| <= max(rel_tol * |thesis|, abs_tol) counts as a match
    abs_tol: float = 0.005
    statistic: str = "mean"  # what the thesis' number is
    ours_statistic: str | None = None  # the statistic of ours that estimates it (default: same)
    thesis_spread: str | None = None  # what the thesis' "±" is over ("tests"), None: unstated

    @property
    def key(self) -> tuple[str, str, str]:
        return (self.method, self.dataset, self.metric)

    @property
    def is_claim(self) -> bool:
        return isinstance(self.thesis, str)

    @property
    def expected_statistic(self) -> str:
        """The ``statistic`` a result row must have to be compared with this target."""
        if self.is_claim:
            return "claim"
        return self.ours_statistic or self.statistic


def _table(experiment, source, metric, columns, rows, **kw):
    """Targets from a table given as ``{method: [(mean, std) or mean per column]}``."""
    out = []
    for method, values in rows.items():
        for dataset, value in zip(columns, values, strict=True):
            mean, std = value if isinstance(value, tuple) else (value, None)
            out.append(Target(experiment, source, method, dataset, metric, mean, std, **kw))
    return out


_MODES3 = ("unimodal", "bimodal", "multimodal")

TARGETS: list[Target] = [
    # -- Chapter 3: social navigation ----------------------------------------------------
    *_table("table_3_1", "Table 3.1", "ade", ("table_3_1_tests",), {
        "SFM": [(0.43, 0.01)], "CNP-sim": [(0.53, 0.01)], "CNP-SCAND-like": [(0.72, 0.02)]}),
    *_table("table_3_1", "Table 3.1", "path_length", ("table_3_1_tests",), {
        "SFM": [(13.18, 0.01)], "CNP-sim": [(13.49, 0.03)], "CNP-SCAND-like": [(13.10, 0.01)]}),
    *_table("table_3_1", "Table 3.1", "time_to_goal", ("table_3_1_tests",), {
        "SFM": [(22.83, 0.08)], "CNP-sim": [(34.83, 0.38)], "CNP-SCAND-like": [(69.86, 0.80)]}),
    *_table("table_3_1", "Table 3.1", "avg_acceleration", ("table_3_1_tests",), {
        "SFM": [(5.24, 1.51)], "CNP-sim": [(6.51, 0.07)], "CNP-SCAND-like": [(-0.06, 0.07)]}),
    *_table("table_3_1", "Table 3.1", "pzic", ("table_3_1_tests",), {
        "SFM": [0.0], "CNP-sim": [0.0], "CNP-SCAND-like": [3.0]}, abs_tol=1.0),
    # Collision Count, IZIC and PZIC of Table 3.2 are integers: totals over the 50 tests
    *[
        Target("table_3_2", "Table 3.2", f"CNP-D{d}", "cluttered_50", metric,
               *(value if isinstance(value, tuple) else (value, None)),
               abs_tol=1.0 if metric != "ade" else 0.005,
               statistic="mean" if metric == "ade" else "total")
        for d, values in {50: (5, (0.17, 0.02), 5, 5), 250: (4, (0.30, 0.03), 5, 6),
                          500: (0, (1.12, 0.02), 5, 10), 1000: (0, (0.25, 0.02), 4, 7),
                          1500: (0, (0.96, 0.02), 0, 0)}.items()
        for metric, value in zip(("collisions", "ade", "izic", "pzic"), values, strict=True)
    ],
    Target("figure_3_9", "Figure 3.9", "CNP", "random_static_1000", "claim",
           "the global CNP keeps larger closest distances and fewer, shorter intimate and "
           "personal intrusions than the FFNN (t-test and z-test at 0.95)"),
    Target("figure_3_13", "Figure 3.13", "pipeline vs A*+EB", "crowd_50", "claim",
           "the pipeline keeps larger distances and makes fewer, shorter intrusions than "
           "A* + Elastic Bands (t-test at 0.95)"),
    Target("figure_3_15", "Figure 3.15", "failure prediction", "cluttered_50", "claim",
           "14 of 50 tests extrapolate and collide without failure prediction; with RND all but "
           "one are caught; intrusions rise because runs now finish"),
    # the thesis' count over its 50 tests; ours: that count per run, averaged over the seeds
    Target("figure_3_15", "Figure 3.15", "no FP", "cluttered_50", "collisions", 14.0,
           abs_tol=3.0, statistic="total", ours_statistic="mean"),
    Target("figure_3_15", "Figure 3.15", "RND", "cluttered_50", "collisions", 0.0, abs_tol=1.0,
           statistic="total", ours_statistic="mean"),
    # Not in the thesis (its scenes have no walls): the book's suites with walls, notebook 03f.
    Target("static_geometry", "Walls (the book's, 03f)", "A*+EB", "wall_suites", "claim",
           "not a thesis claim: A* + Elastic Bands with the walls in its grid and band never "
           "hits a wall or obstacle in the corridor, doorway and L-hallway suites"),
    Target("static_geometry", "Walls (the book's, 03f)", "RND + reach", "wall_suites", "claim",
           "not a thesis claim: the pipeline with failure prediction and the reach test never "
           "hits a wall or obstacle in those suites (3 training seeds)"),
    # -- Chapter 4: CNEP -----------------------------------------------------------------
    *_table("table_4_1", "Table 4.1", "nearest_demo_mad", _MODES3, {
        "ProMP": [(0.017, 0.010), (0.312, 0.314), (0.199, 0.191)],
        "GMM-GMR": [(0.017, 0.009), (0.096, 0.120), (0.162, 0.065)],
        "CNMP": [(0.015, 0.006), (0.043, 0.078), (0.112, 0.074)],
        "Stable MP": [(0.016, 0.014), (0.017, 0.035), (0.058, 0.071)],
        "CNEP": [(0.015, 0.005), (0.013, 0.013), (0.027, 0.042)],
    }, thesis_spread="tests"),
    *_table("table_4_2", "Table 4.2", "nearest_demo_mad", _MODES3, {
        "CNEP-Uni": [(0.042, 0.042), (0.185, 0.057), (0.120, 0.079)],
        "CNEP-UnSpec": [(0.033, 0.031), (0.069, 0.096), (0.050, 0.077)],
        "CNEP-Rec": [(0.031, 0.028), (0.113, 0.045), (0.064, 0.069)],
        "CNEP-MoE": [(0.046, 0.049), (0.061, 0.071), (0.040, 0.061)],
        "CNEP": [(0.046, 0.049), (0.058, 0.071), (0.028, 0.049)],
    }, thesis_spread="tests"),
    *_table("table_4_3", "Table 4.3", "nearest_demo_mad", ("2_modes", "4_modes", "6_modes"), {
        "CNEP-2": [(0.005, 0.087), (0.045, 0.038), (0.063, 0.167)],
        "CNEP-4": [(0.005, 0.090), (0.042, 0.038), (0.033, 0.148)],
        "CNEP-8": [(0.004, 0.048), (0.042, 0.04), (0.032, 0.168)],
    }, thesis_spread="tests"),
    Target("baxter_obstacle", "Figures 4.11-4.12", "CNMP vs CNEP", "obstacle_midpoint_starts",
           "claim", "conditioned between the two demonstrations, CNMP averages them and hits the "
           "obstacle while CNEP follows one side and does not"),
    Target("baxter_pick_place", "Figures 4.13-4.16", "CNEP-4", "pick_and_place", "claim",
           "CNEP with 4 experts completes the four scenarios and switches experts online when "
           "the scene changes"),
    # -- Chapter 5: PEMP -----------------------------------------------------------------
    *_table("table_5_1", "Table 5.1", "whole_trajectory_error", ("simple", "complex"), {
        "ProMP": [(0.015, 0.005), (0.010, 0.003)],
        "CNMP": [(0.015, 0.007), (0.013, 0.001)],
        "PEMP": [(0.007, 0.009), (0.006, 0.005)],
    }, abs_tol=0.002, thesis_spread="tests"),
    Target("figure_5_4", "Figure 5.4", "PEMP vs CNMP", "simple", "claim",
           "PEMP's training loss falls faster and lower than CNMP's"),
    Target("adroit_hammer", "Section 5.3.2", "PEMP", "AdroitHandHammer-v1", "max_nail_depth",
           0.04, rel_tol=0.25, abs_tol=0.005),
    Target("adroit_hammer", "Figures 5.5-5.6", "PEMP vs CNMP vs ProMP", "AdroitHandHammer-v1",
           "claim", "PEMP drives the nail deepest; CNMP keeps the grasp but does not swing "
           "rhythmically; ProMP strikes once and loses the grasp"),
    Target("ur10_bottle", "Figures 5.8-5.9", "PEMP vs CNMP", "ur10_bottle_opening", "claim",
           "PEMP reproduces the periodic wrist turning of the demonstrations better than CNMP"),
    Target("ur10_real", "Figures 5.8-5.9 (real UR10 recordings)", "PEMP vs CNMP",
           "ur10_real_bottle_opening", "claim",
           "PEMP models the rhythmic wrist-3 data of the real recordings better than CNMP"),
]
