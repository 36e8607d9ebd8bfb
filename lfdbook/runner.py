"""The one job runner of the package: a grid of independent jobs, results in job order.

Every experiment grid of the book (trainings over methods, seeds and data sets) goes through
:func:`run_jobs`::

    results = run_jobs(train_job, jobs, processes=2, desc="trainings")

* ``fn`` is a picklable top-level function of one job; the jobs are independent and seeded by
  their own arguments, so the results do not depend on ``processes``.
* With ``processes > 1`` the jobs run in ``spawn`` worker processes with one torch thread each
  (small networks spend most of a step in framework overhead: two one-thread trainings side by
  side take about as long as one two-thread training); with ``processes == 1`` they run in this
  process, on ``threads`` threads as well.
* A progress bar counts finished jobs; an error in a job is raised again with a note that names
  the job.
* A grid is resumable through its jobs' own cache (:mod:`lfdbook.cache`): a job that finds its
  product cached returns at once.

The engine is an :class:`concurrent.futures.Executor` (``submit`` a job, gather its future):
:func:`process_executor` makes the local pool; another engine (a cluster's executor) can be passed
as ``executor`` without touching the callers.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os
import sys
from collections.abc import Callable, Iterable
from typing import TypeVar

from lfdbook.validation import check_positive_int

__all__ = ["SerialExecutor", "process_executor", "run_jobs", "set_threads"]

J = TypeVar("J")
R = TypeVar("R")


def set_threads(threads: int | None) -> None:
    """Run this process's jobs on ``threads`` threads (nothing when ``threads`` is None).

    Sets ``OMP_NUM_THREADS`` (which torch reads when a job imports it) and, when torch is
    already imported, ``torch.set_num_threads``; a worker does not import torch for a job that
    does not need it.
    """
    if threads is None:
        return
    os.environ["OMP_NUM_THREADS"] = str(threads)
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(threads)


class SerialExecutor(cf.Executor):
    """An :class:`~concurrent.futures.Executor` that runs each job in this process when it is
    submitted (on ``threads`` torch threads, which the process keeps afterwards)."""

    def __init__(self, threads: int | None = 1):
        self.threads = None if threads is None else check_positive_int("threads", threads)
        self._threads_set = False

    def submit(self, fn, /, *args, **kwargs):
        if not self._threads_set:
            if self.threads is not None:
                try:  # (this process's environment is left alone)
                    import torch
                except ImportError:  # a numpy-only job
                    pass
                else:
                    torch.set_num_threads(self.threads)
            self._threads_set = True
        future: cf.Future = cf.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # noqa: BLE001 - handed to the caller through the future
            future.set_exception(exc)
        return future


def process_executor(processes: int, threads: int | None = 1) -> cf.ProcessPoolExecutor:
    """A pool of ``processes`` ``spawn`` workers, each set to ``threads`` torch threads."""
    processes = check_positive_int("processes", processes)
    threads = None if threads is None else check_positive_int("threads", threads)
    return cf.ProcessPoolExecutor(processes, mp_context=mp.get_context("spawn"),
                                  initializer=set_threads, initargs=(threads,))


def _raise_failed(future: cf.Future, i: int, jobs: list, desc: str) -> None:
    exc = future.exception()
    if exc is not None:
        exc.add_note(f"in job {i} of {len(jobs)} ({desc}): {jobs[i]!r}")
        raise exc


def run_jobs(fn: Callable[[J], R], jobs: Iterable[J], *, processes: int = 1,
             threads: int | None = 1, desc: str = "jobs", progress: bool = True,
             executor: cf.Executor | None = None) -> list[R]:
    """``[fn(job) for job in jobs]``, in worker processes; results in the order of ``jobs``.

    Parameters
    ----------
    fn
        A top-level (picklable) function of one job.
    jobs
        The jobs (picklable); at least one.
    processes
        Worker processes (at most one per job); 1 runs the jobs in this process.
    threads
        Torch threads of each process that runs jobs (this one too when ``processes == 1``);
        ``None`` leaves them alone.
    desc, progress
        The progress bar's label; ``progress=False`` hides it.
    executor
        Run on this :class:`~concurrent.futures.Executor` instead (``processes`` and
        ``threads`` are then the executor's business); it is not shut down.

    Raises
    ------
    Exception
        A failing job's exception (the first to fail), with a note naming the job; the jobs not
        started yet are cancelled.
    """
    if not callable(fn):
        raise TypeError(f"fn must be callable, got {type(fn).__name__}")
    if isinstance(jobs, (str, bytes)) or not isinstance(jobs, Iterable):
        raise TypeError(f"jobs must be an iterable of jobs, got {type(jobs).__name__}")
    jobs = list(jobs)
    if not jobs:
        raise ValueError("jobs is empty")
    processes = check_positive_int("processes", processes)
    if not isinstance(desc, str):
        raise TypeError(f"desc must be a string, got {type(desc).__name__}")
    if executor is not None and not isinstance(executor, cf.Executor):
        raise TypeError(f"executor must be a concurrent.futures.Executor, got "
                        f"{type(executor).__name__}")
    from tqdm.auto import tqdm

    own = executor is None
    if own:
        n = min(processes, len(jobs))
        executor = SerialExecutor(threads) if n == 1 else process_executor(n, threads)
    bar = tqdm(total=len(jobs), desc=desc, unit="job", disable=not progress)
    try:
        futures = []
        for job in jobs:
            futures.append(executor.submit(fn, job))
            if isinstance(executor, SerialExecutor):
                _raise_failed(futures[-1], len(futures) - 1, jobs, desc)
                bar.update(1)
        if not isinstance(executor, SerialExecutor):
            index = {f: i for i, f in enumerate(futures)}
            for future in cf.as_completed(futures):
                _raise_failed(future, index[future], jobs, desc)
                bar.update(1)
        return [f.result() for f in futures]
    finally:
        bar.close()
        if own:
            executor.shutdown(cancel_futures=True)
