"""The thesis' claims at a glance: one row each, its verdict computed from ``results/*.json``.

Each :class:`Claim` names the result rows that decide it (``(experiment, method, dataset,
metric)`` keys), splits the thesis' sentence into :class:`Check` parts that are computed from
those numbers, and says which effect test checks the claim on a reduced setting and which
notebook section shows it.  The verdict is recomputed every time the book is built:

* **holds** -- every part holds;
* **partly** -- some parts hold;
* **does not** -- no part holds;
* **not yet run** -- a deciding number is missing (its results file was not written yet).

Nothing here is a number of ours: the thresholds are the thesis' own words ("fewer", "lower",
"all but one", "at the 0.95 level") or the ones a notebook fixed before its runs (named where
they are used).  :func:`render_claims` writes the table that opens the reproduction report and
:func:`write_report_figures` draws one small figure per number table of the report (ours against
the thesis), into the staged book.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from lfdbook.book.targets import TARGETS, Target
from lfdbook.results import ExperimentResult, ResultRow
from lfdbook.validation import check_instance

__all__ = [
    "CLAIMS", "DOES_NOT", "FIGURE_DIR", "HOLDS", "NOT_RUN", "PARTLY", "Check", "Claim", "Verdict",
    "evaluate", "figure_line", "render_claims", "row_value", "write_report_figures",
]

HOLDS = "holds"
PARTLY = "partly"
DOES_NOT = "does not"
NOT_RUN = "not yet run"

#: Where :func:`write_report_figures` puts its figures, relative to the report page.
FIGURE_DIR = "report_figures"

#: ``(experiment, method, dataset, metric)``: one row of one results file.
Key = tuple[str, str, str, str]

#: Significance level of the thesis' tests ("a confidence level of 0.95").
ALPHA = 0.05


def row_value(row: ResultRow) -> float:
    """The number a results row carries (the one place that reads it: a rename is one line)."""
    return float(row.mean)


def _find(results: Mapping[str, ExperimentResult], key: Key) -> ResultRow | None:
    experiment, method, dataset, metric = key
    result = results.get(experiment)
    if result is None:
        return None
    return next((r for r in result.rows if (r.method, r.dataset, r.metric)
                 == (method, dataset, metric)), None)


@dataclass(frozen=True)
class Check:
    """One part of a claim: ``holds(*values)`` on the numbers of ``keys``, in that order."""

    text: str
    keys: tuple[Key, ...]
    holds: Callable[..., bool]


@dataclass(frozen=True)
class Claim:
    """One thesis claim: what it says, where, the numbers and parts that decide it."""

    id: str
    short: str  # the table's claim cell
    claim: str  # the claim in the thesis' words (shortened)
    source: str  # where in the thesis
    checks: tuple[Check, ...]
    shown: tuple[tuple[str, Key], ...]  # labelled deciding numbers for the table cell
    section: tuple[str, str]  # (executed notebook stem, heading anchor)
    p_value: Key | None = None
    test: str | None = None  # pytest node id of the effect test
    #: what the effect test checks when it is only part of the claim, or, without a test, why
    #: none runs in ``make test`` and what checks the claim instead (shown in the notes)
    test_note: str | None = None

    @property
    def keys(self) -> tuple[Key, ...]:
        """Every result row the verdict reads (checks, shown numbers and the p-value)."""
        keys = [k for c in self.checks for k in c.keys] + [k for _, k in self.shown]
        if self.p_value is not None:
            keys.append(self.p_value)
        return tuple(dict.fromkeys(keys))

    @property
    def link(self) -> str:
        """The notebook section, relative to the report page of the built book."""
        stem, anchor = self.section
        return f"executed/{stem}.html#{anchor}"


@dataclass(frozen=True)
class Verdict:
    claim: Claim
    status: str
    parts: tuple[tuple[str, bool | None], ...]  # (check text, holds; None where not run)
    values: dict  # key -> ResultRow (present keys only)
    missing: tuple[Key, ...]

    @property
    def p(self) -> float | None:
        row = self.values.get(self.claim.p_value) if self.claim.p_value else None
        return None if row is None else row_value(row)


def evaluate(claim: Claim, results: Mapping[str, ExperimentResult]) -> Verdict:
    """The verdict of ``claim`` on ``results`` (``{experiment: ExperimentResult}``)."""
    check_instance("claim", claim, Claim, "a Claim")
    check_instance("results", results, Mapping, "a mapping of experiment to ExperimentResult")
    values = {k: row for k in claim.keys if (row := _find(results, k)) is not None}
    missing = tuple(k for k in claim.keys if k not in values)
    parts = []
    for check in claim.checks:
        if any(k not in values for k in check.keys):
            parts.append((check.text, None))
        else:
            parts.append((check.text, bool(check.holds(*(row_value(values[k])
                                                          for k in check.keys)))))
    outcomes = [ok for _, ok in parts]
    if missing:
        status = NOT_RUN
    elif all(outcomes):
        status = HOLDS
    elif any(outcomes):
        status = PARTLY
    else:
        status = DOES_NOT
    return Verdict(claim, status, tuple(parts), values, missing)


# -- the claims -----------------------------------------------------------------------------
def _less(a: float, b: float) -> bool:
    return a < b


def _more(a: float, b: float) -> bool:
    return a > b


def _significant(p: float) -> bool:
    return p < ALPHA


def _at_least(threshold: float) -> Callable[[float], bool]:
    return lambda v: v >= threshold


def _k(experiment: str, method: str, dataset: str, metric: str) -> Key:
    return (experiment, method, dataset, metric)


_F39 = ("figure_3_9", "random_static_1000")
_F313 = ("figure_3_13", "crowd_50")
_F315 = ("figure_3_15", "cluttered_50")
_T31 = ("table_3_1", "table_3_1_tests")
_D = (50, 250, 500, 1000, 1500)


def _t32(d: int, metric: str) -> Key:
    return _k("table_3_2", f"CNP-D{d}", "cluttered_50", metric)


def _t4(table: str, method: str, dataset: str) -> Key:
    return _k(table, method, dataset, "nearest_demo_mad")


def _lowest(table: str, method: str, others: Sequence[str], dataset: str, text: str) -> Check:
    keys = (_t4(table, method, dataset), *(_t4(table, o, dataset) for o in others))
    return Check(text, keys, lambda mine, *rest: all(mine < r for r in rest))


_T41_OTHERS = ("ProMP", "GMM-GMR", "CNMP", "Stable MP")
_T42_OTHERS = ("CNEP-Uni", "CNEP-UnSpec", "CNEP-Rec", "CNEP-MoE")
_ADROIT = ("adroit_hammer", "AdroitHandHammer-v1")
_PP = ("baxter_pick_place",)


def _ad(method: str, metric: str) -> Key:
    return _k(_ADROIT[0], method, _ADROIT[1], metric)


def _pp(dataset: str, metric: str) -> Key:
    return _k("baxter_pick_place", "CNEP-4", dataset, metric)


def _t51(method: str, dataset: str) -> Key:
    return _k("table_5_1", method, dataset, "whole_trajectory_error")


def _wrist(experiment: str, dataset: str, method: str) -> Key:
    return _k(experiment, method, dataset, "heldout_wrist3_mse")


CLAIMS: list[Claim] = [
    Claim(
        "global_cnp_vs_ffnn", "global CNP keeps more distance than the FFNN",
        "the global CNP keeps larger closest distances and fewer intimate and personal "
        "intrusions than the FFNN (t-test and z-test at 0.95)", "Figure 3.9",
        checks=(
            Check("CNP's closest distance > FFNN's",
                  (_k(_F39[0], "CNP", _F39[1], "closest_distance"),
                   _k(_F39[0], "FFNN", _F39[1], "closest_distance")), _more),
            Check("that difference is significant (p < 0.05)",
                  (_k(_F39[0], "CNP-vs-FFNN", _F39[1], "closest_distance_p"),), _significant),
            Check("CNP's intimate intrusions < FFNN's",
                  (_k(_F39[0], "CNP", _F39[1], "intimate_count"),
                   _k(_F39[0], "FFNN", _F39[1], "intimate_count")), _less),
            Check("CNP's personal intrusions < FFNN's",
                  (_k(_F39[0], "CNP", _F39[1], "personal_count"),
                   _k(_F39[0], "FFNN", _F39[1], "personal_count")), _less),
        ),
        shown=(("CNP", _k(_F39[0], "CNP", _F39[1], "closest_distance")),
               ("FFNN", _k(_F39[0], "FFNN", _F39[1], "closest_distance"))),
        p_value=_k(_F39[0], "CNP-vs-FFNN", _F39[1], "closest_distance_p"),
        test="tests/test_nav_global_effect.py::test_adam_ffnn_keeps_more_distance_than_the_cnp",
        section=("03b_global_controller",
                 "figure-3-9-closest-distances-and-zone-intrusions-on-the-static-scenes"),
    ),
    Claim(
        "sfm_vs_cnp_local", "the CNP trained on real data is slower and intrudes more",
        "the local controller trained on real-world (SCAND) data takes longer to the goal "
        "than the SFM and the CNP trained in simulation, and makes more personal-zone "
        "intrusions", "Table 3.1",
        checks=(
            Check("ATG: CNP-SCAND-like > CNP-sim",
                  (_k(_T31[0], "CNP-SCAND-like", _T31[1], "time_to_goal"),
                   _k(_T31[0], "CNP-sim", _T31[1], "time_to_goal")), _more),
            Check("ATG: CNP-SCAND-like > SFM",
                  (_k(_T31[0], "CNP-SCAND-like", _T31[1], "time_to_goal"),
                   _k(_T31[0], "SFM", _T31[1], "time_to_goal")), _more),
            Check("PZIC: CNP-SCAND-like > CNP-sim and SFM",
                  (_k(_T31[0], "CNP-SCAND-like", _T31[1], "pzic"),
                   _k(_T31[0], "CNP-sim", _T31[1], "pzic"),
                   _k(_T31[0], "SFM", _T31[1], "pzic")),
                  lambda real, sim, sfm: real > max(sim, sfm)),
        ),
        shown=(("ATG real", _k(_T31[0], "CNP-SCAND-like", _T31[1], "time_to_goal")),
               ("sim", _k(_T31[0], "CNP-sim", _T31[1], "time_to_goal"))),
        test="tests/test_nav_local_effect.py::"
             "test_learned_local_controllers_are_slower_and_scand_like_intrudes_more",
        test_note="the test checks the parts that hold: both learned controllers are slower "
                  "than the SFM, and the SCAND-like one enters more personal zones",
        section=("03c_local_controller",
                 "table-3-1-comparison-of-the-local-controllers-section-3-3-3"),
    ),
    Claim(
        "demonstration_count", "≥ 500 demonstrations avoid collisions",
        "with D = 50 or 250 demonstrations the local controller collides; from D ≥ 500 it "
        "avoids collisions, and intrusions fall as D grows", "Table 3.2",
        checks=(
            Check("some collisions at D = 50 or 250",
                  (_t32(50, "collisions"), _t32(250, "collisions")),
                  lambda a, b: max(a, b) > 0),
            Check("no collisions at D ≥ 500",
                  tuple(_t32(d, "collisions") for d in (500, 1000, 1500)),
                  lambda *c: max(c) == 0),
            Check("PZIC at D = 1500 < at D = 50",
                  (_t32(1500, "pzic"), _t32(50, "pzic")), _less),
        ),
        shown=(("collisions D50", _t32(50, "collisions")),
               ("D500", _t32(500, "collisions"))),
        test="tests/test_nav_local_effect.py::test_more_demonstrations_fewer_collisions_in_clutter",
        test_note="the test compares D = 50 with D = 300 on the cluttered suite",
        section=("03c_local_controller",
                 "table-3-2-how-many-demonstrations-the-local-controller-needs-section-3-3-6"),
    ),
    Claim(
        "pipeline_vs_astar_eb", "the pipeline beats A* + Elastic Bands",
        "the pipeline keeps larger distances and makes fewer, shorter intrusions than "
        "A* + Elastic Bands (t-test at 0.95)", "Figure 3.13",
        checks=(
            Check("closest distance: pipeline > A*+EB",
                  (_k(_F313[0], "pipeline", _F313[1], "closest_distance"),
                   _k(_F313[0], "A*+EB", _F313[1], "closest_distance")), _more),
            Check("that difference is significant (paired t, p < 0.05)",
                  (_k(_F313[0], "pipeline vs A*+EB", _F313[1],
                      "paired_t_p_closest_distance"),), _significant),
            Check("personal intrusions: pipeline < A*+EB",
                  (_k(_F313[0], "pipeline", _F313[1], "pzic"),
                   _k(_F313[0], "A*+EB", _F313[1], "pzic")), _less),
            Check("personal-zone time: pipeline < A*+EB",
                  (_k(_F313[0], "pipeline", _F313[1], "personal_duration"),
                   _k(_F313[0], "A*+EB", _F313[1], "personal_duration")), _less),
        ),
        shown=(("distance", _k(_F313[0], "pipeline", _F313[1], "closest_distance")),
               ("A*+EB", _k(_F313[0], "A*+EB", _F313[1], "closest_distance"))),
        p_value=_k(_F313[0], "pipeline vs A*+EB", _F313[1], "paired_t_p_closest_distance"),
        test="tests/test_nav_pipeline_astar_effect.py::"
             "test_pipeline_keeps_more_distance_than_astar_elastic_bands",
        test_note="at the test's reduced budget only the distance part shows; the intrusion "
                  "parts are checked by notebook 3e's full run",
        section=("03e_pipeline", "figure-3-13-the-pipeline-against-a-elastic-bands"),
    ),
    Claim(
        "failure_prediction", "RND failure prediction prevents the collisions",
        "extrapolating runs collide without failure prediction; with RND all but one are "
        "caught and no run collides; intrusions rise because runs now finish", "Figure 3.15",
        checks=(
            Check("runs collide without failure prediction",
                  (_k(_F315[0], "no FP", _F315[1], "collisions"),), lambda c: c > 0),
            Check("with RND at most one run collides",
                  (_k(_F315[0], "RND", _F315[1], "collisions"),), lambda c: c <= 1),
            Check("personal intrusions rise with RND",
                  (_k(_F315[0], "RND", _F315[1], "pzic"),
                   _k(_F315[0], "no FP", _F315[1], "pzic")), _more),
        ),
        shown=(("collisions no FP", _k(_F315[0], "no FP", _F315[1], "collisions")),
               ("RND", _k(_F315[0], "RND", _F315[1], "collisions"))),
        test="tests/test_nav_pipeline_effect.py::"
             "test_rnd_failure_prediction_prevents_collisions_in_clutter",
        section=("03e_pipeline", "figure-3-15-what-failure-prediction-buys-in-clutter"),
    ),
    Claim(
        "cnep_lowest_error", "CNEP has the lowest error on multimodal data",
        "CNEP generates the trajectories closest to a demonstration on the bimodal and "
        "multimodal sets, ahead of ProMP, GMM-GMR, CNMP and Stable MP", "Table 4.1",
        checks=(
            _lowest("table_4_1", "CNEP", _T41_OTHERS, "bimodal", "lowest of all on bimodal"),
            _lowest("table_4_1", "CNEP", _T41_OTHERS, "multimodal",
                    "lowest of all on multimodal"),
            Check("CNEP < CNMP on bimodal",
                  (_t4("table_4_1", "CNEP", "bimodal"), _t4("table_4_1", "CNMP", "bimodal")),
                  _less),
            Check("CNEP < CNMP on multimodal",
                  (_t4("table_4_1", "CNEP", "multimodal"),
                   _t4("table_4_1", "CNMP", "multimodal")), _less),
        ),
        shown=(("CNEP", _t4("table_4_1", "CNEP", "multimodal")),
               ("CNMP", _t4("table_4_1", "CNMP", "multimodal"))),
        test="tests/test_cnep_effect.py::"
             "test_cnep_beats_a_parameter_matched_cnmp_on_the_via_point_protocol",
        section=("04b_cnep_benchmarks", "table-4-1"),
    ),
    Claim(
        "cnep_ablation", "every loss term and winner-take-all help",
        "CNEP with all its loss terms and the winner-take-all read-out outperforms its "
        "variants (CNEP-Uni, -UnSpec, -Rec, -MoE) on multimodal data", "Table 4.2",
        checks=(
            _lowest("table_4_2", "CNEP", _T42_OTHERS, "bimodal", "CNEP lowest on bimodal"),
            _lowest("table_4_2", "CNEP", _T42_OTHERS, "multimodal",
                    "CNEP lowest on multimodal"),
        ),
        shown=(("CNEP", _t4("table_4_2", "CNEP", "multimodal")),
               ("MoE", _t4("table_4_2", "CNEP-MoE", "multimodal"))),
        test="tests/test_cnep_ablation_effect.py::"
             "test_without_the_batch_entropy_the_gate_collapses_onto_one_expert",
        test_note="the accuracy gap needs 15k-30k iterations; the test checks its cause on a "
                  "2,500-iteration budget: without the batch entropy (CNEP-Uni) the gate sends "
                  "every test to one expert, with it both experts are used",
        section=("04b_cnep_benchmarks",
                 "table-4-2-what-each-loss-term-and-the-read-out-contribute"),
    ),
    Claim(
        "expert_count", "at least as many experts as modes",
        "with 2 modes CNEP-2 and CNEP-8 differ negligibly; as the number of modes grows, "
        "the model needs more experts", "Table 4.3",
        checks=(
            Check("2 modes: CNEP-8 within 0.01 of CNEP-2 (thesis: 0.001)",
                  (_t4("table_4_3", "CNEP-8", "2_modes"), _t4("table_4_3", "CNEP-2", "2_modes")),
                  lambda a, b: abs(a - b) <= 0.01),
            Check("4 modes: CNEP-4 and CNEP-8 < CNEP-2",
                  (_t4("table_4_3", "CNEP-4", "4_modes"), _t4("table_4_3", "CNEP-8", "4_modes"),
                   _t4("table_4_3", "CNEP-2", "4_modes")), lambda a, b, c: max(a, b) < c),
            Check("6 modes: CNEP-4 and CNEP-8 < CNEP-2",
                  (_t4("table_4_3", "CNEP-4", "6_modes"), _t4("table_4_3", "CNEP-8", "6_modes"),
                   _t4("table_4_3", "CNEP-2", "6_modes")), lambda a, b, c: max(a, b) < c),
        ),
        shown=(("6 modes: CNEP-8", _t4("table_4_3", "CNEP-8", "6_modes")),
               ("CNEP-2", _t4("table_4_3", "CNEP-2", "6_modes"))),
        test_note="no effect test runs in make test: the pattern needs 30k-iteration trainings "
                  "with up to 8 experts (minutes each), and below that budget no model has "
                  "learned even the bimodal set; notebook 4b's full profile asserts it "
                  "(CNEP-8 and CNEP-4 below 0.8 and 0.85 of CNEP-2's error at 6 modes)",
        section=("04b_cnep_benchmarks", "table-4-3-how-many-experts"),
    ),
    Claim(
        "cnep_avoids_obstacle", "CNEP avoids the obstacle where CNMP averages",
        "conditioned between the two demonstrations, CNMP averages them and hits the obstacle "
        "while CNEP follows one side and does not", "Figures 4.11-4.12",
        checks=tuple(
            Check(f"{space}: CNEP collides less than CNMP (McNemar p < 0.05)",
                  (_k("baxter_obstacle", "CNEP", space, "collision_rate"),
                   _k("baxter_obstacle", "CNMP", space, "collision_rate"),
                   _k("baxter_obstacle", "CNMP vs CNEP", space, "mcnemar_p")),
                  lambda cnep, cnmp, p: cnep < cnmp and p < ALPHA)
            for space in ("cartesian", "joint")),
        shown=(("collision rate CNEP", _k("baxter_obstacle", "CNEP", "cartesian",
                                          "collision_rate")),
               ("CNMP", _k("baxter_obstacle", "CNMP", "cartesian", "collision_rate"))),
        p_value=_k("baxter_obstacle", "CNMP vs CNEP", "cartesian", "mcnemar_p"),
        test="tests/test_baxter_obstacle.py::test_effect_cnep_passes_the_box_where_cnmp_hits_it",
        section=("04c_baxter_obstacle", "the-claims"),
    ),
    Claim(
        "pick_place_switching", "CNEP switches experts in pick-and-place",
        "CNEP with 4 experts completes the four scenarios and switches experts online when "
        "the scene changes (the notebook's thresholds: ≥ 80 % success per scenario and of "
        "the switching runs, one-to-one expert maps)", "Figures 4.13-4.16",
        checks=(
            Check("every scenario succeeds in ≥ 80 % of its runs",
                  tuple(_pp(f"scenario_{i}", "success_rate") for i in range(4)),
                  lambda *rates: min(rates) >= 0.8),
            Check("≥ 80 % of the switching runs succeed",
                  (_pp("switching_runs", "success_rate"),), _at_least(0.8)),
            Check("every seed's expert map is one-to-one",
                  (_pp("expert_map", "one_to_one"),), _at_least(1.0)),
        ),
        shown=(("switching success", _pp("switching_runs", "success_rate")),
               ("worst scenario", _pp("scenario_3", "success_rate"))),
        section=("04d_baxter_pick_place", "the-claim"),
    ),
    Claim(
        "pemp_table_5_1", "PEMP has the lowest error on periodic data",
        "PEMP reconstructs the periodic trajectories with a lower error than ProMP and CNMP, "
        "on the simple and the complex set", "Table 5.1",
        checks=tuple(
            Check(f"{ds}: PEMP < {other}", (_t51("PEMP", ds), _t51(other, ds)), _less)
            for ds in ("simple", "complex") for other in ("CNMP", "ProMP")),
        shown=(("simple PEMP", _t51("PEMP", "simple")), ("CNMP", _t51("CNMP", "simple"))),
        test="tests/test_pemp_effect.py::test_pemp_beats_cnmp_on_held_out_points",
        section=("05a_pemp_from_scratch", "table-5-1"),
    ),
    Claim(
        "pemp_training_loss", "PEMP's training loss falls faster",
        "PEMP's training loss falls faster and lower than CNMP's, even with smaller models",
        "Figure 5.4",
        checks=(
            Check("every seed's PEMP reaches CNMP's final loss",
                  (_k("figure_5_4", "PEMP", "simple", "seeds_reaching_cnmp_final"),),
                  _at_least(1.0)),
            Check("in under half of CNMP's iterations",
                  (_k("figure_5_4", "PEMP", "simple", "iterations_to_cnmp_final_fraction"),),
                  lambda f: f < 0.5),
            Check("the small PEMP reaches it too",
                  (_k("figure_5_4", "PEMP-small", "simple", "seeds_reaching_cnmp_final"),),
                  _at_least(1.0)),
        ),
        shown=(("iterations needed", _k("figure_5_4", "PEMP", "simple",
                                        "iterations_to_cnmp_final_fraction")),),
        test="tests/test_pemp_effect.py::test_pemp_training_loss_falls_below_cnmps",
        section=("05a_pemp_from_scratch", "figure-5-4-training-curves"),
    ),
    Claim(
        "adroit_hammer", "PEMP hammers best in Adroit",
        "PEMP drives the nail deepest; CNMP keeps the grasp but does not swing rhythmically; "
        "ProMP loses the grasp", "Figures 5.5-5.6",
        checks=(
            Check("PEMP drives the nail deeper than CNMP (p < 0.05)",
                  (_ad("PEMP", "nail_max_depth"), _ad("CNMP", "nail_max_depth"),
                   _k(_ADROIT[0], "PEMP vs CNMP", _ADROIT[1], "depth_welch_p")),
                  lambda a, b, p: a > b and p < ALPHA),
            Check("PEMP drives the nail deeper than ProMP (p < 0.05)",
                  (_ad("PEMP", "nail_max_depth"), _ad("ProMP", "nail_max_depth"),
                   _k(_ADROIT[0], "PEMP vs ProMP", _ADROIT[1], "depth_welch_p")),
                  lambda a, b, p: a > b and p < ALPHA),
            Check("ProMP loses the grasp in most rollouts",
                  (_ad("ProMP", "held"),), lambda h: h < 0.5),
            Check("CNMP holds the hammer in most rollouts",
                  (_ad("CNMP", "held"),), lambda h: h > 0.5),
            Check("CNMP misses the rhythm more than PEMP",
                  (_ad("CNMP", "strike_error"), _ad("PEMP", "strike_error")), _more),
        ),
        shown=(("depth PEMP", _ad("PEMP", "nail_max_depth")),
               ("ProMP", _ad("ProMP", "nail_max_depth"))),
        p_value=_k(_ADROIT[0], "PEMP vs ProMP", _ADROIT[1], "depth_welch_p"),
        test="tests/test_adroit_effect.py::"
             "test_pemp_learns_the_swing_that_cnmp_and_the_plain_nll_miss",
        section=("05b_adroit_hammer", "the-thesis-qualitative-failures-checked"),
    ),
    Claim(
        "pemp_wrist3_sim", "PEMP models wrist 3 better (simulation)",
        "PEMP reproduces the periodic wrist turning of the demonstrations better than CNMP",
        "Figures 5.8-5.9",
        checks=(
            Check("held-out wrist-3 error: PEMP < CNMP",
                  (_wrist("ur10_bottle", "ur10_bottle_opening", "PEMP"),
                   _wrist("ur10_bottle", "ur10_bottle_opening", "CNMP")), _less),
            Check("significant over seeds (Welch p < 0.05)",
                  (_k("ur10_bottle", "PEMP vs CNMP", "ur10_bottle_opening", "wrist3_welch_p"),),
                  _significant),
            Check("PEMP's executed plans turn the cap further",
                  (_k("ur10_bottle", "PEMP", "ur10_bottle_opening", "cap_turn_fraction"),
                   _k("ur10_bottle", "CNMP", "ur10_bottle_opening", "cap_turn_fraction")),
                  _more),
        ),
        shown=(("PEMP", _wrist("ur10_bottle", "ur10_bottle_opening", "PEMP")),
               ("CNMP", _wrist("ur10_bottle", "ur10_bottle_opening", "CNMP"))),
        p_value=_k("ur10_bottle", "PEMP vs CNMP", "ur10_bottle_opening", "wrist3_welch_p"),
        test="tests/test_ur10_effect.py::"
             "test_pemp_models_wrist3_better_than_cnmp_in_simulation",
        section=("05c_ur10_bottle", "the-claims"),
    ),
    Claim(
        "pemp_wrist3_real", "PEMP models wrist 3 better on the real robot",
        "PEMP models the rhythmic wrist-3 data of the real recordings better than CNMP",
        "Figures 5.8-5.9, real UR10",
        checks=(
            Check("held-out wrist-3 error: PEMP < CNMP",
                  (_wrist("ur10_real", "ur10_real_bottle_opening", "PEMP"),
                   _wrist("ur10_real", "ur10_real_bottle_opening", "CNMP")), _less),
            Check("significant over recordings (Wilcoxon p < 0.05)",
                  (_k("ur10_real", "PEMP vs CNMP", "ur10_real_bottle_opening",
                      "wrist3_wilcoxon_p"),), _significant),
        ),
        shown=(("PEMP", _wrist("ur10_real", "ur10_real_bottle_opening", "PEMP")),
               ("CNMP", _wrist("ur10_real", "ur10_real_bottle_opening", "CNMP"))),
        p_value=_k("ur10_real", "PEMP vs CNMP", "ur10_real_bottle_opening",
                   "wrist3_wilcoxon_p"),
        test="tests/test_ur10_effect.py::"
             "test_pemp_models_wrist3_better_than_cnmp_on_the_real_recordings",
        section=("05d_ur10_real", "the-claims"),
    ),
]


# -- the table ------------------------------------------------------------------------------
_MARK = {HOLDS: "**holds**", PARTLY: "partly", DOES_NOT: "**does not**", NOT_RUN: "not yet run"}
_PART = {True: "✓", False: "✗", None: "–"}


def _num(value: float) -> str:
    if value == 0:
        return "0"
    if abs(value) < 1e-3:
        return f"{value:.0e}"
    return f"{value:.3g}" if abs(value) < 1000 else f"{value:.0f}"


def _thesis_of(key: Key, targets: Sequence[Target]) -> float | None:
    experiment, method, dataset, metric = key
    target = next((t for t in targets if t.experiment == experiment
                   and t.key == (method, dataset, metric) and not t.is_claim), None)
    return None if target is None else float(target.thesis)


def _shown_cell(verdict: Verdict, targets: Sequence[Target]) -> str:
    out = []
    for label, key in verdict.claim.shown:
        row = verdict.values.get(key)
        text = f"{label} {'–' if row is None else _num(row_value(row))}"
        thesis = _thesis_of(key, targets)
        if thesis is not None:
            text += f" ({_num(thesis)})"
        out.append(text)
    return " vs ".join(out) if len(out) == 2 else "; ".join(out)


def _test_cell(verdict: Verdict) -> str:
    test = "test" if verdict.claim.test else "no test" + ("*" if verdict.claim.test_note else "")
    p = verdict.p
    return test if p is None else f"{test}, p = {_num(p)}"


def _escape(text: str) -> str:
    return text.replace("|", "\\|")


def render_claims(results: Mapping[str, ExperimentResult], claims: Sequence[Claim] = CLAIMS,
                  targets: Sequence[Target] = TARGETS) -> str:
    """The "Claims at a glance" section (MyST Markdown): one row per claim, notes below."""
    check_instance("results", results, Mapping, "a mapping of experiment to ExperimentResult")
    verdicts = [evaluate(c, results) for c in claims]
    counts = {s: sum(v.status == s for v in verdicts) for s in (HOLDS, PARTLY, DOES_NOT, NOT_RUN)}
    lines = [
        "## Claims at a glance", "",
        f"The thesis' main claims, each decided by our numbers when the book is built: "
        f"**{counts[HOLDS]} hold, {counts[PARTLY]} partly, {counts[DOES_NOT]} do not, "
        f"{counts[NOT_RUN]} not yet run** (of {len(verdicts)}). A claim *holds* when every "
        "part of it listed in the notes below holds, *partly* when some do. The numbers are "
        "ours, the thesis' in brackets where it gives one; *test* names an effect test that "
        "checks the claim on a reduced setting, *p* is the claim's significance test.", "",
        ":::{container} lfdbook-claims",  # book/_assets/lfdbook.css keeps this table narrow
        "| # | claim | holds? | deciding numbers | test, p | see |",
        "|---|---|---|---|---|---|",
    ]
    for i, v in enumerate(verdicts, 1):
        c = v.claim
        link = f'<a href="{c.link}">{c.section[0][:3]}</a>'
        lines.append(f"| {i} | {_escape(c.short)} ({c.source}) | {_MARK[v.status]} | "
                     f"{_escape(_shown_cell(v, targets))} | {_test_cell(v)} | {link} |")
    lines += [":::", "", "Notes on the claims:", ""]
    for i, v in enumerate(verdicts, 1):
        c = v.claim
        parts = "; ".join(f"{_PART[ok]} {text}" for text, ok in v.parts)
        test = f"effect test `{c.test}`" if c.test else "no effect test yet"
        if c.test_note:
            test += f" ({c.test_note})"
        p = ""
        if c.p_value is not None:
            p = f"; p from `{c.p_value[0]}` row {c.p_value[1]} / `{c.p_value[3]}`"
        missing = ""
        if v.missing:
            missing = " Missing: " + ", ".join(f"`{k[0]}` {k[1]}/{k[2]}/{k[3]}"
                                               for k in v.missing) + "."
        lines.append(f"{i}. **{c.source}** (`{c.id}`): {c.claim}. Parts: {parts}. {test}{p}."
                     f"{missing}")
    lines.append("")
    return "\n".join(lines)


# -- one figure per number table --------------------------------------------------------------
def _numeric_groups(results, targets) -> dict[str, list[tuple[Target, ResultRow]]]:
    groups: dict[str, list[tuple[Target, ResultRow]]] = {}
    for t in targets:
        if t.is_claim:
            continue
        row = _find(results, (t.experiment, *t.key))
        if row is not None:
            groups.setdefault(t.experiment, []).append((t, row))
    return groups


def figure_line(experiment: str, results: Mapping[str, ExperimentResult],
                targets: Sequence[Target] = TARGETS) -> list[str]:
    """The Markdown image lines of ``experiment``'s figure (none if it has no number)."""
    if experiment not in _numeric_groups(results, [t for t in targets
                                                   if t.experiment == experiment]):
        return []
    return [f"![{experiment}: ours against the thesis]({FIGURE_DIR}/{experiment}.png)", ""]


