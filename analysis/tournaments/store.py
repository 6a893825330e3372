"""A tournament's results directory: written unit by unit, resumable, checked when read.

==========================  ===================================================================
``tournament.json``         the manifest: ``format``, ``version`` (3; 1 and 2 are read too),
                            ``kind``, ``tournament`` (:meth:`Tournament.as_dict`: each
                            road scenario's ``metagame``, ``estimate`` or ``exact``),
                            ``fingerprint``, ``matches``, ``units``, ``complete``
``games.parquet``           every scenario's game, one row per (scenario, row, column):
                            ``scenario``, ``row_index``, ``col_index``, ``row``, ``col``,
                            ``row_payoff``, ``col_payoff``, ``standard_error`` (NaN if none:
                            a payoff file's or an exact game)
``parts/NNNNN.*.parquet``   unit ``NNNNN``'s ``log``, ``strategies`` and, last, ``summary``,
                            labelled as in the tables below (version 1 and 2 parts lack
                            the labels; they are added when the tables are joined)
``summary.parquet``         one row per match: ``match``, ``scenario``, ``seed``, ``driver``,
                            ``nature``, ``iterations``, ``value`` (the driver's mean payoff),
                            ``nature_value``, ``nash_conv`` and ``exploitability`` (of the final
                            average strategies), ``driver_regret``, ``nature_regret`` (average
                            external regret at the end)
``log.parquet``             one row per match and logged round: ``match``, ``scenario``,
                            ``seed``, ``driver``, ``nature``, ``t``, ``value``,
                            ``driver_regret``, ``nature_regret``, ``nash_conv``,
                            ``exploitability``
``strategies.parquet``      one row per match, logged round, player and strategy: the labels,
                            ``t``, ``player``, ``strategy``, ``current``, ``average``
``leaderboard.parquet``     :func:`analysis.tournaments.leaderboard.leaderboard` of the summary,
                            its last column each driver entrant's ``exploitability``
                            (:mod:`analysis.tournaments.exploitability`)
==========================  ===================================================================

Every file is written to a temporary file, synced and renamed into place, a unit's
summary after its other parts, so a unit is finished exactly when its summary
exists: a tournament killed at any moment resumes (``resume=True``) from its
finished units and loses none of them. The last four tables are written when
every unit is finished (the long tables of a tournament of one unit are copies of its parts).
Every Parquet file is written with page checksums (CRC-32 of each data page) and read back
verifying them.

A directory is refused, and nothing in it changed, when it is not a
tournament's, when it holds another tournament (unless ``force``), or when resuming
finds a manifest or a part that cannot be read or does not fit the tournament. A part
fits when it is readable (its checksums right) and holds exactly its unit's matches,
each with the rows the plan gives it: one summary row, a log row per logged round
(:func:`analysis.selfplay.logged_rounds`) and a strategies row per logged round and
strategy of either player. A damaged part is refused by name, not replayed: parts are
written atomically, so damage is not a kill's doing but the disk's or another program's,
and the user decides (deleting the unit's parts replays it).

``force`` never deletes the tournament there first: the new one is played in a staging
directory and replaces the old one only when it is complete
(:func:`nature_game.base.rundir.commit`: the user's own files stay). A forced tournament
interrupted or killed leaves the old one as it was; run again (``force`` or ``resume``), it
goes on from its staging directory's finished units, which are checked like a resume's.
The caller holds the directory's lock (:func:`nature_game.base.rundir.locked`) throughout.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa

from analysis.selfplay import logged_rounds
from analysis.tournaments.exploitability import driver_exploitability
from analysis.tournaments.leaderboard import leaderboard
from analysis.tournaments.spec import SUMMARY_MEASURES, Prepared, Tournament, Unit
from nature_game import __version__
from nature_game.base import rundir
from nature_game.base.errors import NatureGameError
from nature_game.base.matrix_game import MatrixGame
from nature_game.base.rundir import ResultsDirectoryError

__all__ = [
    "FORMAT",
    "LAYOUT",
    "MANIFEST",
    "ResultsDirectoryError",
    "TournamentResult",
    "TournamentStore",
    "games_frame",
    "load_tournament",
]

FORMAT = "nature-game tournament"
#: The manifest's format version: 3 writes the labels into a unit's parts; 2 records each
#: road scenario's ``metagame`` (estimate or exact); version 1, before it, is read too (its road
#: games were all estimated), and the parts of an unfinished 1 or 2 are labelled when joined.
VERSION = 3
_READABLE = (1, 2, 3)
MANIFEST = "tournament.json"
_PARTS = "parts"
_GAMES = "games.parquet"
_TABLES = ("summary", "log", "strategies", "leaderboard")
_PART_TABLES = ("log", "strategies", "summary")  # in the order written: the summary last
_LABELS = ["match", "scenario", "seed", "driver", "nature"]
_DAMAGED = "nothing was changed (delete parts/{unit:05d}.* to play that unit again)"
#: What a tournament writes (``force`` replaces these names; anything else is left alone).
LAYOUT = rundir.Layout(
    "tournament",
    MANIFEST,
    (
        MANIFEST,
        _GAMES,
        _PARTS,
        *(f"{t}.parquet" for t in _TABLES),
        "report.html",
        "report.md",
        "figures",
    ),
)


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink()


def _write_parquet(frame: pd.DataFrame, path: Path) -> None:
    """``frame`` as Parquet, dictionary-encoding the labels and counters but not the floats.

    Payoffs, regrets and probabilities are nearly all distinct: trying a dictionary for them
    (pyarrow's default for every column) doubles the time of writing the large tables. No
    column statistics are written: a table has one row group per million rows, so
    they could let a reader skip little, and they took a third of a large table's writing.
    """
    labels = [str(column) for column in frame.columns if frame[column].dtype.kind != "f"]
    rundir.write_atomic(
        path,
        lambda file: frame.to_parquet(
            file,
            index=False,
            use_dictionary=labels,
            write_statistics=False,
            write_page_checksum=True,
        ),
    )


def _copy_atomic(source: Path, path: Path) -> None:
    """``source``'s bytes into ``path``, as :func:`nature_game.base.rundir.write_atomic` writes."""
    with open(source, "rb") as original:
        rundir.write_atomic(path, lambda file: shutil.copyfileobj(original, file))


def _write_json(data: Mapping[str, Any], path: Path) -> None:
    text = json.dumps(data, indent=2, sort_keys=True) + "\n"
    rundir.write_atomic(path, lambda file: file.write(text.encode("utf-8")))


def _read_parquet(path: Path, what: str) -> pd.DataFrame:
    """``path``'s table, its page checksums verified (files written without them read too)."""
    try:
        return pd.read_parquet(path, page_checksum_verification=True)
    except (OSError, ValueError, pa.ArrowException) as err:
        raise ResultsDirectoryError(f"{path}: {what} cannot be read ({err})") from err


def _read_manifest(directory: Path) -> dict[str, Any]:
    path = directory / MANIFEST
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ResultsDirectoryError(f"{path}: the manifest cannot be read ({err})") from err
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise ResultsDirectoryError(f"{path}: not a nature-game tournament's manifest")
    if manifest.get("version") not in _READABLE:
        raise ResultsDirectoryError(
            f"{path}: written by format version {manifest.get('version')!r}; this nature-game "
            f"reads versions {', '.join(map(str, _READABLE))}"
        )
    for key in ("tournament", "fingerprint", "matches", "units", "complete"):
        if key not in manifest:
            raise ResultsDirectoryError(f"{path}: the manifest lacks {key!r}")
    return manifest


def _difference(there: Mapping[str, Any], here: Mapping[str, Any]) -> str:
    changed = [
        f"{key} {json.dumps(there.get(key))} there, {json.dumps(here.get(key))} here"
        for key in sorted(set(there) | set(here))
        if there.get(key) != here.get(key)
    ]
    return "; ".join(changed) or "the files its scenarios read have changed since"


def games_frame(games: Mapping[str, MatrixGame]) -> pd.DataFrame:
    """The scenarios' games (scenario name -> game) as one tidy frame (``games.parquet``'s)."""
    frames = []
    for name, game in games.items():
        m, n = game.shape
        rows, cols = np.meshgrid(np.arange(m), np.arange(n), indexing="ij")
        se = game.standard_errors if game.standard_errors is not None else np.full((m, n), np.nan)
        frames.append(
            pd.DataFrame(
                {
                    "scenario": name,
                    "row_index": rows.ravel().astype(np.int64),
                    "col_index": cols.ravel().astype(np.int64),
                    "row": np.asarray(game.row_names, dtype=object)[rows.ravel()],
                    "col": np.asarray(game.col_names, dtype=object)[cols.ravel()],
                    "row_payoff": game.row_payoffs.ravel(),
                    "col_payoff": game.col_payoffs.ravel(),
                    "standard_error": se.ravel(),
                }
            )
        )
    return pd.concat(frames, ignore_index=True)


def _games(frame: pd.DataFrame, path: Path) -> dict[str, MatrixGame]:
    """``games.parquet`` back as games, by scenario."""
    games = {}
    try:
        for name, rows in frame.groupby("scenario", sort=False):
            rows = rows.sort_values(["row_index", "col_index"])
            m, n = int(rows["row_index"].max()) + 1, int(rows["col_index"].max()) + 1
            if len(rows) != m * n:
                raise ValueError(f"scenario {name!r} has {len(rows)} cells, not {m} x {n}")
            row_names = rows.drop_duplicates("row_index")["row"].tolist()
            col_names = rows.sort_values("col_index").drop_duplicates("col_index")["col"].tolist()
            payoffs = np.stack(
                [
                    rows["row_payoff"].to_numpy().reshape(m, n),
                    rows["col_payoff"].to_numpy().reshape(m, n),
                ]
            )
            se = rows["standard_error"].to_numpy().reshape(m, n)
            games[str(name)] = MatrixGame(
                payoffs, row_names, col_names, None if np.isnan(se).all() else se
            )
    except (KeyError, ValueError, NatureGameError) as err:
        raise ResultsDirectoryError(f"{path}: not a table of games ({err})") from err
    return games


@dataclass(frozen=True, eq=False)
class TournamentResult:
    """A finished tournament's tables (:func:`load_tournament` reads them back equal).

    Attributes:
        directory: where it is stored.
        tournament: what was played.
        fingerprint: :meth:`Tournament.fingerprint` when it was played.
        games: each scenario's game.
        summary, log, strategies, leaderboard: the tables (see the module docstring).
    """

    directory: Path
    tournament: Tournament
    fingerprint: str
    games: dict[str, MatrixGame]
    summary: pd.DataFrame = field(repr=False)
    log: pd.DataFrame = field(repr=False)
    strategies: pd.DataFrame = field(repr=False)
    leaderboard: pd.DataFrame = field(repr=False)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, TournamentResult):
            return NotImplemented
        return (
            self.tournament == other.tournament
            and self.fingerprint == other.fingerprint
            and self.games == other.games
            and all(getattr(self, t).equals(getattr(other, t)) for t in _TABLES)
        )

    __hash__ = None  # type: ignore[assignment]


