"""The results schema: what every experiment writes to ``results/<experiment>.json``.

One file per thesis table or figure, written by the code that produced the numbers::

    {
      "schema": "lfdbook.results/2",
      "experiment": "table_4_1",            # the key the report matches targets on
      "profile": "full",                    # smoke | quick | full
      "seeds": [0, 1, 2],
      "rows": [                             # one row per (method, dataset, metric)
        {"method": "CNEP", "dataset": "bimodal", "metric": "nearest_demo_mad",
         "mean": 0.013, "std": 0.004, "n": 3,
         "statistic": "mean", "spread_kind": "std_over_seeds", "test_std": 0.013}
      ],
      "versions": {"python": "3.11.7", "torch": "2.13.0+cpu", ...},
      "wall_time_s": 812.4,
      "command": "make reproduce NOTEBOOKS=04b_cnep_benchmarks",   # a note for the reader
      "created": "2026-12-13T21:40:00+00:00",
      "provenance": {                       # which code made the numbers (see provenance())
        "commit": "b56fd26...", "dirty": false,
        "package_digest": "<sha256 over lfdbook/**/*.py>",
        "notebook": "04b_cnep_benchmarks.py", "parameters": {"PROFILE": "full"},
        "argv": ["python", "-m", "lfdbook.book.harness", "execute", "--profile", "full"]
      }
    }

Every row says what its number is.  ``mean`` holds the row's value (the field keeps its
historical name; :attr:`ResultRow.value` reads it) and ``statistic`` says which statistic it is,
one of :data:`STATISTICS`:

``mean``
    the arithmetic mean over the ``n`` repetitions (training seeds, tests or episodes).
``median``
    the median over the ``n`` repetitions.
``total``
    the sum over the ``n`` tests (e.g. the collisions or zone intrusions of 50 tests).
``count``
    a number of items (seeds, trials) with some property, out of ``n`` considered.
``rate``
    the fraction of the ``n`` items with some property, in [0, 1].
``max`` / ``min``
    the worst (or best) case over the ``n`` repetitions.
``bound``
    an upper bound of a quantity the measurement resolves only coarsely (e.g. a latency known
    to the control step).
``ratio``
    a quotient of two statistics (e.g. of two methods' mean errors).
``p_value``
    a significance test's p-value, in [0, 1]; ``n`` is the number of pairs or samples tested.
``test_statistic``
    a test's statistic or a rank correlation (Wilcoxon's W, Spearman's rho).
``claim``
    a verdict: 1.0 when our run supports the statement (a thesis claim, ``metric="claim"``, or
    a Chapter 6 study's ``helped``), else 0.0.
``parameter``
    a setting of the experiment (a threshold, a tolerance, a searched coefficient).
``value``
    one measured number without repetitions (a parameter count, one run's wall time).

``std`` is the spread that ``spread_kind`` names, one of :data:`SPREAD_KINDS`:

``std_over_seeds``
    the sample standard deviation (ddof 1) of the per-seed values over ``n`` seeds.
``std_over_tests``
    the sample standard deviation (ddof 1) over the ``n`` tests or episodes (of one run, or
    pooled over the runs of several seeds: ``n`` then counts them all).
``std_over_samples``
    the sample standard deviation over ``n`` data points (e.g. the rows of a data set).
``iqr``
    the interquartile range over the ``n`` repetitions (the spread of a median).
``ci95_halfwidth``
    the half-width of a 95 % confidence interval of the statistic.
``none``
    no spread (``std`` must be 0); a row whose ``spread_kind`` is left out gets ``none`` when
    ``std`` is 0 and is refused otherwise.

``test_std`` (optional, ``None`` when not computed) is the spread over the test queries: the
population standard deviation over the tests of the per-test errors averaged over seeds.  It is
what the thesis' "±" is in Tables 4.1-4.3 and 5.1, so the report sets it beside the thesis' ±.

``command`` is the human note of how to reproduce the file; ``provenance`` is recorded
automatically.  Files written before provenance was recorded lack it and still load
(``provenance`` is then ``None``).  Files of version 1 (rows without ``statistic``) are refused.
"""

