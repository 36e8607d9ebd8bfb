"""Why the global CNP bends less around people than an FFNN (thesis Figure 3.9, notebook 3b).

Notebook 3b finds the thesis' Figure 3.9 reversed: an FFNN trained with Adam keeps larger
distances from people than the global CNP.  This study separates two differences between the
CNP's training and the way it is used:

* **observations**: in training the CNP is conditioned on 1 to 10 random points of the
  demonstrated path (the thesis' recipe), which tell it which way the path bends; at planning
  time it only gets the start and the goal.  Variant ``endpoints`` always conditions training on
  exactly those two points, as at planning time.
* **loss**: the Gaussian negative log-likelihood (Eq. 3.1) lets the model explain a hard part of
  a path by a larger predicted spread instead of a better mean; ``mse`` trains the mean alone,
  as the FFNN is trained.

It trains the 2 x 2 variants (same network as ``train_cnp``, Adam 1e-3 with a cosine decay, 300
SFM demonstrations, ``--iters`` iterations, seed 0) and scores their plans on the first 200
scenes of ``random_static_1000`` with :func:`lfdbook.nav.global_controller.figure_3_9`, with
an Adam-trained FFNN as the reference.  Run::

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/global_cnp_probe.py [--iters 600]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from lfdbook.nav import global_controller as gc
from lfdbook.nav.scenarios import book_suite


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--iters", type=int, default=600)
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    demos = gc.global_training_set(300)
    suite = book_suite("random_static_1000.json")[:200]
    planners = {"FFNN-Adam": gc.GlobalPlanner(
        gc.train_ffnn(demos, n_iters=args.iters, seed=0, optimizer="adam", cosine=True), "ffnn")}
    for endpoints in (False, True):
        for mse in (False, True):
            name = (f"CNP {'start+goal' if endpoints else 'random 1-10'} obs, "
                    f"{'MSE' if mse else 'NLL'}")
            planners[name] = gc.GlobalPlanner(gc.train_cnp_variant(
                demos, endpoints=endpoints, mse=mse, n_iters=args.iters), "cnp")
    result = gc.figure_3_9(planners, suite, compare=("FFNN-Adam", "FFNN-Adam"))
    print(f"{args.iters} iterations, 300 demonstrations, 200 scenes; "
          f"{time.perf_counter() - t0:.0f} s\n")
    print(f"{'':34s}{'closest [m]':>12s}{'intimate':>10s}{'through ped':>13s}{'goal err':>10s}")
    for name, ps in result["per_scene"].items():
        print(f"{name:34s}{np.mean(ps['closest_distance']):12.3f}"
              f"{np.mean(ps['intimate_count']):10.3f}{np.mean(ps['through_ped']):13.3f}"
              f"{np.mean(ps['goal_error']):10.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
