"""``nature-game claims``: the whole procedure on many seeds and generated roads, then the claims.

:func:`run_claims` runs ``nature-game reproduce`` once per seed, composes and assesses the
generated roads (:func:`scenarios.generate`) with each seed's primitives, and judges the
paper's claims over the seeds (:func:`analysis.reports.claims.judge_claims`). Its results
directory ``DIR``:

==========================  ==================================================================
``claims.json``             the manifest: ``format``, ``version``, ``settings`` (the master
                            seed's, :meth:`Settings.as_dict`), ``seeds`` (the runs' seeds),
                            ``roads`` (the generated roads), ``alpha``, ``complete``,
                            ``nature_game`` (the version)
``seeds/<s>/``              seed ``s``'s run, as ``nature-game reproduce --seed s`` writes it
                            (without the report)
``generated/<s>/``          the generated roads with seed ``s``'s primitives:
                            ``composition.parquet``, ``composites.parquet`` and
                            ``assessment.parquet`` (the schemas of a run's), ``generated.json``
                            (the run's settings, the stage's seed, the roads and a digest of
                            their cells)
``claims.parquet``          one row per claim and place (:data:`~analysis.reports.claims.\
JUDGED_COLUMNS`)
==========================  ==================================================================

Everything comes from one master seed ``M`` (``settings.seed``): run ``i`` is the procedure
with seed ``M + i`` (so ``seeds/<s>`` is the run ``reproduce --seed s`` makes), the generated
roads are ``gen-<20 M + k>-<2 + k mod 5>`` for ``k = 0 .. 19`` (:func:`generated_roads`; four
of them of six regions, long as ``j``), and run ``s`` composes and assesses them with the
pipeline's seeding under the seed ``SeedSequence(s, spawn_key=(4,))`` draws (stage 4, after
the pipeline's four), so no generated road's games share the random draws of a paper's road.

Nothing is lost on a kill, and nothing partial is trusted: ``DIR`` is locked for the whole
run (:func:`nature_game.base.rundir.locked`), each seed's run and each seed's generated roads
are results directories of their own, built aside and committed whole
(:func:`nature_game.base.rundir.writing`), and ``claims.parquet`` is written atomically at the
end. Run again, the command reuses every seed's run whose ``run.json`` has the same settings
and version (and learned its own primitives from its own demonstrations), and every seed's
generated roads whose ``generated.json`` is the one it would write; it computes the rest. A
``DIR`` holding the claims of other settings or roads is refused unless ``force``.

Each seed is a task: on this process, on ``jobs`` local processes, or on the workers of a Dask
cluster (``scheduler``), as a tournament's units are (:func:`analysis.tournaments.run.run_tasks`).
A task runs in a temporary directory of its own and returns what it made; this process writes
every file, so a cluster's workers need not share its disk. Results do not depend on where the
tasks ran.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import tempfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

import scenarios
from analysis.reports.claims import ALPHA, judge_claims, verdict_counts
from analysis.reports.document import Table, format_floats, render_markdown
from analysis.reports.reproduce import load_results
from analysis.tournaments.run import CONNECT_TIMEOUT, check_address, connect, run_tasks
from nature_game import __version__
from nature_game.base import checks, rundir
from nature_game.base.rundir import Layout, ResultsDirectoryError
from nature_game.learning.pipeline import (
    RUN,
    Settings,
    assess_roads,
    compose_roads,
    final_weights,
    reproduce,
)
from nature_game.learning.primitives import Library, load_library

__all__ = [
    "CLAIMS",
    "GENERATED",
    "GENERATED_ROADS",
    "MANIFEST",
    "claims_markdown",
    "generated_roads",
    "main",
    "read_claims",
    "run_claims",
]

#: The claims run's manifest.
MANIFEST = "claims.json"
#: What ``nature-game claims`` writes in its results directory.
CLAIMS = Layout("claims run", MANIFEST, (MANIFEST, "claims.parquet", "seeds", "generated"))
_GENERATED_MANIFEST = "generated.json"
#: What a seed's generated roads directory holds.
GENERATED = Layout(
    "generated roads' composition and assessment",
    _GENERATED_MANIFEST,
    (_GENERATED_MANIFEST, "composition.parquet", "composites.parquet", "assessment.parquet"),
)
#: How many generated roads a claims run composes and assesses.
GENERATED_ROADS = 20
_FORMAT, _VERSION = "nature-game claims run", 1
_STAGE = 4  # the generated roads' stage, after the pipeline's demonstrate .. assess (0 .. 3)

Progress = Callable[[int, int], None]


def generated_roads(master: int, count: int = GENERATED_ROADS) -> tuple[str, ...]:
    """The generated roads of the master seed ``master``: ``gen-<count M + k>-<2 + k mod 5>``.

    Example:
        >>> generated_roads(0, 6)
        ('gen-0-2', 'gen-1-3', 'gen-2-4', 'gen-3-5', 'gen-4-6', 'gen-5-2')
    """
    return tuple(f"gen-{count * master + k}-{2 + k % 5}" for k in range(count))


def _stage_settings(settings: Settings) -> Settings:
    """The settings the generated roads of the run ``settings`` are composed and assessed with."""
    state = np.random.SeedSequence(settings.seed, spawn_key=(_STAGE,)).generate_state(1)
    return settings.replace(seed=int(state[0]))


def _cells(roads: Sequence[str]) -> str:
    """A digest of the roads' cells: a road of the same name drawn otherwise is another road."""
    digest = hashlib.sha256()
    for road in roads:
        digest.update(scenarios.get(road).navigability.tobytes())
    return digest.hexdigest()


