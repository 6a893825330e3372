"""Running a tournament: here, on local processes, or on a Dask cluster, streamed to disk.

:func:`run_tournament` opens the results directory
(:class:`analysis.tournaments.store.TournamentStore`), prepares the scenarios
(reads or estimates their games, here), then plays every unfinished unit
(:func:`analysis.tournaments.spec.play_unit`) with one of three engines and writes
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

Before anything is written, the results directory is locked for the whole run
(:func:`nature_game.base.rundir.locked`: a second run on it is refused), the scenarios are
prepared and every entrant is made and plays one round (:func:`rehearse`), so a setting
refused only when play starts (``hedge(eta=-1)``) leaves the directory as it was.
"""

from __future__ import annotations

import os
import re
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, wait
from contextlib import closing
from typing import Any

from agents import LearnerError, learner
from analysis.selfplay import Match, play_matches
from analysis.tournaments.spec import (
    Prepared,
    Tournament,
    TournamentError,
    parse_entrant,
    play_unit,
)
from analysis.tournaments.store import TournamentResult, TournamentStore
from nature_game.base import checks, rundir
from nature_game.base.errors import NatureGameError
from nature_game.base.workers import process_pool

__all__ = [
    "CONNECT_TIMEOUT",
    "SCHEMES",
    "SchedulerError",
    "check_address",
    "connect",
    "rehearse",
    "run_tasks",
    "run_tournament",
]

#: How long to wait for a Dask scheduler to answer, in seconds.
CONNECT_TIMEOUT = 10.0

Progress = Callable[[int, int], None]


class SchedulerError(NatureGameError, RuntimeError):
    """A Dask scheduler that cannot be reached or used; the message says which and why."""


#: The schemes of a Dask scheduler's address (``tcp`` when none is written).
SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")
_ADDRESS = re.compile(
    r"(?:(?P<scheme>[A-Za-z][A-Za-z0-9+.-]*)://)?"
    r"(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(?P<port>[0-9]{1,5})"
)


def check_address(address: str) -> None:
    """Refuse a scheduler address that is not ``[SCHEME://]HOST:PORT`` (:data:`SCHEMES`).

    Raises:
        SchedulerError: naming the address and the form it should have; nothing is tried.
    """
    found = _ADDRESS.fullmatch(address) if isinstance(address, str) else None
    scheme = (found["scheme"] or "tcp").lower() if found else None
    if found is None or scheme not in SCHEMES or not 1 <= int(found["port"]) <= 65535:
        raise SchedulerError(
            f"{address!r} is not the address of a Dask scheduler: write [SCHEME://]HOST:PORT, "
            f"e.g. tcp://127.0.0.1:8786 (SCHEME is one of {', '.join(SCHEMES)}; tcp when left "
            "out; PORT in 1..65535)"
        )


def _unanswered(address: str, timeout: float) -> str | None:
    """Why the scheduler at ``address`` cannot be used, or None once it has answered.

    Its identity is asked for on a connection of its own, on an event loop of its own
    in a thread of its own, and ``timeout`` seconds are given for all of it: a server
    that accepts the connection and then says nothing, or something that is no Dask
    scheduler, is an answer here, not a hang (``distributed.Client`` alone waits for
    ever for a silent one).
    """
    import asyncio  # lazy: only to ask a Dask scheduler

    from distributed.comm import connect as open_comm  # lazy: dask is the optional [cluster] extra
    from distributed.core import send_recv  # lazy: dask is the optional [cluster] extra

    async def identity() -> Any:
        comm = await open_comm(address, timeout=timeout)
        try:
            return await send_recv(comm, op="identity")
        finally:
            comm.abort()

    answer: list[Any] = []

    def run() -> None:
        try:
            answer.append(asyncio.run(asyncio.wait_for(identity(), timeout)))
        except BaseException as err:  # reported to the caller, in words
            answer.append(err)

    thread = threading.Thread(target=run, name="nature-game: Dask scheduler", daemon=True)
    thread.start()
    thread.join(timeout + 5)
    if thread.is_alive() or not answer or isinstance(answer[0], TimeoutError | OSError):
        return f"could not reach the Dask scheduler at {address}: no answer within {timeout:g} s"
    if isinstance(answer[0], BaseException):
        err = answer[0]
        return (
            f"could not reach the Dask scheduler at {address}: what answers there is no Dask "
            f"scheduler ({type(err).__name__}: {err})"
        )
    if not isinstance(answer[0], dict) or answer[0].get("type") != "Scheduler":
        return (
            f"could not reach the Dask scheduler at {address}: what answers there is no Dask "
            "scheduler"
        )
    return None