from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import sys
from dataclasses import KW_ONLY, asdict, dataclass, field
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path

from lfdbook.jsonfile import read_versioned, write_versioned
from lfdbook.paths import REPO_ROOT
from lfdbook.profiles import get_profile
from lfdbook.seeding import check_seed
from lfdbook.sources import package_digest

__all__ = [
    "COMMAND_ENV", "NOTEBOOK_ENV", "PARAMETERS_ENV", "RESULTS_FORMAT", "RESULTS_VERSION", "SCHEMA",
    "SPREAD_KINDS", "STATISTICS", "TRACKED_PACKAGES", "ExperimentResult", "ResultRow", "git_state",
    "package_versions", "provenance",
]

#: Environment variables through which the harness tells a notebook's kernel how it was run:
#: the papermill parameters (JSON object), the harness' own command line (JSON list) and the
#: notebook's file name.
PARAMETERS_ENV = "LFDBOOK_PARAMETERS"
COMMAND_ENV = "LFDBOOK_COMMAND"
NOTEBOOK_ENV = "LFDBOOK_NOTEBOOK"

#: The format name of a results file; its header is ``"schema": SCHEMA``.
RESULTS_FORMAT = "lfdbook.results"
#: The version of the results format.
RESULTS_VERSION = 2
SCHEMA = f"{RESULTS_FORMAT}/{RESULTS_VERSION}"

#: What a row's number is (see the module docstring).
STATISTICS = ("mean", "median", "total", "count", "rate", "max", "min", "bound", "ratio",
              "p_value", "test_statistic", "claim", "parameter", "value")
#: What a row's ``std`` is (see the module docstring).
SPREAD_KINDS = ("std_over_seeds", "std_over_tests", "std_over_samples", "iqr",
                "ci95_halfwidth", "none")

#: Packages whose versions every result records (those installed).
TRACKED_PACKAGES = (
    "numpy", "scipy", "torch", "mujoco", "gymnasium", "gymnasium-robotics",
    "movement-primitives", "gmr", "lfdbook",
)


def _mean_std(method, dataset, metric, values) -> tuple[float, float, int]:
    """Mean, sample std (0 for one value) and count of ``values``."""
    values = [float(v) for v in values]
    if not values:
        raise ValueError(f"no values for {method}/{dataset}/{metric}")
    mean = math.fsum(values) / len(values)
    std = (math.sqrt(math.fsum((v - mean) ** 2 for v in values) / (len(values) - 1))
           if len(values) > 1 else 0.0)
    return mean, std, len(values)


