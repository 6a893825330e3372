"""Docstrings say where things are, truly: every Sphinx-style reference in them resolves.

A docstring (or a ``#:`` comment, the doc comment of a constant) that names a module,
function, class, method, attribute or constant with ``:mod:``, ``:func:``, ``:class:``,
``:meth:``, ``:attr:``, ``:data:`` or ``:exc:`` must name one that exists: after code
moves (the move into subpackages renamed every module), a stale reference reads as
true and sends the reader nowhere. Each reference is resolved as Sphinx reads it, by
importing and ``getattr``: a fully qualified name (``nature_game.exact.evaluate``, with or
without ``~``) from its module; a relative one (``Rules.spawn_row``, ``.bind``) in the
enclosing classes of the docstring first, then in its module's namespace.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import io
import re
import tokenize
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType
from typing import Any, NamedTuple

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: The project's packages, whose every module is read.
PACKAGES = ("nature_game", "agents", "scenarios", "analysis")
#: A reference: ``:role:`target``` or ``:role:`title <target>```.
REFERENCE = re.compile(r":(mod|func|class|meth|attr|data|exc|obj):`([^`]+)`")


class Docstring(NamedTuple):
    """One docstring or ``#:`` comment, and where it is read from."""

    path: str  # relative to the checkout
    line: int
    module: str  # the dotted module it is in
    classes: tuple[str, ...]  # the classes around it, outermost first
    text: str


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _source_files() -> list[Path]:
    return sorted(
        path
        for package in PACKAGES
        for path in (ROOT / package).rglob("*.py")
        if "__pycache__" not in path.parts
    )


def _docstrings(path: Path) -> Iterator[Docstring]:
    """The docstrings of a module, its classes and functions (nested too), and its ``#:``."""
    source = path.read_text()
    tree = ast.parse(source)
    relative, module = path.relative_to(ROOT).as_posix(), _module_name(path)
    spans: list[tuple[int, int, tuple[str, ...]]] = []  # the classes' lines

    def visit(node: ast.AST, classes: tuple[str, ...]) -> Iterator[Docstring]:
        inner = classes
        if isinstance(node, ast.ClassDef):  # a class's docstring reads in the class
            inner = (*classes, node.name)
            spans.append((node.lineno, node.end_lineno or node.lineno, inner))
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            text = ast.get_docstring(node, clean=False)
            if text is not None:
                yield Docstring(relative, node.body[0].lineno, module, inner, text)
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            inner = (*classes, "<locals>")  # nothing in a function is reached by getattr
        for child in ast.iter_child_nodes(node):
            yield from visit(child, inner)

    yield from visit(tree, ())
    for token in tokenize.generate_tokens(io.StringIO(source).readline):
        if token.type == tokenize.COMMENT and token.string.startswith("#:"):
            line = token.start[0]
            around = [names for start, end, names in spans if start <= line <= end]
            classes = max(around, key=len) if around else ()
            yield Docstring(relative, line, module, classes, token.string[2:])


def _import(name: str) -> ModuleType | None:
    try:
        return importlib.import_module(name)
    except ImportError:
        return None


def _class_attribute(owner: type, name: str) -> bool:
    """Whether ``name`` is an attribute of ``owner``'s instances that ``getattr`` misses.

    A dataclass's or a named tuple's field, an annotated attribute, or one that a method
    sets on ``self``.
    """
    for cls in inspect.getmro(owner):
        if cls is object:
            continue
        fields = {f.name for f in dataclasses.fields(cls)} if dataclasses.is_dataclass(cls) else ()
        if name in fields or name in inspect.get_annotations(cls):
            return True
        try:
            source = inspect.getsource(cls)
        except (OSError, TypeError):
            continue
        if re.search(rf"\bself\.{re.escape(name)}\s*(:[^=]+)?=(?!=)", source):
            return True
    return False


def _lookup(dotted: str) -> bool:
    """Whether ``dotted`` names something: a module, then attributes, ``getattr`` by ``getattr``."""
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        found: Any = _import(".".join(parts[:cut]))
        if found is None:
            continue
        for i, part in enumerate(parts[cut:]):
            if hasattr(found, part):
                found = getattr(found, part)
            elif inspect.isclass(found) and i == len(parts) - cut - 1:
                return _class_attribute(found, part)
            else:
                return False
        return True
    return False


