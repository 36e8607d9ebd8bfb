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

NOT_YET = "not yet reproduced"
MATCHES = "matches"
DIFFERS = "differs"
CLAIM_HOLDS = "claim holds"
CLAIM_FAILS = "claim not reproduced"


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
        if self.ours is None or self.target.is_claim:
            return None
        return self.ours.mean - float(self.target.thesis)


def status_of(target: Target, ours: ResultRow | None) -> str:
    """Compare one result row with its target (see :class:`lfdbook.book.targets.Target`)."""
    if ours is None:
        return NOT_YET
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


def render_markdown(results: dict[str, ExperimentResult], targets=TARGETS,
                    seed_runs: list[robustness.SeedRun] | None = None) -> str:
    """The report page (MyST Markdown); ``seed_runs`` (``results/robustness.json``) add the
    seed-robustness table at its end."""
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
        lines += [
            "| method | dataset | metric | thesis | ours | difference | status |",
            "|---|---|---|---|---|---|---|",
        ]
        for r in group:
            t = r.target
            thesis = t.thesis if t.is_claim else _fmt(float(t.thesis), t.thesis_std)
            ours = "–" if r.ours is None else (
                ("yes" if r.ours.mean >= 0.5 else "no") if t.is_claim
                else _fmt(r.ours.mean, r.ours.std) + f" (n={r.ours.n})")
            diff = "–" if r.difference is None else f"{r.difference:+.3g}"
            lines.append(f"| {t.method} | {t.dataset} | `{t.metric}` | {thesis} | {ours} | "
                         f"{diff} | {r.status} |")
        lines.append("")
        if result is not None:
            targeted = {r.target.key for r in group}
            others = [r for r in result.rows if (r.method, r.dataset, r.metric) not in targeted]
            if others:
                lines += ["Further rows of this experiment (no thesis number):", "",
                          "| method | dataset | metric | ours |", "|---|---|---|---|"]
                lines += [f"| {r.method} | {r.dataset} | `{r.metric}` | "
                          f"{_fmt(r.mean, r.std)} (n={r.n}) |" for r in others]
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
                "| method | dataset | metric | ours |", "|---|---|---|---|",
            ]
            lines += [f"| {r.method} | {r.dataset} | `{r.metric}` | {_fmt(r.mean, r.std)} "
                      f"(n={r.n}) |" for r in res.rows if r.metric != "helped"]
            lines.append("")
    extra = sorted(set(results) - {t.experiment for t in targets} - set(BEYOND))
    if extra:
        lines += ["## Further results (no thesis target)", ""]
        for name in extra:
            res = results[name]
            lines += [f"### `{name}`", "", "| method | dataset | metric | ours |",
                      "|---|---|---|---|"]
            lines += [f"| {r.method} | {r.dataset} | `{r.metric}` | {_fmt(r.mean, r.std)} |"
                      for r in res.rows]
            lines.append("")
    if seed_runs:
        lines += ["", robustness.render_markdown(seed_runs)]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    results_dir = Path(argv[0]) if argv else RESULTS_DIR
    runs = robustness.load_robustness(results_dir / robustness.ROBUSTNESS_PATH.name)
    print(render_markdown(load_results(results_dir), seed_runs=runs))
    return 0


if __name__ == "__main__":
    sys.exit(main())
