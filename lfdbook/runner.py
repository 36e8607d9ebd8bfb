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

* ``local`` (the default): :class:`SerialExecutor` or :func:`process_executor`, as above;
* ``ray``: :class:`RayExecutor`, every job a Ray task of one CPU.  Chosen by ``engine="ray"``
  or, without touching the callers, by the environment: ``LFDBOOK_RUNNER=ray`` (``make
  reproduce RUNNER=ray``) starts a local Ray instance sized to the machine, and with
  ``RAY_ADDRESS`` set it joins that cluster instead.  ``processes`` is then the cluster's
  business.  A job's cache entries written on another machine come back to the driver's cache
  folder, so a cluster run leaves the same files as a local one; a worker that dies loses only
  the jobs it was running (Ray retries them), and a re-run finds the finished ones in the cache.

Any other :class:`~concurrent.futures.Executor` can be passed as ``executor``.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os
import sys
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TypeVar

from lfdbook import paths
from lfdbook.validation import check_choice, check_positive_int

__all__ = ["ENGINES", "RUNNER_ENV", "RayExecutor", "SerialExecutor", "make_executor",
           "process_executor", "ray_init", "run_jobs", "selected_engine", "set_threads"]

#: The engines :func:`run_jobs` knows.
ENGINES = ("local", "ray")
#: The environment variable that picks the engine when a caller does not (``local`` by default).
RUNNER_ENV = "LFDBOOK_RUNNER"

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


def selected_engine(engine: str | None = None) -> str:
    """``engine``, or the one :data:`RUNNER_ENV` names, or ``"local"``."""
    if engine is None:
        engine = os.environ.get(RUNNER_ENV, "").strip().lower() or "local"
        if engine not in ENGINES:
            raise ValueError(f"{RUNNER_ENV} must be one of {list(ENGINES)}, got {engine!r}")
        return engine
    return check_choice("engine", engine, ENGINES)


# -- Ray --------------------------------------------------------------------------------------
def ray_init(address: str | None = None, *, num_cpus: int | None = None) -> dict:
    """Connect to Ray once per process; returns the cluster's resources.

    With ``address`` (or ``RAY_ADDRESS`` in the environment) this joins that cluster; otherwise
    it starts a local instance with ``num_cpus`` CPUs (default: every core), bound to loopback
    and without the dashboard, so it starts offline in a few seconds.  A process already
    connected (e.g. to a test's cluster) stays as it is.
    """
    import ray

    if not ray.is_initialized():
        address = address or os.environ.get("RAY_ADDRESS") or None
        if address is not None:
            if not isinstance(address, str):
                raise TypeError(f"address must be a string, got {type(address).__name__}")
            ray.init(address=address, log_to_driver=False)
        else:
            os.environ.setdefault("RAY_AUTH_MODE", "disabled")  # a private local instance
            cpus = ((os.cpu_count() or 1) if num_cpus is None
                    else check_positive_int("num_cpus", num_cpus))
            ray.init(num_cpus=cpus, include_dashboard=False, log_to_driver=False,
                     _node_ip_address="127.0.0.1")
    return ray.cluster_resources()


def _ray_task(fn, args, kwargs, threads, driver):
    """One job on a Ray worker: run it on ``threads`` threads and, when this worker's cache
    folder is not the driver's (another machine), send the entries it wrote back with the
    result.  Returns ``(result, node_id, payload or None)``."""
    import socket

    import ray

    from lfdbook import cache

    set_threads(threads)
    root = Path(paths.CACHE_DIR)
    same = (socket.gethostname(), str(root.resolve())) == tuple(driver)
    before = None if same else cache.list_entries(root)
    result = fn(*args, **kwargs)
    payload = None
    if not same:
        new = cache.list_entries(root) - before
        payload = cache.pack_entries(root, new) if new else None
    return result, ray.get_runtime_context().get_node_id(), payload


class RayExecutor(cf.Executor):
    """An :class:`~concurrent.futures.Executor` whose jobs are Ray tasks of one CPU each.

    Parameters
    ----------
    address
        A Ray cluster to join (default: ``RAY_ADDRESS``, else a local instance; see
        :func:`ray_init`).
    threads
        Torch threads of each task.
    max_retries
        How often Ray re-runs a task whose worker died (Ray's default, 3).

    ``node_ids`` lists the Ray node of every finished job, in the order they finished.
    """

    def __init__(self, address: str | None = None, *, threads: int | None = 1,
                 max_retries: int = 3):
        import ray

        self.threads = None if threads is None else check_positive_int("threads", threads)
        if isinstance(max_retries, bool) or not isinstance(max_retries, int) or max_retries < 0:
            raise ValueError(f"max_retries must be a non-negative integer, got {max_retries!r}")
        ray_init(address)
        self._task = ray.remote(_ray_task).options(num_cpus=1, max_retries=max_retries)
        import socket

        self._driver = (socket.gethostname(), str(Path(paths.CACHE_DIR).resolve()))
        self._refs: list = []
        self.node_ids: list[str] = []

    def submit(self, fn, /, *args, **kwargs):
        from lfdbook import cache

        ref = self._task.remote(fn, args, kwargs, self.threads, self._driver)
        self._refs.append(ref)
        out: cf.Future = cf.Future()

        def finished(inner: cf.Future) -> None:
            try:
                result, node, payload = inner.result()
                if payload is not None:
                    cache.unpack_entries(payload, paths.CACHE_DIR)
            except BaseException as exc:  # noqa: BLE001 - handed to the caller
                out.set_exception(exc)
                return
            self.node_ids.append(node)
            out.set_result(result)

        ref.future().add_done_callback(finished)
        return out

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Cancel the jobs not finished (with ``cancel_futures``); Ray itself stays up for the
        next grid of this process."""
        if cancel_futures:
            import ray

            for ref in self._refs:
                try:
                    ray.cancel(ref)
                except Exception:  # noqa: BLE001 - finished already, or gone with its worker
                    pass
        self._refs = []


def make_executor(processes: int = 1, threads: int | None = 1, *,
                  engine: str | None = None) -> cf.Executor:
    """The executor :func:`run_jobs` would use: a :class:`RayExecutor` for the ``ray`` engine
    (:func:`selected_engine`), else :class:`SerialExecutor` for one process or
    :func:`process_executor`.  For a caller that runs several grids on the same workers (shut
    it down when done)."""
    processes = check_positive_int("processes", processes)
    if selected_engine(engine) == "ray":
        return RayExecutor(threads=threads)
    return SerialExecutor(threads) if processes == 1 else process_executor(processes, threads)


def _raise_failed(future: cf.Future, i: int, jobs: list, desc: str) -> None:
    exc = future.exception()
    if exc is not None:
        exc.add_note(f"in job {i} of {len(jobs)} ({desc}): {jobs[i]!r}")
        raise exc


def run_jobs(fn: Callable[[J], R], jobs: Iterable[J], *, processes: int = 1,
             threads: int | None = 1, desc: str = "jobs", progress: bool = True,
             executor: cf.Executor | None = None, engine: str | None = None) -> list[R]:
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
    engine
        ``"local"`` or ``"ray"`` (:class:`RayExecutor`, ``processes`` ignored) when no
        ``executor`` is given; default: :data:`RUNNER_ENV`, else ``"local"``.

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
        executor = make_executor(min(processes, len(jobs)), threads, engine=engine)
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
