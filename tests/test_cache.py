"""The one train-or-load cache (lfdbook.cache): keys, digests, entries."""

import json
from pathlib import Path

import numpy as np
import pytest

from lfdbook import cache, sources


def _build_counter():
    calls = []

    def build():
        calls.append(1)
        return np.arange(5.0) * len(calls)

    return calls, build


def _save(folder, arr):
    np.save(folder / "a.npy", arr)


def _load(folder):
    return np.load(folder / "a.npy")


SRC = ["lfdbook.cache"]


def test_the_key_changes_with_each_part():
    base = {"config": {"width": 64}, "recipe": {"lr": 1e-3}, "data": "ab", "seed": 0,
            "source": "x"}
    key = cache.cache_key(**base)
    assert key == cache.cache_key(**dict(reversed(list(base.items()))))
    for part, value in [("config", {"width": 65}), ("recipe", {"lr": 2e-3}), ("data", "ac"),
                        ("seed", 1), ("source", "y")]:
        assert cache.cache_key(**{**base, part: value}) != key, part
    assert cache.cache_key(**base, extra=None) != key


def test_bad_key_parts_are_refused():
    with pytest.raises(ValueError, match="at least one"):
        cache.cache_key()
    with pytest.raises(ValueError, match="non-finite"):
        cache.cache_key(lr=float("nan"))
    with pytest.raises(TypeError, match="JSON"):
        cache.cache_key(data=np.zeros(3))
    assert cache.cache_key(seed=np.int64(3)) == cache.cache_key(seed=3)


def test_the_data_digest_is_byte_exact():
    x = np.linspace(0, 1, 50)
    d = cache.data_digest(x)
    assert cache.data_digest(x.copy()) == d
    y = x.copy()
    y[17] = np.nextafter(y[17], 2.0)  # one ulp
    assert cache.data_digest(y) != d
    assert cache.data_digest(x.astype(np.float32)) != d  # dtype
    assert cache.data_digest(x.reshape(5, 10)) != d  # shape
    assert cache.data_digest(x[::2]) == cache.data_digest(np.ascontiguousarray(x[::2]))
    assert cache.data_digest([x, None], {"b": 1}) != cache.data_digest([x, None], {"b": 2})
    with pytest.raises(TypeError, match="objects"):
        cache.data_digest(object())
    with pytest.raises(ValueError, match="at least one"):
        cache.data_digest()


def test_the_data_digest_reads_tensors_as_arrays():
    torch = pytest.importorskip("torch")
    x = np.arange(6, dtype=np.float32)
    assert cache.data_digest(torch.from_numpy(x)) == cache.data_digest(x)


def _edit(monkeypatch, filename, extra):
    """Make every digest read ``filename`` with ``extra`` appended (an edit, without writing)."""
    real = sources.read_bytes

    def read(path):
        data = real(path)
        return data + extra.encode() if Path(path).as_posix().endswith(filename) else data

    monkeypatch.setattr(sources, "read_bytes", read)


def test_an_edit_to_a_model_module_changes_the_digest_of_what_imports_it(monkeypatch):
    files = sources.transitive_modules(["lfdbook.models.registry"])
    assert "lfdbook.models.cnp" in files and "lfdbook.validation" in files
    before = sources.source_digest("lfdbook.models.registry")
    unrelated = sources.source_digest("lfdbook.nav.sfm")
    _edit(monkeypatch, "lfdbook/models/cnp.py", "\n# an edit\n")
    assert sources.source_digest("lfdbook.models.registry") != before
    assert sources.source_digest("lfdbook.nav.sfm") == unrelated


def test_an_edit_to_the_simulator_misses_the_demonstration_cache(monkeypatch, tmp_path):
    from lfdbook.nav.learning import SFM_SOURCES

    assert "lfdbook.nav.sfm" in sources.transitive_modules(SFM_SOURCES)
    assert "lfdbook.nav.world" in sources.transitive_modules(SFM_SOURCES)
    calls, build = _build_counter()
    args = dict(save=_save, load=_load, sources=SFM_SOURCES, cache_dir=tmp_path)
    cache.train_or_load("demos", {"n": 3}, build, **args)
    cache.train_or_load("demos", {"n": 3}, build, **args)
    assert len(calls) == 1
    _edit(monkeypatch, "lfdbook/nav/sfm.py", "\n# an edit\n")
    cache.train_or_load("demos", {"n": 3}, build, **args)
    assert len(calls) == 2