class TournamentStore:
    """The results directory of one tournament, opened by :meth:`start`.

    ``directory`` is the results directory; ``root`` is where this session writes: the
    directory itself, or, for a tournament that replaces another (``force``), a staging
    directory committed into ``directory`` when the tournament is complete.
    """

    def __init__(self, directory: Path, tournament: Tournament, fingerprint: str) -> None:
        self.directory = directory
        self.root = directory
        self.tournament = tournament
        self.fingerprint = fingerprint
        self.units = tournament.units()
        self._fresh = True
        self._staged = False
        self._games: dict[str, MatrixGame] = {}
        self._played: dict[int, Mapping[str, pd.DataFrame]] = {}  # this session's units
        self._plan = tournament.plan()  # one row per match, the match number its position
        # the long tables' labels: categoricals of the plan's names, in the plan's order
        self._codes = {
            column: pd.factorize(self._plan[column]) for column in ("scenario", "driver", "nature")
        }

    # -- opening -------------------------------------------------------------------------------

    @classmethod
    def check(
        cls,
        directory: str | os.PathLike[str],
        tournament: Tournament,
        *,
        resume: bool = False,
        force: bool = False,
    ) -> TournamentStore:
        """Refuse what can be refused without the lock, writing nothing; the store to start.

        Raises:
            ResultsDirectoryError: see the module docstring (all but a damaged part).
        """
        directory = Path(directory)
        cls.check_directory(directory)
        rundir.refuse_in_use(directory)  # a tournament being played looks unfinished
        store = cls(directory, tournament, tournament.fingerprint())
        has_manifest = (directory / MANIFEST).is_file()
        staged = store._staged_before() if force or resume else None
        if (
            staged is not None
            and not force
            and has_manifest
            and _read_manifest(directory)["fingerprint"] == store.fingerprint
        ):
            staged = None  # resuming: the tournament in the directory itself, this one
        if staged is not None:
            # the same tournament, begun by an earlier --force: go on from its finished units
            store.root, store._staged, store._fresh = staged, True, False
        elif resume:
            if not has_manifest:
                raise ResultsDirectoryError(
                    f"nothing to resume: {directory} holds no tournament ({MANIFEST} is missing)"
                )
            store._check_same(_read_manifest(directory))
            store._fresh = False
        elif rundir.contents(directory, LAYOUT):
            if not force:
                store._refuse_existing()
            store._staged = True  # replace it only once the new one is complete
        return store

    @classmethod
    def start(
        cls, directory: str | os.PathLike[str], tournament: Tournament, **options: bool
    ) -> TournamentStore:
        """Check that ``directory`` can take ``tournament`` (afresh, or to finish it).

        :meth:`check` (``options``: its ``resume`` and ``force``), then, under the
        directory's lock (:func:`nature_game.base.rundir.locked`, which the caller holds), the
        leftovers of killed runs are cleaned up and the parts to go on from are checked.
        :meth:`begin` then writes. Checking first means a tournament that cannot start (a
        bad entrant, an unreadable file) leaves the directory as it was.

        Raises:
            ResultsDirectoryError: see the module docstring.
        """
        store = cls.check(directory, tournament, **options)
        reused = store.root if store.root != store.directory else None
        rundir.clean(store.directory, LAYOUT, keep=[reused] if reused else [])
        if reused is not None:
            for name in rundir.contents(reused) - set(LAYOUT.names):
                _remove(reused / name)  # the user's files a killed commit had carried over
        if not store._fresh:
            store.finished()  # every part readable and in its place, or refuse
        return store

    @staticmethod
    def check_directory(directory: str | os.PathLike[str]) -> None:
        """Refuse, writing nothing, a ``directory`` that is a file or holds no tournament.

        Raises:
            ResultsDirectoryError: naming the directory.
        """
        directory = Path(directory)
        if directory.exists() and not directory.is_dir():
            raise ResultsDirectoryError(f"{directory} is a file, not a directory")
        if rundir.contents(directory, LAYOUT) and not (directory / MANIFEST).is_file():
            raise ResultsDirectoryError(
                f"{directory} is not empty and holds no tournament: choose another --out "
                "(--force only replaces a tournament)"
            )

    def _staging_token(self) -> str:
        return f"t{self.fingerprint[:16]}"

    def _staged_before(self) -> Path | None:
        """This tournament's staging directory, left by an earlier ``force`` run, if any."""
        for staging in rundir.stagings(self.directory):
            if staging.name.endswith(self._staging_token()):
                try:
                    manifest = _read_manifest(staging)
                except ResultsDirectoryError:
                    continue
                if manifest["fingerprint"] == self.fingerprint:
                    return staging
        return None

    def begin(self, prepared: Sequence[Prepared]) -> None:
        """Start writing: a fresh directory (or staging directory) or the resumed one.

        Writes the manifest and ``games.parquet``; when resuming, checks the games
        are those played before.
        """
        if self._fresh:
            if self._staged:
                self.root = rundir.new_staging(self.directory, self._staging_token())
            else:
                self.directory.mkdir(parents=True, exist_ok=True)
                rundir.record(self.directory, LAYOUT, LAYOUT.names)
            (self.root / _PARTS).mkdir()
            self._write_manifest(complete=False)
        self._save_games(prepared)
        self._games = {ready.name: ready.game for ready in prepared}

    def _check_same(self, manifest: Mapping[str, Any]) -> None:
        if manifest["fingerprint"] != self.fingerprint:
            raise ResultsDirectoryError(
                f"{self.directory} holds another tournament, not this one "
                f"({_difference(manifest['tournament'], self.tournament.as_dict())}); nothing "
                "was changed: run it with its own settings, or choose another --out"
            )

    def _refuse_existing(self) -> None:
        manifest = _read_manifest(self.directory)
        if manifest["fingerprint"] != self.fingerprint:
            raise ResultsDirectoryError(
                f"{self.directory} holds another tournament "
                f"({_difference(manifest['tournament'], self.tournament.as_dict())}); use "
                "--force to replace it, or choose another --out"
            )
        if manifest["complete"]:
            raise ResultsDirectoryError(
                f"{self.directory} already holds this tournament, finished; use --force to play "
                "it again"
            )
        done = sum(len(self.units[i].matches) for i in self.finished())
        raise ResultsDirectoryError(
            f"{self.directory} holds this tournament, unfinished ({done} of "
            f"{manifest['matches']} matches): use --resume to finish it, or --force to start "
            "afresh"
        )

    def _write_manifest(self, *, complete: bool) -> None:

        _write_json(
            {
                "format": FORMAT,
                "version": VERSION,
                "kind": self.tournament.kind,
                "tournament": self.tournament.as_dict(),
                "fingerprint": self.fingerprint,
                "matches": sum(len(unit.matches) for unit in self.units),
                "units": len(self.units),
                "complete": complete,
                "nature_game": __version__,
            },
            self.root / MANIFEST,
        )

    # -- parts ---------------------------------------------------------------------------------

    def _part(self, unit: int, table: str) -> Path:
        return self.root / _PARTS / f"{unit:05d}.{table}.parquet"

    def _rows(self) -> dict[str, int]:
        """Each table's rows per match: 1 summary, ``L`` log, ``L (m + n)`` strategies rows.

        ``L`` is the number of logged rounds, ``m`` and ``n`` the game's strategies, read
        from ``games.parquet`` (by scenario name; empty when it is missing).
        """
        path = self.root / _GAMES
        if not path.exists():
            return {}
        logged = len(logged_rounds(self.tournament.iterations, self.tournament.log_every))
        games = _games(_read_parquet(path, "the games"), path)
        return {name: (logged, logged * sum(game.shape)) for name, game in games.items()}

    def finished(self) -> list[int]:
        """The finished units, each checked: its parts readable, its rows the plan's.

        Raises:
            ResultsDirectoryError: for a part that cannot be read or does not fit, by name.
        """
        folder = self.root / _PARTS
        names = (
            {p.name for p in folder.iterdir() if not p.name.startswith(".")}
            if folder.is_dir()
            else set()
        )
        expected = {self._part(u.index, t).name for u in self.units for t in _PART_TABLES}
        strangers = sorted(names - expected)
        if strangers:
            raise ResultsDirectoryError(
                f"{folder} holds {', '.join(strangers[:3])}, which no unit of this tournament "
                "writes; nothing was changed"
            )
        done = []
        rows: dict[str, tuple[int, int]] | None = None
        for unit in self.units:
            path = self._part(unit.index, "summary")
            if not path.exists():
                continue
            if rows is None:
                rows = self._rows()
            scenario = self.tournament.scenarios[unit.scenario].name
            if scenario not in rows:
                raise ResultsDirectoryError(
                    f"{self.root / _GAMES} is missing or lacks scenario {scenario!r}, though "
                    f"unit {unit.index} is finished; nothing was changed"
                )
            per_match = dict(zip(("log", "strategies"), rows[scenario], strict=True))
            summary = _read_parquet(path, "the unit's summary")
            if "match" not in summary or summary["match"].tolist() != list(unit.matches):
                raise ResultsDirectoryError(
                    f"{path}: holds other matches than unit {unit.index}'s; "
                    f"{_DAMAGED.format(unit=unit.index)}"
                )
            for table in ("log", "strategies"):
                part = self._part(unit.index, table)
                if not part.exists():
                    raise ResultsDirectoryError(
                        f"{part} is missing though its unit's summary exists; "
                        f"{_DAMAGED.format(unit=unit.index)}"
                    )
                frame = _read_parquet(part, f"the unit's {table}")
                counts = frame.get("match", pd.Series(dtype=np.int64)).value_counts()
                want = per_match[table]
                if set(counts.index) != set(unit.matches) or (counts != want).any():
                    raise ResultsDirectoryError(
                        f"{part}: {len(frame)} rows, not the {want * len(unit.matches)} of unit "
                        f"{unit.index} ({want} for each of its {len(unit.matches)} matches); "
                        f"{_DAMAGED.format(unit=unit.index)}"
                    )
            done.append(unit.index)
        return done

    def _save_games(self, prepared: Sequence[Prepared]) -> None:
        frame = games_frame({ready.name: ready.game for ready in prepared})
        path = self.root / _GAMES
        if path.exists():
            before = _read_parquet(path, "the games")
            if not before.equals(frame):
                raise ResultsDirectoryError(
                    f"{path}: the games played before differ from this tournament's; nothing "
                    "was changed"
                )
            return
        _write_parquet(frame, path)

    def save_unit(self, unit: Unit, frames: Mapping[str, pd.DataFrame]) -> None:
        """Write a unit's parts, labelled, its summary last (then the unit counts as finished)."""
        labelled = {table: self._labelled(table, frames[table]) for table in _PART_TABLES}
        for table in _PART_TABLES:
            _write_parquet(labelled[table], self._part(unit.index, table))
        self._played[unit.index] = labelled

    def _labelled(self, table: str, frame: pd.DataFrame) -> pd.DataFrame:
        """``frame`` (a unit's ``table``) with its matches' labels after ``match``, in match order.

        As it is if it has them already. The summary's labels are the plan's strings; the
        long tables' are categoricals (smaller, and quicker to write and read). The rows of
        a match keep their order (the log comes round by round, for all its matches at once).
        """
        if "driver" in frame:
            return frame
        rows = frame["match"].to_numpy()
        if np.any(rows[1:] < rows[:-1]):
            frame = frame.iloc[np.argsort(rows, kind="stable")].reset_index(drop=True)
            rows = frame["match"].to_numpy()
        columns: dict[str, Any] = {"match": frame["match"]}
        for column in _LABELS[1:]:
            if column == "seed" or table == "summary":
                columns[column] = self._plan[column].array.take(rows)
            else:
                codes, names = self._codes[column]
                columns[column] = pd.Categorical.from_codes(codes[rows], names)
        for column in frame.columns.drop("match"):
            columns[column] = frame[column]
        return pd.DataFrame(columns, copy=False)

    def _unit_table(self, unit: Unit, table: str) -> tuple[pd.DataFrame, bool]:
        """A finished unit's ``table``, labelled; and whether its part holds exactly that."""
        if unit.index in self._played:
            return self._played[unit.index][table], True
        frame = _read_parquet(self._part(unit.index, table), f"the unit's {table}")
        labelled = self._labelled(table, frame)
        return labelled, labelled is frame

    # -- finishing -----------------------------------------------------------------------------

    def complete(self) -> TournamentResult:
        """Join the parts into the tables, rank the entrants and mark the tournament complete.

        A tournament played in a staging directory then replaces the one in ``directory``.

        Returns:
            The tables, equal to what :func:`load_tournament` reads back.
        """
        tables, copies = {}, {}
        for table in _PART_TABLES:
            parts, exact = zip(*(self._unit_table(unit, table) for unit in self.units), strict=True)
            frame = parts[0] if len(parts) == 1 else pd.concat(parts, ignore_index=True)
            if table == "strategies" and not isinstance(
                frame["strategy"].dtype, pd.CategoricalDtype
            ):
                # the parts of games with different strategies: one categorical of them all
                frame["strategy"] = frame["strategy"].astype("category")
            tables[table] = frame
            if len(parts) == 1 and exact[0]:  # the table is its one part: copied, not rewritten
                copies[table] = self._part(self.units[0].index, table)
        exploitability = driver_exploitability(self.tournament, tables["strategies"])
        tables["leaderboard"] = leaderboard(tables["summary"], exploitability=exploitability)
        for table in _TABLES:
            path = self.root / f"{table}.parquet"
            if table in copies:
                _copy_atomic(copies[table], path)
            else:
                _write_parquet(tables[table], path)
        self._write_manifest(complete=True)
        if self._staged:  # the old tournament is replaced only now, whole
            rundir.commit(self.root, self.directory, LAYOUT)
            self.root = self.directory
        return TournamentResult(
            self.directory, self.tournament, self.fingerprint, dict(self._games), **tables
        )


