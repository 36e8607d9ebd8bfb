"""Versioned JSON: the one writer and reader of the package's JSON files with a format header.

Every JSON file the package writes for later reading starts with a header that names its format
and version, so that a reader refuses a file of another kind, or of a version it does not know,
with a message naming the file instead of failing somewhere in the middle.  Two header styles are
in use, and both are read by the same functions:

* a name and a number, ``{"format": "lfdbook.nav.suite", "format_version": 1, ...}`` (the
  default: ``key="format"``, ``version_key="format_version"``);
* one string, ``{"schema": "lfdbook.results/2", ...}`` (``key="schema"``, ``version_key=None``:
  the version is written after a slash).

:func:`write_versioned` / :func:`read_versioned` work on files, :func:`dumps_versioned` /
:func:`loads_versioned` on text (e.g. the metadata string inside an ``.npz``).  The body the
reader returns is the object without its header keys, the inverse of what the writer was given.
"""

from __future__ import annotations

import json
from pathlib import Path

from lfdbook.validation import check_positive_int

__all__ = ["dumps_versioned", "loads_versioned", "read_versioned", "write_versioned"]


def _header(fmt: str, version: int, key: str, version_key: str | None) -> dict:
    if not isinstance(fmt, str) or not fmt:
        raise TypeError(f"fmt must be a non-empty string, got {fmt!r}")
    version = check_positive_int("version", version)
    if not isinstance(key, str) or not key:
        raise TypeError(f"key must be a non-empty string, got {key!r}")
    if version_key is not None and (not isinstance(version_key, str) or not version_key):
        raise TypeError(f"version_key must be a non-empty string or None, got {version_key!r}")
    if version_key is None:
        return {key: f"{fmt}/{version}"}
    if version_key == key:
        raise ValueError(f"key and version_key must differ, both are {key!r}")
    return {key: fmt, version_key: version}


def dumps_versioned(fmt: str, version: int, body: dict, *, key: str = "format",
                    version_key: str | None = "format_version", indent: int | None = None,
                    sort_keys: bool = False, rows: str | None = None) -> str:
    """The JSON text of ``body`` behind a header naming ``fmt`` and ``version``.

    Parameters
    ----------
    fmt
        Name of the format, e.g. ``"lfdbook.nav.suite"``.
    version
        Its version, a positive integer.
    body
        The content (a dict of JSON-writable values, without the header keys).
    key, version_key
        Header keys: the format name goes under ``key`` and the version under ``version_key``;
        with ``version_key=None`` one string ``"<fmt>/<version>"`` goes under ``key``.
    indent, sort_keys
        As in :func:`json.dumps`; the header comes first unless ``sort_keys`` is set.
    rows
        Name of a list in ``body`` to write last, one compact item per line in its own key
        order (a diff of the file then shows which items changed); the rest is written on the
        first line.  Not with ``indent``.

    Returns
    -------
    str
        The text, without a final newline.

    Raises
    ------
    TypeError
        If ``body`` is not a dict or a header argument has the wrong type.
    ValueError
        If ``body`` holds a header key, or ``rows`` does not name a list of ``body``.
    """
    header = _header(fmt, version, key, version_key)
    if not isinstance(body, dict):
        raise TypeError(f"body must be a dict, got {type(body).__name__}")
    clash = sorted(set(header) & set(body))
    if clash:
        raise ValueError(f"body must not hold the header keys {clash}")
    data = {**header, **body}
    if rows is None:
        return json.dumps(data, indent=indent, sort_keys=sort_keys)
    if indent is not None:
        raise ValueError("rows writes one item per line and cannot be combined with indent")
    if not isinstance(body.get(rows), list):
        raise ValueError(f"rows={rows!r} must name a list in body")
    items = data.pop(rows)
    lines = [json.dumps(item, separators=(",", ":")) for item in items]
    head = json.dumps(data, sort_keys=sort_keys)[:-1]
    return head + f", {json.dumps(rows)}: [\n" + ",\n".join(lines) + "\n]}"


def write_versioned(path: str | Path, fmt: str, version: int, body: dict, *,
                    key: str = "format", version_key: str | None = "format_version",
                    indent: int | None = None, sort_keys: bool = False,
                    rows: str | None = None) -> Path:
    """Write ``body`` behind its format header to ``path`` (UTF-8, final newline).

    Parameters
    ----------
    path
        Target file; its parent folders are created.
    fmt, version, body, key, version_key, indent, sort_keys, rows
        As in :func:`dumps_versioned`.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    text = dumps_versioned(fmt, version, body, key=key, version_key=version_key, indent=indent,
                           sort_keys=sort_keys, rows=rows)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text + "\n", encoding="utf-8")
    return path


def loads_versioned(text: str, fmt: str, version: int, *, key: str = "format",
                    version_key: str | None = "format_version", where: str = "<text>") -> dict:
    """The body of versioned JSON ``text`` after checking its header.

    Parameters
    ----------
    text
        The JSON text.
    fmt, version
        The format name and version the text must carry.
    key, version_key
        Where the header holds them (see :func:`dumps_versioned`).
    where
        What the text is, for messages (e.g. the file it came from).

    Returns
    -------
    dict
        The top-level object without its header keys.

    Raises
    ------
    ValueError
        Naming ``where``, if the text is not JSON, not a JSON object, of another format, or of
        another version.
    """
    header = _header(fmt, version, key, version_key)
    try:
        data = json.loads(text)
    except ValueError as exc:
        raise ValueError(f"{where}: not valid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{where}: not a {fmt} file (expected a JSON object at the top level, "
                         f"got {type(data).__name__})")
    found = data.get(key)
    if version_key is None:
        name, _, found_version = found.rpartition("/") if isinstance(found, str) else ("", "",
                                                                                       found)
    else:
        name, found_version = found, data.get(version_key)
    if name != fmt:
        raise ValueError(f"{where}: not a {fmt} file ({key} is {found!r}, expected "
                         f"{header[key]!r})")
    if found != header[key] or (version_key is not None and (
            isinstance(found_version, bool) or found_version != version)):
        raise ValueError(f"{where}: {fmt} version {found_version!r} is not supported "
                         f"(expected {version})")
    return {k: v for k, v in data.items() if k not in header}


def read_versioned(path: str | Path, fmt: str, version: int, *, key: str = "format",
                   version_key: str | None = "format_version") -> dict:
    """The body of the versioned JSON file ``path`` after checking its header.

    Parameters
    ----------
    path
        A file written by :func:`write_versioned` (or with the same header).
    fmt, version, key, version_key
        As in :func:`loads_versioned`.

    Returns
    -------
    dict
        The file's top-level object without its header keys.

    Raises
    ------
    FileNotFoundError
        If there is no file at ``path``.
    ValueError
        Naming the file, if it is not UTF-8 JSON, not a JSON object, of another format, or of
        another version.
    """
    _header(fmt, version, key, version_key)  # bad arguments fail before the file is read
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not a UTF-8 text file ({exc})") from None
    return loads_versioned(text, fmt, version, key=key, version_key=version_key, where=str(path))
