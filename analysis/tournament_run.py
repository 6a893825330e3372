"""Running a tournament: here, on local processes, or on a Dask cluster, streamed to disk.

:func:`run_tournament` opens the results directory
(:class:`analysis.tournament_store.TournamentStore`), prepares the scenarios
(reads or estimates their games, here), then plays every unfinished unit
(:func:`analysis.tournament.play_unit`) with one of three engines and writes
each unit's results as soon as it arrives:

* ``jobs=1``: one after the other, in this process;
* ``jobs=N``: on ``N`` local processes (``concurrent.futures``, started with
  ``spawn``);
* ``scheduler="tcp://host:8786"``: on the workers of a Dask cluster
  (``dask.distributed``; optional, ``pip install 'nature-game[cluster]'``).
  The workers need nature-game installed; they only compute, and this
  process writes every file, so they need not share its disk.

A unit's results depend only on the tournament, so all three give the same
tables. Interrupted (Ctrl-C, or the process killed), the finished units stay
on disk and ``resume=True`` plays the rest.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, wait
from contextlib import closing
from typing import Any

from analysis.tournament import Tournament, TournamentError, play_unit
from analysis.tournament_store import TournamentResult, TournamentStore
from nature_game.errors import NatureGameError
from nature_game.workers import process_pool

__all__ = ["SchedulerError", "connect", "run_tasks", "run_tournament"]

#: How long to wait for a Dask scheduler to answer, in seconds.
CONNECT_TIMEOUT = 10.0

Progress = Callable[[int, int], None]


class SchedulerError(NatureGameError, RuntimeError):
    """A Dask scheduler that cannot be reached or used; the message says which and why."""


def connect(address: str, *, timeout: float = CONNECT_TIMEOUT) -> Any:
    """A ``distributed.Client`` of the scheduler at ``address``, with at least one worker.

    Raises:
        SchedulerError: when dask.distributed is missing, the scheduler does not answer
            within ``timeout`` seconds, or it has no worker within that time.
    """
    try:
        from distributed import Client
    except ImportError as err:
        raise SchedulerError(
            "running on a Dask cluster needs dask.distributed: pip install 'nature-game[cluster]'"
        ) from err
    try:
        client = Client(address, timeout=f"{timeout}s", set_as_default=False)
    except (OSError, TimeoutError, ValueError) as err:
        raise SchedulerError(
            f"could not reach the Dask scheduler at {address} within {timeout:g} s ({err}); "
            "start one with `dask scheduler` and workers with `dask worker ADDRESS`"
        ) from err
    try:
        if not client.scheduler_info().get("workers"):
            client.wait_for_workers(1, timeout=timeout)
    except (OSError, TimeoutError) as err:
        client.close()
        raise SchedulerError(
            f"the Dask scheduler at {address} has no workers (waited {timeout:g} s): start "
            f"some with `dask worker {address}`"
        ) from err
    return client


def run_tasks(
    function: Callable[..., Any],
    tasks: Sequence[tuple[Any, ...]],
    *,
    jobs: int = 1,
    scheduler: Any = None,
    timeout: float = CONNECT_TIMEOUT,
) -> Iterator[tuple[int, Any]]:
    """``(index, function(*tasks[index]))`` for every task, as each finishes.

    Serial (``jobs=1``), on ``jobs`` local processes, or on a Dask cluster:
    ``scheduler`` is its address (connected to, and closed at the end, here) or a
    client from :func:`connect` (left open). Closing the iterator early (or an
    exception, or Ctrl-C) cancels the tasks not yet started.
    """
    if jobs < 1:
        raise TournamentError(f"jobs must be a positive integer, not {jobs}")
    if scheduler is not None:
        client = connect(scheduler, timeout=timeout) if isinstance(scheduler, str) else scheduler
        try:
            yield from _on_dask(function, tasks, client)
        finally:
            if client is not scheduler:
                client.close()
    elif jobs == 1 or len(tasks) <= 1:
        for index, args in enumerate(tasks):
            yield index, function(*args)
    else:
        yield from _on_processes(function, tasks, jobs)


def _on_processes(
    function: Callable[..., Any], tasks: Sequence[tuple[Any, ...]], jobs: int
) -> Iterator[tuple[int, Any]]:
    with process_pool(min(jobs, len(tasks))) as pool:
        pending = {pool.submit(function, *args): index for index, args in enumerate(tasks)}
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                yield pending.pop(future), future.result()


def _on_dask(
    function: Callable[..., Any], tasks: Sequence[tuple[Any, ...]], client: Any
) -> Iterator[tuple[int, Any]]:
    from distributed import as_completed

    futures: dict[Any, int] = {}
    try:
        futures = {
            client.submit(function, *args, pure=False): index for index, args in enumerate(tasks)
        }
        for future in as_completed(list(futures), loop=client.loop):
            yield futures[future], future.result()
    finally:
        for future in futures:
            future.cancel()


def run_tournament(
    tournament: Tournament,
    out: str | os.PathLike[str],
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    resume: bool = False,
    force: bool = False,
    progress: Progress | None = None,
    connect_timeout: float = CONNECT_TIMEOUT,
) -> TournamentResult:
    """Play ``tournament`` into the results directory ``out`` (see the module docstring).

    Args:
        tournament: what to play.
        out: the results directory (:mod:`analysis.tournament_store`).
        jobs: local processes (ignored with ``scheduler``).
        scheduler: a Dask scheduler's address, to play on its cluster.
        resume: finish the tournament already begun in ``out``.
        force: replace another tournament in ``out``.
        progress: called with (matches finished, matches in all) as units finish.
        connect_timeout: seconds to wait for the Dask scheduler and a worker.

    Returns:
        The finished tournament's tables (equal to what ``load_tournament(out)`` reads).

    Raises:
        ResultsDirectoryError: ``out`` cannot take the tournament (nothing is written).
        SchedulerError: the scheduler cannot be used (nothing is written).
    """
    store = TournamentStore.start(out, tournament, resume=resume, force=force)
    prepared = tournament.prepare()
    # connect before writing anything
    client = connect(scheduler, timeout=connect_timeout) if scheduler is not None else None
    try:
        store.begin(prepared)
        return _play(store, tournament, prepared, jobs, client, progress)
    finally:
        if client is not None:
            client.close()


def _play(
    store: TournamentStore,
    tournament: Tournament,
    prepared: list,
    jobs: int,
    client: Any,
    progress: Progress | None,
) -> TournamentResult:
    """Play the unfinished units, save each as it comes, and finish the tables."""
    units = store.units
    finished = set(store.finished())
    todo = [unit for unit in units if unit.index not in finished]
    total = sum(len(unit.matches) for unit in units)
    done = total - sum(len(unit.matches) for unit in todo)
    if progress:
        progress(done, total)
    tasks = [(tournament, prepared[unit.scenario], unit) for unit in todo]
    with closing(run_tasks(play_unit, tasks, jobs=jobs, scheduler=client)) as results:
        for index, frames in results:
            store.save_unit(todo[index], frames)
            done += len(todo[index].matches)
            if progress:
                progress(done, total)
    return store.complete()
