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

# Test files that share the build folder: the notebooks write build/executed/smoke and the rendered
# book is staged from those copies, so under pytest-xdist they run on one worker, in this order.
# The Ray tests join them, after them: their cluster is half a dozen processes, which beside a
# notebook's own two worker processes would eat into that notebook's smoke budget.
BOOK_FILES = ("test_notebooks.py", "test_rendered_book.py", "test_runner_ray.py")
BOOK_GROUP = "book"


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
    built once, and the notebook, rendered-book and Ray files share one group, which goes
    first: it is the longest and the rest of the suite fills the other worker beside it.
    """
    if not os.environ.get("PYTEST_XDIST_WORKER"):
        return
    for item in items:
        name = item.path.name
        item.add_marker(pytest.mark.xdist_group(BOOK_GROUP if name in BOOK_FILES else name))
    items.sort(key=lambda item: item.path.name not in BOOK_FILES)  # stable: order kept within


def pytest_terminal_summary(terminalreporter):
    if not NOTEBOOK_TIMES:
        return
    terminalreporter.section("notebook wall times")
    for name, profile, wall, budget in sorted(NOTEBOOK_TIMES):
        flag = "" if wall <= budget else "  OVER BUDGET"
        terminalreporter.write_line(f"{name:40s} {profile:5s} {wall:7.1f} s / {budget:.0f} s{flag}")
