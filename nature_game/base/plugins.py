"""Objects named ``"package.module:Attribute"``, and installed plugins (entry points).

A user's nature policy, driver policy or learner lives in their own module and
is named ``"mypkg.mod:MyNature"`` wherever a built-in name goes; an installed
package can also offer them under an entry-point group (in its own
``pyproject.toml``: ``[project.entry-points."nature_game.natures"]``,
``my_nature = "mypkg.mod:MyNature"``), and is then found by its entry-point
name. Anything that cannot be imported is a clear error that names it.
"""

from __future__ import annotations

import importlib
from importlib import metadata
from typing import Any

from nature_game.base.errors import NatureGameError

__all__ = ["PluginError", "entry_point", "is_import_path", "load"]


class PluginError(NatureGameError, ValueError):
    """A plugin that cannot be imported, or that breaks the protocol it is used for."""


def is_import_path(spec: object) -> bool:
    """Whether ``spec`` looks like ``"package.module:Attribute"``."""
    return isinstance(spec, str) and spec.count(":") == 1 and all(spec.split(":"))


def load(spec: str, what: str) -> Any:
    """The object that ``"package.module:Attribute"`` names.

    Raises:
        PluginError: if the module cannot be imported or lacks the attribute.
    """
    module_name, _, attribute = spec.partition(":")
    try:
        module = importlib.import_module(module_name)
    except Exception as err:  # an import can fail in any way the module likes
        raise PluginError(
            f"cannot import module {module_name!r} for the {what} {spec!r}: "
            f"{type(err).__name__}: {err}"
        ) from None
    try:
        obj = module
        for part in attribute.split("."):
            obj = getattr(obj, part)
    except AttributeError:
        raise PluginError(
            f"module {module_name!r} has no {attribute!r} (the {what} {spec!r})"
        ) from None
    return obj


def entry_point(group: str, name: str, what: str) -> Any | None:
    """The object an installed plugin offers as ``name`` in entry-point ``group``, if any."""
    for point in metadata.entry_points(group=group):
        if point.name == name:
            try:
                return point.load()
            except Exception as err:
                raise PluginError(
                    f"the installed {what} {name!r} ({point.value}) cannot be loaded: "
                    f"{type(err).__name__}: {err}"
                ) from None
    return None


def entry_point_names(group: str) -> list[str]:
    """The names of the installed plugins of entry-point ``group``."""
    return sorted(point.name for point in metadata.entry_points(group=group))
