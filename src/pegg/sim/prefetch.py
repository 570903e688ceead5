"""Rendering overlapped with the controller: the next camera frame is rendered on a background
thread while the caller works on the current one.

``frames.next()`` returns the frame rendered since the previous call and starts rendering the
one after it, so a frame shows the world as it stood when the previous frame was handed over:
one control cycle of sensing delay, as a camera streaming beside the computer has. The render
thread uses the pybullet client while the caller runs, so the caller must not touch the world
(step physics, move bodies) between calls: the closed-loop bench, whose gripper holds still,
is the user; the simulator's trials render in turn with the cycle (``run_attempt``).
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from types import TracebackType
from typing import Generic, TypeVar

__all__ = ["PrefetchedFrames"]

FrameT = TypeVar("FrameT")


class PrefetchedFrames(Generic[FrameT]):
    """``render()`` called on one background thread, one frame ahead of ``next()``; the frames
    come in the order of the calls (the same frames as calling ``render()`` in turn)."""

    def __init__(self, render: Callable[[], FrameT]) -> None:
        self._render = render
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="pegg-render")
        self._pending: Future[FrameT] = self._pool.submit(render)

    def next(self) -> FrameT:
        """The frame rendered ahead (waiting for it if needed); the next one starts rendering."""
        frame = self._pending.result()
        self._pending = self._pool.submit(self._render)
        return frame

    def close(self) -> None:
        """Wait for the frame being rendered and stop the thread."""
        self._pool.shutdown(wait=True)

    def __enter__(self) -> PrefetchedFrames[FrameT]:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        trace: TracebackType | None,
    ) -> None:
        self.close()
