"""The data sets and saved via-point tests of Chapter 4's synthetic benchmarks (Section 4.4.3).

Tables 4.1-4.3 score every model on the same protocol: 50 conditioning pairs per data set, each
an intermediate point where the modes come close plus the end point, read off a training
demonstration; the score is the deviation from the training demonstration nearest to the pair
(:func:`lfdbook.evaluation.protocols.evaluate_via_point_tests`).  This module fixes everything that
protocol depends on, so that every notebook, benchmark and test uses the same numbers:

* :data:`CNEP_DATASETS`: the six data sets by name, each with a fixed data seed,
* :func:`cnep_dataset`: the seeded training / validation split (one fifth for validation,
  stratified by mode: 24 / 6 unimodal, 128 / 32 bimodal, 104 / 24 for 4 modes),
* :func:`make_tests`: the 50 tests, from :func:`lfdbook.evaluation.protocols.via_point_tests` on the
  training demonstrations of a pair of modes that come close, under a fixed test seed,
* :func:`save_tests` / :func:`load_tests`: the JSON files in ``data/cnep/`` and
  :func:`tests_for`, which reads them; :func:`check_saved_tests` regenerates a file's tests
  and fails if the saved ones differ, so the data cannot drift unnoticed.

=============  ================================================  ============================
name           data                                              thesis
=============  ================================================  ============================
``unimodal``   ProMP toy, 30 trajectories of 100 steps           Table 4.1, 4.2
``bimodal``    two sinusoids, 2 x 80 trajectories of 200 steps   Table 4.1, 4.2
``multimodal`` first 4 multimodal modes, 4 x 32 of 200 steps     Table 4.1, 4.2 (4 modes)
``modes_2``    first 2 multimodal modes, 2 x 32 of 200 steps     Table 4.3
``modes_4``    the same set as ``multimodal``                    Table 4.3
``modes_6``    all 6 multimodal modes, 6 x 32 of 200 steps       Table 4.3
=============  ================================================  ============================

The formulas are in :mod:`lfdbook.data.synthetic`.  The unimodal set has one mode, so "where the
modes come close" is undefined; its intermediate point is drawn uniformly from the interior steps
(``0.05 < t < 0.95``, the margin of :func:`lfdbook.evaluation.protocols.close_mode_steps`), which
the protocol does when given the single mode twice (a mode is always close to itself).  With more
than two modes each test first picks a pair of modes that come close, so that its intermediate point
is where the chosen demonstration's own mode meets another (:func:`make_tests`).

File format (``data/cnep/<name>_tests.json``): a JSON object with ``format``
(:data:`TESTS_FORMAT`), ``format_version``, ``dataset``, ``seed``, ``threshold``, ``n`` and
``tests``, one ``{"demo": i, "obs_t": [...], "obs_y": [[...], ...]}`` per line.  Python writes
floats in their shortest round-tripping form, so a loaded test equals the generated one.
Regenerate all six with ``python -m lfdbook.evaluation.cnep_protocol``.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np

from lfdbook import paths
from lfdbook.data import synthetic
from lfdbook.data.demonstrations import Demonstrations
from lfdbook.evaluation.protocols import ViaPointTest, close_mode_steps, via_point_tests
from lfdbook.jsonfile import read_versioned, write_versioned
from lfdbook.seeding import check_seed
from lfdbook.validation import check_positive_int

__all__ = [
    "CLOSE_THRESHOLD", "CNEP_DATASETS", "DATA_DIR", "N_TESTS", "VAL_FRACTION", "CNEPDataset",
    "check_saved_tests", "close_mode_pairs", "cnep_dataset", "dataset_spec",
    "draw_close_mode_tests", "load_tests", "make_tests", "save_tests", "tests_equal", "tests_for",
    "tests_path", "write_all_tests",
]

#: Where the saved tests live (the repository's ``data/cnep``).
DATA_DIR = paths.DATA_DIR / "cnep"

TESTS_FORMAT = "lfdbook-via-point-tests"
TESTS_FORMAT_VERSION = 1

#: Fraction of each data set held out for validation (stratified by mode).
VAL_FRACTION = 0.2
#: Two modes "come close" where their means are nearer than this (the thesis: ~0.1-0.2).
CLOSE_THRESHOLD = 0.2
#: Conditioning pairs per data set (Section 4.4.3).
N_TESTS = 50


@dataclass(frozen=True)
class CNEPDataset:
    """One benchmark data set: a seeded generator, its mode means and its seeds.

    Calling it returns the whole set (training and validation together), drawn from
    ``numpy.random.default_rng(data_seed)``; the split uses ``data_seed`` as well.
    """

    name: str
    generate: Callable[[np.random.Generator], Demonstrations]
    mode_means: Callable[[np.ndarray], np.ndarray]
    data_seed: int = 0
    test_seed: int = 1
    thesis: str = ""

    def __call__(self) -> Demonstrations:
        return self.generate(np.random.default_rng(self.data_seed))


def _multimodal(name: str, n_modes: int, thesis: str) -> CNEPDataset:
    return CNEPDataset(
        name,
        lambda rng: synthetic.multimodal_sinusoids(n_modes, 32, 200, rng=rng),
        partial(synthetic.multimodal_mode_means, n_modes=n_modes),
        thesis=thesis,
    )


#: The six data sets of Tables 4.1-4.3 by name (see the module docstring).
CNEP_DATASETS: dict[str, CNEPDataset] = {
    "unimodal": CNEPDataset(
        "unimodal", lambda rng: synthetic.unimodal_promp_toy(30, 100, rng=rng),
        synthetic.unimodal_promp_toy_mode_means, thesis="Tables 4.1 and 4.2, unimodal"),
    # The same seeds as lfdbook.chapters.cnp_from_scratch.bimodal_setup, so both give the same
    # tests.
    "bimodal": CNEPDataset(
        "bimodal", lambda rng: synthetic.bimodal_sinusoids(80, 200, rng=rng),
        synthetic.bimodal_mode_means, thesis="Tables 4.1 and 4.2, bimodal"),
    "multimodal": _multimodal("multimodal", 4, "Tables 4.1 and 4.2, multimodal (4 modes)"),
    "modes_2": _multimodal("modes_2", 2, "Table 4.3, 2 modes"),
    "modes_4": _multimodal("modes_4", 4, "Table 4.3, 4 modes"),
    "modes_6": _multimodal("modes_6", 6, "Table 4.3, 6 modes"),
}


def dataset_spec(name: str) -> CNEPDataset:
    """The :class:`CNEPDataset` called ``name`` (ValueError for an unknown name)."""
    if not isinstance(name, str) or name not in CNEP_DATASETS:
        raise ValueError(f"unknown data set {name!r}; known: {sorted(CNEP_DATASETS)}")
    return CNEP_DATASETS[name]


def cnep_dataset(name: str) -> tuple[Demonstrations, Demonstrations]:
    """The seeded ``(train, validation)`` split of data set ``name`` (Section 4.4.3).

    One fifth of each mode goes to validation: 24 / 6 for ``unimodal``, 128 / 32 for
    ``bimodal``, 52 / 12, 104 / 24 and 156 / 36 for 2, 4 and 6 modes.
    """
    spec = dataset_spec(name)
    return spec().split(VAL_FRACTION, seed=spec.data_seed)


def close_mode_pairs(mode_means, t, threshold: float = CLOSE_THRESHOLD) -> list[tuple[int, int]]:
    """The pairs ``(a, b)``, ``a < b``, of modes that come closer than ``threshold`` somewhere
    in the interior (:func:`lfdbook.evaluation.protocols.close_mode_steps` of the two)."""
    means = np.asarray(mode_means, float)
    pairs = []
    for a in range(len(means)):
        for b in range(a + 1, len(means)):
            try:
                close_mode_steps(means[[a, b]], t, threshold)
            except ValueError:
                continue
            pairs.append((a, b))
    return pairs


def make_tests(name: str, n_tests: int = N_TESTS, seed: int | None = None, *,
               split: str = "train") -> list[ViaPointTest]:
    """The via-point tests of data set ``name``, drawn on its training set (or, with
    ``split="val"``, on its validation set: the tests baselines and models select sizes on).

    Each test picks a pair of modes that come close (uniformly among
    :func:`close_mode_pairs`), then :func:`lfdbook.evaluation.protocols.via_point_tests` on the
    training demonstrations of those two modes picks one of them and a step where the two modes are
    within :data:`CLOSE_THRESHOLD`.  So the intermediate point always lies where the chosen
    demonstration's own mode is close to another one; with more than two modes, "some pair is close
    there" would also admit steps where the chosen mode is far from all others.  With two modes
    there is one pair and no pair draw, so the tests are exactly those of a single
    ``via_point_tests`` call (``bimodal`` matches
    :func:`lfdbook.chapters.cnp_from_scratch.bimodal_setup`). The single-mode set gets its mode
    twice, i.e. an intermediate step drawn uniformly from the interior.

    Parameters
    ----------
    name
        A key of :data:`CNEP_DATASETS`.
    n_tests
        Conditioning pairs (the thesis: 50).
    seed
        Seeds the draws, per test: the mode pair (only when there are several), the
        demonstration, the intermediate step.  Default: the data set's ``test_seed``, which is
        what ``data/cnep`` holds.
    """
    spec = dataset_spec(name)
    n_tests = check_positive_int("n_tests", n_tests)
    rng = np.random.default_rng(spec.test_seed if seed is None else check_seed(seed))
    if split not in ("train", "val"):
        raise ValueError(f"split must be 'train' or 'val', got {split!r}")
    train, val = cnep_dataset(name)
    if split == "val":
        train = val
    return draw_close_mode_tests(train, spec.mode_means(train.t), n_tests, rng=rng,
                                 what=repr(name))


def draw_close_mode_tests(demos: Demonstrations, means: np.ndarray, n_tests: int, *,
                          rng: np.random.Generator, what: str = "the set") -> list[ViaPointTest]:
    """``n_tests`` via-point tests on labelled ``demos`` whose mode means are ``means``.

    Each test picks a pair of modes that come closer than :data:`CLOSE_THRESHOLD`
    (:func:`close_mode_pairs`), then a demonstration of that pair and a step where the two
    modes are that close, and conditions on that step and on the end point; a one-mode set
    draws its tests on its only mode. The draws use ``rng`` in this order, so the saved tests
    of :func:`make_tests` are reproduced exactly.
    """
    if len(means) == 1:
        return via_point_tests(demos, np.concatenate([means, means]), n_tests, rng=rng,
                               threshold=CLOSE_THRESHOLD)
    pairs = close_mode_pairs(means, demos.t)
    if not pairs:
        raise ValueError(f"no two modes of {what} come closer than {CLOSE_THRESHOLD}")
    members = [np.flatnonzero(np.isin(demos.labels, pair)) for pair in pairs]
    subsets = [demos.subset(m) for m in members]
    tests = []
    for _ in range(n_tests):
        j = int(rng.integers(len(pairs))) if len(pairs) > 1 else 0
        (test,) = via_point_tests(subsets[j], means[list(pairs[j])], 1, rng=rng,
                                  threshold=CLOSE_THRESHOLD)
        tests.append(ViaPointTest(int(members[j][test.demo]), test.obs_t, test.obs_y))
    return tests


# -- saving and loading ---------------------------------------------------------------------------
def _test_to_dict(test: ViaPointTest) -> dict:
    return {"demo": int(test.demo), "obs_t": [float(v) for v in np.asarray(test.obs_t)],
            "obs_y": np.asarray(test.obs_y, float).tolist()}


def save_tests(tests: list[ViaPointTest], path: str | Path, *, dataset: str | None = None,
               seed: int | None = None) -> Path:
    """Write ``tests`` to ``path`` as JSON (format in the module docstring); returns the path.

    ``dataset`` and ``seed`` are recorded in the header (:func:`check_saved_tests` uses them).
    """
    tests = list(tests)
    if not tests or not all(isinstance(s, ViaPointTest) for s in tests):
        raise TypeError("tests must be a non-empty list of "
                        "lfdbook.evaluation.protocols.ViaPointTest")
    body = {"dataset": dataset, "seed": seed, "threshold": CLOSE_THRESHOLD, "n": len(tests),
            "tests": [_test_to_dict(s) for s in tests]}
    return write_versioned(path, TESTS_FORMAT, TESTS_FORMAT_VERSION, body, sort_keys=True,
                           rows="tests")


def _float_array(path: Path, where: str, value, ndim: int) -> np.ndarray:
    """A finite float array of ``ndim`` dimensions from JSON, or a ValueError naming the file."""
    flat = np.asarray(value, dtype=object).ravel()
    if not all(isinstance(v, numbers.Real) and not isinstance(v, bool) for v in flat):
        raise ValueError(f"{path}: {where} must hold numbers")
    arr = np.asarray(value, dtype=float)
    if arr.ndim != ndim or arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ValueError(f"{path}: {where} must be a non-empty finite {ndim}-D array, "
                         f"got shape {arr.shape}")
    return arr


def _test_from_dict(path: Path, i: int, item) -> ViaPointTest:
    where = f"test {i}"
    if not isinstance(item, dict) or set(item) != {"demo", "obs_t", "obs_y"}:
        raise ValueError(f"{path}: {where} must be an object with keys demo, obs_t, obs_y")
    demo = item["demo"]
    if isinstance(demo, bool) or not isinstance(demo, int) or demo < 0:
        raise ValueError(f"{path}: {where}: demo must be a non-negative integer, got {demo!r}")
    try:
        obs_t = _float_array(path, f"{where}: obs_t", item["obs_t"], 1)
        obs_y = _float_array(path, f"{where}: obs_y", item["obs_y"], 2)
    except (TypeError, ValueError) as exc:  # ragged nested lists end up here too
        if str(exc).startswith(str(path)):
            raise
        raise ValueError(f"{path}: {where}: obs_t / obs_y are not numeric arrays") from None
    if len(obs_y) != len(obs_t):
        raise ValueError(f"{path}: {where}: {len(obs_t)} times but {len(obs_y)} values")
    if obs_t.min() < 0 or obs_t.max() > 1 or np.any(np.diff(obs_t) <= 0):
        raise ValueError(f"{path}: {where}: obs_t must be increasing times in [0, 1]")
    return ViaPointTest(demo, obs_t, obs_y)


def _read(path: str | Path) -> tuple[dict, list[ViaPointTest]]:
    path = Path(path)
    data = read_versioned(path, TESTS_FORMAT, TESTS_FORMAT_VERSION)
    items = data.get("tests")
    if not isinstance(items, list) or not items:
        raise ValueError(f"{path}: 'tests' must be a non-empty list")
    if data.get("n") != len(items):
        raise ValueError(f"{path}: header says {data.get('n')!r} tests, file has {len(items)}")
    tests = [_test_from_dict(path, i, item) for i, item in enumerate(items)]
    if len({s.obs_y.shape[1] for s in tests}) != 1:
        raise ValueError(f"{path}: the tests disagree on the output dimension")
    head = {k: v for k, v in data.items() if k != "tests"}
    return head, tests


def load_tests(path: str | Path) -> list[ViaPointTest]:
    """Read tests written by :func:`save_tests`; a ValueError naming ``path`` for bad content
    (a FileNotFoundError if there is no file)."""
    return _read(path)[1]


def tests_path(name: str, directory: str | Path | None = None) -> Path:
    """``<directory>/<name>_tests.json`` (default directory: :data:`DATA_DIR`)."""
    dataset_spec(name)
    return Path(DATA_DIR if directory is None else directory) / f"{name}_tests.json"


def tests_for(name: str) -> list[ViaPointTest]:
    """The saved tests of data set ``name`` (regenerated, identically, if the file is absent,
    e.g. in an installed copy of the package without the repository's ``data/``)."""
    path = tests_path(name)
    return load_tests(path) if path.is_file() else make_tests(name)


def tests_equal(a: list[ViaPointTest], b: list[ViaPointTest], atol: float = 1e-12) -> bool:
    """Whether two test lists pick the same demonstrations, times and values."""
    return len(a) == len(b) and all(
        x.demo == y.demo and x.obs_t.shape == y.obs_t.shape and x.obs_y.shape == y.obs_y.shape
        and np.allclose(x.obs_t, y.obs_t, rtol=0, atol=atol)
        and np.allclose(x.obs_y, y.obs_y, rtol=0, atol=atol)
        for x, y in zip(a, b, strict=True))


def check_saved_tests(name: str, directory: str | Path | None = None) -> Path:
    """Raise a ValueError unless the saved file of ``name`` holds what :func:`make_tests`
    regenerates (same data set, seed, threshold and tests); returns the file's path."""
    spec = dataset_spec(name)
    path = tests_path(name, directory)
    head, saved = _read(path)
    expected = (name, spec.test_seed, CLOSE_THRESHOLD)
    found = (head.get("dataset"), head.get("seed"), head.get("threshold"))
    if found != expected:
        raise ValueError(f"{path}: header (dataset, seed, threshold) = {found}, expected "
                         f"{expected}")
    if not tests_equal(saved, make_tests(name, len(saved))):
        raise ValueError(f"{path}: saved tests differ from make_tests({name!r}); the data or "
                         "the protocol changed: regenerate with "
                         "python -m lfdbook.evaluation.cnep_protocol")
    return path


def write_all_tests(directory: str | Path | None = None) -> list[Path]:
    """Write the tests of every data set in :data:`CNEP_DATASETS` (to :data:`DATA_DIR`)."""
    return [save_tests(make_tests(name), tests_path(name, directory), dataset=name,
                       seed=CNEP_DATASETS[name].test_seed)
            for name in CNEP_DATASETS]


if __name__ == "__main__":
    for written in write_all_tests():
        print(written)
