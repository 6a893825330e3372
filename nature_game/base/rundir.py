"""Results directories: one run at a time, committed whole, the user's own files kept.

Every command that writes a results directory (``reproduce``, ``train``, ``compose --out``,
``assess --out``, ``tournament``, ``selfplay`` and ``report``) goes through this module.
What it promises, for a results directory ``OUT`` (``--out``):

**Nothing is written when a run is refused.** :func:`check` refuses, before anything is
written (the lock included), an ``OUT`` that is a file, that is not empty and holds no run of
the kind asked for (its :attr:`Layout.marker` is missing, or its record of names is another
kind's: even ``--force`` replaces only a run of its own kind), that holds one and ``force``
is not given, or that holds a file of the user's under a name the run writes. Each command
makes its own checks (its inputs, a tournament's entrants) before it opens ``OUT``.

**One run per directory at a time.** :func:`locked` holds an operating-system lock
(:mod:`filelock`: ``flock`` on Unix) on ``OUT/.nature-game/lock`` for the whole run; a
second run on the same ``OUT`` (through any path to it: a symlink, ``.``) is refused at once,
in one line naming the directory and the holder's process id, host and start time. The lock
dies with its process, so a killed run never blocks the next; the holder file a killed run
leaves behind is only read for that message, never taken for a live lock. The lock is
re-entrant within a process (a tournament's command holds it, and so does the library call).
The lock's file goes over to the new run as the same file (a hard link), so the lock is held
through the swap below; where there are no hard links it is a copy, and a run that starts in
the instant between the swap and the end of the commit may find ``OUT`` unlocked (it then
sees the new run, whole).

**Either the old or the new run, whole.** A run is built in a staging directory and
:meth:`Output.commit` then moves it into place:

* where Linux's ``renameat2(RENAME_EXCHANGE)`` works (every local file system nature-game
  runs on: ext4, XFS, Btrfs, tmpfs), the staged directory and ``OUT`` are swapped in one
  system call, so at every instant the path ``OUT`` holds either the whole old run or the
  whole new one; the old one is deleted afterwards;
* where it does not (another system, a network file system), and when ``OUT`` holds the
  current directory (a shell in it keeps seeing the new run, since ``OUT`` keeps its inode)
  or is a mount point, the entries are moved in place one by one under a journal
  (``OUT/.nature-game/commit.json``, written once the new run is complete): a run killed
  during those moves leaves the whole new run on disk (half in ``OUT``, half in the
  staging directory), and the next command to lock ``OUT`` finishes the moves before
  anything else (:func:`locked`). Each entry is replaced by one ``rename``; a reader in
  ``OUT`` during the moves may see part of each run.

The files are synced to disk before the swap, and the directories after it.

**Only what the project wrote is touched.** A run records the names it wrote in
``OUT/.nature-game/files.json``; ``--force`` replaces exactly those, and every other entry of
``OUT`` (a user's ``notes.txt``) stays, the same file: hard-linked into the new run before the
swap (copied where the file system has no hard links), so it never leaves the path ``OUT``.
A directory written before this record existed counts as the project's the names of its
kind's :class:`Layout`. A symlinked ``OUT`` is resolved to its target, which is replaced; the
link stays a link.

**Leftovers are cleaned up.** Staging directories (``.OUT.partial-*`` beside ``OUT``, and
``OUT/.nature-game/staging-*``), the bookkeeping's leftovers and temporary files
(``.NAME.*.tmp`` of a name the project writes, any ``*.tmp`` inside a directory it wrote) of
killed runs are deleted by the next run that locks ``OUT`` (:func:`clean`; a tournament may
reuse its own staging directory, :mod:`analysis.tournaments.store`), and a directory that
holds nothing but them counts as empty. A run that fails or is interrupted deletes its own
staging directory, and what taking the lock created when nothing else was written.

``docs/results.md`` lists these promises with the tests that check them.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import fnmatch
import glob
import json
import os
import secrets
import shutil
import socket
import sys
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from filelock import FileLock, Timeout

from nature_game.base.errors import NatureGameError

__all__ = [
    "BOOKKEEPING",
    "DirectoryInUseError",
    "Layout",
    "Output",
    "ResultsDirectoryError",
    "check",
    "claim",
    "clean",
    "commit",
    "contents",
    "locked",
    "new_staging",
    "owned",
    "record",
    "refuse_in_use",
    "resolve",
    "staging_path",
    "stagings",
    "write_atomic",
    "writing",
]

#: The project's bookkeeping inside a results directory: the lock, its holder, the record of
#: the names the project wrote, a pending commit's journal.
BOOKKEEPING = ".nature-game"
_LOCK = "lock"
_HOLDER = "holder.json"
_RECORD = "files.json"
_JOURNAL = "commit.json"
_RECORD_FORMAT = "nature-game results directory"


class ResultsDirectoryError(NatureGameError, ValueError):
    """A results directory that cannot be used as asked; the message names it and says why."""


class DirectoryInUseError(ResultsDirectoryError):
    """A results directory another run holds the lock of."""


@dataclass(frozen=True)
class Layout:
    """What one kind of run writes into its results directory.

    Attributes:
        what: the kind, as messages name it ("run", "primitive library", "tournament").
        marker: the file whose presence says the directory holds one.
        names: every name the kind may write at the top of the directory.
        patterns: ``fnmatch`` patterns of more names it writes (a library's ``R1.npz``): in a
            directory written before the record of names existed, those count as the
            project's too.
    """

    what: str
    marker: str
    names: tuple[str, ...]
    patterns: tuple[str, ...] = ()

    def writes(self, name: str) -> bool:
        """Whether ``name`` is one this kind of run writes."""
        return name in self.names or any(fnmatch.fnmatchcase(name, p) for p in self.patterns)

    def with_names(self, names: Iterable[str]) -> Layout:
        """The layout with ``names`` added."""
        return Layout(self.what, self.marker, (*self.names, *names), self.patterns)


def resolve(out: str | os.PathLike[str]) -> Path:
    """The directory ``out`` stands for: absolute, every symlink resolved (a link's target)."""
    return Path(os.path.realpath(os.path.abspath(out)))


def _label(out: str | os.PathLike[str]) -> str:
    """The name a run's results go by: ``out``'s last part, ``.`` read as the directory's."""
    return Path(os.path.abspath(out)).name


# -- what a directory holds --------------------------------------------------------------------


_REPORT = ("report.html", "report.md")  # ``nature-game report`` writes them into any run


def _is_leftover(name: str, layout: Layout | None) -> bool:
    """A temporary file a killed run of ``layout``'s kind left at the top of its directory."""
    if not name.endswith(".tmp"):
        return False
    stem = name[:-4]
    if stem.startswith("."):  # .NAME.<something>.tmp (an atomic write beside NAME)
        base = stem[1:].rsplit(".", 1)[0]
        return any(
            (layout is not None and layout.writes(candidate)) or candidate in _REPORT
            for candidate in (base, stem[1:])
        )
    return layout is not None and layout.writes(stem)  # NAME.tmp


def contents(directory: Path, layout: Layout | None = None) -> set[str]:
    """The names in ``directory`` that are results: not the bookkeeping, not a leftover."""
    if not directory.is_dir():
        return set()
    return {
        entry.name
        for entry in directory.iterdir()
        if entry.name != BOOKKEEPING and not _is_leftover(entry.name, layout)
    }


def _read_record(directory: Path) -> dict[str, Any] | None:
    """The record of the names the project wrote in ``directory``, if it has a sound one."""
    try:
        data = json.loads((directory / BOOKKEEPING / _RECORD).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    if (
        not isinstance(data, dict)
        or data.get("format") != _RECORD_FORMAT
        or not isinstance(data.get("files"), list)
    ):
        return None
    return data


def owned(directory: Path, layout: Layout) -> set[str]:
    """The entries of ``directory`` the project wrote (the record's; else ``layout``'s names)."""
    present = contents(directory, layout)
    recorded = _read_record(directory)
    if recorded is not None:
        return present & {str(name) for name in recorded["files"]}
    return {name for name in present if layout.writes(name)}


def write_atomic(path: Path, write: Any) -> None:
    """``write(file)`` into a temporary file beside ``path``, synced, then renamed into place.

    The temporary file is ``.NAME.PID.tmp``: one a killed run leaves is a leftover that
    :func:`clean` deletes. A reader sees the old file or the new one, never part of one.
    """
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(temporary, "wb") as file:
            write(file)
            file.flush()
            os.fsync(file.fileno())
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise


def _write_json(path: Path, data: Any) -> None:
    """``data`` as JSON into ``path``, atomically (:func:`write_atomic`)."""
    text = json.dumps(data, indent=2, sort_keys=True) + "\n"
    write_atomic(path, lambda file: file.write(text.encode("utf-8")))


def record(directory: Path, layout: Layout, names: Iterable[str]) -> None:
    """Record ``names`` as the entries of ``directory`` the project wrote (as a ``layout``)."""
    (directory / BOOKKEEPING).mkdir(exist_ok=True)
    _write_json(
        directory / BOOKKEEPING / _RECORD,
        {"format": _RECORD_FORMAT, "version": 1, "what": layout.what, "files": sorted(names)},
    )


def claim(directory: str | os.PathLike[str], names: Iterable[str]) -> None:
    """Add ``names`` to the record of a directory that has one (the report's files)."""
    real = resolve(directory)
    recorded = _read_record(real)
    if recorded is not None:
        recorded["files"] = sorted({*map(str, recorded["files"]), *names})
        _write_json(real / BOOKKEEPING / _RECORD, recorded)


def _refuse_foreign(out: str | os.PathLike[str], real: Path, layout: Layout) -> set[str]:
    """Refuse a non-empty ``real`` that holds no run of ``layout``'s kind; what it holds.

    It holds one when it has the kind's marker and, if it has a record, the record is of
    that kind (``compose --out`` a reproduce run's directory, which has a
    ``composition.parquet``, is refused).
    """
    present = contents(real, layout)
    if not present:
        return present
    recorded = _read_record(real)
    if recorded is not None and recorded.get("what") != layout.what:
        raise ResultsDirectoryError(
            f"{out} holds a nature-game {recorded.get('what')}, not a {layout.what}: choose "
            f"another --out (--force only replaces an earlier {layout.what})"
        )
    if not (real / layout.marker).is_file():
        raise ResultsDirectoryError(
            f"{out} is not empty and holds no nature-game {layout.what}: choose another "
            f"--out (--force only replaces an earlier {layout.what})"
        )
    return present


def check(out: str | os.PathLike[str], layout: Layout, *, force: bool) -> None:
    """Refuse an ``out`` the run may not write (see the module docstring); write nothing.

    Raises:
        ResultsDirectoryError: naming ``out`` and what holds it.
    """
    real = resolve(out)
    if real.exists() and not real.is_dir():
        raise ResultsDirectoryError(f"{out} is a file, not a directory")
    refuse_in_use(out)
    present = _refuse_foreign(out, real, layout)
    if not present:
        return
    if not force:
        raise ResultsDirectoryError(
            f"{out} already holds a {layout.what} ({layout.marker}); use --force to replace it"
        )
    strangers = sorted(name for name in present - owned(real, layout) if name in layout.names)
    if strangers:
        raise ResultsDirectoryError(
            f"{out / strangers[0]} was not written by nature-game, but a {layout.what} writes "
            "that name: move it away, or choose another --out"
        )


# -- the lock -----------------------------------------------------------------------------------


@dataclass
class _Held:
    lock: Any
    depth: int = 1
    made: list[Path] = field(default_factory=list)  # what taking the lock created, newest last
    kept: bool = False


_HELD: dict[Path, _Held] = {}


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # another user's process
        return True
    return True


def _holder_line(directory: Path, *, wait: float = 2.0) -> str:
    """Who holds the lock of ``directory``, from the holder file it writes once it has it.

    The file of a killed holder may still be there when the next one has just taken the
    lock and not yet written its own: a holder on this host whose process is gone is not
    believed, and the file is read again for up to ``wait`` seconds.
    """
    deadline = time.monotonic() + wait
    while True:
        try:
            holder = json.loads((directory / BOOKKEEPING / _HOLDER).read_text(encoding="utf-8"))
            pid, host = int(holder["pid"]), str(holder["host"])
            if host != socket.gethostname() or _alive(pid):
                return f"pid {pid} on {host}, since {holder['since']}: {holder['command']}"
        except (OSError, ValueError, KeyError, TypeError):
            pass
        if time.monotonic() > deadline:
            return "its holder has not said who it is"
        time.sleep(0.05)


def _in_use(out: str | os.PathLike[str], real: Path) -> DirectoryInUseError:
    return DirectoryInUseError(
        f"{out} is in use by another nature-game run ({_holder_line(real)}); wait for it "
        "to finish, or choose another --out"
    )


def _held_elsewhere(real: Path) -> bool:
    """Whether another process holds the lock of ``real``, asked without writing anything.

    A shared ``flock`` is tried on the lock's file, opened read-only, and let go at once; it
    fails exactly when a run holds the exclusive one. (Where there is no ``flock``, the
    answer is no, and taking the lock says.)
    """
    if real in _HELD:
        return False
    try:
        import fcntl  # lazy: Unix only; elsewhere there is no lock to peek at
    except ImportError:
        return False
    try:
        handle = os.open(real / BOOKKEEPING / _LOCK, os.O_RDONLY)
    except OSError:
        return False
    try:
        fcntl.flock(handle, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except OSError as err:  # held, or no flock on this file system (then: not known)
        return err.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES)
    finally:
        os.close(handle)  # which lets go of a shared lock taken
    return False


def refuse_in_use(out: str | os.PathLike[str]) -> None:
    """Refuse an ``out`` another run holds, before any other check (which it could confuse).

    Raises:
        DirectoryInUseError: naming ``out`` and the holder.
    """
    real = resolve(out)
    if _held_elsewhere(real):
        raise _in_use(out, real)


def _command() -> str:
    return " ".join([Path(sys.argv[0]).name, *sys.argv[1:]])[:200]


@contextlib.contextmanager
def locked(out: str | os.PathLike[str], layout: Layout | None = None) -> Iterator[Path]:
    """Hold the lock of ``out`` for the block; yield the resolved directory.

    Creates ``out`` (and its bookkeeping) if need be, and removes what it created when the
    block leaves nothing else there. Taking the lock first finishes a commit a killed run
    left half done (:func:`commit`). With a ``layout``, ``out`` is first checked to be a
    directory that is empty or holds a run of that kind (nothing is written otherwise).

    Raises:
        DirectoryInUseError: another run holds the lock (the message names it).
        ResultsDirectoryError: ``out`` is a file (or, with ``layout``, another's directory).
    """
    real = resolve(out)
    held = _HELD.get(real)
    if held is not None:
        held.depth += 1
        try:
            yield real
        finally:
            held.depth -= 1
        return
    if real.exists() and not real.is_dir():
        raise ResultsDirectoryError(f"{out} is a file, not a directory")
    if layout is not None:
        _refuse_foreign(out, real, layout)
    made = []
    for directory in (real, real / BOOKKEEPING):
        try:
            directory.mkdir(parents=True)
            made.append(directory)
        except FileExistsError:
            pass
    lock = FileLock(str(real / BOOKKEEPING / _LOCK), timeout=0)
    try:
        lock.acquire()
    except Timeout:
        _unmake(made)
        raise _in_use(out, real) from None
    held = _HELD[real] = _Held(lock, made=made)
    try:
        _write_json(
            real / BOOKKEEPING / _HOLDER,
            {
                "pid": os.getpid(),
                "host": socket.gethostname(),
                "since": time.strftime("%Y-%m-%d %H:%M:%S"),
                "command": _command(),
            },
        )
        _recover(real)
        yield real
    finally:
        del _HELD[real]
        (real / BOOKKEEPING / _HOLDER).unlink(missing_ok=True)
        if not held.kept and not contents(real) and not _read_record(real):
            (real / BOOKKEEPING / _LOCK).unlink(missing_ok=True)
            _unmake(held.made)
        lock.release()


def _unmake(made: list[Path]) -> None:
    """Remove the directories taking a lock created, if they hold nothing (newest first)."""
    for directory in reversed(made):
        with contextlib.suppress(OSError):
            directory.rmdir()


def _keep(real: Path) -> None:
    """Keep what taking the lock of ``real`` created: the run has written there."""
    held = _HELD.get(real)
    if held is not None:
        held.kept = True


def _require_lock(real: Path) -> None:
    if real not in _HELD:
        raise RuntimeError(f"{real}: write a results directory only while holding its lock")


# -- staging, cleaning up ------------------------------------------------------------------------


def _partial_prefix(real: Path) -> str:
    return f".{real.name}.partial-"


def _holds_cwd(real: Path) -> bool:
    try:
        here = Path(os.getcwd())
    except OSError:  # the current directory was deleted
        return False
    return here == real or real in here.parents


def _exchange_at(real: Path) -> bool:
    """Whether a commit into ``real`` swaps directories (else it moves entries in place)."""
    parent = real.parent
    if parent == real or _holds_cwd(real) or not os.access(parent, os.W_OK):
        return False
    if os.stat(parent).st_dev != os.stat(real).st_dev:  # a mount point
        return False
    return _exchange_works(real / BOOKKEEPING)


def staging_path(out: str | os.PathLike[str], token: str) -> Path:
    """Where the staging directory ``token`` of a run of ``out`` goes (not created).

    Beside ``out`` (``.OUT.partial-TOKEN``) when the commit will swap directories, else in
    ``out``'s bookkeeping (``OUT/.nature-game/staging-TOKEN``).
    """
    real = resolve(out)
    _require_lock(real)
    if _exchange_at(real):
        return real.parent / f"{_partial_prefix(real)}{token}"
    return real / BOOKKEEPING / f"staging-{token}"


def new_staging(out: str | os.PathLike[str], token: str | None = None) -> Path:
    """A new, empty staging directory for a run of ``out`` (whose lock the caller holds).

    At :func:`staging_path`; ``token`` names it (default: the process id and a random one).
    """
    staging = staging_path(out, token or f"{os.getpid()}-{secrets.token_hex(4)}")
    if staging.exists():
        shutil.rmtree(staging)
    staging.mkdir()
    return staging


def stagings(out: str | os.PathLike[str]) -> list[Path]:
    """The staging directories of runs of ``out`` on disk."""
    real = resolve(out)
    found = list(real.parent.glob(f"{glob.escape(_partial_prefix(real))}*"))
    if (real / BOOKKEEPING).is_dir():
        found += (real / BOOKKEEPING).glob("staging-*")
    return [path for path in found if path.is_dir() and not path.is_symlink()]


def clean(
    out: str | os.PathLike[str], layout: Layout | None, *, keep: Iterable[Path] = ()
) -> list[Path]:
    """Delete what killed runs of ``out`` left: stagings (but ``keep``), temporary files.

    Only while holding ``out``'s lock (so no live run is using them): the staging
    directories of :func:`stagings`, whatever else is in the bookkeeping but the lock, its
    holder and the record (an in-place commit's old entries, a probe, a temporary file),
    :func:`contents`'s leftovers, and any ``*.tmp`` inside a directory the project wrote (a
    tournament's ``parts/``). Returns what was deleted.
    """
    real = resolve(out)
    _require_lock(real)
    kept = {Path(path) for path in keep}
    doomed = [staging for staging in stagings(real) if staging not in kept]
    if (real / BOOKKEEPING).is_dir():
        doomed += [
            entry
            for entry in (real / BOOKKEEPING).iterdir()
            if entry.name not in (_LOCK, _HOLDER, _RECORD, _JOURNAL) and entry not in kept
        ]
    if real.is_dir():
        doomed += [
            entry
            for entry in real.iterdir()
            if entry.is_file() and _is_leftover(entry.name, layout)
        ]
        for name in owned(real, layout) if layout is not None else ():
            directory = real / name
            if directory.is_dir() and not directory.is_symlink():
                doomed += [
                    entry
                    for entry in directory.iterdir()
                    if entry.name.endswith(".tmp") and entry.is_file()
                ]
    for path in dict.fromkeys(doomed):
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink(missing_ok=True)
    return doomed


# -- the commit -----------------------------------------------------------------------------------

_RENAME_EXCHANGE = 2
_AT_FDCWD = -100
_EXCHANGE_WORKS: dict[int, bool] = {}


def _renameat2() -> Any:
    if not sys.platform.startswith("linux"):
        return None
    try:
        function = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return None
    function.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p]
    function.argtypes += [ctypes.c_uint]
    function.restype = ctypes.c_int
    return function


def exchange(a: Path, b: Path) -> None:
    """Swap the paths ``a`` and ``b`` in one step (Linux's ``renameat2(RENAME_EXCHANGE)``).

    Raises:
        OSError: ``ENOSYS`` where the system has no such call, or the file system's error.
    """
    function = _renameat2()
    if function is None:
        raise OSError(errno.ENOSYS, "renameat2 is not available", str(a))
    if function(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) != 0:
        code = ctypes.get_errno()
        raise OSError(code, os.strerror(code), str(a), None, str(b))


def _exchange_works(directory: Path) -> bool:
    """Whether :func:`exchange` swaps directories on ``directory``'s file system (tried once)."""
    device = os.stat(directory).st_dev
    if device not in _EXCHANGE_WORKS:
        a = directory / f"probe-{os.getpid()}-a"
        b = directory / f"probe-{os.getpid()}-b"
        try:
            a.mkdir(exist_ok=True)
            b.mkdir(exist_ok=True)
            exchange(a, b)
            _EXCHANGE_WORKS[device] = True
        except OSError:
            _EXCHANGE_WORKS[device] = False
        finally:
            for probe in (a, b):
                with contextlib.suppress(OSError):
                    probe.rmdir()
    return _EXCHANGE_WORKS[device]


def _sync_tree(directory: Path) -> None:
    """Flush every file under ``directory``, and the directories, to disk."""
    for root, _, files in os.walk(directory):
        for name in files:
            path = os.path.join(root, name)
            if not os.path.islink(path):
                with open(path, "rb") as file:
                    os.fsync(file.fileno())
        _sync_directory(Path(root))


def _sync_directory(directory: Path) -> None:
    handle = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(handle)
    except OSError:  # some file systems cannot sync a directory
        pass
    finally:
        os.close(handle)


def _link_or_copy(source: str, target: str) -> None:
    try:
        os.link(source, target, follow_symlinks=False)
    except OSError:  # no hard links here (or too many): a copy, with its times and mode
        shutil.copy2(source, target, follow_symlinks=False)


def _carry(source: Path, target: Path) -> None:
    """``source`` at ``target``, without copying: files hard-linked, directories rebuilt."""
    if source.is_dir() and not source.is_symlink():
        shutil.copytree(source, target, symlinks=True, copy_function=_link_or_copy)
    else:
        _link_or_copy(str(source), str(target))


def commit(staging: Path, out: str | os.PathLike[str], layout: Layout) -> None:
    """Replace the project's entries of ``out`` by ``staging``'s (see the module docstring).

    ``staging`` (from :func:`new_staging`) holds the whole new run; the caller holds ``out``'s
    lock. The user's entries of ``out`` stay; ``staging`` is gone afterwards.
    """
    real = resolve(out)
    _require_lock(real)
    old = owned(real, layout)
    new = contents(staging) - {BOOKKEEPING}
    users = contents(real, layout) - old
    clash = sorted(users & new)
    if clash:  # check() refuses these up front; a name outside the layout lands here
        raise ResultsDirectoryError(
            f"{real / clash[0]} was not written by nature-game, but the new {layout.what} "
            "holds that name: move it away, or choose another --out"
        )
    record(staging, layout, new)
    _sync_tree(staging)
    _keep(real)
    if staging.parent == real.parent:
        _swap(staging, real, users, old)
    else:
        _write_json(
            real / BOOKKEEPING / _JOURNAL,
            {
                "staging": staging.name,
                "old": f"old-{staging.name.removeprefix('staging-')}",
                "remove": sorted(old),
                "add": sorted(new),
            },
        )
        _recover(real)


def _swap(staging: Path, real: Path, users: set[str], old: set[str]) -> None:
    """Carry the user's entries into ``staging``, swap it with ``real``, drop the old run."""
    for name in sorted(users):
        _carry(real / name, staging / name)
    # the lock's file goes over as the same file: the lock stays held through the swap
    for name in (_LOCK, _HOLDER):  # (a staging directory reused after a kill may have them)
        (staging / BOOKKEEPING / name).unlink(missing_ok=True)
    _link_or_copy(str(real / BOOKKEEPING / _LOCK), str(staging / BOOKKEEPING / _LOCK))
    if (real / BOOKKEEPING / _HOLDER).exists():
        shutil.copy2(real / BOOKKEEPING / _HOLDER, staging / BOOKKEEPING / _HOLDER)
    _sync_directory(staging / BOOKKEEPING)
    exchange(staging, real)
    _sync_directory(real.parent)
    # what the user changed between the carrying and the swap goes over too
    for name in sorted(users):
        before, after = staging / name, real / name
        if not after.exists() and not after.is_symlink():
            os.rename(before, after)
        elif before.is_file() and after.is_file() and not os.path.samefile(before, after):
            os.replace(before, after)
    for name in sorted(contents(staging) - users - old - contents(real)):
        os.rename(staging / name, real / name)  # appeared during the commit: the user's
    shutil.rmtree(staging, ignore_errors=True)  # the old run (a leftover if this fails)


def _recover(real: Path) -> None:
    """Finish the in-place commit the journal of ``real`` describes, if there is one.

    Every step can be repeated: a run killed during this one is finished by the next.
    """
    journal_path = real / BOOKKEEPING / _JOURNAL
    try:
        journal = json.loads(journal_path.read_text(encoding="utf-8"))
        staging = real / BOOKKEEPING / str(journal["staging"])
        old = real / BOOKKEEPING / str(journal["old"])
        remove, add = set(journal["remove"]), set(journal["add"])
    except FileNotFoundError:
        return
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as err:
        raise ResultsDirectoryError(
            f"{journal_path}: an interrupted commit's journal cannot be read ({err}); move it "
            "away to use the directory as it is"
        ) from err
    if not staging.is_dir():  # it goes only after the journal: someone else removed it
        raise ResultsDirectoryError(
            f"{real} holds an unfinished commit whose new run is gone ({staging} is missing); "
            f"move {journal_path} away to use the directory as it is"
        )
    old.mkdir(exist_ok=True)
    for name in sorted(remove | add):
        target = real / name
        pending = (staging / name).exists() or (staging / name).is_symlink()
        present = target.exists() or target.is_symlink()
        if name in remove and present and (pending or name not in add):
            os.rename(target, old / name)
        if name in add and pending:
            os.rename(staging / name, target)
    if (staging / BOOKKEEPING / _RECORD).exists():
        os.replace(staging / BOOKKEEPING / _RECORD, real / BOOKKEEPING / _RECORD)
    _sync_directory(real)
    journal_path.unlink()
    shutil.rmtree(old, ignore_errors=True)
    shutil.rmtree(staging, ignore_errors=True)


# -- a staged run, from start to commit ------------------------------------------------------


class Output:
    """A results directory being written by one run: check, lock, stage, commit.

    Use :func:`writing`. ``staging`` is where the run writes; :meth:`commit` puts it in
    place. Leaving the block without committing (an error, Ctrl-C) deletes the staging
    directory and leaves ``out`` as it was.

    Attributes:
        out: the directory as given.
        name: what the results are called (``out``'s last part; ``.`` is the directory's name).
        staging: the staging directory.
    """

    def __init__(self, out: Path, layout: Layout, staging: Path) -> None:
        self.out = out
        self.layout = layout
        self.name = _label(out)
        self.staging = staging
        self.committed = False

    def commit(self) -> Path:
        """Move the finished run into ``out`` (:func:`commit`); return ``out`` as given.

        From here on the staging directory is the commit's: a commit that fails half way
        leaves it to the next run (which finishes the commit or deletes it), never deleted
        under the journal that needs it.
        """
        self.committed = True
        commit(self.staging, self.out, self.layout)
        return self.out


@contextlib.contextmanager
def writing(out: str | os.PathLike[str], layout: Layout, *, force: bool) -> Iterator[Output]:
    """Open ``out`` for a run of ``layout``'s kind, for the block (see :class:`Output`).

    :func:`check` refuses before anything is written; then the lock is taken, the check
    repeated under it (another run may have finished there meanwhile) and the leftovers of
    killed runs cleaned up.
    """
    out = Path(out)
    check(out, layout, force=force)
    with locked(out) as real:
        check(out, layout, force=force)
        clean(real, layout)
        output = Output(out, layout, new_staging(real))
        try:
            yield output
        finally:
            if not output.committed:
                shutil.rmtree(output.staging, ignore_errors=True)
