"""Nothing reaches the network at run time.

``make test`` runs the whole suite (papermill kernels, jupyter-book and Chromium included) in a
network namespace whose only interface is loopback (``scripts/offline``).  These tests show that
the cut is real, in this process and in a fresh subprocess, and that loopback (which Jupyter
kernels need) still works.
"""

import socket
import subprocess
import sys
import textwrap

import pytest

OUTSIDE = ("93.184.215.14", 80)  # an IP literal, so that no DNS lookup is involved

PROBE = textwrap.dedent(f"""
    import socket
    s = socket.socket()
    s.settimeout(3)
    try:
        s.connect({OUTSIDE!r})
    except OSError as exc:
        print("blocked", type(exc).__name__, exc.errno)
    else:
        print("connected")
""")


def test_this_process_cannot_reach_the_internet():
    s = socket.socket()
    s.settimeout(3)
    with pytest.raises(OSError):
        s.connect(OUTSIDE)
    s.close()


def test_child_processes_cannot_reach_the_internet(in_network_namespace):
    if not in_network_namespace:
        pytest.skip("not inside scripts/offline's network namespace (run `make test`); only "
                    "this test process is guarded")
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True,
                         timeout=30).stdout
    assert out.startswith("blocked"), out


def test_loopback_still_works():
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(1)
    client = socket.create_connection(server.getsockname(), timeout=3)
    conn, _ = server.accept()
    client.sendall(b"ok")
    assert conn.recv(2) == b"ok"
    for s in (client, conn, server):
        s.close()
