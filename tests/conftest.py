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

import pytest

from lfdbook import headless

os.environ.update(headless.script_env())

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
NOTEBOOK_TIMES: list[tuple[str, str, float, float]] = []


def pytest_terminal_summary(terminalreporter):
    if not NOTEBOOK_TIMES:
        return
    terminalreporter.section("notebook wall times")
    for name, profile, wall, budget in NOTEBOOK_TIMES:
        flag = "" if wall <= budget else "  OVER BUDGET"
        terminalreporter.write_line(f"{name:40s} {profile:5s} {wall:7.1f} s / {budget:.0f} s{flag}")