@dataclass(frozen=True)
class ResultRow:
    """One measured number: its ``statistic`` over ``n`` repetitions, ``mean`` (the value), and
    ``std``, the spread ``spread_kind`` names; ``test_std`` is the spread over test queries."""

    method: str
    dataset: str
    metric: str
    mean: float
    std: float = 0.0
    n: int = 1
    _: KW_ONLY
    statistic: str
    spread_kind: str | None = None
    test_std: float | None = None

    def __post_init__(self):
        for name in ("method", "dataset", "metric"):
            value = getattr(self, name)
            if not isinstance(value, str) or not value:
                raise TypeError(f"ResultRow.{name} must be a non-empty string, got {value!r}")
        where = f"({self.method}/{self.dataset}/{self.metric})"
        for name in ("mean", "std", "test_std"):
            value = getattr(self, name)
            if name == "test_std" and value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise TypeError(f"ResultRow.{name} must be a number, got {value!r} {where}")
            if not math.isfinite(value):
                raise ValueError(f"ResultRow.{name} must be finite, got {value!r} {where}")
        if self.std < 0 or (self.test_std is not None and self.test_std < 0):
            raise ValueError(f"ResultRow.std and test_std must be >= 0, got {self.std}, "
                             f"{self.test_std} {where}")
        if isinstance(self.n, bool) or not isinstance(self.n, int) or self.n < 1:
            raise ValueError(f"ResultRow.n must be a positive integer, got {self.n!r} {where}")
        if self.statistic not in STATISTICS:
            raise ValueError(f"ResultRow.statistic must be one of {STATISTICS}, got "
                             f"{self.statistic!r} {where}")
        if self.spread_kind is None:
            if self.std != 0:
                raise ValueError(f"ResultRow.spread_kind must say what std={self.std} is, one "
                                 f"of {SPREAD_KINDS} {where}")
            object.__setattr__(self, "spread_kind", "none")
        if self.spread_kind not in SPREAD_KINDS:
            raise ValueError(f"ResultRow.spread_kind must be one of {SPREAD_KINDS}, got "
                             f"{self.spread_kind!r} {where}")
        if self.spread_kind == "none" and self.std != 0:
            raise ValueError(f"ResultRow.spread_kind 'none' needs std == 0, got {self.std} "
                             f"{where}")
        if self.statistic in ("rate", "p_value") and not 0 <= self.mean <= 1:
            raise ValueError(f"a {self.statistic} lies in [0, 1], got {self.mean} {where}")
        if self.statistic == "claim" and self.mean not in (0.0, 1.0):
            raise ValueError(f"a claim row holds 1.0 or 0.0, got {self.mean} {where}")
        if self.statistic == "count" and (self.mean < 0 or self.mean != int(self.mean)):
            raise ValueError(f"a count is a non-negative integer, got {self.mean} {where}")

    @property
    def value(self) -> float:
        """The row's number (stored as ``mean`` whatever its ``statistic``)."""
        return self.mean

    @classmethod
    def over_seeds(cls, method: str, dataset: str, metric: str, values, *,
                   test_std: float | None = None) -> ResultRow:
        """The row of one number per seed: their mean, sample std (0 for one) and count
        (``statistic="mean"``, ``spread_kind="std_over_seeds"``); ``test_std`` is passed on."""
        mean, std, n = _mean_std(method, dataset, metric, values)
        return cls(method, dataset, metric, mean, std, n, statistic="mean",
                   spread_kind="std_over_seeds", test_std=test_std)

    @classmethod
    def over_tests(cls, method: str, dataset: str, metric: str, values) -> ResultRow:
        """The row of one number per test (or episode): their mean, sample std and count
        (``statistic="mean"``, ``spread_kind="std_over_tests"``)."""
        mean, std, n = _mean_std(method, dataset, metric, values)
        return cls(method, dataset, metric, mean, std, n, statistic="mean",
                   spread_kind="std_over_tests")

    @classmethod
    def single(cls, method: str, dataset: str, metric: str, value, *, statistic: str = "value",
               n: int = 1) -> ResultRow:
        """A row of one number without a spread (a p-value, a verdict, a parameter ...)."""
        return cls(method, dataset, metric, float(value), 0.0, n, statistic=statistic,
                   spread_kind="none")


