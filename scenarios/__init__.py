"""The roads of the paper, built in by name (docs/game.md), and user road files.

Every built-in road is a text file in this package's ``roads/`` folder, in the
format of docs/game.md, "Roads" (see :mod:`nature_game.game.road`):

* the **basis** ``R1`` .. ``R8`` (figure 2 of Rosman & Ramamoorthy, ICRA 2010);
  ``R1``, ``R2``, ``R4``, ``R5`` are the "broad" roads and ``R3``, ``R6``,
  ``R7``, ``R8`` the "narrow" ones;
* the other one-region **templates**: ``NARROW``, ``WIDEN``, ``CORNERS``,
  ``LEFT2``, ``RIGHT2``, ``OFFSPLIT``, ``MEANDER_L``, ``MEANDER_R``;
* the **composite** roads: ``fig4`` (the paper's "new scenario"), ``fig5`` (the
  "extended" scenario) and the assessment set ``a`` .. ``k`` (figure 6).

Example:
    >>> import scenarios
    >>> scenarios.get("fig4").n_regions
    3
    >>> scenarios.composition("fig4")
    ('NARROW', 'CORNERS', 'NARROW')
"""

from __future__ import annotations

from importlib import resources
from os import PathLike
from pathlib import Path

from nature_game.base.errors import ParameterError, UnknownNameError
from nature_game.game.road import Road

__all__ = [
    "ASSESSMENT",
    "BASIS",
    "BROAD",
    "COMPOSITES",
    "NARROW",
    "TEMPLATES",
    "composition",
    "get",
    "names",
    "resolve",
]

#: The basis roads, on which primitives are learned.
BASIS: tuple[str, ...] = ("R1", "R2", "R3", "R4", "R5", "R6", "R7", "R8")
#: The paper's "broad" basis roads: two or more adjacent paved lanes.
BROAD: tuple[str, ...] = ("R1", "R2", "R4", "R5")
#: The paper's "narrow" basis roads.
NARROW: tuple[str, ...] = ("R3", "R6", "R7", "R8")
#: Every one-region road: the basis and the other region templates.
TEMPLATES: tuple[str, ...] = (
    *BASIS,
    "NARROW",
    "WIDEN",
    "CORNERS",
    "LEFT2",
    "RIGHT2",
    "OFFSPLIT",
    "MEANDER_L",
    "MEANDER_R",
)
#: The assessment roads of figure 6, sorted by length.
ASSESSMENT: tuple[str, ...] = tuple("abcdefghijk")
#: Every road made of several templates.
COMPOSITES: tuple[str, ...] = ("fig4", "fig5", *ASSESSMENT)

_SUFFIX = ".road"
_REGIONS_LINE = "; regions, region 0 first:"


def names() -> list[str]:
    """Every built-in road's name: the templates, then ``fig4``, ``fig5``, ``a`` .. ``k``."""
    return list(TEMPLATES + COMPOSITES)


def _builtin_text(name: str) -> str:
    return resources.files(__name__).joinpath("roads", name + _SUFFIX).read_text(encoding="utf-8")


def get(name_or_path: str | PathLike[str], region_length: int = 5) -> Road:
    """A built-in road by name, or a road read from a file.

    Args:
        name_or_path: a name from :func:`names`, or the path of a road file.
        region_length: rows per region (built-in roads are drawn in regions of 5).

    Raises:
        UnknownNameError: for a name that is neither built in nor a file,
            listing the built-in names.
        RoadFormatError: for a file that breaks the format, with its line and column.
    """
    if isinstance(name_or_path, str) and name_or_path in names():
        return Road.from_text(
            _builtin_text(name_or_path),
            region_length,
            source=f"scenarios/roads/{name_or_path}{_SUFFIX}",
            name=name_or_path,
        )
    if not str(name_or_path).strip():  # Path("") is the working directory
        raise UnknownNameError("road (or road file)", str(name_or_path), names())
    path = Path(name_or_path)
    if path.is_file():
        return Road.from_file(path, region_length)
    if path.exists():
        raise ParameterError(f"{path} is not a road file (it is a directory or a device)")
    raise UnknownNameError("road (or road file)", str(name_or_path), names())


def resolve(road: Road | str | PathLike[str], region_length: int = 5) -> Road:
    """``road`` itself if it is a ``Road``, else :func:`get` of the name or path."""
    return road if isinstance(road, Road) else get(road, region_length)


def composition(name: str) -> tuple[str, ...]:
    """The templates a built-in road is made of, region 0 first (one name for a template)."""
    if name in TEMPLATES:
        return (name,)
    if name not in COMPOSITES:
        raise UnknownNameError("road", name, names())
    for line in _builtin_text(name).splitlines():
        if line.startswith(_REGIONS_LINE):
            return tuple(part.strip() for part in line[len(_REGIONS_LINE) :].split(","))
    raise RuntimeError(f"the built-in road file of {name!r} does not list its regions")
