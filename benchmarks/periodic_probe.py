"""PEMP vs CNMP vs the contextual ProMP on the periodic sets (thesis Table 5.1), as a probe.

Trains PEMP (27-dim positional encoding of the step index, scale 0.2) and CNMP (linear time),
both with the frequency context g = cycles / 5 and the author's sizes (one hidden layer of 256,
batch 20, n_max = m_max = 100, Adam 3e-4), and prints the held-out MSE of the 1000-test protocol
(on the unobserved points, and on the whole trajectory as the thesis reports it) every
``--every`` iterations; the validation-selected contextual ProMP is scored on the same tests.
Runs the two networks in two one-thread processes.

    .venv/bin/python benchmarks/periodic_probe.py --set simple --iters 15000 --every 3000
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import time

import numpy as np


def data(set_name: str):
    from lfdbook import periodic

    make = {"simple": periodic.simple_periodic_set, "complex": periodic.complex_periodic_set}
    demos = make[set_name](200, 1200, rng=np.random.default_rng(0))
    train, test = demos.split(0.1, seed=0)
    tests = periodic.periodic_tests(test, 1000, rng=np.random.default_rng(2))
    return train, test, tests


def train_network(args):
    import torch

    from lfdbook import periodic
    from lfdbook.cnp import CNMP
    from lfdbook.pemp import PEMP, step_index_scale
    from lfdbook.seeding import seed_everything
    from lfdbook.training import fit

    kind, set_name, iters, every, seed = args
    torch.set_num_threads(1)
    train, test, tests = data(set_name)
    seed_everything(seed)
    sizes = dict(d_y=1, d_gamma=1, encoder_widths=(256,), latent_dim=256, decoder_widths=(256,))
    model = (PEMP(**sizes, pe_dim=27, pe_scale=step_index_scale(1200)) if kind == "PEMP"
             else CNMP(**sizes))
    lines, start = [], time.perf_counter()

    def report(i, m, history):
        scores = periodic.score_periodic_tests(
            lambda ot, oy, qt, ctx: m.predict(ot, oy, qt, context=ctx).mean, test, tests)
        lines.append(f"{kind:5s} it {i:6d} {time.perf_counter() - start:6.0f} s  "
                     f"train NLL {np.mean(history.loss[-40:]):7.3f}  "
                     f"MSE unobserved {scores.unobserved.mean():.4f}  "
                     f"whole {scores.full.mean():.4f}")
        print(lines[-1], flush=True)
        return False

    fit(model, train, None, n_iters=iters, seed=seed, batch_size=20, n_max=100, m_max=100,
        lr=3e-4, callback=report, callback_every=every, progress=False)
    return lines


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--set", default="simple", choices=["simple", "complex"])
    parser.add_argument("--iters", type=int, default=15000)
    parser.add_argument("--every", type=int, default=3000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    from lfdbook import periodic
    from lfdbook.promp_baseline import ContextualProMP, select_basis_count

    train, test, tests = data(args.set)
    fit_set, val = train.split(0.1, seed=0)
    val_tests = periodic.periodic_tests(val, 1000, rng=np.random.default_rng(1))
    sweep = select_basis_count(fit_set, val, val_tests)
    promp = ContextualProMP(int(sweep.count)).fit(train)
    scores = periodic.score_periodic_tests(promp.predict, test, tests)
    print(f"ProMP ({sweep.count} bases, validation-selected): MSE unobserved "
          f"{scores.unobserved.mean():.4f}  whole {scores.full.mean():.4f}", flush=True)
    jobs = [(kind, args.set, args.iters, args.every, args.seed) for kind in ("PEMP", "CNMP")]
    with mp.get_context("spawn").Pool(2) as pool:
        pool.map(train_network, jobs)


if __name__ == "__main__":
    main()