@dataclass
class ExperimentResult:
    """All rows of one experiment plus how they were produced."""

    experiment: str
    profile: str
    seeds: list[int]
    rows: list[ResultRow]
    wall_time_s: float
    command: str
    versions: dict[str, str] = field(default_factory=lambda: package_versions())
    created: str = field(default_factory=lambda: datetime.now(UTC).isoformat(timespec="seconds"))
    schema: str = SCHEMA
    provenance: dict | None = field(default_factory=lambda: provenance())

    def __post_init__(self):
        if not isinstance(self.experiment, str) or not self.experiment.isidentifier():
            raise ValueError(
                f"experiment must be an identifier such as 'table_4_1', got {self.experiment!r}"
            )
        get_profile(self.profile)
        if not isinstance(self.seeds, list | tuple) or not self.seeds:
            raise ValueError("seeds must be a non-empty list of integers")
        self.seeds = [check_seed(s) for s in self.seeds]
        rows = []
        for i, r in enumerate(self.rows):
            if not isinstance(r, ResultRow):
                if not isinstance(r, dict):
                    raise TypeError(f"{self.experiment}: rows[{i}] must be a ResultRow or dict, "
                                    f"got {type(r).__name__}")
                for key in ("statistic", "spread_kind"):
                    if key not in r:
                        raise ValueError(
                            f"{self.experiment}: rows[{i}] ({r.get('method')}/"
                            f"{r.get('dataset')}/{r.get('metric')}) has no {key!r}: every row "
                            f"of schema {SCHEMA} says what statistic it is and what its spread is")
                r = ResultRow(**r)
            rows.append(r)
        self.rows = rows
        if not self.rows:
            raise ValueError(f"{self.experiment}: an experiment result needs at least one row")
        keys = [(r.method, r.dataset, r.metric) for r in self.rows]
        dupes = {k for k in keys if keys.count(k) > 1}
        if dupes:
            raise ValueError(f"{self.experiment}: duplicate rows for {sorted(dupes)}")
        if not math.isfinite(self.wall_time_s) or self.wall_time_s < 0:
            raise ValueError(f"wall_time_s must be a non-negative number, got {self.wall_time_s}")
        if not isinstance(self.command, str) or not self.command:
            raise ValueError("command must say how the result was produced")
        if self.schema != SCHEMA:
            raise ValueError(f"unsupported results schema {self.schema!r}, expected {SCHEMA!r}")
        if self.provenance is not None and not isinstance(self.provenance, dict):
            raise TypeError(f"provenance must be a dict or None, got {self.provenance!r}")

    def to_dict(self) -> dict:
        d = asdict(self)
        return {"schema": d.pop("schema"), **d}

    def save(self, directory: str | Path) -> Path:
        """Write ``<directory>/<experiment>.json`` and return its path."""
        body = self.to_dict()
        del body["schema"]  # written by write_versioned, first
        return write_versioned(Path(directory) / f"{self.experiment}.json", RESULTS_FORMAT,
                               RESULTS_VERSION, body, key="schema", version_key=None, indent=2)

    @classmethod
    def load(cls, path: str | Path) -> ExperimentResult:
        """Read and validate a results file; errors name the file and the problem."""
        path = Path(path)
        data = read_versioned(path, RESULTS_FORMAT, RESULTS_VERSION, key="schema",
                              version_key=None)
        expected = {f for f in cls.__dataclass_fields__} - {"schema"}
        data.setdefault("provenance", None)  # written before provenance was recorded
        missing, unknown = expected - data.keys(), data.keys() - expected
        if missing or unknown:
            raise ValueError(
                f"{path}: fields missing {sorted(missing)} / unknown {sorted(unknown)}"
            )
        try:
            return cls(**data)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{path}: {exc}") from None


def package_versions(packages=TRACKED_PACKAGES) -> dict[str, str]:
    """Python and installed package versions, for the record."""
    versions = {"python": platform.python_version()}
    for name in packages:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    return versions


def git_state(root: str | Path = REPO_ROOT) -> tuple[str | None, bool | None]:
    """The commit checked out at ``root`` and whether the tree differs from it (untracked files
    that git does not ignore count); ``(None, None)`` outside a git checkout or without git."""
    try:
        run = dict(cwd=root, capture_output=True, text=True, check=True, timeout=30)
        commit = subprocess.run(["git", "rev-parse", "HEAD"], **run).stdout.strip()
        status = subprocess.run(["git", "status", "--porcelain"], **run).stdout
    except (OSError, subprocess.SubprocessError):
        return None, None
    return commit or None, bool(status.strip())


def _json_env(name: str):
    raw = os.environ.get(name)
    if not raw:
        return None
    try:
        return json.loads(raw)
    except json.JSONDecodeError:
        return raw


def provenance(root: str | Path = REPO_ROOT) -> dict:
    """Which code made a result: the git commit and dirty flag of ``root``, a digest of the
    package source (:func:`lfdbook.sources.package_digest`), and how it was run.

    Inside a notebook executed by the harness, ``parameters`` are the papermill parameters and
    ``argv`` the harness' command line (passed through :data:`PARAMETERS_ENV`,
    :data:`COMMAND_ENV` and :data:`NOTEBOOK_ENV`); elsewhere ``argv`` is ``sys.argv``.
    """
    commit, dirty = git_state(root)
    argv = _json_env(COMMAND_ENV)
    return {
        "commit": commit,
        "dirty": dirty,
        "package_digest": package_digest(root),
        "notebook": os.environ.get(NOTEBOOK_ENV) or None,
        "parameters": _json_env(PARAMETERS_ENV),
        "argv": argv if argv is not None else list(sys.argv),
    }
