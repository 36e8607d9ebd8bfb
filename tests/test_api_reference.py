"""The book's API reference lists every public name of the public layers."""

from __future__ import annotations

import ast

import pytest
import yaml

from lfdbook.book import api
from lfdbook.paths import REPO_ROOT

LAYER_PACKAGES = ("models", "data", "evaluation", "baselines", "control", "sim", "nav")
PLUMBING = ("training", "validation", "seeding", "profiles", "paths", "headless", "sources",
            "jsonfile", "results")


def _public_modules() -> list[str]:
    names = [f"lfdbook.{m}" for m in PLUMBING]
    for package in LAYER_PACKAGES:
        folder = REPO_ROOT / "lfdbook" / package
        names += [f"lfdbook.{package}.{p.stem}" for p in sorted(folder.glob("*.py"))
                  if p.stem != "__init__" and not p.stem.startswith("_")]
    return names


@pytest.mark.parametrize("module", _public_modules())
def test_every_public_module_has_all(module):
    assert api.public_names(module), f"{module} has no __all__ (or an empty one)"


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    folder = tmp_path_factory.mktemp("api")
    return {p.stem: p.read_text() for p in api.write_pages(folder)}


@pytest.mark.parametrize("module", _public_modules())
def test_every_public_name_appears_in_the_reference(module, pages):
    text = "\n".join(pages.values())
    assert f".. automodule:: {module}" in text
    page = text.split(f".. automodule:: {module}\n", 1)[1].split("```", 1)[0]
    missing = [n for n, _ in api.public_names(module)
               if f"\n   {n}\n" not in page or f":: {module}.{n}\n" not in page]
    assert not missing, f"{module}: not in the API reference: {missing}"


def test_directives_follow_the_definitions(pages):
    text = pages["models"]
    assert ".. autoclass:: lfdbook.models.cnep.CNEP\n   :members:" in text
    assert ".. autofunction:: lfdbook.models.cnp.gaussian_nll" in text
    assert ".. autodata:: lfdbook.sim.arm.LINK_LENGTHS" in pages["sim"]


def test_the_toc_lists_every_page():
    toc = yaml.safe_load((REPO_ROOT / "book" / "_toc.yml").read_text())
    part = next(p for p in toc["parts"] if p["caption"] == "API reference")
    files = [s["file"] for s in part["chapters"][0]["sections"]]
    assert files == [f"api/{layer.slug}" for layer in api.LAYERS]
    assert (REPO_ROOT / "book" / "api" / "index.md").exists()


def test_all_must_name_defined_things(tmp_path, monkeypatch):
    (tmp_path / "lfdbook").mkdir()
    (tmp_path / "lfdbook" / "bad.py").write_text('__all__ = ["missing"]\n')
    monkeypatch.setattr(api, "REPO_ROOT", tmp_path)
    with pytest.raises(ValueError, match=r"lfdbook.bad.__all__ names \['missing'\]"):
        api.public_names("lfdbook.bad")


def test_all_lists_are_literal():
    for module in _public_modules():
        path = REPO_ROOT.joinpath(*module.split(".")).with_suffix(".py")
        tree = ast.parse(path.read_text())
        assert any(isinstance(n, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "__all__" for t in n.targets) for n in tree.body)
