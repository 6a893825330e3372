"""Worker processes that leave Ctrl-C to the process that started them.

Ctrl-C in a terminal sends SIGINT to every process of the foreground group: the
command and each of its workers. A worker that took it would raise
``KeyboardInterrupt`` wherever it was and print its own traceback, and the pool
would then wait for the tasks in flight before the command could stop. So every
pool of nature-game (the pipeline's stages, :mod:`analysis.tournaments.run`) is
made by :func:`process_pool`:

* its workers ignore SIGINT, from their first instruction: SIGINT is blocked in
  the starting thread while a worker is started (a blocked signal stays blocked
  across ``fork`` and ``exec``), and the worker ignores it, then unblocks it,
  before it runs anything else (a Ctrl-C pending then is discarded);
* the command decides: its own ``KeyboardInterrupt`` (or any other exception)
  leaving the pool cancels the tasks not started and ends the workers at once,
  without waiting for the ones in flight. A normal exit waits for them.

Processes are started with ``spawn`` (fresh interpreters, the same on every
platform, and no fork of a threaded process). A spawned worker imports the project
before its first task, which takes seconds (numba's kernels, pandas, scipy), so a run
of several stages keeps one pool for all of them: :func:`task_pool`, whose batches of
tasks each share a payload (the settings, a library) sent to each worker once.
"""

from __future__ import annotations

import itertools
import multiprocessing
import pickle
import signal
import tempfile
import threading
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import contextmanager
from pathlib import Path
from typing import Any

__all__ = ["TaskPool", "process_pool", "task_pool"]

_CAN_BLOCK = hasattr(signal, "pthread_sigmask")


def _start_worker(initializer: Callable[..., Any] | None, initargs: tuple[Any, ...]) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if _CAN_BLOCK:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    if initializer is not None:
        initializer(*initargs)


def _handle(handler: Any, signum: int, frame: Any) -> None:
    """Do what ``handler`` (a ``signal.signal`` handler) does with a signal that came."""
    if callable(handler):
        handler(signum, frame)
    elif handler == signal.SIG_DFL:
        signal.default_int_handler(signum, frame)


class _Pool(ProcessPoolExecutor):
    """A ``ProcessPoolExecutor`` whose workers are born with SIGINT blocked (see the module)."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        if not _CAN_BLOCK or threading.current_thread() is not threading.main_thread():
            return super().submit(fn, *args, **kwargs)
        # submit starts the workers. SIGINT is blocked here so that they are born with it
        # blocked; another thread (pyarrow's, say) may still take it, so Python's handler is
        # held meanwhile, and a Ctrl-C that came is handled once the worker is started.
        came: list[tuple[int, Any]] = []
        handler = signal.signal(signal.SIGINT, lambda signum, frame: came.append((signum, frame)))
        mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            return super().submit(fn, *args, **kwargs)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)
            signal.signal(signal.SIGINT, handler)
            if came:
                _handle(handler, *came[0])

    def stop(self) -> None:
        """Cancel the tasks not started and end the workers now (the ones in flight are lost)."""
        if hasattr(self, "terminate_workers"):  # Python 3.14
            self.terminate_workers()
            return
        processes = list((getattr(self, "_processes", None) or {}).values())
        self.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            if process.is_alive():
                process.terminate()
        for process in processes:
            process.join()


@contextmanager
def process_pool(
    workers: int,
    *,
    initializer: Callable[..., Any] | None = None,
    initargs: tuple[Any, ...] = (),
) -> Iterator[ProcessPoolExecutor]:
    """A pool of ``workers`` processes that ignore Ctrl-C (see the module docstring).

    Args:
        workers: how many processes.
        initializer: called in each worker with ``initargs`` once it ignores SIGINT.
        initargs: its arguments.

    Yields:
        The pool. Leaving the block by an exception (``KeyboardInterrupt`` among
        them, or a generator closed early) ends the workers at once; leaving it
        normally waits for them.
    """
    pool = _Pool(
        max_workers=workers,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=_start_worker,
        initargs=(initializer, initargs),
    )
    try:
        yield pool
    except BaseException:
        pool.stop()
        raise
    pool.shutdown(wait=True)


#: In a worker of a :class:`TaskPool`: the payload of the batch it last ran a task of, by file.
_PAYLOAD: dict[str, Any] = {}


def _with_payload(function: Callable[..., Any], path: str, args: tuple[Any, ...]) -> Any:
    """``function(payload, *args)``, the payload read from ``path`` once per worker and batch."""
    if _PAYLOAD.get("path") != path:
        _PAYLOAD.clear()  # the previous batch's payload goes before the next one is read
        with open(path, "rb") as file:
            _PAYLOAD["payload"] = pickle.load(file)
        _PAYLOAD["path"] = path
    return function(_PAYLOAD["payload"], *args)


class TaskPool:
    """Worker processes for several batches of tasks, each batch with a payload of its own.

    Made by :func:`task_pool`. A batch's payload (read-only data every task of the batch
    needs: settings, demonstrations, a library) is pickled once to a file of the pool's
    scratch directory, and each worker reads it once, at its first task of the batch,
    instead of receiving it with every task.
    """

    def __init__(self, pool: ProcessPoolExecutor, scratch: Path) -> None:
        self._pool = pool
        self._scratch = scratch
        self._batches = itertools.count()

    def map(
        self, function: Callable[..., Any], payload: Any, arguments: Iterable[tuple[Any, ...]]
    ) -> Iterator[Any]:
        """``function(payload, *args)`` for every ``args`` of ``arguments``, in their order.

        The tasks are all submitted at once and run on the pool's workers; the results are
        yielded in the order of ``arguments`` as they come. An exception of a task is raised
        here, when its result is reached.
        """
        path = self._scratch / f"batch-{next(self._batches)}.pickle"
        with open(path, "wb") as file:
            pickle.dump(payload, file, protocol=pickle.HIGHEST_PROTOCOL)
        futures = [
            self._pool.submit(_with_payload, function, str(path), args) for args in arguments
        ]
        for future in futures:
            yield future.result()


@contextmanager
def task_pool(workers: int) -> Iterator[TaskPool]:
    """A :class:`TaskPool` of ``workers`` processes made by :func:`process_pool`.

    The payload files live in a temporary directory removed when the block is left; the
    workers are ended first, as :func:`process_pool` ends them.
    """
    with (
        tempfile.TemporaryDirectory(prefix="nature-game-tasks-") as scratch,
        process_pool(workers) as pool,
    ):
        yield TaskPool(pool, Path(scratch))