def _draw(pairs: list[tuple[Target, ResultRow]], title: str):
    """Paired bars, thesis against ours: one panel per metric (per data set if one metric)."""
    from matplotlib.figure import Figure

    by = "metric" if len({t.metric for t, _ in pairs}) > 1 else "dataset"
    panels = list(dict.fromkeys(getattr(t, by) for t, _ in pairs))
    ncols = min(3, len(panels))
    nrows = -(-len(panels) // ncols)
    fig = Figure(figsize=(3.3 * ncols, 2.4 * nrows + 0.5), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for ax, panel in zip(axes, panels, strict=False):
        group = [(t, r) for t, r in pairs if getattr(t, by) == panel]
        x = list(range(len(group)))
        several = len({t.dataset for t, _ in group}) > 1
        labels = [f"{t.method}\n{t.dataset}" if several else t.method for t, _ in group]
        ax.bar([i - 0.2 for i in x], [float(t.thesis) for t, _ in group], 0.4,
               yerr=[t.thesis_std or 0 for t, _ in group], color="0.7", label="thesis",
               capsize=2)
        ax.bar([i + 0.2 for i in x], [row_value(r) for _, r in group], 0.4,
               yerr=[r.std for _, r in group], color="tab:blue", label="ours", capsize=2)
        tilt = len(group) > 3
        ax.set_xticks(x, labels, rotation=35 if tilt else 0, ha="right" if tilt else "center",
                      fontsize=7)
        ax.set_title(panel if by == "metric" else f"{panel} ({group[0][0].metric})", fontsize=8)
        ax.tick_params(axis="y", labelsize=7)
    for ax in axes[len(panels):]:
        ax.set_visible(False)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"{title}: thesis (grey) and ours (blue)", fontsize=9)
    return fig


def write_report_figures(results: Mapping[str, ExperimentResult], out_dir: str | Path,
                         targets: Sequence[Target] = TARGETS) -> list[Path]:
    """Draw ``<out_dir>/<experiment>.png`` for every experiment with a numeric target.

    A file is rewritten only when its bytes change (so an unchanged report does not make the
    book rebuild its page); figures of experiments that no longer qualify are removed.
    """
    import io

    check_instance("results", results, Mapping, "a mapping of experiment to ExperimentResult")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    groups = _numeric_groups(results, targets)
    for experiment, pairs in groups.items():
        buf = io.BytesIO()
        _draw(pairs, pairs[0][0].source).savefig(buf, format="png", dpi=90,
                                                 metadata={"Software": None})
        path = out_dir / f"{experiment}.png"
        if not path.exists() or path.read_bytes() != buf.getvalue():
            path.write_bytes(buf.getvalue())
        written.append(path)
    for stale in out_dir.glob("*.png"):
        if stale.stem not in groups:
            stale.unlink()
    return written
