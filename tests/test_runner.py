"""The one job runner (lfdbook.runner)."""

import concurrent.futures as cf

import pytest

from lfdbook.runner import SerialExecutor, run_jobs


def square(x):
    return x * x


def fail_on_three(x):
    if x == 3:
        raise ValueError("three is bad")
    return x


def square_and_threads(x):
    import os
    import sys

    torch = sys.modules.get("torch")
    return x * x, os.environ.get("OMP_NUM_THREADS"), torch and torch.get_num_threads()


def test_results_come_in_job_order():
    assert run_jobs(square, [3, 1, 2], progress=False) == [9, 1, 4]
    assert run_jobs(square, iter(range(5)), progress=False) == [0, 1, 4, 9, 16]


def test_two_processes_give_the_same_results_on_one_thread_workers():
    jobs = list(range(6))
    two = run_jobs(square_and_threads, jobs, processes=2, progress=False)
    one = run_jobs(square_and_threads, jobs, processes=1, progress=False)
    assert [r[0] for r in two] == [r[0] for r in one] == [x * x for x in jobs]
    assert {r[1] for r in two} == {"1"}  # torch, when a job imports it, runs on one thread
    assert {r[2] for r in one} <= {None, 1}


def test_progress_can_be_shown_or_hidden(capsys):
    run_jobs(square, [1, 2], progress=False, desc="quiet")
    assert "quiet" not in capsys.readouterr().err
    run_jobs(square, [1, 2], progress=True, desc="loud")
    assert "loud" in capsys.readouterr().err


@pytest.mark.parametrize("processes", [1, 2])
def test_an_error_names_its_job(processes):
    with pytest.raises(ValueError, match="three is bad") as info:
        run_jobs(fail_on_three, [1, 3, 5], processes=processes, progress=False)
    assert any("job 1 of 3" in n and "3" in n for n in info.value.__notes__)


def test_another_executor_can_run_the_jobs():
    with cf.ThreadPoolExecutor(2) as ex:
        assert run_jobs(square, [1, 2, 3], executor=ex, progress=False) == [1, 4, 9]
    assert run_jobs(square, [2], executor=SerialExecutor(None), progress=False) == [4]


def test_bad_arguments_name_themselves():
    with pytest.raises(ValueError, match="jobs"):
        run_jobs(square, [], progress=False)
    with pytest.raises(TypeError, match="jobs"):
        run_jobs(square, 3, progress=False)
    with pytest.raises(TypeError, match="fn"):
        run_jobs(3, [1], progress=False)
    with pytest.raises(ValueError, match="processes"):
        run_jobs(square, [1], processes=0, progress=False)
    with pytest.raises(TypeError, match="executor"):
        run_jobs(square, [1], executor=object(), progress=False)
