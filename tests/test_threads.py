"""pegg.threads: items read ahead and worked on in threads come back in order, errors at their
place, and numpy's BLAS is held to one thread."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from pegg.threads import BLAS_THREAD_VARIABLES, in_order, one_blas_thread


def slow_square(value: int) -> int:
    time.sleep(0.001 * (5 - value % 5))  # later items often finish first
    return value * value


@pytest.mark.parametrize("workers", [0, 1, 2, 3])
def test_results_come_in_the_order_of_the_items_whatever_the_workers(workers):
    results = list(in_order(range(12), slow_square, workers=workers, ahead=2))
    assert results == [(i, i * i) for i in range(12)]


def test_work_runs_on_worker_threads_and_items_are_read_on_another():
    readers, workers = set(), set()

    def items():
        for i in range(4):
            readers.add(threading.current_thread().name)
            yield i

    def work(value: int) -> int:
        workers.add(threading.current_thread().name)
        return value

    assert [r for _, r in in_order(items(), work, workers=2)] == [0, 1, 2, 3]
    assert readers == {"pegg-reader"}
    assert workers and all(name.startswith("pegg-work") for name in workers)


def test_no_workers_runs_everything_in_the_callers_thread():
    names = set()

    def work(value: int) -> int:
        names.add(threading.current_thread().name)
        return value

    assert [r for _, r in in_order(iter(range(3)), work, workers=0)] == [0, 1, 2]
    assert names == {threading.current_thread().name}


def test_an_error_of_the_work_comes_after_the_results_before_it():
    def work(value: int) -> int:
        if value == 3:
            raise ValueError("item 3 is bad")
        return value

    seen = []
    with pytest.raises(ValueError, match="item 3 is bad"):
        for item, _ in in_order(range(8), work, workers=2):
            seen.append(item)
    assert seen == [0, 1, 2]


def test_an_error_of_the_items_comes_after_the_items_before_it():
    def items():
        yield from range(3)
        raise KeyboardInterrupt  # a camera's Ctrl-C, raised on the reader thread

    seen = []
    with pytest.raises(KeyboardInterrupt):
        for item, _ in in_order(items(), slow_square, workers=2):
            seen.append(item)
    assert seen == [0, 1, 2]


def test_closing_early_stops_the_reader_and_closes_the_items():
    read, closed = [], threading.Event()

    def items():
        try:
            for i in range(1000):
                read.append(i)
                yield i
        finally:
            closed.set()

    results = in_order(items(), slow_square, workers=2, ahead=2)
    assert next(results) == (0, 0)
    results.close()
    assert closed.wait(5)
    assert len(read) <= 1 + 2 + 2 + 2  # the first, the queued work, the read-ahead, one more
    assert not [t for t in threading.enumerate() if t.name == "pegg-reader"]


def blas_threads() -> list[int]:
    from threadpoolctl import threadpool_info

    return [pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"]


def test_one_blas_thread_inside_the_block_and_the_count_restored_after(monkeypatch):
    pytest.importorskip("threadpoolctl")
    for name in BLAS_THREAD_VARIABLES:
        monkeypatch.delenv(name, raising=False)
    before = blas_threads()
    if not before:
        pytest.skip("numpy here has no BLAS that threadpoolctl sees")
    with one_blas_thread():
        assert blas_threads() == [1] * len(before)
        product = np.ones((200, 3)) @ np.ones((3, 50))
    assert product[0, 0] == 3.0
    assert blas_threads() == before


def test_a_blas_thread_count_set_by_the_user_is_kept(monkeypatch):
    pytest.importorskip("threadpoolctl")
    before = blas_threads()
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "2")
    with one_blas_thread():
        assert blas_threads() == before


@pytest.mark.parametrize(("cores", "threads"), [({0}, 1), ({0, 1}, 1), ({0, 1, 2, 3}, 3)])
def test_the_network_beside_workers_gets_every_core_but_one(monkeypatch, cores, threads):
    import os

    from pegg.threads import network_threads

    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: cores, raising=False)
    assert network_threads() == threads
