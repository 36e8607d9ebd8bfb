"""CNEP vs CNMP on the bimodal Table 4.1 protocol, with a linear and a positional-encoding phase.

A finding of the core-models work (Chapter 2 notes): with the linear time input the gate of CNEP
does not learn, within minutes, that the two modes swap values between t = 0.9 and t = 1, so
the protocol's end-point context is often routed to the wrong expert.  Giving both models the
positional-encoding phase of PEMP (Eq. 5.1) removes that bottleneck.  This script prints the
protocol's mean absolute deviation from the nearest training demonstration during training.

    .venv/bin/python benchmarks/bimodal_phase_study.py --iters 20000 --every 5000
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from lfdbook import protocols
from lfdbook.cnep import CNEP
from lfdbook.cnp import CNMP
from lfdbook.experiments import THESIS_BIMODAL_RECIPE, bimodal_setup
from lfdbook.pemp import PositionalEncoding, step_index_scale
from lfdbook.seeding import seed_everything
from lfdbook.training import fit


def _phase():
    return PositionalEncoding(16, step_index_scale(200))


MODELS = {
    # two hidden layers of 128 per network; the CNMP query network is widened to match
    "CNEP-2, linear time": lambda: CNEP(d_y=1, n_experts=2),
    "CNMP, linear time": lambda: CNMP(d_y=1, decoder_widths=(200, 200)),
    "CNEP-2, positional encoding": lambda: CNEP(d_y=1, n_experts=2, phase=_phase()),
    "CNMP, positional encoding (PEMP)": lambda: CNMP(d_y=1, decoder_widths=(200, 200),
                                                     phase=_phase()),
}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--iters", type=int, default=20000)
    parser.add_argument("--every", type=int, default=5000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    train, val, tests = bimodal_setup()
    print(f"thesis recipe {THESIS_BIMODAL_RECIPE}, seed {args.seed}; MAD over 50 via-point tests")
    for name, make in MODELS.items():
        seed_everything(args.seed)
        model = make()
        start = time.perf_counter()

        def report(i, m, history, name=name, start=start):
            mad = protocols.evaluate_via_point_tests(
                lambda ot, oy, qt: m.predict(ot, oy, qt).mean, train, tests)["mad"].mean()
            extra = ""
            if isinstance(m, CNEP):
                acc = protocols.routing_accuracy(m, val, n_obs=3, rng=np.random.default_rng(7))[0]
                extra = f"  routing {acc:.3f}"
            print(f"{name:34s} it {i:6d} {time.perf_counter() - start:5.0f} s  MAD {mad:.3f}"
                  f"{extra}", flush=True)
            return False

        fit(model, train, None, n_iters=args.iters, seed=args.seed, callback=report,
            callback_every=args.every, progress=False, **THESIS_BIMODAL_RECIPE)


if __name__ == "__main__":
    main()