def connect(address: str, *, timeout: float = CONNECT_TIMEOUT) -> Any:
    """A ``distributed.Client`` of the scheduler at ``address``, with at least one worker.

    The address's form is checked first (:func:`check_address`), then the scheduler
    must answer within ``timeout`` seconds (:data:`CONNECT_TIMEOUT`, 10, by default;
    ``--scheduler-timeout`` on the command line) and have a worker within as long.

    Raises:
        SchedulerError: when the address is malformed, dask.distributed is missing, the
            scheduler does not answer within ``timeout`` seconds (or answers as no Dask
            scheduler does), or it has no worker within that time.
    """
    check_address(address)
    if not checks.is_positive(timeout):
        raise SchedulerError(
            f"the scheduler's timeout must be a positive number of seconds, not {timeout!r}"
        )
    try:
        from distributed import Client  # lazy: dask is the optional [cluster] extra
    except ImportError as err:
        raise SchedulerError(
            "running on a Dask cluster needs dask.distributed: pip install 'nature-game[cluster]'"
        ) from err
    problem = _unanswered(address, timeout)
    if problem is not None:
        raise SchedulerError(
            f"{problem}; start one with `dask scheduler` and workers with `dask worker ADDRESS`"
        )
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
    from distributed import as_completed  # lazy: dask is the optional [cluster] extra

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
        out: the results directory (:mod:`analysis.tournaments.store`).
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
    if scheduler is not None:
        check_address(scheduler)  # its form, before anything starts
    TournamentStore.check(out, tournament, resume=resume, force=force)  # before the lock writes
    with rundir.locked(out):
        store = TournamentStore.start(out, tournament, resume=resume, force=force)
        prepared = tournament.prepare()
        rehearse(tournament, prepared)
        # connect before writing anything
        client = connect(scheduler, timeout=connect_timeout) if scheduler is not None else None
        try:
            store.begin(prepared)
            return _play(store, tournament, prepared, jobs, client, progress)
        finally:
            if client is not None:
                client.close()


def rehearse(tournament: Tournament, prepared: Sequence[Prepared]) -> None:
    """Make every entrant and play it one round on every scenario's game; keep nothing.

    Each entrant plays against the uniform strategy (a ``fixed`` learner), so a refusal
    names the entrant at fault: a learner setting checked only when play starts
    (``hedge(eta=-1)``) is refused here, before the results directory is written.

    Raises:
        TournamentError: naming the entrant, the scenario and the complaint.
        LearnerError: the entrant raised or returned no distribution (it names the entrant).
    """
    seed = tournament.match_seed(0)  # a rehearsal's draws are thrown away
    for ready in prepared:
        game = ready.game
        uniform = {
            side: learner("fixed", strategy=[1 / size] * size)
            for side, size in zip(("driver", "nature"), game.shape, strict=True)
        }
        for side, entrants, names in (
            ("driver", tournament.drivers, game.row_names),
            ("nature", tournament.natures, game.col_names),
        ):
            for text in entrants:
                made = parse_entrant(text).make(names, side)
                other = uniform["nature" if side == "driver" else "driver"].clone()
                players = (made, other) if side == "driver" else (other, made)
                try:
                    play_matches(
                        [Match(game, *players, seed)], iterations=1, payoffs=tournament.payoffs
                    )
                except LearnerError:
                    raise  # it names the entrant, and carries the learner's own traceback
                except NatureGameError as err:
                    raise TournamentError(
                        f"{side} entrant {text!r} on scenario {ready.name!r}: {err}"
                    ) from err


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
