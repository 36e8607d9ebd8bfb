"""The one train-or-load cache of the package.

Anything that takes long to make (a trained network, a recorded set of demonstrations, the
scores of a training job) is made once and kept on disk under ``build/cache/`` (a build product,
never committed).  An entry is found again only when *everything that changes the product* is
the same, so a cache can never serve a stale result:

* :func:`cache_key` -- a hash of the canonical JSON of the key parts (the model config, the
  recipe, the seed, ...);
* :func:`data_digest` -- a hash of the exact bytes (dtype, shape and values) of the training
  data, so a one-ulp change misses;
* :func:`lfdbook.sources.source_digest` -- a hash of the source text of the modules that make
  the product and of every ``lfdbook`` module they import, transitively, so an edit to a model
  or to the simulator misses;
* :func:`train_or_load` -- builds the product or loads it back.  The entry is a folder
  ``<cache_dir>/<name>-<key>`` written atomically (a temporary folder renamed into place) with a
  ``key.json`` that records the key parts.

A cache only decides whether to recompute: a loaded product is the one the same call would
build.  Delete ``build/cache`` (or pass ``cache_dir=None``) to recompute everything.  The module
imports only the standard library and numpy (tensors are recognised without importing torch).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import numbers
import os
import shutil
import tempfile
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import TypeVar

import numpy as np

from lfdbook import paths
from lfdbook.sources import source_digest

__all__ = ["CACHE_DIR", "KEY_FILE", "cache_key", "canonical_json", "data_digest", "entry_parts",
           "entry_path", "is_cached", "list_entries", "pack_entries", "train_or_load",
           "unpack_entries"]

#: The root of every cache (``build/cache``); each chapter keeps its entries in a sub-folder.
CACHE_DIR = paths.CACHE_DIR

#: The file in each entry that records its key parts.
KEY_FILE = "key.json"

T = TypeVar("T")


# -- keys ----------------------------------------------------------------------------------------
def _jsonable(obj):
    """``json.dumps`` fallback: numpy scalars and paths; anything else is refused."""
    if isinstance(obj, np.generic) and not isinstance(obj, np.ndarray):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"{type(obj).__name__} is not JSON-serialisable (hash arrays with "
                    f"data_digest)")


def _check_finite(obj, where: str) -> None:
    if isinstance(obj, float) and not math.isfinite(obj):
        raise ValueError(f"{where} holds a non-finite number {obj!r}")
    if isinstance(obj, Mapping):
        for k, v in obj.items():
            _check_finite(v, f"{where}[{k!r}]")
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            _check_finite(v, f"{where}[{i}]")


def canonical_json(obj, *, name: str = "obj") -> str:
    """The canonical JSON text of ``obj``: sorted keys, no spaces, no NaN or infinity.

    Raises
    ------
    TypeError
        If ``obj`` holds something JSON cannot write (an array: use :func:`data_digest`).
    ValueError
        If it holds NaN or an infinity.
    """
    _check_finite(obj, name)
    try:
        return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False,
                          default=_jsonable)
    except TypeError as exc:
        raise TypeError(f"{name} must be JSON-serialisable: {exc}") from None
    except ValueError as exc:  # a NaN inside a numpy scalar
        raise ValueError(f"{name} holds a non-finite number: {exc}") from None


def cache_key(**parts) -> str:
    """A stable 16-hex-digit hash of the canonical JSON of ``parts``.

    Pass everything that changes the product, e.g. ``config=model.config(), recipe=RECIPE,
    data=data_digest(Y), seed=seed, source=source_digest("lfdbook.models.cnep")``.  The order of
    the keyword arguments and of dict keys does not matter.
    """
    if not parts:
        raise ValueError("cache_key needs at least one key part")
    text = canonical_json(parts, name="key parts")
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# -- data ----------------------------------------------------------------------------------------
def _is_tensor(obj) -> bool:
    return type(obj).__module__.split(".")[0] == "torch" and hasattr(obj, "detach")


def _feed(h, obj, where: str) -> None:
    if _is_tensor(obj):
        obj = obj.detach().cpu().numpy()
    if isinstance(obj, np.ndarray):
        if obj.dtype == object:
            raise TypeError(f"{where} is an object array: its bytes are not its values")
        arr = np.ascontiguousarray(obj)
        h.update(f"array:{arr.dtype.str}:{arr.shape}:".encode())
        h.update(arr.tobytes())
    elif dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        h.update(f"dataclass:{type(obj).__qualname__}:".encode())
        for f in dataclasses.fields(obj):
            h.update(f"{f.name}=".encode())
            _feed(h, getattr(obj, f.name), f"{where}.{f.name}")
    elif isinstance(obj, Mapping):
        h.update(f"dict:{len(obj)}:".encode())
        for k in sorted(obj, key=str):
            h.update(f"{k!s}=".encode())
            _feed(h, obj[k], f"{where}[{k!r}]")
    elif isinstance(obj, (list, tuple)):
        h.update(f"list:{len(obj)}:".encode())
        for i, v in enumerate(obj):
            _feed(h, v, f"{where}[{i}]")
    elif obj is None or isinstance(obj, (str, bool, numbers.Number, np.generic)):
        if isinstance(obj, (float, np.floating)):
            h.update(f"float:{float(obj).hex()};".encode())  # exact, NaN included
        else:
            h.update(f"{type(obj).__name__}:{obj!r};".encode())
    else:
        raise TypeError(f"{where} must be an array, tensor, dataclass, dict, list or scalar, "
                        f"got {type(obj).__name__}")


def data_digest(*objects) -> str:
    """The sha256 of the exact bytes of ``objects`` (hex).

    Arrays and tensors contribute their dtype, shape and raw bytes, so changing one value by one
    ulp changes the digest; dataclasses (e.g. :class:`~lfdbook.data.demonstrations.
    Demonstrations`), dicts, lists and scalars are walked.
    """
    if not objects:
        raise ValueError("data_digest needs at least one object")
    h = hashlib.sha256()
    for i, obj in enumerate(objects):
        h.update(f"#{i}:".encode())
        _feed(h, obj, f"objects[{i}]")
    return h.hexdigest()


# -- entries -------------------------------------------------------------------------------------
def _check_name(name) -> str:
    if not isinstance(name, str):
        raise TypeError(f"name must be a string, got {type(name).__name__}")
    if not name or name.startswith(".") or "/" in name or os.sep in name:
        raise ValueError(f"name must be a non-empty file-name prefix, got {name!r}")
    return name


def entry_parts(key_parts: Mapping, sources: Iterable[str]) -> dict:
    """The key parts an entry records: ``key_parts`` plus ``"source"`` (the sorted module names
    and their :func:`source_digest`)."""
    if not isinstance(key_parts, Mapping):
        raise TypeError(f"key_parts must be a dict, got {type(key_parts).__name__}")
    if "source" in key_parts:
        raise ValueError("key_parts must not hold 'source': name the modules in sources")
    if isinstance(sources, str) or not isinstance(sources, Iterable):
        raise TypeError(f"sources must be a sequence of module names, got {sources!r}")
    sources = sorted(set(sources))
    if not sources:
        raise ValueError("sources is empty: name the modules that make the product")
    return {**key_parts, "source": {"modules": sources, "digest": source_digest(*sources)}}


def entry_path(name: str, key_parts: Mapping, *, sources: Iterable[str],
               cache_dir: str | Path | None) -> Path | None:
    """The folder ``<cache_dir>/<name>-<key>`` of an entry (``None`` when ``cache_dir`` is None).

    The key is :func:`cache_key` of ``key_parts`` plus the :func:`source_digest` of
    ``sources``.
    """
    return _entry(name, key_parts, sources, cache_dir)[0]


def _entry(name, key_parts, sources, cache_dir) -> tuple[Path | None, dict]:
    name = _check_name(name)
    parts = entry_parts(key_parts, sources)
    if cache_dir is None:
        return None, parts
    if not isinstance(cache_dir, (str, Path)):
        raise TypeError(f"cache_dir must be a path or None, got {type(cache_dir).__name__}")
    return Path(cache_dir) / f"{name}-{cache_key(**parts)}", parts


def is_cached(name: str, key_parts: Mapping, *, sources: Iterable[str],
              cache_dir: str | Path | None) -> bool:
    """Whether :func:`train_or_load` would load (not build) this entry."""
    path = entry_path(name, key_parts, sources=sources, cache_dir=cache_dir)
    return path is not None and (path / KEY_FILE).is_file()


def train_or_load(name: str, key_parts: Mapping, build: Callable[[], T], *,
                  save: Callable[[Path, T], object], load: Callable[[Path], T],
                  sources: Iterable[str], cache_dir: str | Path | None) -> T:
    """``build()`` once for these key parts and keep the product; later calls ``load`` it.

    Parameters
    ----------
    name
        A readable prefix of the entry's folder name (e.g. ``"global-cnp"``).
    key_parts
        Everything that changes the product, JSON-able: model config, recipe, seed, a
        :func:`data_digest` of the training data...  Recorded in the entry's ``key.json``.
    build
        Makes the product (trains, records, scores).
    save
        ``save(folder, product)`` writes the product into an (empty, existing) folder.
    load
        ``load(folder)`` reads it back.
    sources
        The ``lfdbook`` modules that make the product; their :func:`source_digest` (with that of
        every module they import) joins the key, so editing any of them misses the cache.
    cache_dir
        Where entries live; ``None`` always builds and keeps nothing.

    Returns
    -------
    The product, built or loaded.
    """
    for arg, fn in (("build", build), ("save", save), ("load", load)):
        if not callable(fn):
            raise TypeError(f"{arg} must be callable, got {type(fn).__name__}")
    path, parts = _entry(name, key_parts, sources, cache_dir)
    if path is not None and (path / KEY_FILE).is_file():
        return load(path)
    product = build()
    if path is None:
        return product
    def fill(tmp: Path) -> None:
        save(tmp, product)
        (tmp / KEY_FILE).write_text(json.dumps({"name": name, "key": path.name[len(name) + 1:],
                                                "parts": json.loads(canonical_json(parts))},
                                               indent=1, sort_keys=True))

    _write_entry(path, fill)
    return product


def _write_entry(path: Path, fill: Callable[[Path], None]) -> bool:
    """Write an entry atomically: ``fill`` a temporary folder beside ``path``, then rename it
    into place.  Returns False when another process wrote ``path`` first (theirs is kept)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent))
    try:
        fill(tmp)
        try:
            os.rename(tmp, path)
        except OSError:  # another process wrote the same entry first: keep theirs
            if not (path / KEY_FILE).is_file():
                raise
            return False
        return True
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