def _generated_manifest(settings: Settings, roads: Sequence[str]) -> dict[str, Any]:
    return {
        "format": "nature-game generated roads",
        "settings": settings.as_dict(),
        "stage_seed": _stage_settings(settings).seed,
        "roads": list(roads),
        "cells": _cells(roads),
        "nature_game": __version__,
    }


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None


def _finished_run(directory: Path, settings: Settings) -> bool:
    """Whether ``directory`` holds a finished run of ``settings`` that learned its primitives."""
    run = _read_json(directory / "run.json")
    return (
        isinstance(run, dict)
        and run.get("settings") == settings.as_dict()
        and run.get("version") == __version__
        and run.get("primitives_from") is None
        and run.get("demonstrations_from") is None
    )


def _finished_generated(directory: Path, settings: Settings, roads: Sequence[str]) -> bool:
    return _read_json(directory / _GENERATED_MANIFEST) == _generated_manifest(settings, roads)


# -- one seed: a task ---------------------------------------------------------------------------


@dataclass(frozen=True)
class _Task:
    settings: Settings
    roads: tuple[str, ...]
    library: Library | None  # the seed's finished run's, or None: run it
    jobs: int


@dataclass(frozen=True)
class _Made:
    run: dict[str, bytes] | None  # the run's files, by path relative to it
    composition: pd.DataFrame
    weights: pd.DataFrame
    assessment: pd.DataFrame


def _files(directory: Path) -> dict[str, bytes]:
    """Every file under ``directory`` but the bookkeeping, by relative path."""
    return {
        str(path.relative_to(directory)): path.read_bytes()
        for path in sorted(directory.rglob("*"))
        if path.is_file() and rundir.BOOKKEEPING not in path.relative_to(directory).parts
    }


def _seed_task(task: _Task) -> _Made:
    """Seed ``task.settings.seed``'s run (unless its library is given), then its generated roads.

    The generated roads are composed with the library read back from the run's files, as a
    later task that reuses the run reads it, so the results are the same either way.
    """
    with tempfile.TemporaryDirectory(prefix="nature-game-claims-") as scratch:
        files, library = None, task.library
        if library is None:
            run = reproduce(Path(scratch) / "run", task.settings, jobs=task.jobs)
            files = _files(run)
            library = load_library(run / "primitives", expect=scenarios.BASIS)
        stage = _stage_settings(task.settings)
        compositions = compose_roads(stage, library, task.roads, jobs=task.jobs)
        assessment = assess_roads(stage, library, compositions, task.roads, jobs=task.jobs)
    return _Made(
        files,
        pd.concat([c.log for c in compositions.values()], ignore_index=True),
        final_weights(compositions.values()),
        assessment,
    )