def test_a_model_source_edit_misses_cached_model(monkeypatch, tmp_path):
    torch = pytest.importorskip("torch")
    from lfdbook.models.cnp import CNMP
    from lfdbook.training import cached_model

    calls = []

    def train():
        calls.append(1)
        torch.manual_seed(0)
        return CNMP(d_y=1, encoder_widths=(8,), latent_dim=8, decoder_widths=(8,))

    a = cached_model("m", {"seed": 0}, train, cache_dir=tmp_path)
    b = cached_model("m", {"seed": 0}, train, cache_dir=tmp_path)
    assert len(calls) == 1
    torch.testing.assert_close(a.state_dict(), b.state_dict())
    _edit(monkeypatch, "lfdbook/models/cnp.py", "\n# an edit\n")
    cached_model("m", {"seed": 0}, train, cache_dir=tmp_path)
    assert len(calls) == 2


def test_a_second_call_loads_and_records_its_key(tmp_path):
    calls, build = _build_counter()
    first = cache.train_or_load("x", {"seed": 1}, build, save=_save, load=_load, sources=SRC,
                                cache_dir=tmp_path)
    again = cache.train_or_load("x", {"seed": 1}, build, save=_save, load=_load, sources=SRC,
                                cache_dir=tmp_path)
    assert len(calls) == 1
    np.testing.assert_array_equal(first, again)
    (entry,) = tmp_path.iterdir()
    assert entry.name.startswith("x-") and not list(tmp_path.glob(".*"))
    record = json.loads((entry / cache.KEY_FILE).read_text())
    assert record["parts"]["seed"] == 1 and record["parts"]["source"]["modules"] == SRC
    assert cache.is_cached("x", {"seed": 1}, sources=SRC, cache_dir=tmp_path)
    assert not cache.is_cached("x", {"seed": 2}, sources=SRC, cache_dir=tmp_path)


def test_no_cache_dir_always_builds(tmp_path):
    calls, build = _build_counter()
    for _ in range(2):
        cache.train_or_load("x", {"seed": 1}, build, save=_save, load=_load, sources=SRC,
                            cache_dir=None)
    assert len(calls) == 2
    assert cache.entry_path("x", {"seed": 1}, sources=SRC, cache_dir=None) is None


def test_a_failed_save_leaves_no_entry(tmp_path):
    def bad_save(folder, product):
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        cache.train_or_load("x", {"s": 1}, lambda: 1, save=bad_save, load=_load, sources=SRC,
                            cache_dir=tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_bad_arguments_name_themselves(tmp_path):
    args = dict(save=_save, load=_load, sources=SRC, cache_dir=tmp_path)
    with pytest.raises(ValueError, match="name"):
        cache.train_or_load("a/b", {}, lambda: 1, **args)
    with pytest.raises(TypeError, match="name"):
        cache.train_or_load(3, {}, lambda: 1, **args)
    with pytest.raises(TypeError, match="key_parts"):
        cache.train_or_load("a", [1], lambda: 1, **args)
    with pytest.raises(TypeError, match="build"):
        cache.train_or_load("a", {}, 1, **args)
    with pytest.raises(ValueError, match="source"):
        cache.train_or_load("a", {"source": 1}, lambda: 1, **args)
    with pytest.raises(ValueError, match="sources"):
        cache.train_or_load("a", {}, lambda: 1, **{**args, "sources": []})
    with pytest.raises(TypeError, match="sources"):
        cache.train_or_load("a", {}, lambda: 1, **{**args, "sources": "lfdbook.cache"})
    with pytest.raises(ValueError, match="lfdbook modules"):
        sources.source_digest("numpy")
    with pytest.raises(ValueError, match="no module"):
        sources.source_digest("lfdbook.no_such_module")
    with pytest.raises(TypeError, match="cache_dir"):
        cache.train_or_load("a", {}, lambda: 1, **{**args, "cache_dir": 3})


def test_the_cache_module_loads_without_torch():
    import subprocess
    import sys

    code = "import sys, lfdbook.cache, lfdbook.runner; assert 'torch' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)
