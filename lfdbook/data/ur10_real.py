"""The real UR10's bottle-opening recordings of thesis Section 5.3.3 (Figures 5.7-5.9).

The thesis author recorded 24 runs of a real UR10 arm with a three-finger gripper that grasps
the cap of a thermos and twists it open with wrist 3 (public under the Apache License 2.0;
``data/ur10_real/README.md`` says where from).  The book ships a compact copy,
``data/ur10_real/ur10_real.npz``, derived from the original CSV files by :func:`derive`
(``python -m lfdbook.data.ur10_real <csv folder>`` rebuilds it).  The file holds every sample of
every recording, concatenated:

* ``stamp_ns`` (int64): the ROS time stamp, ``secs * 10**9 + nsecs``;
* ``joints`` (float32, ``(N, 6)``): the six joint angles in rad, in :data:`JOINTS` order;
* ``gripper`` (float32): the gripper position command, 0 (open) to 255 (closed) in the CSVs,
  stored divided by 255;
* ``ee_pose`` (float32, ``(N, 7)``): the recorded end-effector pose ``p_x p_y p_z q_x q_y q_z
  q_w`` (m, unit quaternion, x-y-z-w order);
* ``offsets`` (int64, ``(R + 1,)``): recording ``r`` is rows ``offsets[r]:offsets[r + 1]``;
* ``names``: the CSV file names.

The CSVs' ``Time`` column (a millisecond counter, within 8 ms of the time stamps) and the
constant ``gripper_force`` column (-1 throughout) are left out.

On top of the file:

* :func:`load_recordings` reads it into :class:`Recording` objects (named columns, time in
  seconds from the first sample) and checks every array;
* :func:`read_csv` reads one original CSV with the same checks;
* :func:`turning_phase` finds the turning from the data: the longest stretch in which the five
  other joints hold still, trimmed to where wrist 3 moves;
* :func:`turn_count` counts the twists (the strokes of wrist 3 with the gripper closed);
* :func:`resample` puts a turning phase onto ``n_steps`` evenly spaced times.

Numpy only; nothing here imports torch.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lfdbook.paths import DATA_DIR
from lfdbook.validation import check_positive_float, check_positive_int

__all__ = ["COLUMNS", "DATA_FILE", "GRIPPER_CLOSED", "JOINTS", "POSE_COLUMNS", "WRIST3",
           "Recording", "derive", "derived_arrays", "load_recordings", "main", "read_csv",
           "resample", "turn_count", "turning_phase"]

#: The six joints, base to tool, as the CSVs name them.
JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
          "wrist_2_joint", "wrist_3_joint")
#: Columns of :meth:`Recording.columns` and :func:`resample`: the joints, then the gripper.
COLUMNS = (*JOINTS, "gripper")
#: Index of wrist 3 in :data:`COLUMNS`.
WRIST3 = 5
#: The end-effector pose columns (the CSVs pad their names with underscores).
POSE_COLUMNS = ("p_x", "p_y", "p_z", "q_x", "q_y", "q_z", "q_w")
#: The gripper command of a closed gripper in the CSVs (0 is open).
GRIPPER_CLOSED = 255.0
#: The committed derived file.
DATA_FILE = DATA_DIR / "ur10_real" / "ur10_real.npz"
#: Fewest samples a recording may have (the real ones have about 3300).
MIN_SAMPLES = 50

_CSV_COLUMNS = ("ROS secs", "ROS nsecs", *POSE_COLUMNS, "gripper_position", *JOINTS)
_NPZ_KEYS = ("stamp_ns", "joints", "gripper", "ee_pose", "offsets", "names")


@dataclass(frozen=True)
class Recording:
    """One recording: ``time (n,)`` in s from its first sample, ``joints (n, 6)`` in rad,
    ``gripper (n,)`` in [0, 1] (1 closed), ``ee_pose (n, 7)`` (position in m, quaternion x-y-z-w)
    and the file ``name``.  The constructor checks every array (a ``ValueError`` names it)."""

    name: str
    time: np.ndarray
    joints: np.ndarray
    gripper: np.ndarray
    ee_pose: np.ndarray

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise TypeError(f"name must be a non-empty string, got {self.name!r}")
        n = None
        for field, width in (("time", None), ("joints", 6), ("gripper", None), ("ee_pose", 7)):
            arr = np.asarray(getattr(self, field), float)
            shape = (arr.shape[0],) if width is None else (arr.shape[0], width)
            if arr.ndim != (1 if width is None else 2) or arr.shape != shape:
                want = "(n,)" if width is None else f"(n, {width})"
                raise ValueError(f"{self.name}: {field} must have shape {want}, got {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{self.name}: {field} contains NaN or infinite values")
            if n is not None and len(arr) != n:
                raise ValueError(f"{self.name}: {field} has {len(arr)} samples, time has {n}")
            n = len(arr) if n is None else n
            object.__setattr__(self, field, arr)
        if n < MIN_SAMPLES:
            raise ValueError(f"{self.name}: too short, {n} samples (at least {MIN_SAMPLES})")
        if np.any(np.diff(self.time) <= 0):
            k = int(np.flatnonzero(np.diff(self.time) <= 0)[0])
            raise ValueError(f"{self.name}: time must increase strictly; sample {k + 1} "
                             f"({self.time[k + 1]:.6f} s) follows {self.time[k]:.6f} s")
        if self.gripper.min() < 0 or self.gripper.max() > 1:
            raise ValueError(f"{self.name}: gripper must lie in [0, 1] (the CSV's 0..255 / 255)")
        norms = np.linalg.norm(self.ee_pose[:, 3:], axis=1)
        if np.any(np.abs(norms - 1) > 1e-3):
            raise ValueError(f"{self.name}: ee_pose quaternions must have unit norm, found "
                             f"{norms.min():.4f}..{norms.max():.4f}")

    def __len__(self) -> int:
        return len(self.time)

    def columns(self) -> np.ndarray:
        """``(n, 7)``: the six joints and the gripper (:data:`COLUMNS`)."""
        return np.column_stack([self.joints, self.gripper])

    def column(self, name: str) -> np.ndarray:
        """One of :data:`COLUMNS` by name."""
        if name not in COLUMNS:
            raise ValueError(f"name must be one of {COLUMNS}, got {name!r}")
        return self.columns()[:, COLUMNS.index(name)]

    @property
    def duration(self) -> float:
        return float(self.time[-1])


# -- reading -------------------------------------------------------------------------------------

def _read_table(path: Path) -> tuple[list[str], np.ndarray]:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    with path.open() as f:
        header = f.readline().strip()
    if not header:
        raise ValueError(f"{path}: empty file")
    names = [h.strip().strip("_") for h in header.split(",")]
    missing = [c for c in _CSV_COLUMNS if c not in names]
    if missing:
        raise ValueError(f"{path}: missing columns {missing}")
    try:
        table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as exc:
        raise ValueError(f"{path}: unreadable values ({exc})") from None
    if table.shape[1] != len(names):
        raise ValueError(f"{path}: {table.shape[1]} values a row, {len(names)} column names")
    return names, table


def _csv_arrays(path: Path) -> dict:
    """The stored arrays of one CSV (the rows of :data:`DATA_FILE` it contributes)."""
    names, table = _read_table(path)
    col = {n: table[:, names.index(n)] for n in _CSV_COLUMNS}
    for n in ("ROS secs", "ROS nsecs"):
        if np.any(col[n] != np.round(col[n])) or np.any(col[n] < 0):
            raise ValueError(f"{path}: {n} must hold non-negative integers")
    stamp = col["ROS secs"].astype(np.int64) * 1_000_000_000 + col["ROS nsecs"].astype(np.int64)
    return {"stamp_ns": stamp,
            "joints": np.column_stack([col[j] for j in JOINTS]).astype(np.float32),
            "gripper": (col["gripper_position"] / GRIPPER_CLOSED).astype(np.float32),
            "ee_pose": np.column_stack([col[p] for p in POSE_COLUMNS]).astype(np.float32)}


def _recording(name: str, arrays: dict) -> Recording:
    stamp = np.asarray(arrays["stamp_ns"], np.int64)
    if stamp.ndim != 1 or stamp.size == 0:
        raise ValueError(f"{name}: stamp_ns must be a non-empty vector")
    return Recording(name, (stamp - stamp[0]) * 1e-9, arrays["joints"], arrays["gripper"],
                     arrays["ee_pose"])


def read_csv(path) -> Recording:
    """One original CSV as a :class:`Recording` (the same rounding as the derived file)."""
    path = Path(path)
    return _recording(path.name, _csv_arrays(path))


def _csv_sort_key(path: Path):
    head = path.name.split("_", 1)[0]
    return (int(head), path.name) if head.isdigit() else (sys.maxsize, path.name)


def derived_arrays(csv_dir) -> dict:
    """The arrays of :data:`DATA_FILE` from the original CSVs in ``csv_dir`` (by index)."""
    csv_dir = Path(csv_dir)
    paths = sorted(csv_dir.glob("*.csv"), key=_csv_sort_key)
    if not paths:
        raise FileNotFoundError(f"{csv_dir}: no CSV files")
    parts = [_csv_arrays(p) for p in paths]
    for p, part in zip(paths, parts, strict=True):
        _recording(p.name, part)  # the same checks as on loading
    out = {k: np.concatenate([part[k] for part in parts]) for k in _NPZ_KEYS[:4]}
    out["offsets"] = np.cumsum([0] + [len(part["stamp_ns"]) for part in parts]).astype(np.int64)
    out["names"] = np.array([p.name for p in paths])
    return out


def derive(csv_dir, out=DATA_FILE) -> Path:
    """Write :data:`DATA_FILE` (or ``out``) from the CSVs in ``csv_dir``; returns the path."""
    out = Path(out)
    arrays = derived_arrays(csv_dir)
    out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out, **arrays)
    return out


def load_recordings(path=DATA_FILE) -> list[Recording]:
    """All recordings of the derived file, in the order of their indices (0..23)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file (rebuild it with "
                                "`python -m lfdbook.data.ur10_real <csv folder>`)")
    with np.load(path, allow_pickle=False) as f:
        missing = [k for k in _NPZ_KEYS if k not in f.files]
        if missing:
            raise ValueError(f"{path}: missing arrays {missing}")
        arrays = {k: f[k] for k in _NPZ_KEYS}
    off = arrays["offsets"]
    n = len(arrays["stamp_ns"])
    if (off.ndim != 1 or len(off) != len(arrays["names"]) + 1 or off[0] != 0 or off[-1] != n
            or np.any(np.diff(off) <= 0)):
        raise ValueError(f"{path}: offsets must rise from 0 to {n} with one entry per "
                         "recording plus one")
    for k in ("joints", "gripper", "ee_pose"):
        if len(arrays[k]) != n:
            raise ValueError(f"{path}: {k} has {len(arrays[k])} rows, stamp_ns {n}")
    return [_recording(str(name), {k: arrays[k][a:b] for k in _NPZ_KEYS[:4]})
            for name, a, b in zip(arrays["names"], off[:-1], off[1:], strict=True)]