# -- moving entries between machines ------------------------------------------------------------
def list_entries(root: str | Path) -> set[str]:
    """The finished entries under ``root`` (folders holding a :data:`KEY_FILE`), as paths
    relative to ``root`` (POSIX); empty when ``root`` does not exist."""
    root = Path(root)
    if not root.is_dir():
        return set()
    return {p.parent.relative_to(root).as_posix() for p in root.rglob(KEY_FILE)
            if not p.parent.name.startswith(".")}


def pack_entries(root: str | Path, names: Iterable[str]) -> bytes:
    """The entries ``names`` of :func:`list_entries` under ``root`` as one gzipped tar (bytes),
    so that a worker on another machine can send what it trained back to the driver."""
    import io
    import tarfile

    root = Path(root)
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as tar:
        for name in sorted(names):
            tar.add(root / name, arcname=name)
    return buf.getvalue()


def unpack_entries(payload: bytes, root: str | Path) -> list[str]:
    """Write the entries of a :func:`pack_entries` payload under ``root``; returns the ones
    written.  An entry that ``root`` already holds is kept as it is, and each new one appears
    at once (unpacked beside it, then renamed into place), as :func:`train_or_load` writes."""
    import io
    import tarfile

    if not isinstance(payload, (bytes, bytearray)):
        raise TypeError(f"payload must be bytes, got {type(payload).__name__}")
    root = Path(root)
    written = []
    with tarfile.open(fileobj=io.BytesIO(payload), mode="r:gz") as tar:
        members = tar.getmembers()
        names = sorted({m.name.rsplit("/", 1)[0] for m in members
                        if m.name.endswith("/" + KEY_FILE) or m.name == KEY_FILE})
        for name in names:
            target = root / name
            if (target / KEY_FILE).is_file():
                continue
            prefix = name + "/"

            def fill(tmp: Path, prefix=prefix) -> None:
                for m in members:
                    if m.name.startswith(prefix):
                        tar.extract(m.replace(name=m.name[len(prefix):]), tmp, filter="data")

            if _write_entry(target, fill):
                written.append(name)
    return written
