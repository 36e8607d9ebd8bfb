"""Why Chapter 5a trains with two hidden layers and Adam at 1e-3: a probe on the periodic sets.

Trains PEMP / CNMP configurations side by side (two one-thread processes) on the simple or
complex set of thesis Section 5.3.1 and prints, every ``--iters / 4`` iterations, the held-out
MSE on the unobserved points of 300 of the 1000 tests, then the final scores on all 1000.  Each
configuration is ``KIND:SIZE:LR`` with a size of ``lfdbook.chapters.pemp_from_scratch.MODEL_SIZES``
(``author`` is the thesis author's one hidden layer of 256, ``thesis`` the book's two).

    .venv/bin/python benchmarks/periodic_probe.py --iters 6000 \
        --configs PEMP:author:3e-4 PEMP:author:1e-3 PEMP:thesis:1e-3 CNMP:thesis:1e-3

Measured on the 2-core CPU machine (simple set, seed 0, 6000 iterations; in an earlier version
of this script that scored the same 300 tests): PEMP author/3e-4 0.201, author/1e-3 0.092,
thesis/1e-3 0.021, CNMP thesis/1e-3 0.247.  Also add ``--validated-promp`` to score the
validation-selected contextual ProMP on the same tests (about a minute).
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def parse_config(text: str) -> dict:
    kind, size, lr = text.split(":")
    return {"kind": kind, "size": size, "lr": float(lr)}


def main():
    from lfdbook.chapters import pemp_from_scratch as px

    parser = argparse.ArgumentParser()
    parser.add_argument("--set", default="simple", choices=list(px.PERIODIC_SETS))
    parser.add_argument("--iters", type=int, default=6000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--configs", nargs="+", default=[
        "PEMP:author:3e-4", "PEMP:author:1e-3", "PEMP:thesis:1e-3", "CNMP:thesis:1e-3"])
    parser.add_argument("--validated-promp", action="store_true")
    args = parser.parse_args()

    configs = [parse_config(c) for c in args.configs]
    jobs = [dict(c, set=args.set, n_iters=args.iters, seed=args.seed,
                 eval_every=max(args.iters // 4, 1), n_curve_tests=300) for c in configs]
    start = time.perf_counter()
    runs = px.run_periodic_grid(jobs, processes=2)
    print(f"{args.set} set, seed {args.seed}, {args.iters} iterations "
          f"({time.perf_counter() - start:.0f} s wall)")
    for text, r in zip(args.configs, runs, strict=True):
        curve = " ".join(f"{i}:{v:.4f}" for i, v in zip(r["curve"]["iters"],
                                                       r["curve"]["unobserved"], strict=True))
        print(f"{text:20s} {r['n_params']:8,d} params {r['wall_s']:6.0f} s  "
              f"300-test curve {curve}  |  1000 tests: unobserved "
              f"{np.mean(r['unobserved']):.4f}, whole {np.mean(r['full']):.4f}")
    if args.validated_promp:
        promp = px.promp_baseline(px.periodic_setup(args.set))
        for name in ("ProMP", "ProMP (oracle count)", "ProMP (frequency only)"):
            p = promp[name]
            print(f"{name:24s} {p['count']:3d} bases: unobserved {p['unobserved'].mean():.4f}, "
                  f"whole {p['full'].mean():.4f}")


if __name__ == "__main__":
    main()
