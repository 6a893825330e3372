"""The primitive library: a policy per basis road, learned from the expert by MWAL, on disk.

A library directory holds::

    library.json            the manifest: format, versions, the game's rules, the
                            learning settings, and per primitive its file and checksum
    R1.npz .. R8.npz        the primitives (:class:`~nature_game.policies.tabular.TabularPolicy`)
    primitives.parquet      lane use and collisions per step, expert and apprentice
    mwal.parquet            MWAL's log, per primitive, iteration and feature
    features.parquet        mu of the expert and the apprentice, with standard errors

:func:`load_library` checks all of it and refuses a directory that is
missing, partial, from another format version, or made for another game,
saying what is wrong; nothing is read half.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path, PurePath
from typing import Any

import numpy as np
import pandas as pd

from nature_game.base.errors import NatureGameError
from nature_game.game.rules import Rules
from nature_game.policies.tabular import PolicyFileError, StateSpace, TabularPolicy

__all__ = [
    "LIBRARY_FORMAT_VERSION",
    "MANIFEST",
    "Library",
    "LibraryError",
    "lane_use_table",
    "load_library",
    "rules_signature",
]

#: The version of the library format this nature-game writes and reads.
LIBRARY_FORMAT_VERSION = 1
#: The library's manifest file, written last.
MANIFEST = "library.json"
_FORMAT = "nature-game primitive library"
_TABLES = ("primitives.parquet", "mwal.parquet", "features.parquet")


class LibraryError(NatureGameError, ValueError):
    """A primitives directory that is missing, partial, of another version or for another game."""


def rules_signature(rules: Rules) -> dict[str, Any]:
    """What a primitive depends on in the game's rules (the road aside)."""
    return {
        "lanes": rules.lanes,
        "region_length": rules.road.region_length,
        "horizon": rules.horizon,
        "max_spawn": rules.max_spawn,
        "paved_reward": rules.paved_reward,
        "unpaved_reward": rules.unpaved_reward,
        "collision_reward": rules.collision_reward,
    }


@dataclass
class Library:
    """A set of primitives and what was measured of them.

    Attributes:
        primitives: name -> policy, in the basis order.
        settings: how they were learned (features, gamma, epsilon, seed, ...).
        signature: :func:`rules_signature` of the game they were learned in.
        tables: the tables of the module docstring, by file name.
    """

    primitives: dict[str, TabularPolicy]
    settings: dict[str, Any]
    signature: dict[str, Any]
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)

    @property
    def names(self) -> list[str]:
        """The primitives' names, in order."""
        return list(self.primitives)

    @property
    def space(self) -> StateSpace:
        """The state space the primitives share."""
        return next(iter(self.primitives.values())).space

    def check_fits(self, rules: Rules, road_label: str) -> None:
        """Refuse a road whose lanes, region length or horizon the primitives were not made for."""
        self.space.check(rules, what=f"the primitives (for road {road_label})")

    def save(self, directory: str | PathLike[str]) -> Path:
        """Write the library to ``directory`` (created if need be); the manifest goes last."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        entries = {}
        for name, policy in self.primitives.items():
            path = policy.save(directory / _file_name(name))
            entries[name] = {"file": path.name, "sha256": _sha256(path)}
        for file_name, table in self.tables.items():
            tmp = directory / (file_name + ".tmp")
            table.to_parquet(tmp, index=False)
            tmp.replace(directory / file_name)
        manifest = {
            "format": _FORMAT,
            "version": LIBRARY_FORMAT_VERSION,
            "rules": self.signature,
            "settings": self.settings,
            "primitives": entries,
            "tables": sorted(self.tables),
        }
        tmp = directory / (MANIFEST + ".tmp")
        tmp.write_text(json.dumps(manifest, indent=2, sort_keys=True), encoding="utf-8")
        tmp.replace(directory / MANIFEST)
        return directory


def _file_name(name: str) -> str:
    """The file, inside the library, of the primitive ``name``: ``NAME.npz`` for a plain name.

    A primitive learned on a road file is named by the file's path (``../roads/x.road``);
    its file is then ``x.road-HASH.npz``, inside the library all the same.
    """
    if re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9_.-]*", name):
        return f"{name}.npz"
    digest = hashlib.sha256(name.encode()).hexdigest()[:12]
    stem = re.sub(r"[^A-Za-z0-9_.-]", "_", PurePath(name).name) or "primitive"
    return f"{stem}-{digest}.npz"


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def load_library(directory: str | PathLike[str], *, expect: Sequence[str] | None = None) -> Library:
    """Read and check a library written by :meth:`Library.save`.

    Args:
        directory: the library's directory.
        expect: the primitive names it must hold (e.g. the basis), if any.

    Raises:
        LibraryError: naming the directory and what is wrong.
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise LibraryError(f"{directory}: no such primitives directory")
    manifest_path = directory / MANIFEST
    if not manifest_path.is_file():
        raise LibraryError(
            f"{directory}: not a primitive library, or only part of one ({MANIFEST} is missing)"
        )
    try:
        manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise LibraryError(f"{manifest_path}: not readable JSON ({err})") from None
    if not isinstance(manifest, Mapping) or manifest.get("format") != _FORMAT:
        raise LibraryError(f"{manifest_path}: not a nature-game primitive library manifest")
    if manifest.get("version") != LIBRARY_FORMAT_VERSION:
        raise LibraryError(
            f"{directory}: library format version {manifest.get('version')!r}; this nature-game "
            f"reads version {LIBRARY_FORMAT_VERSION} (learn the primitives again with "
            "`nature-game train`)"
        )
    entries = manifest.get("primitives") or {}
    if not isinstance(entries, Mapping) or not all(
        isinstance(entry, Mapping) for entry in entries.values()
    ):
        raise LibraryError(f"{manifest_path}: 'primitives' must map each name to its file")
    if expect is not None:
        missing = [name for name in expect if name not in entries]
        if missing:
            raise LibraryError(f"{directory}: the library lacks primitive(s) {', '.join(missing)}")
    primitives: dict[str, TabularPolicy] = {}
    for name, entry in entries.items():
        path = directory / str(entry.get("file", ""))
        if not path.is_file():
            raise LibraryError(f"{directory}: primitive {name}'s file {path.name} is missing")
        if _sha256(path) != entry.get("sha256"):
            raise LibraryError(f"{path}: the file does not match the manifest's checksum")
        try:
            primitives[name] = TabularPolicy.load(path)
        except PolicyFileError as err:
            raise LibraryError(str(err)) from None
    if not primitives:
        raise LibraryError(f"{directory}: the library holds no primitives")
    spaces = {p.space for p in primitives.values()}
    if len(spaces) > 1:
        raise LibraryError(f"{directory}: the primitives were made for different games")
    tables = {}
    for file_name in manifest.get("tables", []):
        path = directory / file_name
        try:
            tables[file_name] = pd.read_parquet(path)
        except Exception as err:  # pyarrow raises many kinds of error for a bad file
            raise LibraryError(f"{path}: missing or unreadable ({err})") from None
    return Library(primitives, dict(manifest.get("settings", {})), dict(manifest["rules"]), tables)


def lane_use_table(
    rows: Sequence[tuple[str, str, np.ndarray, float]],
) -> pd.DataFrame:
    """The ``primitives`` table (docs/interface.md) of (primitive, driver, lane_use, collisions)."""
    records = [
        (primitive, driver, lane, float(use), float(collisions))
        for primitive, driver, lane_use, collisions in rows
        for lane, use in enumerate(lane_use)
    ]
    return pd.DataFrame(
        records, columns=["primitive", "driver", "lane", "lane_use", "collisions_per_step"]
    )
