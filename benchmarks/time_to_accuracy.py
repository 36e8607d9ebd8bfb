"""Wall time until CNEP's bimodal via-point error first falls below a threshold.

The per-iteration cost at the thesis' batch size is mostly framework overhead, so what matters
is how fast a recipe reaches a given accuracy.  Each recipe trains CNEP-2 on the bimodal set and,
every ``--every`` iterations, scores it with the Table 4.1 protocol (mean absolute deviation from
the nearest training demonstration over 50 via-point tests); the clock excludes the scoring.

    .venv/bin/python benchmarks/time_to_accuracy.py --budget 600
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from lfdbook import protocols
from lfdbook.experiments import THESIS_BIMODAL_RECIPE, bimodal_setup, make_bimodal_model
from lfdbook.seeding import seed_everything
from lfdbook.training import fit

RECIPES = {
    "thesis (batch 32, lr 3e-4, n_max = m_max = 10)": dict(THESIS_BIMODAL_RECIPE),
    "small contexts (batch 32, lr 3e-4, n_max 3, m_max 20)":
        dict(THESIS_BIMODAL_RECIPE, n_max=3, m_max=20),
}


def run(name, recipe, *, threshold, budget_s, every, seed):
    train, val, tests = bimodal_setup()
    seed_everything(seed)
    model = make_bimodal_model("CNEP")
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
    parser.add_argument("--budget", type=float, default=600.0, help="seconds per recipe")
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
            ratio = f", {base / hit:.1f}x faster than the thesis recipe" if base else ""
            print(f"  {name}: {hit:.0f} s ({it} iterations){ratio}")


if __name__ == "__main__":
    np.set_printoptions(precision=4)
    main()