def _save(directory: Path, task: _Task, made: _Made) -> None:
    """Commit what a task made: the seed's run, then its generated roads, each whole."""
    seed = task.settings.seed
    if made.run is not None:
        with rundir.writing(directory / "seeds" / str(seed), RUN, force=True) as output:
            for name, data in made.run.items():
                path = output.staging / name
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_bytes(data)
            output.commit()
    with rundir.writing(directory / "generated" / str(seed), GENERATED, force=True) as output:
        made.composition.to_parquet(output.staging / "composition.parquet", index=False)
        made.weights.to_parquet(output.staging / "composites.parquet", index=False)
        made.assessment.to_parquet(output.staging / "assessment.parquet", index=False)
        manifest = _generated_manifest(task.settings, task.roads)
        (output.staging / _GENERATED_MANIFEST).write_text(
            json.dumps(manifest, indent=2), encoding="utf-8"
        )
        output.commit()


def _tables(directory: Path, seed: int) -> dict[str, pd.DataFrame | None]:
    """Seed ``seed``'s tables, read and checked, as the claims take them."""
    run = load_results(directory / "seeds" / str(seed))
    generated = load_results(directory / "generated" / str(seed))
    return {
        "primitives": run.primitives,
        "composition": run.composition,
        "composites": run.composites,
        "assessment": run.assessment,
        "generated": generated.assessment,
    }


# -- the results directory ------------------------------------------------------------------------


def _manifest(settings: Settings, seeds: Sequence[int], roads: Sequence[str], complete: bool):
    return {
        "format": _FORMAT,
        "version": _VERSION,
        "settings": settings.as_dict(),
        "seeds": list(seeds),
        "roads": list(roads),
        "alpha": ALPHA,
        "complete": complete,
        "nature_game": __version__,
    }


def _refuse_other(out: Path, settings: Settings, roads: Sequence[str], *, force: bool) -> None:
    """Refuse an ``out`` holding the claims of other settings or roads (unless ``force``)."""
    path = out / MANIFEST
    if not path.is_file():
        return
    there = _read_json(path)
    if not isinstance(there, dict) or there.get("format") != _FORMAT:
        raise ResultsDirectoryError(
            f"{path} is not a nature-game claims run's manifest: move it away, or choose "
            "another --out"
        )
    here = {"settings": settings.as_dict(), "roads": list(roads), "nature_game": __version__}
    differ = [
        f"{key} {there.get('settings', {}).get(key)!r} there, {value!r} here"
        for key, value in here["settings"].items()
        if there.get("settings", {}).get(key) != value
    ]
    if there.get("roads") != here["roads"]:
        differ.append("other generated roads")
    if there.get("nature_game") != here["nature_game"]:
        differ.append(f"nature-game {there.get('nature_game')} there, {__version__} here")
    if differ and not force:
        raise ResultsDirectoryError(
            f"{out} holds the claims of other settings ({'; '.join(differ)}): use --force to "
            "replace them, or choose another --out"
        )


def _write_json(path: Path, data: Any) -> None:
    text = json.dumps(data, indent=2) + "\n"
    rundir.write_atomic(path, lambda file: file.write(text.encode("utf-8")))


