"""The job runner on Ray (lfdbook.runner.RayExecutor): a two-node cluster on this machine.

The cluster has two one-CPU nodes bound to loopback (the suite runs in a loopback-only network
namespace).  A grid of four short CNEP/CNMP trainings gives the same numbers on it as in this
process, bit for bit, and runs on both nodes; a worker killed in the middle of a grid loses only
its job, and the re-run finds the others in the cache.
"""

import functools
import os
import signal
import sys

import pytest

ray = pytest.importorskip("ray")
from ray.cluster_utils import Cluster  # noqa: E402

from lfdbook import cache  # noqa: E402
from lfdbook.chapters import cnep_benchmarks as cx  # noqa: E402
from lfdbook.runner import RayExecutor, ray_init, run_jobs, selected_engine  # noqa: E402

JOBS = [{"method": m, "dataset": "bimodal", "n_iters": 40, "seed": s}
        for m in ("CNEP", "CNMP") for s in (0, 1)]


@pytest.fixture(scope="module")
def cluster():
    os.environ.setdefault("RAY_AUTH_MODE", "disabled")
    if ray.is_initialized():
        ray.shutdown()
    c = Cluster(initialize_head=True,
                head_node_args={"num_cpus": 1, "node_ip_address": "127.0.0.1",
                                "include_dashboard": False})
    c.add_node(num_cpus=1, node_ip_address="127.0.0.1")
    ray.init(address=c.address, log_to_driver=False)
    # the test functions below travel to the workers by value (the tests are not installed)
    import ray.cloudpickle as cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    yield c
    cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    ray.shutdown()
    c.shutdown()


def _comparable(result: dict) -> dict:
    return {k: v for k, v in result.items() if k != "wall_s"}  # everything but the clock


def test_a_grid_on_two_nodes_equals_the_local_runner_bit_for_bit(cluster):
    assert ray_init()["CPU"] == 2  # joins the test's cluster instead of starting one
    local = run_jobs(cx.train_job, JOBS, processes=1, threads=1, progress=False)
    ex = RayExecutor(threads=1)
    remote = run_jobs(cx.train_job, JOBS, executor=ex, progress=False)
    assert [_comparable(r) for r in remote] == [_comparable(r) for r in local]
    assert len(set(ex.node_ids)) == 2  # both nodes ran jobs


def _train_and_log(job, cache_dir, log_dir, crash_marker):
    """``cached_train_job``, logging every real training; the job with seed 1 of CNMP kills its
    own worker process while ``crash_marker`` exists (once: it removes the marker first)."""
    if job["method"] == "CNMP" and job["seed"] == 1 and os.path.exists(crash_marker):
        os.remove(crash_marker)
        os.kill(os.getpid(), signal.SIGKILL)

    def train():
        with open(os.path.join(log_dir, f"{cx.job_name(job)}.{os.getpid()}"), "w"):
            pass
        return cx.train_job(job)

    return cache.train_or_load(cx.job_name(job), cx.job_cache_key(job), train,
                               save=lambda f, r: (f / "r.json").write_text(__import__("json")
                                                                           .dumps(r)),
                               load=lambda f: __import__("json").loads((f / "r.json")
                                                                       .read_text()),
                               sources=cx.SOURCES, cache_dir=cache_dir)


@pytest.fixture
def crashing(tmp_path):
    """``(fn, store, log, marker)``: :func:`_train_and_log` on a fresh cache, armed to crash."""
    store, log, marker = tmp_path / "cache", tmp_path / "log", tmp_path / "crash-once"
    log.mkdir()
    marker.touch()
    fn = functools.partial(_train_and_log, cache_dir=str(store), log_dir=str(log),
                           crash_marker=str(marker))
    return fn, store, log, marker


def test_a_killed_worker_loses_only_its_job_and_the_rerun_resumes(cluster, crashing):
    fn, store, log, _ = crashing
    with pytest.raises(ray.exceptions.RayError):
        run_jobs(fn, JOBS, executor=RayExecutor(threads=1, max_retries=0), progress=False)
    trained_first = len(list(log.iterdir()))
    results = run_jobs(fn, JOBS, executor=RayExecutor(threads=1), progress=False)
    local = run_jobs(cx.train_job, JOBS, processes=1, threads=1, progress=False)
    assert [_comparable(r) for r in results] == [_comparable(r) for r in local]
    assert len(cache.list_entries(store)) == len(JOBS)
    trained_again = len(list(log.iterdir())) - trained_first
    assert trained_first >= 1 and trained_again < len(JOBS)  # the finished ones were kept


def test_with_ray_retries_a_killed_worker_costs_nothing(cluster, crashing):
    fn, _, _, marker = crashing
    results = run_jobs(fn, JOBS[2:], executor=RayExecutor(threads=1), progress=False)
    assert not marker.exists()  # the worker did die once, and Ray ran its job again
    assert [r["seed"] for r in results] == [0, 1]


def test_cache_entries_travel_between_machines(tmp_path):
    worker, driver = tmp_path / "worker", tmp_path / "driver"
    for name in ("cnep/a-1", "cnep/b-2", "x-3"):
        cache.train_or_load(name.rsplit("/", 1)[-1].split("-")[0], {"n": name},
                            functools.partial(str, name),
                            save=lambda f, p: (f / "p.txt").write_text(p),
                            load=lambda f: (f / "p.txt").read_text(), sources=("lfdbook.cache",),
                            cache_dir=worker / os.path.dirname(name))
    entries = cache.list_entries(worker)
    assert len(entries) == 3
    payload = cache.pack_entries(worker, entries)
    assert sorted(cache.unpack_entries(payload, driver)) == sorted(entries)
    assert cache.list_entries(driver) == entries
    assert cache.unpack_entries(payload, driver) == []  # what is there already is kept
    for e in entries:
        assert (driver / e / "p.txt").read_text() == (worker / e / "p.txt").read_text()
    with pytest.raises(TypeError, match="payload"):
        cache.unpack_entries("not bytes", driver)


def test_the_engine_comes_from_the_argument_or_the_environment(monkeypatch):
    monkeypatch.delenv("LFDBOOK_RUNNER", raising=False)
    assert selected_engine() == "local"
    monkeypatch.setenv("LFDBOOK_RUNNER", "ray")
    assert selected_engine() == "ray" and selected_engine("local") == "local"
    monkeypatch.setenv("LFDBOOK_RUNNER", "dask")
    with pytest.raises(ValueError, match="LFDBOOK_RUNNER"):
        selected_engine()
    with pytest.raises(ValueError, match="engine"):
        selected_engine("spark")
