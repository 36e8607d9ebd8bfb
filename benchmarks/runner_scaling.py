"""The job runner on Ray against the in-process pool: the same grid of 8 short trainings.

Rows (all one torch thread per job, the same 8 CNEP/CNMP trainings on the bimodal set):

* ``serial``: :func:`lfdbook.runner.run_jobs` in this process (the baseline of the speed-ups);
* ``pool x2``: the local pool of two ``spawn`` worker processes (what ``make test`` and a
  laptop use);
* ``ray x1`` and ``ray x2``: a local Ray instance with one and with two CPUs
  (:class:`lfdbook.runner.RayExecutor`), started before its row is timed (the start-up time is
  printed apart).

It prints each row's wall time, its speed-up over ``serial``, Ray's speed-up from one worker to
two, and Ray's overhead per task: the difference to the pool of the same width, per job, and
the wall time of 200 empty tasks.  Every row must give the same numbers as ``serial``.

    .venv/bin/python benchmarks/runner_scaling.py     # about 2 minutes on 2 cores
"""

from __future__ import annotations

import os
import time

os.environ.setdefault("RAY_AUTH_MODE", "disabled")

import ray  # noqa: E402

from lfdbook.chapters import cnep_benchmarks as cx  # noqa: E402
from lfdbook.runner import RayExecutor, process_executor, ray_init, run_jobs  # noqa: E402

N_ITERS = int(os.environ.get("RUNNER_SCALING_ITERS", 600))
JOBS = [{"method": m, "dataset": "bimodal", "n_iters": N_ITERS, "seed": s}
        for m in ("CNEP", "CNMP") for s in range(4)]
N_EMPTY = 200
#: One-iteration trainings that bring each worker up (imports, data) before the clock starts.
WARM = [dict(JOBS[i % 2], n_iters=1) for i in range(2)]


def nothing(x):
    return x


def _same(a, b) -> bool:
    strip = lambda r: {k: v for k, v in r.items() if k != "wall_s"}  # noqa: E731
    return [strip(r) for r in a] == [strip(r) for r in b]


def timed(fn):
    start = time.perf_counter()
    out = fn()
    return time.perf_counter() - start, out


def main() -> None:
    rows = {}
    rows["serial"] = timed(lambda: run_jobs(cx.train_job, JOBS, processes=1, threads=1,
                                            progress=False))
    base = rows["serial"][1]
    with process_executor(2, 1) as pool:
        run_jobs(cx.train_job, WARM, executor=pool, progress=False)  # workers up, warm
        rows["pool x2"] = timed(lambda: run_jobs(cx.train_job, JOBS, executor=pool,
                                                 progress=False))
        empty_pool, _ = timed(lambda: run_jobs(nothing, range(N_EMPTY), executor=pool,
                                               progress=False))
    empty_ray = {}
    for cpus in (1, 2):
        start = time.perf_counter()
        ray_init(num_cpus=cpus)
        ex = RayExecutor(threads=1)
        run_jobs(cx.train_job, WARM[:cpus], executor=ex, progress=False)  # workers up, warm
        print(f"ray with {cpus} CPU(s): started in {time.perf_counter() - start:.1f} s")
        rows[f"ray x{cpus}"] = timed(lambda ex=ex: run_jobs(cx.train_job, JOBS, executor=ex,
                                                            progress=False))
        empty_ray[cpus], _ = timed(lambda ex=ex: run_jobs(nothing, range(N_EMPTY), executor=ex,
                                                          progress=False))
        ray.shutdown()

    serial = rows["serial"][0]
    print(f"\n{len(JOBS)} trainings of {N_ITERS} iterations (bimodal CNEP and CNMP, seeds 0-3),"
          f" one thread per job, {os.cpu_count()} cores")
    print(f"{'engine':10s} {'wall s':>8s} {'vs serial':>10s}  same numbers")
    for name, (wall, out) in rows.items():
        print(f"{name:10s} {wall:8.2f} {serial / wall:9.2f}x  {_same(out, base)}")
    print(f"\nray x2 over ray x1: {rows['ray x1'][0] / rows['ray x2'][0]:.2f}x")
    per_job = (rows["ray x2"][0] - rows["pool x2"][0]) / len(JOBS)
    print(f"ray x2 against pool x2: {per_job * 1e3:+.0f} ms per training job")
    print(f"{N_EMPTY} empty jobs: pool x2 {empty_pool * 1e3 / N_EMPTY:.2f} ms per job, "
          f"ray x1 {empty_ray[1] * 1e3 / N_EMPTY:.2f}, ray x2 {empty_ray[2] * 1e3 / N_EMPTY:.2f}")
    assert all(_same(out, base) for _, out in rows.values()), "an engine changed the numbers"


if __name__ == "__main__":
    main()
