"""Test harness: headless environment, no network, and the smoke profile for notebooks.

The headless variables (MuJoCo EGL, matplotlib Agg, throttled tqdm) are set here and by the
package itself, never by the reader.  ``make test`` runs pytest inside a network namespace with
only loopback (``scripts/offline``); when pytest is started some other way, this file at least
blocks non-loopback connections from the test process itself.
"""

from __future__ import annotations

import ipaddress
import os
import socket
import sys
import time
from pathlib import Path

import pytest

from lfdbook import headless

os.environ.update(headless.script_env())

# ``make test`` runs two pytest-xdist workers on a 2-core machine: one torch thread each (two
# 2-thread torch processes slow each other down about tenfold).  Notebook kernels started by a
# worker inherit the setting.
if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ["OMP_NUM_THREADS"] = os.environ["MKL_NUM_THREADS"] = "1"
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)

_LOOPBACK_NAMES = {"localhost", "ip6-localhost", ""}


def _is_loopback(address) -> bool:
    if not isinstance(address, tuple) or not address:
        return True  # AF_UNIX paths and the like
    host = address[0]
    if host in _LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host.split("%")[0]).is_loopback
    except ValueError:
        return False  # a host name: resolving it would already need the network


class NetworkBlockedError(OSError):
    """Raised by the in-process guard for a connection that would leave the machine."""


_real_connect = socket.socket.connect
_real_connect_ex = socket.socket.connect_ex


def _guarded_connect(self, address):
    if self.family in (socket.AF_INET, socket.AF_INET6) and not _is_loopback(address):
        raise NetworkBlockedError(f"network access blocked in tests: connect to {address!r}")
    return _real_connect(self, address)


def _guarded_connect_ex(self, address):
    if self.family in (socket.AF_INET, socket.AF_INET6) and not _is_loopback(address):
        raise NetworkBlockedError(f"network access blocked in tests: connect to {address!r}")
    return _real_connect_ex(self, address)


def pytest_configure(config):
    socket.socket.connect = _guarded_connect
    socket.socket.connect_ex = _guarded_connect_ex


def pytest_report_header(config):
    netns = os.environ.get("LFDBOOK_NETNS") == "1"
    return (f"lfdbook: network {'namespace with loopback only' if netns else 'guard in-process'}"
            f", MUJOCO_GL={os.environ.get('MUJOCO_GL')}, MPLBACKEND={os.environ.get('MPLBACKEND')}")


@pytest.fixture(scope="session")
def in_network_namespace() -> bool:
    return os.environ.get("LFDBOOK_NETNS") == "1"


#: (notebook, profile, wall seconds, budget seconds) for every notebook executed in this session.
#: Under pytest-xdist the workers send theirs to the controller through the test reports'
#: ``user_properties`` (see :func:`record_notebook_time` and :func:`pytest_runtest_logreport`).
NOTEBOOK_TIMES: list[tuple[str, str, float, float]] = []

_TIME_PROPERTY = "lfdbook_notebook_time"

# Under pytest-xdist the notebooks go first, each its own unit of work, so both workers execute
# them (two at a time, one torch thread each, as `make book` does).  The rendered book is staged
# from their executed copies: its tests form one group that waits until every notebook test of
# the run has finished (see :func:`wait_for_notebooks`).  The Ray tests join that group, after
# it: their cluster is half a dozen processes, which beside a notebook's own worker processes
# would eat into that notebook's smoke budget.
NOTEBOOK_FILE = "test_notebooks.py"
BOOK_FILES = ("test_rendered_book.py", "test_runner_ray.py")
BOOK_GROUP = "book"
#: Where each notebook test leaves a mark when it ends (passed or not), per test run.
DONE_DIR = Path(__file__).resolve().parent.parent / "build" / "test-runs"


def notebook_done(name: str) -> None:
    """Mark notebook ``name``'s smoke test of this run as finished (under pytest-xdist)."""
    run = os.environ.get("PYTEST_XDIST_TESTRUNUID")
    if run:
        folder = DONE_DIR / run
        folder.mkdir(parents=True, exist_ok=True)
        (folder / name).touch()


def wait_for_notebooks(names, timeout_s: float = 1800.0) -> None:
    """Under pytest-xdist, block until every notebook in ``names`` has been marked done by
    :func:`notebook_done` in this run (the other worker may still be executing one)."""
    run = os.environ.get("PYTEST_XDIST_TESTRUNUID")
    if not run:
        return  # one process: the notebook tests ran before, in collection order
    folder, start = DONE_DIR / run, time.monotonic()
    while True:
        missing = [n for n in names if not (folder / n).exists()]
        if not missing:
            return
        if time.monotonic() - start > timeout_s:
            raise TimeoutError(f"notebook tests not finished after {timeout_s:.0f} s: {missing}")
        time.sleep(2.0)


def record_notebook_time(node, name: str, profile: str, wall: float, budget: float) -> None:
    """Remember one notebook's wall time for the summary, from a worker or a plain run."""
    node.user_properties.append((_TIME_PROPERTY, (name, profile, float(wall), float(budget))))


def pytest_runtest_logreport(report):
    if report.when != "call":
        return
    for key, value in report.user_properties:
        if key == _TIME_PROPERTY:
            NOTEBOOK_TIMES.append(tuple(value))


def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist (``make test`` runs two workers), keep each test file on one worker.

    Every file becomes an ``xdist_group`` of its own, so module fixtures (trained models) are
    built once; each notebook is a group of its own, and the notebooks go first, then the
    rendered-book and Ray group, then the rest of the suite.
    """
    if not os.environ.get("PYTEST_XDIST_WORKER"):
        return

    def group(item) -> str:
        name, callspec = item.path.name, getattr(item, "callspec", None)
        if name == NOTEBOOK_FILE and callspec is not None and "source" in callspec.params:
            return f"notebook-{callspec.id}"
        return BOOK_GROUP if name in BOOK_FILES else name

    def rank(item) -> int:
        name = item.path.name
        return 0 if name == NOTEBOOK_FILE else 1 if name in BOOK_FILES else 2

    for item in items:
        item.add_marker(pytest.mark.xdist_group(group(item)))
    items.sort(key=rank)  # stable: the order within each rank is kept


def pytest_terminal_summary(terminalreporter):
    if not NOTEBOOK_TIMES:
        return
    terminalreporter.section("notebook wall times")
    for name, profile, wall, budget in sorted(NOTEBOOK_TIMES):
        flag = "" if wall <= budget else "  OVER BUDGET"
        terminalreporter.write_line(f"{name:40s} {profile:5s} {wall:7.1f} s / {budget:.0f} s{flag}")