def load_tournament(directory: str | os.PathLike[str]) -> TournamentResult:
    """Read a finished tournament's directory back, checked.

    Raises:
        ResultsDirectoryError: when it is not a tournament's, is unfinished, or a table
            cannot be read or lacks its columns (naming the file).
    """
    directory = Path(directory)
    if not (directory / MANIFEST).is_file():
        raise ResultsDirectoryError(f"{directory} holds no tournament ({MANIFEST} is missing)")
    manifest = _read_manifest(directory)
    if not manifest["complete"]:
        raise ResultsDirectoryError(
            f"{directory} holds an unfinished tournament: finish it with --resume first"
        )
    try:
        tournament = Tournament.from_dict(manifest["tournament"])
    except (TypeError, NatureGameError) as err:
        raise ResultsDirectoryError(f"{directory / MANIFEST}: {err}") from err
    tables = {}
    required = {
        "summary": [*_LABELS, *SUMMARY_MEASURES],
        "log": [
            *_LABELS,
            "t",
            "value",
            "driver_regret",
            "nature_regret",
            "nash_conv",
            "exploitability",
        ],
        "strategies": [*_LABELS, "t", "player", "strategy", "current", "average"],
        "leaderboard": ["scenario", "role", "learner", "rank", "score"],
    }
    for table, columns in required.items():
        path = directory / f"{table}.parquet"
        frame = _read_parquet(path, f"the {table} table")
        missing = [c for c in columns if c not in frame.columns]
        if missing:
            raise ResultsDirectoryError(f"{path}: lacks the column(s) {', '.join(missing)}")
        tables[table] = frame
    games_path = directory / _GAMES
    games = _games(_read_parquet(games_path, "the games"), games_path)
    return TournamentResult(directory, tournament, manifest["fingerprint"], games, **tables)