def target_of(text: str) -> str:
    """The name a reference's text points at: its title, ``~``, a leading dot and ``()`` off."""
    text = " ".join(text.split())
    if text.endswith(">") and "<" in text:
        text = text[text.rindex("<") + 1 : -1]
    return text.lstrip("~").lstrip(".").removesuffix("()")


def resolves(text: str, module: str, classes: tuple[str, ...]) -> bool:
    """Whether the reference ``text`` resolves from a docstring of ``module`` in ``classes``.

    In the enclosing classes, innermost first, then in the module, then as a fully
    qualified name, then among the builtins (``int``, ``ValueError``). A name with a
    leading dot (``.memory``, ``~.tabular.KernelRows``) is looked for in the packages
    around the module too, as Sphinx looks for it among every name that ends so.
    """
    target = target_of(text)
    if not re.fullmatch(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)*", target):
        return False
    reachable = classes[: classes.index("<locals>")] if "<locals>" in classes else classes
    scopes = [".".join((module, *reachable[:i])) for i in range(len(reachable), 0, -1)]
    if not module.endswith("__main__"):  # importing it runs the command
        scopes.append(module)
    if text.lstrip("~").startswith("."):
        packages = module.split(".")[:-1]
        scopes += [".".join(packages[:i]) for i in range(len(packages), 0, -1)]
    candidates = [*(f"{scope}.{target}" for scope in scopes), target, f"builtins.{target}"]
    return any(_lookup(candidate) for candidate in candidates)


def _all_docstrings() -> list[Docstring]:
    return [doc for path in _source_files() for doc in _docstrings(path)]


def test_the_walk_reads_every_package_and_kind_of_docstring():
    """A walk that found nothing would pass: it reads modules, classes, methods and ``#:``."""
    docs = _all_docstrings()
    modules = {doc.module for doc in docs}
    assert {"nature_game.exact.model", "agents.learners", "scenarios", "analysis.stats"} <= modules
    assert any(doc.classes == ("ExactModel",) for doc in docs)  # a method's
    assert any(doc.text.startswith(" The most states") for doc in docs)  # a #: comment
    roles = {m.group(1) for doc in docs for m in REFERENCE.finditer(doc.text)}
    assert {"mod", "func", "class", "meth", "data", "attr"} <= roles


@pytest.mark.parametrize(
    ("text", "module", "classes", "ok"),
    [
        ("nature_game.exact.evaluate", "agents", (), True),
        ("~nature_game.policies.tabular.TabularPolicy", "agents", (), True),
        ("nature_game.exact.model.ExactModel.observation_is_state", "agents", (), True),
        ("nature_game.exact.model.Evaluation.occupancy", "agents", (), True),  # a field
        ("nature_game.policies.tabular.TabularPolicy.table", "agents", (), True),  # self.table
        ("evaluate", "nature_game.exact.model", (), True),
        ("bind", "nature_game.policies.policy", ("Policy",), True),
        (".bind", "nature_game.policies.policy", ("Policy",), True),
        ("the rules <nature_game.game.rules.Rules>", "agents", (), True),
        ("nature_game.policies.rollout.rollout()", "agents", (), True),
        ("ValueError", "agents", (), True),
        ("nature_game.engine", "agents", (), False),  # before the move into subpackages
        ("nature_game.exact.evaluate_all", "agents", (), False),
        ("nature_game.policies.tabular.TabularPolicy.tables", "agents", (), False),
        ("evaluate", "nature_game.policies.policy", (), False),
        ("bind", "nature_game.policies.policy", (), False),
        ("two words", "agents", (), False),
        (".memory", "nature_game.cli.commands", (), True),  # a sibling module
        ("~.tabular.KernelRows", "nature_game.policies.stacked", (), True),
        ("memory", "nature_game.cli.commands", (), False),  # without the dot, not searched
    ],
)
def test_a_reference_resolves_where_sphinx_would_find_it(text, module, classes, ok):
    assert resolves(text, module, classes) is ok


def test_every_docstring_reference_resolves():
    """Each ``:role:`name``` in a docstring or ``#:`` comment names what exists there."""
    broken = [
        f"{doc.path}:{doc.line + doc.text[: match.start()].count(chr(10))}: "
        f":{match.group(1)}:`{' '.join(match.group(2).split())}`"
        for doc in _all_docstrings()
        for match in REFERENCE.finditer(doc.text)
        if not resolves(match.group(2), doc.module, doc.classes)
    ]
    assert not broken, "references to nothing:\n" + "\n".join(broken)
