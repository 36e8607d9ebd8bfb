"""CNEP-2 vs a parameter-matched CNMP on the bimodal Table 4.1 protocol, over several seeds.

Both models have the thesis' sizes and train with the thesis recipe (batch 32, n_max = m_max =
10, Adam 3e-4) for the same number of iterations, with the positional-encoding phase; CNEP draws
one set of context times per batch, CNMP one per sample (each model's better setting; see
:mod:`lfdbook.chapters.cnp_from_scratch`).  Runs go to two one-thread processes.  Prints, per seed,
the mean absolute deviation from the nearest training demonstration (the thesis' metric), the MSE to
it, CNEP's routing accuracy, and the mean ± std over seeds with Welch's t-test on the per-seed MADs.

    .venv/bin/python benchmarks/bimodal_cnep_vs_cnmp.py --iters 15000     # about 3 minutes
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy import stats

from lfdbook.chapters.cnp_from_scratch import compare_bimodal


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--iters", type=int, default=15000)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--phase", default="positional", choices=["positional", "linear"])
    args = parser.parse_args()
    start = time.perf_counter()
    rows = compare_bimodal(args.iters, seeds=tuple(args.seeds), phase=args.phase)
    print(f"{args.iters} iterations, {args.phase} phase, seeds {args.seeds} "
          f"({time.perf_counter() - start:.0f} s wall)")
    print(f"{'model':6s} {'seed':>4s} {'MAD':>7s} {'MSE':>8s} {'routing':>8s} {'train s':>8s}")
    for r in rows:
        routing = f"{r['routing']:.3f}" if "routing" in r else "-"
        print(f"{r['kind']:6s} {r['seed']:4d} {r['mad']:7.4f} {r['mse']:8.5f} {routing:>8s} "
              f"{r['wall_s']:8.1f}")
    mads = {k: np.array([r["mad"] for r in rows if r["kind"] == k]) for k in ("CNEP", "CNMP")}
    for k, v in mads.items():
        print(f"{k}: MAD {v.mean():.4f} ± {v.std(ddof=1) if len(v) > 1 else 0:.4f}")
    print(f"CNEP / CNMP mean MAD ratio: {mads['CNEP'].mean() / mads['CNMP'].mean():.2f}")
    if len(args.seeds) > 1:
        t = stats.ttest_ind(mads["CNEP"], mads["CNMP"], equal_var=False)
        print(f"Welch t-test on per-seed MADs: t = {t.statistic:.2f}, p = {t.pvalue:.3f}")


if __name__ == "__main__":
    main()
