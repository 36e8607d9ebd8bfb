"""lfdbook: the package behind the book *Learning navigation and manipulation primitives from
demonstration*.

The notebooks under ``notebooks/`` import this package; it never imports them.  Importing it is
cheap (no torch, no MuJoCo, no Gymnasium): each layer is a subpackage, imported where used.

Layers, from the bottom up (a module imports only from its own layer or the ones below; the rule
is checked by ``tests/test_layers.py`` with import-linter):

plumbing
    :mod:`~lfdbook.validation` (argument checks), :mod:`~lfdbook.paths`,
    :mod:`~lfdbook.seeding`, :mod:`~lfdbook.profiles` (``smoke`` / ``quick`` / ``full``),
    :mod:`~lfdbook.headless`, :mod:`~lfdbook.jsonfile` (versioned JSON files),
    :mod:`~lfdbook.sources` (which code made a product),
    :mod:`~lfdbook.cache` (the one train-or-load cache), :mod:`~lfdbook.runner` (the one job
    runner), :mod:`~lfdbook.results` (the results schema).
:mod:`lfdbook.data`
    The demonstrations container and the chapters' data sets.
:mod:`lfdbook.models`
    The conditional core and the primitives built on it: CNMP, CNEP, PEMP, their phases.
:mod:`lfdbook.training`
    The context/target sampler, ``fit``, checkpoints, resume and cached models.
:mod:`lfdbook.evaluation`
    Via-point and periodic protocols, Chapter 4's saved tests, significance tests.
:mod:`lfdbook.baselines`, :mod:`lfdbook.control`, :mod:`lfdbook.sim`
    The classical movement primitives; the PID via-point controller; the simulated robots.
:mod:`lfdbook.nav`
    Social navigation: the world, the Social Force Model, metrics, planners, the learned
    controllers, failure prediction and the pipeline.
:mod:`lfdbook.chapters`
    One module per notebook: its experiments, tables and figures.
:mod:`lfdbook.book`
    The notebook harness, the thesis' targets, the reproduction report, the API reference.
"""

from lfdbook import headless as _headless

# A reader who opens a notebook in their own Jupyter gets the same headless defaults as the
# harness; values already set in the environment win.
_headless.apply_defaults()

__version__ = "0.1.0"
