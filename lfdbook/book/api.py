"""The book's API reference: one page per layer, written from each module's ``__all__``.

``__all__`` decides what is public; this module turns it into MyST pages that Sphinx autodoc
fills from the numpydoc docstrings (through ``sphinx.ext.napoleon``).  The harness writes the
pages into the staged book (``api/<layer>.md``) every time it stages, so the reference cannot
fall behind the code.  Nothing is imported here: the modules are read with :mod:`ast`, and the
kind of each name (class, function or data) comes from its definition.
"""

from __future__ import annotations

import ast
import functools
from dataclasses import dataclass
from pathlib import Path

from lfdbook.paths import REPO_ROOT

__all__ = ["LAYERS", "Layer", "module_names", "public_names", "render_page", "write_pages"]


@dataclass(frozen=True)
class Layer:
    """One page of the reference: a title, a lead paragraph and the modules it covers."""

    slug: str
    title: str
    lead: str
    modules: tuple[str, ...]


def _package(name: str) -> tuple[str, ...]:
    """The package ``name`` and its public submodules, sorted (package first)."""
    folder = REPO_ROOT.joinpath(*name.split("."))
    subs = sorted(f"{name}.{p.stem}" for p in folder.glob("*.py")
                  if p.stem != "__init__" and not p.stem.startswith("_"))
    return (name, *subs)


#: The pages in the order the book lists them: the models first, the plumbing last.
LAYERS: tuple[Layer, ...] = (
    Layer("models", "Models", "The neural movement primitives: CNMP and FFNN, CNEP, PEMP, their "
          "phase encodings and the registry that builds a model from its configuration.",
          _package("lfdbook.models")),
    Layer("training", "Training", "One ``fit`` for every model: the context-target sampler, the "
          "training history, checkpoints and resuming.", ("lfdbook.training",)),
    Layer("data", "Data", "The demonstrations container and the data sets of the book: synthetic, "
          "periodic and toy sets, and the real UR10's recordings.", _package("lfdbook.data")),
    Layer("evaluation", "Evaluation", "How a model is scored and two methods compared: via-point "
          "and periodic protocols and the statistics.", _package("lfdbook.evaluation")),
    Layer("baselines", "Baselines", "The methods the neural primitives are compared with: ProMP, "
          "GMM-GMR and Stable MP.", _package("lfdbook.baselines")),
    Layer("control", "Control", "Tracking a trajectory through via points with PID control.",
          _package("lfdbook.control")),
    Layer("sim", "Simulators", "The MuJoCo robots of the book: the planar arm, Adroit, UR10 and "
          "Baxter, and the meshcat export.", _package("lfdbook.sim")),
    Layer("nav", "Navigation", "Social navigation: the world, the Social Force Model, metrics, "
          "scenarios, planners, the CNP controllers, failure prediction and the pipeline.",
          _package("lfdbook.nav")),
    Layer("plumbing", "Plumbing", "What every layer stands on: input validation, seeding, run "
          "profiles, paths, headless defaults, source digests, versioned JSON files and the "
          "results schema.",
          tuple(f"lfdbook.{m}" for m in ("validation", "seeding", "profiles", "paths",
                                         "headless", "sources", "jsonfile", "results", "cache",
                                         "runner")
                if REPO_ROOT.joinpath("lfdbook", f"{m}.py").exists())),
)


def _tree(module: str) -> ast.Module:
    base = REPO_ROOT.joinpath(*module.split("."))
    path = base / "__init__.py" if base.is_dir() else base.with_suffix(".py")
    return ast.parse(path.read_text(), str(path))


def public_names(module: str) -> list[tuple[str, str]]:
    """``(name, directive)`` for each name in ``module.__all__`` (empty without ``__all__``);
    the directive is ``autoclass``, ``autofunction`` or ``autodata``.

    Raises
    ------
    ValueError
        When ``__all__`` is not a literal list of strings, or names something the module does not
        define at its top level.
    """
    kinds, names = _definitions(module)
    if names is None:
        return []
    unknown = [n for n in names if n not in kinds]
    if unknown:
        raise ValueError(f"{module}.__all__ names {unknown}, not defined in the module")
    return [(n, kinds[n]) for n in names]


@functools.cache
def _definitions(module: str, _seen: frozenset = frozenset()) -> tuple[dict[str, str],
                                                                         list[str] | None]:
    """The directive of every top-level name of ``module`` and its ``__all__`` (or ``None``); a
    name imported from another ``lfdbook`` module takes the kind it has there."""
    tree = _tree(module)
    kinds: dict[str, str] = {}
    names = None
    for node in tree.body:
        if (isinstance(node, ast.ImportFrom) and node.level == 0 and node.module
                and node.module.partition(".")[0] == "lfdbook"
                and node.module not in _seen | {module}):
            there, _ = _definitions(node.module, _seen | {module})
            for alias in node.names:
                if alias.name in there:
                    kinds[alias.asname or alias.name] = there[alias.name]
        elif isinstance(node, ast.ClassDef):
            kinds[node.name] = "autoclass"
        elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            kinds[node.name] = "autofunction"
        elif isinstance(node, ast.Assign | ast.AnnAssign):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for target in targets:
                if isinstance(target, ast.Name):
                    if target.id == "__all__":
                        try:
                            names = ast.literal_eval(node.value)
                        except ValueError:
                            raise ValueError(f"{module}.__all__ must be a literal list") from None
                    else:
                        kinds.setdefault(target.id, "autodata")
    return kinds, names


def module_names(layer: Layer) -> dict[str, list[str]]:
    """The public names of each module of ``layer``."""
    return {m: [n for n, _ in public_names(m)] for m in layer.modules}


def render_page(layer: Layer) -> str:
    """The MyST source of one layer's page: per module its docstring (``automodule``), a summary
    table of its public names (``autosummary``) and each name's full entry."""
    out = [f"# {layer.title}", "", layer.lead, ""]
    for module in layer.modules:
        entries = public_names(module)
        out += [f"## `{module}`", "", "```{eval-rst}", f".. automodule:: {module}",
                "   :no-members:", ""]
        if entries:
            out += [".. autosummary::", "   :nosignatures:", ""]
            out += [f"   {name}" for name, _ in entries] + [""]  # automodule set the module
            for name, directive in entries:
                out.append(f".. {directive}:: {module}.{name}")
                if directive == "autoclass":
                    out.append("   :members:")
                out.append("")
        out += ["```", ""]
    return "\n".join(out)


def write_pages(folder: Path) -> list[Path]:
    """Write ``<folder>/<layer>.md`` for every layer, touching only pages whose text changed
    (Sphinx rebuilds by modification time); return the paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for layer in LAYERS:
        page = folder / f"{layer.slug}.md"
        text = render_page(layer)
        if not page.exists() or page.read_text() != text:
            page.write_text(text)
        written.append(page)
    return written
