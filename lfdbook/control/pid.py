"""The PID via-point controller of thesis Section 4.2.3.3.

A generated trajectory does not pass exactly through its conditioning points (the model predicts
a distribution).  Before execution the thesis runs it through a PID controller whose error is the
gap between the trajectory and the conditioning point, with a decay so that the correction fades
within a few time steps.  Here that is two explicit steps:

1. :func:`via_point_reference`: add each via point's offset ``y_c - traj(t_c)`` to the
   trajectory, weighted by a triangular decay ``max(0, 1 - |k - k_c| / decay_steps)``, so the
   reference passes through the via point and returns to the model's trajectory ``decay_steps``
   steps away from it;
2. :func:`pid_track`: a velocity-commanded follower with feed-forward and PID feedback,
   ``u_k = (r_{k+1} - r_k)/dt + Kp e_k + Ki sum(e) dt + Kd (e_k - e_{k-1})/dt``, which starts
   wherever the robot is and converges onto the reference.

:func:`pid_via_points` runs both.
"""

from __future__ import annotations

import numpy as np
import torch

from lfdbook.validation import (
    as_tensor,
    check_positive_float,
    check_positive_int,
    check_unit_interval,
)

__all__ = ["pid_track", "pid_via_points", "via_point_reference"]


def _traj(name, x):
    a = as_tensor(name, x, ndim=(1, 2), dtype=torch.float64).numpy()
    return a[:, None] if a.ndim == 1 else a


def via_point_reference(traj, times, via_t, via_y, decay_steps: int = 10) -> np.ndarray:
    """The trajectory bent through the via points with a triangular decay (see module doc).

    Parameters
    ----------
    traj
        ``(T, d)`` (or ``(T,)``) generated trajectory.
    times
        ``(T,)`` its times in [0, 1].
    via_t, via_y
        ``(P,)`` via-point times in [0, 1] and ``(P, d)`` values.
    decay_steps
        How many steps the correction takes to fade out on each side.
    """
    x = _traj("traj", traj)
    f64 = torch.float64
    t = check_unit_interval("times", as_tensor("times", times, ndim=1, dtype=f64)).numpy()
    if len(t) != len(x):
        raise ValueError(f"times has {len(t)} entries but traj has {len(x)} steps")
    vt = check_unit_interval("via_t", as_tensor("via_t", via_t, ndim=1, dtype=f64)).numpy()
    vy = _traj("via_y", via_y)
    if len(vy) != len(vt) or vy.shape[1] != x.shape[1]:
        raise ValueError(f"via_y must have shape ({len(vt)}, {x.shape[1]}), got {vy.shape}")
    decay_steps = check_positive_int("decay_steps", decay_steps)
    k = np.arange(len(x))
    idx = np.abs(t[None, :] - vt[:, None]).argmin(axis=1)  # nearest step of each via point
    weight = np.clip(1.0 - np.abs(k[None, :] - idx[:, None]) / decay_steps, 0.0, None)  # (P,T)
    offset = vy - x[idx]  # (P, d)
    return x + weight.T @ offset


def pid_track(reference, *, dt: float, kp: float = 20.0, ki: float = 0.0, kd: float = 0.0,
              x0=None) -> np.ndarray:
    """Follow ``reference`` (T, d) with a feed-forward PID velocity controller from ``x0``."""
    r = _traj("reference", reference)
    dt = check_positive_float("dt", dt)
    kp = check_positive_float("kp", kp, allow_zero=True)
    ki = check_positive_float("ki", ki, allow_zero=True)
    kd = check_positive_float("kd", kd, allow_zero=True)
    x = r[0].copy() if x0 is None else _traj("x0", np.atleast_1d(x0))[:, 0].copy()
    if x.shape != r[0].shape:
        raise ValueError(f"x0 must have {r.shape[1]} values, got {x.shape}")
    out = np.empty_like(r)
    integral = np.zeros_like(x)
    e_prev = r[0] - x
    for k in range(len(r)):
        out[k] = x
        e = r[k] - x
        integral += e * dt
        ff = (r[k + 1] - r[k]) / dt if k + 1 < len(r) else 0.0
        u = ff + kp * e + ki * integral + kd * (e - e_prev) / dt
        e_prev = e
        x = x + u * dt
    return out


def pid_via_points(traj, times, via_t, via_y, *, decay_steps: int = 10, kp: float = 20.0,
                   ki: float = 0.0, kd: float = 0.0, x0=None) -> np.ndarray:
    """Bend ``traj`` through the via points and track it with the PID (see module doc).

    ``dt`` is the spacing of ``times``.  Returns the executed trajectory, shaped like ``traj``.
    """
    ref = via_point_reference(traj, times, via_t, via_y, decay_steps)
    dt = float(np.mean(np.diff(np.asarray(times, float))))
    out = pid_track(ref, dt=dt, kp=kp, ki=ki, kd=kd, x0=x0)
    return out[:, 0] if np.ndim(traj) == 1 else out