# -- the turning phase ---------------------------------------------------------------------------

def _check_recording(rec) -> Recording:
    if not isinstance(rec, Recording):
        raise TypeError(f"rec must be a Recording, got {type(rec).__name__}")
    return rec


def turning_phase(rec: Recording, *, hold_speed: float = 0.05,
                  move_speed: float = 0.05) -> tuple[int, int]:
    """``(start, stop)``: the turning is samples ``start:stop`` of ``rec``.

    The five joints other than wrist 3 *hold* where all their speeds (finite differences over
    the time stamps) stay below ``hold_speed`` rad/s; the turning is the longest such stretch,
    trimmed to its first and last sample where wrist 3 moves faster than ``move_speed`` rad/s.
    (On the real recordings the held joints' speeds stay below 0.015 rad/s, the approach and
    retreat move at about 0.3 rad/s, and wrist 3 turns at about 0.3 rad/s.)

    Raises
    ------
    ValueError
        If the other joints never hold still or wrist 3 does not move while they do.
    """
    rec = _check_recording(rec)
    hold_speed = check_positive_float("hold_speed", hold_speed)
    move_speed = check_positive_float("move_speed", move_speed)
    speed = np.abs(np.gradient(rec.joints, rec.time, axis=0))
    hold = np.all(speed[:, :WRIST3] < hold_speed, axis=1)
    edges = np.flatnonzero(np.diff(np.r_[0, hold.astype(np.int8), 0]))
    if edges.size == 0:
        raise ValueError(f"{rec.name}: the joints other than wrist 3 never hold still "
                         f"(speeds below {hold_speed} rad/s)")
    runs = edges.reshape(-1, 2)
    a, b = runs[np.argmax(runs[:, 1] - runs[:, 0])]
    moving = a + np.flatnonzero(speed[a:b, WRIST3] > move_speed)
    if moving.size < 2:
        raise ValueError(f"{rec.name}: wrist 3 does not move while the other joints hold")
    return int(moving[0]), int(moving[-1]) + 1


