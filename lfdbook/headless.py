"""Environment defaults for running without a screen.

The harness (``make``, the tests, papermill kernels) and ``import lfdbook`` both call
:func:`apply_defaults`, so no reader ever has to export a variable by hand.

* ``MUJOCO_GL=egl`` – MuJoCo renders offscreen through EGL (software Mesa works).
* ``PYOPENGL_PLATFORM=egl`` – PyOpenGL picks the same platform as MuJoCo.
* ``TQDM_MININTERVAL`` – progress bars redraw at most every few seconds, so papermill outputs
  and CI logs do not fill up with thousands of lines (tqdm reads ``TQDM_*`` variables).
* ``MPLBACKEND`` is *not* forced here: inside a Jupyter kernel the inline backend is already
  headless and is what puts figures into executed notebooks.  Outside a kernel the harness sets
  ``Agg`` (see :func:`kernel_env` and :func:`script_env`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping

__all__ = ["apply_defaults", "kernel_env", "script_env"]

#: Defaults that hold everywhere (scripts, tests and kernels).
COMMON_DEFAULTS: dict[str, str] = {
    "MUJOCO_GL": "egl",
    "PYOPENGL_PLATFORM": "egl",
    "TQDM_MININTERVAL": "5",
    # ipykernel's debugger warns about frozen modules on every start; it changes nothing.
    "PYDEVD_DISABLE_FILE_VALIDATION": "1",
}

#: The matplotlib backend of a notebook kernel: headless, and it records figures as outputs.
KERNEL_MPLBACKEND = "module://matplotlib_inline.backend_inline"


def apply_defaults(environ: os._Environ | dict | None = None) -> None:
    """Set :data:`COMMON_DEFAULTS` in ``environ`` (``os.environ`` by default) where unset."""
    env = os.environ if environ is None else environ
    for key, value in COMMON_DEFAULTS.items():
        env.setdefault(key, value)


def _merged(extra: Mapping[str, str], base: Mapping[str, str] | None) -> dict[str, str]:
    env = dict(os.environ if base is None else base)
    for key, value in COMMON_DEFAULTS.items():
        env.setdefault(key, value)
    env.update(extra)
    return env


def kernel_env(base: Mapping[str, str] | None = None) -> dict[str, str]:
    """Environment for a papermill-launched kernel: headless defaults plus the inline backend."""
    return _merged({"MPLBACKEND": KERNEL_MPLBACKEND}, base)


def script_env(base: Mapping[str, str] | None = None) -> dict[str, str]:
    """Environment for plain Python processes (tests, scripts): headless defaults plus ``Agg``."""
    return _merged({"MPLBACKEND": "Agg"}, base)
