"""CNEP vs CNMP on the bimodal Table 4.1 protocol: time input and context sampling.

The evidence behind two findings of the core-models work (see
:mod:`lfdbook.chapters.cnp_from_scratch`):

* with the thesis' linear time input neither model learns the bimodal set within CPU minutes,
  while the positional-encoding phase of PEMP (Eq. 5.1) learns it in seconds;
* with one context per sample, CNEP's gate balances its experts by context size and sends the
  protocol's 2-point contexts to the wrong expert; drawing one set of context times per batch
  (``shared_times``) makes it route by mode.  The "oracle" column scores the best expert for
  each test: a large gap between it and the gate's choice means the experts are fine and the
  gate is not.

All models have the thesis' sizes (one hidden layer of 128; CNMP widened to match) and train
with the thesis recipe (batch 32, n_max = m_max = 10, Adam 3e-4).

    .venv/bin/python benchmarks/bimodal_phase_study.py --iters 20000 --every 5000   # ~8 min
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from lfdbook.chapters.cnp_from_scratch import (
    THESIS_BIMODAL_RECIPE,
    bimodal_setup,
    make_bimodal_model,
)
from lfdbook.evaluation import protocols
from lfdbook.models.cnep import CNEP
from lfdbook.seeding import seed_everything
from lfdbook.training import fit

#: (model, phase, shared_times)
CONFIGS = [
    ("CNEP", "linear", False),
    ("CNMP", "linear", False),
    ("CNEP", "positional", False),
    ("CNEP", "positional", True),
    ("CNMP", "positional", False),
    ("CNMP", "positional", True),
]


def oracle_mad(model: CNEP, train, tests) -> float:
    """Mean over tests of the best single expert's MAD (what a perfect gate would get)."""
    q = torch.as_tensor(train.t, dtype=torch.float32)[None, :, None]
    best = []
    for test in tests:
        ot = torch.as_tensor(test.obs_t, dtype=torch.float32)[None, :, None]
        oy = torch.as_tensor(test.obs_y, dtype=torch.float32)[None]
        with torch.no_grad():
            mean, _, _ = model(ot, oy, torch.ones(1, len(test.obs_t), dtype=torch.bool), q)
        j = protocols.nearest_demo(train, test.obs_t, test.obs_y)
        best.append(np.abs(mean[0].numpy() - train.Y[j][None]).mean(axis=(1, 2)).min())
    return float(np.mean(best))


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--iters", type=int, default=20000)
    parser.add_argument("--every", type=int, default=5000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    train, val, tests = bimodal_setup()
    print(f"thesis recipe {THESIS_BIMODAL_RECIPE}, seed {args.seed}; MAD over 50 via-point tests")
    for kind, phase, shared in CONFIGS:
        name = f"{kind} {phase:10s} {'shared' if shared else 'per-sample'}"
        seed_everything(args.seed)
        model = make_bimodal_model(kind, phase=phase)
        start = time.perf_counter()

        def report(i, m, history, name=name, start=start):
            mad = protocols.evaluate_via_point_tests(
                lambda ot, oy, qt: m.predict(ot, oy, qt).mean, train, tests)["mad"].mean()
            extra = ""
            if isinstance(m, CNEP):
                acc = protocols.routing_accuracy(m, val, n_obs=3, rng=np.random.default_rng(7))[0]
                extra = f"  oracle {oracle_mad(m, train, tests):.3f}  routing {acc:.3f}"
            print(f"{name:34s} it {i:6d} {time.perf_counter() - start:5.0f} s  MAD {mad:.3f}"
                  f"{extra}", flush=True)
            return False

        fit(model, train, None, n_iters=args.iters, seed=args.seed, callback=report,
            callback_every=args.every, progress=False, shared_times=shared,
            **THESIS_BIMODAL_RECIPE)


if __name__ == "__main__":
    main()