def turn_count(rec: Recording, phase: tuple[int, int] | None = None) -> int:
    """Number of twists in the turning phase, read from wrist 3.

    A twist is a stroke of wrist 3 from the top of its range to the bottom: with the range
    ``[lo, hi]`` of wrist 3 over the phase, the count is the number of times wrist 3 reaches
    ``lo + 0.25 (hi - lo)`` after having been above ``hi - 0.25 (hi - lo)`` (hysteresis, so
    that sensor noise at a turning point is not counted twice).  The gripper is closed during
    these strokes and open on the way back.
    """
    rec = _check_recording(rec)
    start, stop = turning_phase(rec) if phase is None else phase
    w3 = rec.joints[start:stop, WRIST3]
    lo, hi = w3.min(), w3.max()
    if hi - lo < 1e-3:
        raise ValueError(f"{rec.name}: wrist 3 does not move in samples {start}:{stop}")
    low, high = lo + 0.25 * (hi - lo), hi - 0.25 * (hi - lo)
    count, armed = 0, w3[0] > high
    for v in w3:
        if armed and v < low:
            count, armed = count + 1, False
        elif v > high:
            armed = True
    return count


def resample(rec: Recording, n_steps: int, phase: tuple[int, int] | None = None
             ) -> tuple[np.ndarray, np.ndarray]:
    """The turning phase at ``n_steps`` evenly spaced times: ``(times (n_steps,), Y (n_steps, 7))``.

    ``times`` run from 0 (the phase's first sample) to the phase's duration in seconds; every
    column of :data:`COLUMNS` is interpolated linearly in the time stamps.
    """
    rec = _check_recording(rec)
    n_steps = check_positive_int("n_steps", n_steps, minimum=2)
    start, stop = turning_phase(rec) if phase is None else phase
    if not (0 <= start < stop <= len(rec)) or stop - start < 2:
        raise ValueError(f"phase must be (start, stop) with 0 <= start < stop - 1 < {len(rec)}, "
                         f"got {(start, stop)}")
    t = rec.time[start:stop] - rec.time[start]
    grid = np.linspace(0.0, t[-1], n_steps)
    cols = rec.columns()[start:stop]
    return grid, np.column_stack([np.interp(grid, t, cols[:, j]) for j in range(cols.shape[1])])


def main(argv=None) -> int:
    """``python -m lfdbook.data.ur10_real CSV_DIR [OUT]``: rebuild the derived file."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if not 1 <= len(argv) <= 2:
        print("usage: python -m lfdbook.data.ur10_real CSV_DIR [OUT.npz]", file=sys.stderr)
        return 2
    out = derive(argv[0], *(argv[1:] or [DATA_FILE]))
    recs = load_recordings(out)
    print(f"wrote {out} ({out.stat().st_size / 1e6:.2f} MB): {len(recs)} recordings, "
          f"{sum(len(r) for r in recs)} samples")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
