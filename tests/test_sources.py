"""lfdbook.sources: the import walk behind the notebook fingerprint and the cache key."""

from __future__ import annotations

import pytest

from lfdbook import sources


@pytest.fixture
def pkg(tmp_path):
    """A tiny ``lfdbook`` package: a -> b (relative, inside a function), b -> c, d alone."""
    root = tmp_path
    (root / "lfdbook" / "sub").mkdir(parents=True)
    (root / "lfdbook" / "__init__.py").write_text("")
    (root / "lfdbook" / "sub" / "__init__.py").write_text('ENTRY = "lfdbook.d:Thing"\n')
    (root / "lfdbook" / "sub" / "a.py").write_text("def f():\n    from . import b\n")
    (root / "lfdbook" / "sub" / "b.py").write_text("import numpy\nfrom lfdbook.c import X\n")
    (root / "lfdbook" / "c.py").write_text("X = 1\n")
    (root / "lfdbook" / "d.py").write_text("class Thing:\n    pass\n")
    return root


def test_module_imports_follow_relative_function_level_and_entry_point_imports(pkg):
    assert sources.module_imports("lfdbook.sub.a", pkg) == {"lfdbook.sub", "lfdbook.sub.b"}
    assert sources.module_imports("lfdbook.sub.b", pkg) == {"lfdbook.c"}
    assert sources.module_imports("lfdbook.sub", pkg) == {"lfdbook.d"}
    assert sources.transitive_modules(["lfdbook.sub.b"], pkg) == [
        "lfdbook", "lfdbook.c", "lfdbook.d", "lfdbook.sub", "lfdbook.sub.b"]


def test_source_digest_changes_with_the_source_it_covers_only(pkg):
    before = sources.source_digest("lfdbook.c", root=pkg)
    assert sources.source_digest(["lfdbook.c"], root=pkg) == before
    (pkg / "lfdbook" / "d.py").write_text("class Thing:\n    x = 2\n")
    assert sources.source_digest("lfdbook.c", root=pkg) == before
    (pkg / "lfdbook" / "c.py").write_text("X = 2\n")
    assert sources.source_digest("lfdbook.c", root=pkg) != before
    whole = sources.package_digest(pkg)
    (pkg / "lfdbook" / "d.py").write_text("class Thing:\n    x = 3\n")
    assert sources.package_digest(pkg) != whole


def test_bad_names_are_rejected(pkg):
    with pytest.raises(ValueError, match="name: no module 'lfdbook.nope'"):
        sources.module_imports("lfdbook.nope", pkg)
    with pytest.raises(TypeError, match="names must be an iterable"):
        sources.transitive_modules("lfdbook.c", pkg)
    with pytest.raises(ValueError, match="at least one"):
        sources.source_digest(root=pkg)


def test_the_real_package_walk_finds_the_simulator_below_the_world():
    assert "lfdbook.nav.sfm" in sources.transitive_modules(["lfdbook.nav.world"])