def run_claims(
    out: str | os.PathLike[str],
    settings: Settings,
    seeds: int,
    *,
    roads: Sequence[str] | None = None,
    jobs: int = 1,
    scheduler: str | None = None,
    connect_timeout: float = CONNECT_TIMEOUT,
    force: bool = False,
    progress: Progress | None = None,
) -> pd.DataFrame:
    """Run the procedure on ``seeds`` seeds and the generated roads, and judge the claims.

    Args:
        out: the results directory (see the module docstring).
        settings: the runs' settings; ``settings.seed`` is the master seed.
        seeds: how many runs (seeds ``settings.seed`` .. ``settings.seed + seeds - 1``).
        roads: the generated roads (default: :func:`generated_roads` of the master seed).
        jobs: local processes, one seed each (a single seed to run uses them for its stages).
        scheduler: a Dask scheduler's address, to run the seeds on its cluster.
        connect_timeout: seconds to wait for the Dask scheduler and a worker.
        force: replace the claims of other settings or roads in ``out``.
        progress: called with (seeds finished, seeds in all) as each seed is saved.

    Returns:
        The claims (:func:`analysis.reports.claims.judge_claims`), as ``claims.parquet`` holds.

    Raises:
        ParameterError: for a number of seeds or jobs that is not a positive integer, or an
            unknown road.
        ResultsDirectoryError: ``out`` cannot take the run (nothing is written).
        SchedulerError: the scheduler cannot be used (nothing is written).
    """
    seeds = checks.integer("the number of seeds", seeds, low=1)
    jobs = checks.integer("the number of jobs", jobs, low=1)
    roads = tuple(roads) if roads is not None else generated_roads(settings.seed)
    for road in roads:
        scenarios.get(road)  # an unknown road, refused in its words
    if scheduler is not None:
        check_address(scheduler)  # its form, before anything starts
    out = Path(out)
    rundir.check(out, CLAIMS, force=True)  # a file, a run in use, another kind's directory
    _refuse_other(out, settings, roads, force=force)
    numbers = [settings.seed + i for i in range(seeds)]
    with rundir.locked(out) as real:
        rundir.check(out, CLAIMS, force=True)
        _refuse_other(out, settings, roads, force=force)
        rundir.clean(real, CLAIMS)
        client = connect(scheduler, timeout=connect_timeout) if scheduler is not None else None
        try:
            (real / "claims.parquet").unlink(missing_ok=True)
            _write_json(real / MANIFEST, _manifest(settings, numbers, roads, complete=False))
            rundir.record(real, CLAIMS, CLAIMS.names)
            for name in ("seeds", "generated"):
                (real / name).mkdir(exist_ok=True)
            tasks = []
            for seed in numbers:
                run_settings = settings.replace(seed=seed)
                reused = _finished_run(real / "seeds" / str(seed), run_settings)
                if reused and _finished_generated(
                    real / "generated" / str(seed), run_settings, roads
                ):
                    continue
                library = (
                    load_library(real / "seeds" / str(seed) / "primitives", expect=scenarios.BASIS)
                    if reused
                    else None
                )
                tasks.append(_Task(run_settings, roads, library, jobs))
            alone = client is None and (jobs == 1 or len(tasks) == 1)
            if not alone:  # one seed a process: each runs its stages in its own
                tasks = [_Task(t.settings, t.roads, t.library, 1) for t in tasks]
            done = seeds - len(tasks)
            if progress:
                progress(done, seeds)
            for index, made in run_tasks(
                _seed_task, [(task,) for task in tasks], jobs=jobs, scheduler=client
            ):
                _save(real, tasks[index], made)
                done += 1
                if progress:
                    progress(done, seeds)
            claims = judge_claims([_tables(real, seed) for seed in numbers])
            rundir.write_atomic(
                real / "claims.parquet", lambda file: claims.to_parquet(file, index=False)
            )
            _write_json(real / MANIFEST, _manifest(settings, numbers, roads, complete=True))
        finally:
            if client is not None:
                client.close()
    return claims


def read_claims(out: str | os.PathLike[str]) -> pd.DataFrame:
    """The claims of a finished claims run in ``out`` (``claims.parquet``).

    Raises:
        ResultsDirectoryError: ``out`` holds no finished claims run.
    """
    manifest = _read_json(Path(out) / MANIFEST)
    if not isinstance(manifest, Mapping) or not manifest.get("complete"):
        raise ResultsDirectoryError(f"{out} holds no finished claims run ({MANIFEST})")
    return pd.read_parquet(Path(out) / "claims.parquet")


def claims_markdown(claims: pd.DataFrame) -> str:
    """The claims as ``docs/reproduction.md`` shows them, in Markdown: two tables.

    The first counts the places each claim holds, fails or is undecided in, on the paper's
    roads and on the generated ones apart; the second is every row of ``claims``, the
    statistic with its ``1 - alpha`` one-sided bounds (to five decimals).
    """
    generated = claims["road"].str.startswith("gen-")
    counted = claims.assign(roads=np.where(generated, "generated", "the paper's"))
    seeds = sorted(set(claims["seeds"]))
    shown = format_floats(claims, 5)  # collisions per step differ in the fourth decimal
    shown["region"] = shown["region"].astype(object).where(shown["region"].notna(), None)
    return render_markdown(
        [
            Table(
                verdict_counts(counted, by=("figure", "claim", "roads")),
                f"How many places each claim holds, fails or is undecided in, over "
                f"{' or '.join(map(str, seeds))} seeds.",
            ),
            Table(shown, "Every claim and place."),
        ]
    )


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m analysis.reports.claims_run DIR``: print ``DIR``'s claims in Markdown."""
    arguments = list(sys.argv[1:] if argv is None else argv)
    if len(arguments) != 1:
        print("usage: python -m analysis.reports.claims_run DIR", file=sys.stderr)
        return 2
    try:
        claims = read_claims(arguments[0])
    except ResultsDirectoryError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(claims_markdown(claims), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
