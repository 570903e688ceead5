"""Threads of a streamed prediction: items read ahead, worked on in parallel, handed back in order.

:func:`in_order` reads an iterable (a camera source) on a reader thread, a few items ahead,
runs ``work`` on each in a pool of worker threads and yields ``(item, result)`` in the order
of the items, so a stream's outputs are the same as working through the items one by one.
On a CPU of two cores this overlaps a frame's network pass (OpenVINO and ONNX Runtime release
the GIL while they run) with the decoding, the post-processing and the checks of the frames
around it (numpy and OpenCV release it in their array work).

:func:`one_blas_thread` keeps numpy's BLAS (OpenBLAS, MKL) to one thread in a block. The
matrix products of a frame are small (points ``(N, 3)`` times a few planes or normals); a
BLAS that splits them over threads spends far more than it saves, and its threads spin while
they wait, taking the cores the network needs (``docs/benchmarks.md``).
"""

from __future__ import annotations

import contextlib
import os
import queue
import threading
from collections import deque
from collections.abc import Callable, Generator, Iterable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any, Generic, TypeVar

__all__ = ["BLAS_THREAD_VARIABLES", "in_order", "network_threads", "one_blas_thread"]

ItemT = TypeVar("ItemT")
ResultT = TypeVar("ResultT")

BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS")
"""Environment variables that set the BLAS's thread count; one set by the user is kept."""
_POLL_S = 0.1  # how often a blocked reader looks whether it was told to stop


def network_threads() -> int:
    """The runtime threads of a network run beside :func:`in_order`'s workers: every core this
    process may use but one, which is left to the other frames' decoding and checks (at least
    one)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # no affinity call (macOS, Windows)
        cores = os.cpu_count() or 1
    return max(cores - 1, 1)


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """numpy's BLAS limited to one thread inside the block (through ``threadpoolctl``, which
    the ``deploy`` extra installs); unchanged where ``threadpoolctl`` is missing or
    one of :data:`BLAS_THREAD_VARIABLES` is set."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        yield
        return
    if any(os.environ.get(name) for name in BLAS_THREAD_VARIABLES):
        yield
        return
    with threadpool_limits(limits=1, user_api="blas"):
        yield


class _Failed:
    """An error raised by the items' iterator on the reader thread, handed to the caller at
    its place in the order."""

    def __init__(self, error: BaseException) -> None:
        self.error = error


_END = object()


class _Reader(Generic[ItemT]):
    """``items`` iterated on a daemon thread into a queue of at most ``ahead`` items."""

    def __init__(self, items: Iterable[ItemT], ahead: int) -> None:
        self._items = items
        self._queue: queue.Queue[Any] = queue.Queue(maxsize=max(int(ahead), 1))
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="pegg-reader", daemon=True)
        self._thread.start()

    def _put(self, value: Any) -> bool:
        while not self._stop.is_set():
            try:
                self._queue.put(value, timeout=_POLL_S)
                return True
            except queue.Full:
                continue
        return False

    def _run(self) -> None:
        iterator = iter(self._items)
        try:
            for item in iterator:
                if not self._put(item):
                    return
            self._put(_END)
        except BaseException as error:  # handed to the caller, raised there
            self._put(_Failed(error))
        finally:
            close = getattr(iterator, "close", None)
            if close is not None:
                close()  # a generator source (a bag's reader) is closed on its own thread

    def __iter__(self) -> Iterator[ItemT | _Failed]:
        """The items, then the iterator's error (a :class:`_Failed`) where it raised one."""
        while True:
            value = self._queue.get()
            if value is _END:
                return
            yield value
            if isinstance(value, _Failed):
                return

    def stop(self) -> None:
        """Tell the thread to stop and wait for it (it ends after the item it is reading)."""
        self._stop.set()
        self._thread.join()


def in_order(
    items: Iterable[ItemT],
    work: Callable[[ItemT], ResultT],
    workers: int = 2,
    ahead: int = 2,
) -> Generator[tuple[ItemT, ResultT], None, None]:
    """``(item, work(item))`` for every item, in the items' order (module docstring).

    ``workers``: threads running ``work``, up to ``workers`` items at once (0: no thread at
    all, each item worked on in the caller's thread as it is read); ``ahead``: items read
    beyond those being worked on. An error of ``work`` or of the iterator is raised here at
    its item's place, after the results before it. Closing the generator (the caller stops, an
    error, Ctrl-C) stops the reader, drops the items not started and waits for those running.
    """
    if workers < 1:
        for item in items:
            yield item, work(item)
        return
    reader = _Reader(items, ahead)
    pool = ThreadPoolExecutor(max_workers=int(workers), thread_name_prefix="pegg-work")
    pending: deque[tuple[ItemT, Future[ResultT]]] = deque()
    failed: _Failed | None = None
    try:
        for value in reader:
            if isinstance(value, _Failed):
                failed = value
                break
            pending.append((value, pool.submit(work, value)))
            if len(pending) > workers:  # one queued beyond the running ones, none idle
                first, result = pending.popleft()
                yield first, result.result()
        while pending:
            first, result = pending.popleft()
            yield first, result.result()
        if failed is not None:
            raise failed.error
    finally:
        for _, result in pending:
            result.cancel()
        reader.stop()
        pool.shutdown(wait=True)
