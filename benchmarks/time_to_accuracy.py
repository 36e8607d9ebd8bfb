"""Wall time until CNEP's bimodal via-point error first falls below a threshold.

The per-iteration cost at the thesis' batch size is mostly framework overhead, so what matters
is how fast a recipe reaches a given accuracy.  Each recipe trains CNEP-2 on the bimodal set and,
every ``--every`` iterations, scores it with the Table 4.1 protocol (mean absolute deviation from
the nearest training demonstration over 50 via-point tests); the clock excludes the scoring.

The thesis recipe uses the linear time input and one context per sample, as the author's code
did; the other recipes use the positional-encoding phase and one set of context times per batch
(why: :mod:`lfdbook.chapters.cnp_from_scratch`).  A recipe that never reaches the threshold within
the budget is reported as such; the speed-up is then a lower bound.

    .venv/bin/python benchmarks/time_to_accuracy.py --budget 300
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from lfdbook.chapters.cnp_from_scratch import (
    THESIS_BIMODAL_RECIPE,
    bimodal_setup,
    make_bimodal_model,
)
from lfdbook.evaluation import protocols
from lfdbook.seeding import seed_everything
from lfdbook.training import cosine_schedule, fit

_COSINE = cosine_schedule()

RECIPES = {
    "thesis (linear t, batch 32, lr 3e-4)": dict(THESIS_BIMODAL_RECIPE, phase="linear"),
    "PE phase, shared times, lr 3e-4": dict(THESIS_BIMODAL_RECIPE, phase="positional",
                                              shared_times=True),
    "PE phase, shared times, lr 1e-3 cosine/20k": dict(
        THESIS_BIMODAL_RECIPE, phase="positional", shared_times=True, lr=1e-3,
        lr_schedule=lambda i, n: _COSINE(min(i, 20000), 20000)),  # then stays at 5%
}


def run(name, recipe, *, threshold, budget_s, every, seed):
    train, val, tests = bimodal_setup()
    seed_everything(seed)
    model = make_bimodal_model("CNEP", phase=recipe.pop("phase"))
    clock = {"train": 0.0, "last": time.perf_counter(), "hit": None, "it": None}

    def callback(i, m, history):
        now = time.perf_counter()
        clock["train"] += now - clock["last"]
        res = protocols.evaluate_via_point_tests(
            lambda ot, oy, qt: m.predict(ot, oy, qt).mean, train, tests)
        mad = float(res["mad"].mean())
        print(f"  {name[:24]:24s} it {i:6d}  {clock['train']:6.0f} s  MAD {mad:.4f}", flush=True)
        clock["last"] = time.perf_counter()
        if mad < threshold:
            clock["hit"], clock["it"] = clock["train"], i
            return True
        return clock["train"] > budget_s

    fit(model, train, None, n_iters=10**6, seed=seed, callback=callback, callback_every=every,
        progress=False, **recipe)
    return clock["hit"], clock["it"]


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--threshold", type=float, default=0.02)
    parser.add_argument("--budget", type=float, default=300.0, help="seconds per recipe")
    parser.add_argument("--every", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    results = {}
    for name, recipe in RECIPES.items():
        print(name, flush=True)
        results[name] = run(name, dict(recipe), threshold=args.threshold, budget_s=args.budget,
                            every=args.every, seed=args.seed)
    print(f"\nwall time (training only) until MAD < {args.threshold}:")
    base = results[next(iter(RECIPES))][0]
    for name, (hit, it) in results.items():
        if hit is None:
            print(f"  {name}: not reached within {args.budget:.0f} s")
        else:
            if base:
                ratio = f", {base / hit:.1f}x faster than the thesis recipe"
            else:  # the thesis recipe ran out of budget: its time is at least the budget
                ratio = f", at least {args.budget / hit:.1f}x faster than the thesis recipe"
            print(f"  {name}: {hit:.0f} s ({it} iterations){ratio}")


if __name__ == "__main__":
    np.set_printoptions(precision=4)
    main()
