"""Objects named ``"package.module:Attribute"``, and installed plugins (entry points).

A user's nature policy, driver policy or learner lives in their own module and
is named ``"mypkg.mod:MyNature"`` wherever a built-in name goes; an installed
package can also offer them under an entry-point group (in its own
``pyproject.toml``: ``[project.entry-points."nature_game.natures"]``,
``my_nature = "mypkg.mod:MyNature"``), and is then found by its entry-point
name. Anything that cannot be imported is a clear error that names it.

Any of them may be given keyword arguments, as ``"mypkg.mod:MyNature(p=0.5)"`` or
``"hedge(eta=0.1)"``: :func:`parse_spec` reads that grammar, the one place it is
stated, for learners, tournament entrants and natures alike.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import re
from importlib import metadata
from typing import Any

from nature_game.base.errors import NatureGameError, ParameterError

__all__ = [
    "PluginError",
    "entry_point",
    "is_import_path",
    "keywords",
    "load",
    "parse_spec",
    "split_specs",
]

_SPEC = re.compile(r"^\s*(?P<name>[A-Za-z_][\w.:]*)\s*(?:\((?P<params>.*)\))?\s*$", re.S)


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


def entry_point_value(group: str, name: str) -> str | None:
    """Where the installed plugin ``name`` of entry-point ``group`` lives (``module:Attr``)."""
    for point in metadata.entry_points(group=group):
        if point.name == name:
            return point.value
    return None


def entry_point_names(group: str) -> list[str]:
    """The names of the installed plugins of entry-point ``group``."""
    return sorted(point.name for point in metadata.entry_points(group=group))


def parse_spec(
    text: str, what: str = "entrant", *, kind: str = "a learner", example: str = "hedge(eta=0.1)"
) -> tuple[str, dict[str, Any]]:
    """``name`` or ``name(key=value, ...)`` as the name and its keyword arguments.

    The values are Python literals, read with :func:`ast.literal_eval` (never run):
    numbers, strings in quotes, lists, tuples, dicts, ``True``, ``None`` ... The name
    is a registered name, ``package.module:Attribute`` or an entry point's name.

    Args:
        text: the spec as written, e.g. ``"mypkg.mod:MyNature(p=0.5)"``.
        what: what the spec is, in refusals (``"entrant"``, ``"nature"``).
        kind: what it names, in the refusal of a malformed spec (``"a learner"``).
        example: a well-formed spec, shown in that refusal.

    Raises:
        ParameterError: in one line naming ``text``, for a malformed spec, parameters
            that are not ``key=value``, a key given twice or a value that is not a literal.
    """
    found = _SPEC.match(text)
    if not found:
        raise ParameterError(
            f"{what} {text!r}: write {kind} as name or name(key=value, ...), e.g. {example}"
        )
    params: dict[str, Any] = {}
    if found["params"] is not None and found["params"].strip():
        try:
            call = ast.parse(f"f({found['params']})", mode="eval").body
        except SyntaxError as err:
            raise ParameterError(
                f"{what} {text!r}: cannot read its parameters ({err.msg})"
            ) from err
        if not isinstance(call, ast.Call) or call.args:
            raise ParameterError(f"{what} {text!r}: give parameters as key=value")
        for keyword in call.keywords:
            if keyword.arg is None:
                raise ParameterError(f"{what} {text!r}: give parameters as key=value")
            if keyword.arg in params:
                raise ParameterError(f"{what} {text!r}: {keyword.arg} is given twice")
            try:
                params[keyword.arg] = ast.literal_eval(keyword.value)
            except (ValueError, TypeError, RecursionError) as err:  # TypeError: {[1]: 2}
                raise ParameterError(
                    f"{what} {text!r}: {keyword.arg} must be a Python literal "
                    "(a number, a string in quotes, a list ...)"
                ) from err
    return found["name"], params


def keywords(function: Any) -> tuple[str, ...] | None:
    """The names ``function`` (or a class's constructor) takes by keyword; None if it takes any.

    Every parameter that can be passed by keyword counts, so a spec's keyword
    arguments can be checked before the call (``self`` excluded).
    """
    try:
        parameters = inspect.signature(function).parameters.values()
    except (TypeError, ValueError):  # a builtin without a signature: let the call say
        return None
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters):
        return None
    return tuple(
        p.name
        for p in parameters
        if p.kind in (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    )


def split_specs(text: str) -> list[str] | None:
    """A comma-separated list of specs, split at the commas outside parentheses.

    ``"hedge(eta=0.1, gamma=0), mymod:Blocker"`` is two specs. The items are
    stripped, empty ones kept (the caller says what an empty one means); None
    when the parentheses do not balance.
    """
    items, depth, start = [], 0, 0
    for at, char in enumerate(text):
        depth += {"(": 1, ")": -1}.get(char, 0)
        if depth < 0:
            return None
        if char == "," and depth == 0:
            items.append(text[start:at])
            start = at + 1
    items.append(text[start:])
    return None if depth != 0 else [item.strip() for item in items]
