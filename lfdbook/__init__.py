"""lfdbook: the helper package of the book *Learning navigation and manipulation primitives
from demonstration*.

The notebooks under ``notebooks/`` import this package; it never imports them.  Importing it is
cheap (no torch, no MuJoCo): each concept lives in its own module and is imported where used.

Modules
-------
profiles
    The ``smoke`` / ``quick`` / ``full`` run profiles and per-profile settings.
seeding
    One call that seeds Python, NumPy and (when installed) PyTorch.
headless
    The environment variables that let everything render without a screen.
meshcat_scene
    A serverless exporter: a MuJoCo model and a recorded ``qpos`` trajectory become a
    self-contained animated HTML page.
arm
    A small planar arm in MuJoCo used by the tour.
toy_data, synthetic
    Seeded demonstration generators (the tour and Chapter 2; the thesis' synthetic sets).
checks
    Input validation shared by the models and the data container.
cnp, cnep, pemp
    The neural movement primitives: CNMP/CNP and FFNN, CNEP, PEMP (Chapter 2).
demos, training
    The demonstrations container; the sampler, ``fit``, checkpoints and resume.
pid, protocols, experiments
    The PID via-point controller, the evaluation protocols, reproduced experiments.
results, targets, report
    The results schema, the thesis' target numbers and the reproduction report.
harness
    Notebook discovery, checks and headless execution (used by ``make`` and the tests).
"""

from lfdbook import headless as _headless

# A reader who opens a notebook in their own Jupyter gets the same headless defaults as the
# harness; values already set in the environment win.
_headless.apply_defaults()

__version__ = "0.1.0"
