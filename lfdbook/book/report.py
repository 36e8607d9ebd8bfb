"""The reproduction report: every thesis target beside our number, generated from ``results/``.

``python -m lfdbook.book.report [results_dir]`` prints the Markdown page the book includes.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

from lfdbook.book import claims, robustness
from lfdbook.book.targets import TARGETS, Target
from lfdbook.paths import RESULTS_DIR
from lfdbook.results import ExperimentResult, ResultRow

NOT_YET = "no result yet"
MATCHES = "matches"
DIFFERS = "differs"
CLAIM_HOLDS = "holds"
CLAIM_FAILS = "not reproduced"
NOT_COMPARABLE = "not comparable"

#: How a cell names a statistic that is not a mean (``value``: the plain number).
STATISTIC_LABELS = {"mean": "", "value": "", "median": "median ", "total": "total ",
                    "count": "count ", "rate": "rate ", "max": "max ", "min": "min ",
                    "bound": "≤ ", "ratio": "ratio ", "p_value": "p = ",
                    "test_statistic": "stat. ", "parameter": "set to ", "claim": ""}
#: What the ``n`` of a row counts, by its ``spread_kind``.
SPREAD_UNITS = {"std_over_seeds": "seeds", "std_over_tests": "tests",
                "std_over_samples": "samples"}


# Chapter 6 studies (no thesis target): experiment -> (title, notebook, the question asked).
BEYOND = {
    "beyond_pe_cnep": (
        "PE-CNEP: several modes of a periodic skill", "06a_pe_cnep",
        "Does a CNEP with the positional-encoding phase (or the linear and angular phase "
        "together, thesis Section 6.3) model periodic skills with several modes better than "
        "CNMP, PEMP and a linear-phase CNEP?"),
    "beyond_global_cnep": (
        "CNEP as the global navigation planner", "06b_global_cnep",
        "Does a global CNEP avoid the averaged, through-the-pedestrian plans of the global "
        "CNP when demonstrations pass on either side (thesis Section 6.2)?"),
    "beyond_local_velocity": (
        "A local controller that sees pedestrian velocities", "06c_local_velocity",
        "Does adding the velocity of the nearest pedestrian (relative to the robot's, or the "
        "pedestrian's own) to the local CNP's task parameters (the limitation of thesis "
        "Section 3.4) make it safer around moving people?"),
    "beyond_expert_count": (
        "How many experts?", "06d_expert_count",
        "Can the number of experts be read from the gate of a CNEP with too many experts, "
        "and pruned to the number of modes without losing accuracy (thesis Section 4.5)?"),
    "beyond_coefficient_search": (
        "CNEP's loss coefficients, searched again", "06e_coefficient_search",
        "Do the loss coefficients an Optuna search finds on the validation via-point tests of "
        "the multimodal set beat the author's (16.81, 10.672, 7.553, thesis Section 4.3.2) on "
        "its test set?"),
}


@dataclass(frozen=True)
class ReportRow:
    target: Target
    ours: ResultRow | None
    profile: str | None
    status: str

    @property
    def difference(self) -> float | None:
        if self.ours is None or self.target.is_claim or self.status == NOT_COMPARABLE:
            return None
        return self.ours.mean - float(self.target.thesis)


def status_of(target: Target, ours: ResultRow | None) -> str:
    """Compare one result row with its target (see :class:`lfdbook.book.targets.Target`):
    only a row whose ``statistic`` is the target's :attr:`~Target.expected_statistic` is
    compared (a per-test mean is not a total over the tests)."""
    if ours is None:
        return NOT_YET
    if ours.statistic != target.expected_statistic:
        return NOT_COMPARABLE
    if target.is_claim:
        return CLAIM_HOLDS if ours.mean >= 0.5 else CLAIM_FAILS
    thesis = float(target.thesis)
    tol = max(target.rel_tol * abs(thesis), target.abs_tol)
    return MATCHES if abs(ours.mean - thesis) <= tol else DIFFERS


def load_results(results_dir: str | Path) -> dict[str, ExperimentResult]:
    """Every ``results/*.json`` keyed by experiment; a malformed file raises with its name."""
    out = {}
    for path in sorted(Path(results_dir).glob("*.json")):
        if path.name == robustness.ROBUSTNESS_PATH.name:
            continue  # the seed-robustness record, not an experiment (see robustness_section)
        result = ExperimentResult.load(path)
        if result.experiment != path.stem:
            raise ValueError(f"{path}: experiment {result.experiment!r} does not match file name")
        out[result.experiment] = result
    return out


def compare(results: dict[str, ExperimentResult], targets=TARGETS) -> list[ReportRow]:
    """One :class:`ReportRow` per target, in the order of ``targets``."""
    rows = []
    for target in targets:
        result = results.get(target.experiment)
        ours = None
        if result is not None:
            ours = next((r for r in result.rows
                         if (r.method, r.dataset, r.metric) == target.key), None)
        rows.append(ReportRow(target, ours, result.profile if result else None,
                              status_of(target, ours)))
    return rows


def _fmt(value: float | None, std: float | None = None) -> str:
    if value is None:
        return "–"
    text = f"{value:.3g}" if abs(value) < 1000 else f"{value:.0f}"
    return text + (f" ± {std:.2g}" if std else "")


def spread_label(row: ResultRow) -> str:
    """What a row's ± is, in words: "std over 3 seeds", "IQR over 60", "" for none (or one)."""
    kind = row.spread_kind
    if kind == "none" or row.n == 1:
        return ""
    if kind == "iqr":
        return f"IQR over {row.n}"
    if kind == "ci95_halfwidth":
        return "95 % CI"
    return f"std over {row.n} {SPREAD_UNITS[kind]}"


def format_row(row: ResultRow, head: str = "") -> str:
    """One row's number as a cell: its statistic when not a mean (``median 8.3``, ``total 17``,
    ``p = 0.003``), ``± std`` and what the ± is, unless the column head ``head`` says it
    already (a head without the count, "std over seeds", leaves the cell its ``n``)."""
    if row.statistic == "claim":
        return "yes" if row.mean >= 0.5 else "no"
    text = STATISTIC_LABELS[row.statistic] + _fmt(row.mean)
    if row.spread_kind == "iqr":
        return text + f" (IQR {row.std:.2g}, n={row.n})"
    if row.std:
        text += f" ± {row.std:.2g}"
    label = spread_label(row)
    if label and label == head:
        return text
    if label and head != _generic(row):
        return text + f" ({label})"
    if row.statistic == "total":
        return text + f" over {row.n} tests"
    if row.n == 1:
        return text + (" (one run)" if head else "")
    return text + f" (n={row.n})"


def _generic(row: ResultRow) -> str:
    """A row's spread without its count: "std over seeds"."""
    unit = SPREAD_UNITS.get(row.spread_kind)
    return f"std over {unit}" if unit else ""


def _thesis_cell(t: Target) -> str:
    if t.is_claim:
        return t.thesis
    label = "" if t.statistic == "mean" else STATISTIC_LABELS[t.statistic]
    return label + _fmt(float(t.thesis), t.thesis_std)


def _uniform(labels) -> str | None:
    labels = set(labels)
    return labels.pop() if len(labels) == 1 else None


def _target_table(group: list[ReportRow]) -> list[str]:
    """The table of one thesis table or figure: both ± columns say what their spread is."""
    numeric = [r for r in group if not r.target.is_claim]
    thesis_over = _uniform(r.target.thesis_spread for r in numeric)
    if not numeric:
        thesis_head = "thesis"
    elif thesis_over == "tests":
        thesis_head = "thesis ± over tests"
    else:
        thesis_head = "thesis (± as printed)" if any(
            r.target.thesis_std for r in numeric) else "thesis"
    ours_rows = [r.ours for r in numeric if r.ours is not None]
    spread_rows = [o for o in ours_rows if spread_label(o)]
    ours_over = (_uniform(spread_label(o) for o in spread_rows)
                 or _uniform(_generic(o) for o in spread_rows) or "") if spread_rows else ""
    ours_head = f"ours ± {ours_over}" if ours_over else "ours"
    with_tests = thesis_over == "tests" or any(o.test_std is not None for o in ours_rows)
    head = ["method", "dataset · metric", thesis_head, ours_head]
    if with_tests:
        head.append("ours ± over tests")
    head += ["Δ", "status"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    missing_tests = False
    for r in group:
        t = r.target
        ours = "–" if r.ours is None else format_row(r.ours, ours_over)
        cells = [t.method, f"{t.dataset} · `{t.metric}`", _thesis_cell(t), ours]
        if with_tests:
            if r.ours is None or r.ours.test_std is None:
                cells.append("–")
                missing_tests |= r.ours is not None and not t.is_claim
            else:
                cells.append(f"{_fmt(r.ours.mean)} ± {r.ours.test_std:.2g}")
        cells += ["–" if r.difference is None else f"{r.difference:+.3g}", r.status]
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    if missing_tests:
        lines += ["Our spread over the test queries (the thesis' ±) is not in this results "
                  "file yet: its next `full` run writes it.", ""]
    for t in {r.target.key: r.target for r in group
              if r.target.ours_statistic not in (None, r.target.statistic)}.values():
        lines += [f"{t.method} `{t.metric}`: the thesis' {t.statistic} of its one run beside our "
                  f"{t.ours_statistic} of that {t.statistic} over the seeds' runs.", ""]
    if any(r.status == NOT_COMPARABLE for r in group):
        lines += ["*not comparable*: our row is another statistic than the thesis' number "
                  "(e.g. a per-test mean beside a total over the tests).", ""]
    return lines


def _rows_table(rows) -> list[str]:
    """Rows without a thesis number: each cell says its statistic and spread."""
    lines = ["| method | dataset · metric | ours |", "|---|---|---|"]
    lines += [f"| {r.method} | {r.dataset} · `{r.metric}` | {format_row(r)} |" for r in rows]
    return lines


def render_markdown(results: dict[str, ExperimentResult], targets=TARGETS,
                    seed_runs: list[robustness.SeedRun] | None = None,
                    seed_fingerprints: dict[str, str] | None = None) -> str:
    """The report page (MyST Markdown); ``seed_runs`` (``results/robustness.json``) add the
    seed-robustness table at its end, marking runs whose fingerprint differs from the
    notebook's in ``seed_fingerprints``."""
    rows = compare(results, targets)
    n_done = sum(r.status != NOT_YET for r in rows)
    lines = [
        "# Reproduction report",
        "",
        "Every number and claim of the thesis that this book sets out to reproduce, beside ours.",
        "The page is generated from `results/*.json` by `lfdbook.book.report` each time the",
        "book is built; a result file is written only by the notebook code that measured it",
        "(`full` profile unless the *profile* column says otherwise).",
        "",
        claims.render_claims(results),  # claims at a glance (lfdbook.book.claims)
        "## The numbers",
        "",
        f"**{n_done} of {len(rows)} targets have a result so far.**",
        "",
        "*Status*: **matches** when |ours − thesis| ≤ max(25 % of the thesis value, a small",
        "absolute tolerance for values near zero or counts); **differs** otherwise; claims are",
        "marked by whether our run supports them. A difference is not automatically a failure:",
        "the thesis' metrics are not always what their labels say (each chapter explains), and",
        "the chapter notebooks compare the *pattern* across methods as well.",
        "",
        "*Reading the ±*: each column head says what its ± is. The thesis' ± in Tables 4.1-4.3",
        "and 5.1 is the standard deviation over the test queries; ours is usually the standard",
        "deviation over training seeds, and *ours ± over tests* sets our spread over the test",
        "queries beside the thesis'. A number that is not a mean names its statistic (`median`,",
        "`total`, `rate`, `p =` ...); a row is compared only with a thesis number of the same",
        "statistic, else it is marked **not comparable**.",
        "",
    ]
    by_exp: dict[str, list[ReportRow]] = {}
    for row in rows:
        by_exp.setdefault(row.target.experiment, []).append(row)
    for experiment, group in by_exp.items():
        source = group[0].target.source
        result = results.get(experiment)
        lines += [f"## {source} (`{experiment}`)", ""]
        lines += claims.figure_line(experiment, results, targets)  # ours vs thesis figure
        if result is not None:
            lines += [
                f"Profile `{result.profile}`, seeds {result.seeds}, wall time "
                f"{result.wall_time_s:.0f} s, produced by `{result.command}` on "
                f"{result.created}.", "",
            ]
        lines += _target_table(group)
        if result is not None:
            targeted = {r.target.key for r in group}
            others = [r for r in result.rows if (r.method, r.dataset, r.metric) not in targeted]
            if others:
                lines += ["Further rows of this experiment (no thesis number):", ""]
                lines += _rows_table(others)
                lines.append("")
    beyond = [name for name in BEYOND if name in results]
    if beyond:
        lines += [
            "## Beyond the thesis (Chapter 6)", "",
            "Studies of the directions the thesis leaves open. The thesis has no numbers for",
            "them: each compares our extension with the thesis' own model on one protocol, and",
            "the notebook named below states whether the idea helped. A row `helped` of a method",
            "is 1 when the study's main significance test favours it at p < 0.05.", "",
        ]
        for name in beyond:
            res, (title, notebook, question) = results[name], BEYOND[name]
            verdicts = [f"{r.method} **{'helped' if r.mean >= 0.5 else 'did not help'}**"
                        for r in res.rows if r.metric == "helped"]
            verdict = f" Verdict: {'; '.join(verdicts)}." if verdicts else ""
            lines += [
                f"### {title} (`{name}`, notebook `{notebook}`)", "",
                f"{question}{verdict}", "",
                f"Profile `{res.profile}`, seeds {res.seeds}, wall time {res.wall_time_s:.0f} s "
                f"(trainings loaded from the cache are not counted), produced by "
                f"`{res.command}` on {res.created}.", "",
            ]
            lines += _rows_table([r for r in res.rows if r.metric != "helped"])
            lines.append("")
    extra = sorted(set(results) - {t.experiment for t in targets} - set(BEYOND))
    if extra:
        lines += ["## Further results (no thesis target)", ""]
        for name in extra:
            lines += [f"### `{name}`", ""]
            lines += _rows_table(results[name].rows)
            lines.append("")
    if seed_runs:
        lines += ["", robustness.render_markdown(seed_runs, seed_fingerprints)]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    results_dir = Path(argv[0]) if argv else RESULTS_DIR
    runs = robustness.load_robustness(results_dir / robustness.ROBUSTNESS_PATH.name)
    print(render_markdown(load_results(results_dir), seed_runs=runs))
    return 0


if __name__ == "__main__":
    sys.exit(main())
