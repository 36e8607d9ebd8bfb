"""The one versioned-JSON writer and reader."""

from __future__ import annotations

import json

import pytest

from lfdbook.jsonfile import dumps_versioned, loads_versioned, read_versioned, write_versioned

BODY = {"n": 2, "items": [{"b": 1, "a": [0.1, 0.2]}, {"b": 2, "a": []}], "note": "é"}


@pytest.mark.parametrize("style", [
    dict(),
    dict(indent=2),
    dict(sort_keys=True, rows="items"),
    dict(key="schema", version_key=None, indent=1),
])
def test_round_trip(tmp_path, style):
    path = write_versioned(tmp_path / "sub" / "a.json", "lfdbook.test", 3, BODY, **style)
    assert path == tmp_path / "sub" / "a.json" and path.read_text().endswith("}\n")
    read_style = {k: v for k, v in style.items() if k in ("key", "version_key")}
    assert read_versioned(path, "lfdbook.test", 3, **read_style) == BODY
    assert loads_versioned(path.read_text(), "lfdbook.test", 3, **read_style) == BODY


def test_header_layouts():
    data = json.loads(dumps_versioned("lfdbook.test", 3, BODY))
    assert list(data)[:2] == ["format", "format_version"]
    assert data["format"] == "lfdbook.test" and data["format_version"] == 3
    one = json.loads(dumps_versioned("lfdbook.test", 3, BODY, key="schema", version_key=None))
    assert list(one)[0] == "schema" and one["schema"] == "lfdbook.test/3"
    assert "format" not in one and "format_version" not in one


def test_rows_are_one_item_per_line():
    text = dumps_versioned("lfdbook.test", 1, BODY, sort_keys=True, rows="items")
    lines = text.splitlines()
    assert lines[0] == ('{"format": "lfdbook.test", "format_version": 1, "n": 2, '
                        '"note": "\\u00e9", "items": [')
    assert lines[1:] == ['{"b":1,"a":[0.1,0.2]},', '{"b":2,"a":[]}', "]}"]


@pytest.mark.parametrize("header,match", [
    ({"format": "lfdbook.other", "format_version": 1}, "not a lfdbook.test file"),
    ({"format_version": 1}, "not a lfdbook.test file"),
    ({"format": "lfdbook.test", "format_version": 2}, "version 2 is not"),
    ({"format": "lfdbook.test", "format_version": "1"}, "version '1' is not"),
    ({"format": "lfdbook.test", "format_version": True}, "version True is not"),
    ({"format": "lfdbook.test"}, "version None is not"),
])
def test_wrong_format_or_version(tmp_path, header, match):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({**header, "n": 1}))
    with pytest.raises(ValueError, match=f"bad.json: .*{match}"):
        read_versioned(path, "lfdbook.test", 1)


@pytest.mark.parametrize("schema,match", [
    ("lfdbook.other/1", "not a lfdbook.test file"),
    ("lfdbook.test", "not a lfdbook.test file"),
    ("lfdbook.test/2", "lfdbook.test version '2' is not supported"),
    (None, "not a lfdbook.test file"),
])
def test_wrong_one_string_header(tmp_path, schema, match):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"schema": schema}))
    with pytest.raises(ValueError, match=f"bad.json: {match}"):
        read_versioned(path, "lfdbook.test", 1, key="schema", version_key=None)


@pytest.mark.parametrize("text", ["{not json", "", "[1, 2]", '"format"'])
def test_not_json_or_not_an_object(tmp_path, text):
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(ValueError, match="bad.json: not "):
        read_versioned(path, "lfdbook.test", 1)
    path.write_bytes(b"\xff\xfe{")
    with pytest.raises(ValueError, match="bad.json: not a UTF-8"):
        read_versioned(path, "lfdbook.test", 1)
    with pytest.raises(ValueError, match="meta: not "):
        loads_versioned(text, "lfdbook.test", 1, where="meta")


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.json"):
        read_versioned(tmp_path / "missing.json", "lfdbook.test", 1)


def test_bad_arguments(tmp_path):
    with pytest.raises(TypeError, match="body"):
        dumps_versioned("lfdbook.test", 1, [1, 2])
    with pytest.raises(ValueError, match="header keys"):
        dumps_versioned("lfdbook.test", 1, {"format": "x"})
    with pytest.raises(TypeError, match="fmt"):
        dumps_versioned("", 1, {})
    with pytest.raises(ValueError, match="version"):
        dumps_versioned("lfdbook.test", 0, {})
    with pytest.raises(TypeError, match="version"):
        read_versioned(tmp_path / "a.json", "lfdbook.test", 1.0)
    with pytest.raises(ValueError, match="differ"):
        dumps_versioned("lfdbook.test", 1, {}, version_key="format")
    with pytest.raises(ValueError, match="rows"):
        dumps_versioned("lfdbook.test", 1, BODY, rows="n")
    with pytest.raises(ValueError, match="indent"):
        dumps_versioned("lfdbook.test", 1, BODY, rows="items", indent=1)
