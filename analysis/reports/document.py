"""Reports as a list of content blocks, rendered to one self-contained HTML page and to Markdown.

A report is built in two steps that know nothing of each other. The *content* (what a run or a
tournament found) is a flat list of blocks, in reading order:

=====================================  ============================================================
:class:`Heading` ``(level, text,       a section title, ``level`` 1 .. 6; the first heading is the
anchor)``                              page's ``<title>``; the level-2 headings that have an
                                       ``anchor`` are listed, as links, in a table of contents
                                       under the first level-1 heading
:class:`Paragraph` ``(text)``          running text; a span in backticks is shown as ``code``
:class:`Table` ``(frame, caption)``    a pandas frame shown without its index, under its caption
:class:`Figure` ``(name, png,          a PNG image and its caption; ``name`` is its alt text and
caption)``                             its file name in Markdown (``figures/NAME.png``)
=====================================  ============================================================

:func:`draw_figure` turns a drawing function (one of :mod:`analysis.reports.plots`, say) into a
:class:`Figure` and closes what it drew (:class:`PendingFigure` defers it, and
:func:`draw_pending` draws a report's deferred figures at once, on worker processes if
given a pool); :func:`number`, :func:`with_ci` and
:func:`format_floats` format values for tables.

The *rendering* is generic: :func:`render_html` gives one page that opens offline (every
figure embedded as a base64 PNG, the style sheet inline, no script, font or link outside the
page), :func:`render_markdown` the same content in Markdown, and :func:`write_document` writes
both into a directory (``figures/*.png``, ``report.md``, then ``report.html``), each file
through :func:`write_atomic`, so that a failure never leaves a half-written file. All text is
escaped in both formats, so data (a strategy's name from a user's file, say) cannot inject
markup: in HTML with ``html.escape``; in Markdown, ``&``, ``<`` and ``>`` as HTML entities and
Markdown's own punctuation with backslashes, so that a name shows as itself in a table, a
heading or a caption, and never as HTML, a link or a table's border.

The tables a report reads are tidy Parquet files with a known schema: :func:`read_table`
reads one and checks that it has its columns, each of its kind (:data:`TEXT`,
:data:`INTEGER`, :data:`NUMBER`, see :func:`check_column`), and one row per key;
:func:`read_json_object` reads a JSON object. Both raise :class:`ReportError`, naming the file
and the problem.

Example:
    >>> import pandas as pd
    >>> blocks = [
    ...     Heading(1, "A report"),
    ...     Heading(2, "Results", "results"),
    ...     Paragraph("The `value` column is a mean."),
    ...     Table(pd.DataFrame({"road": ["a"], "value": [number(0.25, 2)]}), "One road."),
    ... ]
    >>> print(render_markdown(blocks))
    # A report
    <BLANKLINE>
    ## Results
    <BLANKLINE>
    The `value` column is a mean.
    <BLANKLINE>
    One road.
    <BLANKLINE>
    | road | value |
    |---|---|
    | a | 0.25 |
    <BLANKLINE>
    >>> '<li><a href="#results">Results</a></li>' in render_html(blocks)
    True
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
import os
import re
import tempfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pandas as pd
import pyarrow as pa

from nature_game.base.checks import is_integer
from nature_game.base.errors import NatureGameError

if TYPE_CHECKING:
    from matplotlib.figure import Figure as MatplotlibFigure

    from nature_game.base.workers import TaskPool

__all__ = [
    "FIGURES_DIR",
    "HTML_FILE",
    "INTEGER",
    "MARKDOWN_FILE",
    "NUMBER",
    "PNG_SIGNATURE",
    "TEXT",
    "Block",
    "Figure",
    "Heading",
    "Paragraph",
    "ReportError",
    "Table",
    "check_column",
    "draw_figure",
    "format_floats",
    "number",
    "read_json_object",
    "read_table",
    "render_html",
    "render_markdown",
    "with_ci",
    "write_atomic",
    "write_document",
]

#: The kinds of column :func:`read_table` checks: text, integers (not booleans), numbers.
TEXT, INTEGER, NUMBER = "text", "integers", "numbers"
_KINDS = (TEXT, INTEGER, NUMBER)
#: The files :func:`write_document` writes into its directory.
HTML_FILE, MARKDOWN_FILE, FIGURES_DIR = "report.html", "report.md", "figures"
#: The first eight bytes of every PNG file.
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: What a table cell shows for a missing value.
_MISSING = "—"
_ANCHOR = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.:-]*")
_FIGURE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]*")
#: A span of running text shown as code: in backticks, not empty.
_CODE = re.compile(r"`([^`]+)`")
_LINE_BREAK = re.compile(r"\r\n|\r|\n")
#: What Markdown text must escape to show as itself (see ``_markdown_plain``).
_ENTITIES = {"&": "&amp;", "<": "&lt;", ">": "&gt;"}
_MARKDOWN_SPECIALS = frozenset("\\`*[]~$|#")
#: What starts a list item, a thematic break or a setext underline at a block's start.
_BLOCK_START = re.compile(r"[-+=]|[0-9]{1,9}[.)]")


class ReportError(NatureGameError, ValueError):
    """A results directory or table that the report cannot use; the message names the file."""


# --- the blocks -------------------------------------------------------------------------------


@dataclass(frozen=True)
class Heading:
    """A section title.

    Attributes:
        level: 1 (the document's title) .. 6.
        text: the title, as plain text.
        anchor: the section's HTML id (letters, digits, ``_ . : -``), or ``None``; a level-2
            heading with an anchor is listed in the page's table of contents.

    Raises:
        ValueError: for a level outside 1 .. 6 or an anchor that is not a plain HTML id.
    """

    level: int
    text: str
    anchor: str | None = None

    def __post_init__(self) -> None:
        if not is_integer(self.level):
            raise ValueError(f"Heading {self.text!r}: level should be an int, not {self.level!r}")
        if not 1 <= self.level <= 6:
            raise ValueError(f"Heading {self.text!r}: level {self.level} is not in 1 .. 6")
        if self.anchor is not None and not _ANCHOR.fullmatch(self.anchor):
            raise ValueError(
                f"Heading {self.text!r}: anchor {self.anchor!r} should be letters, digits and "
                "'_', '.', ':' or '-', starting with a letter or digit"
            )


@dataclass(frozen=True)
class Paragraph:
    """Running text; a span in backticks (`` `like this` ``) is shown as code.

    Attributes:
        text: the paragraph, as plain text (escaped in HTML).
    """

    text: str


@dataclass(frozen=True)
class Table:
    """A table, shown without the frame's index, under its caption.

    Attributes:
        frame: the rows; every cell is shown with ``str`` (format numbers first, e.g. with
            :func:`format_floats`), a missing value as "—".
        caption: what the table shows, as plain text (backticks mark code).

    Raises:
        TypeError: when ``frame`` is not a pandas ``DataFrame``.
    """

    frame: pd.DataFrame
    caption: str

    def __post_init__(self) -> None:
        if not isinstance(self.frame, pd.DataFrame):
            raise TypeError(
                f"Table {self.caption!r}: frame should be a pandas DataFrame, "
                f"not {type(self.frame).__name__}"
            )


@dataclass(frozen=True)
class Figure:
    """A PNG image and its caption.

    Attributes:
        name: the image's alt text and its Markdown file name (``figures/NAME.png``): letters,
            digits and ``_ . + -``, starting with a letter or digit.
        png: the PNG file's bytes (see :func:`draw_figure`).
        caption: what the figure shows, as plain text (backticks mark code).

    Raises:
        ValueError: for a name that is not a plain file name, or bytes that are not a PNG file.
    """

    name: str
    png: bytes
    caption: str

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not _FIGURE_NAME.fullmatch(self.name):
            raise ValueError(
                f"Figure name {self.name!r} should be letters, digits and '_', '.', '+' or '-', "
                "starting with a letter or digit (it is the figure's file name)"
            )
        if not isinstance(self.png, bytes) or not self.png.startswith(PNG_SIGNATURE):
            raise ValueError(f"Figure {self.name!r}: png should be the bytes of a PNG file")

    def __repr__(self) -> str:
        return f"Figure(name={self.name!r}, png=<{len(self.png)} bytes>, caption={self.caption!r})"


#: One block of a document.
Block = Heading | Paragraph | Table | Figure


# --- making blocks ----------------------------------------------------------------------------


def _encode(figure: MatplotlibFigure) -> bytes:
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=100, bbox_inches="tight", metadata={"Software": None})
    return buffer.getvalue()


def draw_figure(name: str, caption: str, draw: Callable[[], Any]) -> Figure:
    """Draw a matplotlib figure, encode it as PNG and close every figure the drawing opened.

    The PNG is drawn at 100 dpi, cropped to what was drawn and has no time stamp or software
    name in its metadata, so the same drawing gives the same bytes. Its text is shown as
    written: a ``$`` in a name is not matplotlib's mathematics (``text.parse_math`` off).
    The figures ``draw`` opened are closed whether it succeeds or raises; figures open
    before are left alone.

    Args:
        name: the figure's name (see :class:`Figure`).
        caption: its caption.
        draw: draws the figure and returns what it drew on: a matplotlib ``Axes``, ``Figure``
            or seaborn ``FacetGrid`` (anything with a ``figure`` attribute).

    Returns:
        The figure, as a block.

    Raises:
        TypeError: when what ``draw`` returns has no ``figure``.
        ValueError: for a bad name (see :class:`Figure`).

    Example:
        >>> import matplotlib
        >>> matplotlib.use("Agg")
        >>> import matplotlib.pyplot as plt
        >>> figure = draw_figure("line", "A line.", lambda: plt.subplots()[1].plot([0, 1])[0].axes)
        >>> figure.png.startswith(PNG_SIGNATURE), plt.get_fignums()
        (True, [])
    """
    import matplotlib  # lazy: only when drawing, so importing this module stays light
    import matplotlib.pyplot as plt  # lazy: as matplotlib

    before = set(plt.get_fignums())
    try:
        # names from users' files reach titles, legends and ticks: "$" there is text, not math
        with matplotlib.rc_context({"text.parse_math": False}):
            drawn = draw()
            figure = getattr(drawn, "figure", None)
            if figure is None or not hasattr(figure, "savefig"):
                raise TypeError(
                    f"figure {name!r}: the drawing returned {type(drawn).__name__}, which has "
                    "no matplotlib figure (return the Axes, Figure or FacetGrid drawn on)"
                )
            return Figure(name, _encode(figure), caption)
    finally:
        for opened in set(plt.get_fignums()) - before:
            plt.close(opened)


@dataclass(frozen=True)
class PendingFigure:
    """A figure not drawn yet: :func:`draw_figure`'s arguments, for :func:`draw_pending`.

    A report's builder makes these instead of drawing each figure in turn, so that the
    figures can be drawn at once on worker processes. ``draw`` is then sent to a worker:
    make it picklable (a module-level function, or ``functools.partial`` of one with
    its data), not a lambda.
    """

    name: str
    caption: str
    draw: Callable[[], Any]


def _draw_one(_: None, pending: PendingFigure) -> Figure:
    """:func:`draw_figure` of ``pending`` (a task of :func:`draw_pending`'s pool)."""
    return draw_figure(pending.name, pending.caption, pending.draw)


def draw_pending(
    blocks: Iterable[Block | PendingFigure], pool: TaskPool | None = None
) -> list[Block]:
    """The blocks with every :class:`PendingFigure` drawn into a :class:`Figure`, in place.

    With a ``pool`` (:func:`nature_game.base.workers.task_pool`'s) the figures are drawn on
    its workers, all at once; without one, here, in turn. Either way each is drawn by
    :func:`draw_figure`, whose bytes depend on the drawing alone.
    """
    blocks = list(blocks)
    pending = [index for index, block in enumerate(blocks) if isinstance(block, PendingFigure)]
    if pool is None or len(pending) < 2:
        drawn = (_draw_one(None, blocks[index]) for index in pending)
    else:
        drawn = pool.map(_draw_one, None, [(blocks[index],) for index in pending])
    for index, figure in zip(pending, drawn, strict=True):
        blocks[index] = figure
    return blocks


def number(value: float | None, digits: int = 4) -> str:
    """A number with ``digits`` decimals, or "—" for ``None`` and NaN.

    Example:
        >>> number(0.123456), number(2.0, 1), number(float("nan"))
        ('0.1235', '2.0', '—')
    """
    if value is None or math.isnan(value):
        return _MISSING
    return f"{value:.{digits}f}"


def with_ci(mean: float, half_width: float, digits: int = 4) -> str:
    """A mean and the half-width of its confidence interval, as "mean ± half-width".

    A NaN half-width (one sample) gives the mean alone.

    Example:
        >>> with_ci(0.5, 0.01234), with_ci(0.5, float("nan"))
        ('0.5000 ± 0.0123', '0.5000')
    """
    if math.isnan(half_width):
        return number(mean, digits)
    return f"{number(mean, digits)} ± {number(half_width, digits)}"


def format_floats(frame: pd.DataFrame, digits: int = 4) -> pd.DataFrame:
    """A copy of ``frame`` whose float columns are shown with :func:`number`; others as they are."""
    shown = frame.copy()
    for column in shown.columns:
        if pd.api.types.is_float_dtype(shown[column].dtype):
            shown[column] = shown[column].map(lambda value: number(value, digits))
    return shown


# --- reading checked tables ---------------------------------------------------------------------


def read_table(
    path: str | PathLike[str], columns: Mapping[str, str], key: Sequence[str]
) -> pd.DataFrame | None:
    """Read a tidy Parquet table and check it against its schema.

    Args:
        path: the Parquet file.
        columns: every column the table must have, and its kind (:data:`TEXT`,
            :data:`INTEGER` or :data:`NUMBER`); other columns are kept unchecked.
        key: the columns that identify a row: no two rows may share them.

    Returns:
        The table, its checked columns converted to ``str``, ``int64`` or ``float64`` and its
        index reset; ``None`` when the file does not exist (a table the run did not make).

    Raises:
        ReportError: when the file is not readable Parquet, lacks a column, holds a column of
            the wrong kind (see :func:`check_column`) or repeats a key; the message names
            the file.
        ValueError: when ``columns`` names an unknown kind or ``key`` a column not in it.
    """
    path = Path(path)
    unknown = [column for column in key if column not in columns]
    if unknown:
        raise ValueError(f"{path}: the key column(s) {unknown} are not in the schema's columns")
    if not path.exists():
        return None
    try:
        frame = pd.read_parquet(path)
    except (OSError, ValueError, pa.ArrowException) as err:
        raise ReportError(f"{path}: not a readable Parquet file ({err})") from err
    missing = [column for column in columns if column not in frame.columns]
    if missing:
        raise ReportError(
            f"{path}: lacks the required column(s) {', '.join(map(repr, missing))} "
            f"(it has {', '.join(map(repr, frame.columns)) or 'no columns'})"
        )
    frame = frame.copy()
    for column, kind in columns.items():
        frame[column] = check_column(path, column, kind, frame[column])
    duplicated = frame.duplicated(list(key))
    if duplicated.any():
        first = frame.loc[duplicated, list(key)].iloc[0].to_dict()
        raise ReportError(
            f"{path}: {int(duplicated.sum())} row(s) repeat a key ({', '.join(key)}), "
            f"e.g. {first}; the table holds one row per key"
        )
    return frame.reset_index(drop=True)


def check_column(path: str | PathLike[str], column: str, kind: str, values: pd.Series) -> pd.Series:
    """Check that a column holds values of its kind, and convert them.

    Args:
        path: the file the column comes from (for the message).
        column: the column's name (for the message).
        kind: :data:`TEXT` (strings, objects or categories; converted to ``str``),
            :data:`INTEGER` (integers, not booleans; to ``int64``) or :data:`NUMBER` (any
            numbers but booleans; to ``float64``).
        values: the column.

    Returns:
        The converted column.

    Raises:
        ReportError: when the column's type is not of its kind (naming the file and column).
        ValueError: for an unknown kind.
    """
    if kind not in _KINDS:
        raise ValueError(f"{path}: column {column!r} has the unknown kind {kind!r} (not {_KINDS})")
    dtype = values.dtype
    if kind == TEXT:
        if (
            pd.api.types.is_string_dtype(dtype)
            or pd.api.types.is_object_dtype(dtype)
            or isinstance(dtype, pd.CategoricalDtype)
        ):
            return values.astype(str)
    elif kind == INTEGER:
        if pd.api.types.is_integer_dtype(dtype) and not pd.api.types.is_bool_dtype(dtype):
            return values.astype("int64")
    elif pd.api.types.is_numeric_dtype(dtype) and not pd.api.types.is_bool_dtype(dtype):
        return values.astype("float64")
    raise ReportError(f"{path}: column {column!r} should hold {kind}, but its type is {dtype}")


def read_json_object(path: str | PathLike[str]) -> dict[str, Any] | None:
    """Read a JSON file that holds one object.

    Args:
        path: the JSON file.

    Returns:
        The object; ``None`` when the file does not exist.

    Raises:
        ReportError: when the file is not readable JSON or holds something else than an
            object; the message names the file.
    """
    path = Path(path)
    if not path.exists():
        return None
    try:
        value = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ReportError(f"{path}: not a readable JSON file ({err})") from err
    if not isinstance(value, dict):
        raise ReportError(f"{path}: should hold a JSON object, not {type(value).__name__}")
    return value


# --- rendering --------------------------------------------------------------------------------

_CSS = """
body { font-family: sans-serif; max-width: 70em; margin: 2em auto; padding: 0 1em;
       color: #222; line-height: 1.4; }
h1 { border-bottom: 2px solid #444; }
h2 { border-bottom: 1px solid #aaa; margin-top: 2em; }
figure { margin: 1.5em 0; }
figure img { max-width: 100%; height: auto; }
figcaption, .caption { font-size: 0.9em; color: #444; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; font-size: 0.85em; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.5em; text-align: right; }
th { background: #f0f0f0; }
code { background: #f4f4f4; padding: 0 0.2em; }
nav ul { columns: 2; }
"""


def _inline_html(text: str) -> str:
    return _CODE.sub(r"<code>\1</code>", html.escape(text))


def _checked(blocks: Iterable[Block]) -> list[Block]:
    blocks = list(blocks)
    for position, block in enumerate(blocks):
        if not isinstance(block, Heading | Paragraph | Table | Figure):
            raise TypeError(
                f"block {position} is a {type(block).__name__}, not a Heading, Paragraph, "
                "Table or Figure"
            )
    return blocks


def render_html(blocks: Iterable[Block]) -> str:
    """One self-contained HTML page of the blocks.

    The page's title is the first heading's text; the level-2 headings with an anchor are
    listed, as links, under the first level-1 heading. Figures are embedded as base64 PNG
    data; the style sheet is inline; the page refers to nothing outside itself.

    Args:
        blocks: the document, in reading order; it must hold at least one heading.

    Returns:
        The page, ending with a newline.

    Raises:
        ValueError: when there is no heading to title the page.
        TypeError: when an item is not a block.
    """
    blocks = _checked(blocks)
    headings = [block for block in blocks if isinstance(block, Heading)]
    if not headings:
        raise ValueError("a document needs a heading: its first heading is the page's title")
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en">',
        "<head>",
        '<meta charset="utf-8">',
        f"<title>{html.escape(headings[0].text)}</title>",
        f"<style>{_CSS}</style>",
        "</head>",
        "<body>",
    ]
    contents = "".join(
        f'<li><a href="#{block.anchor}">{html.escape(block.text)}</a></li>'
        for block in headings
        if block.level == 2 and block.anchor
    )
    first_title = next((block for block in headings if block.level == 1), None)
    for block in blocks:
        if isinstance(block, Heading):
            anchor = f' id="{block.anchor}"' if block.anchor else ""
            parts.append(f"<h{block.level}{anchor}>{html.escape(block.text)}</h{block.level}>")
            if block is first_title:
                parts.append(f"<nav><ul>{contents}</ul></nav>")
        elif isinstance(block, Paragraph):
            parts.append(f"<p>{_inline_html(block.text)}</p>")
        elif isinstance(block, Table):
            parts.append(f'<p class="caption">{_inline_html(block.caption)}</p>')
            parts.append(block.frame.to_html(index=False, escape=True, border=0, na_rep=_MISSING))
        else:
            data = base64.b64encode(block.png).decode("ascii")
            alt = html.escape(block.name, quote=True)
            parts.append(
                f'<figure><img src="data:image/png;base64,{data}" alt="{alt}">'
                f"<figcaption>{_inline_html(block.caption)}</figcaption></figure>"
            )
    parts += ["</body>", "</html>", ""]
    return "\n".join(parts)


def _markdown_plain(text: str) -> str:
    """Plain text as Markdown that shows as itself: nothing in it is markup.

    ``&``, ``<`` and ``>`` become HTML entities (a Markdown renderer passes raw HTML on to
    the page); every character that could start a Markdown construct within a line
    (emphasis, code, links, strikethrough, math, a table's cell border, a heading's closing
    ``#``) is escaped with a backslash, ``_`` only where it could emphasise (not between
    two letters or digits, as in ``random_lane``); a line break becomes a space.
    """
    text = _LINE_BREAK.sub(" ", text)
    shown = []
    for at, char in enumerate(text):
        if char in _ENTITIES:
            shown.append(_ENTITIES[char])
        elif char in _MARKDOWN_SPECIALS or (
            char == "_"
            and not (0 < at < len(text) - 1 and text[at - 1].isalnum() and text[at + 1].isalnum())
        ):
            shown.append("\\" + char)
        else:
            shown.append(char)
    return "".join(shown)


def _markdown_inline(text: str) -> str:
    """Running text as Markdown: spans in backticks as code (as in HTML), the rest plain.

    Two code spans with nothing between them are written as one: written one after the
    other, their backticks would meet and make one code span of ``a``b``.
    """
    parts = _CODE.split(text)  # plain, code, plain, code, ..., plain
    shown, codes = [_markdown_plain(parts[0])], []
    for code, plain in zip(parts[1::2], parts[2::2], strict=True):
        codes.append(_LINE_BREAK.sub(" ", code))
        if plain:
            shown += [f"`{''.join(codes)}`", _markdown_plain(plain)]
            codes = []
    if codes:
        shown.append(f"`{''.join(codes)}`")
    return "".join(shown)


def _markdown_block(text: str) -> str:
    """A paragraph as Markdown: inline text that cannot start a list, a quote or code."""
    shown = _markdown_inline(text.strip())
    start = _BLOCK_START.match(shown)
    if start is None:
        return shown
    at = start.end() - 1  # before the list's or the rule's punctuation
    return shown[:at] + "\\" + shown[at:]


def _markdown_cell(value: object) -> str:
    missing = value is None or (isinstance(value, float) and math.isnan(value))
    return _MISSING if missing else _markdown_plain(str(value))


def _markdown_table(frame: pd.DataFrame) -> str:
    header = "| " + " | ".join(_markdown_cell(column) for column in frame.columns) + " |"
    rule = "|" + "|".join("---" for _ in frame.columns) + "|"
    rows = [
        "| " + " | ".join(_markdown_cell(value) for value in row) + " |"
        for row in frame.itertuples(index=False, name=None)
    ]
    return "\n".join([header, rule, *rows])


def render_markdown(blocks: Iterable[Block]) -> str:
    """The blocks in Markdown; each figure is linked as ``figures/NAME.png``.

    Args:
        blocks: the document, in reading order.

    Returns:
        The Markdown, the blocks separated by blank lines, ending with a newline.

    Raises:
        TypeError: when an item is not a block.
    """
    parts = []
    for block in _checked(blocks):
        if isinstance(block, Heading):
            parts.append(f"{'#' * block.level} {_markdown_plain(block.text)}")
        elif isinstance(block, Paragraph):
            parts.append(_markdown_block(block.text))
        elif isinstance(block, Table):
            parts.append(f"{_markdown_block(block.caption)}\n\n{_markdown_table(block.frame)}")
        else:
            parts.append(
                f"![{_markdown_plain(block.name)}]({FIGURES_DIR}/{block.name}.png)\n\n"
                f"*{_markdown_inline(block.caption.strip())}*"
            )
    return "\n\n".join(parts) + "\n"


# --- writing ----------------------------------------------------------------------------------


def write_atomic(path: str | PathLike[str], data: bytes) -> None:
    """Write ``data`` to a temporary file next to ``path`` and rename it into place.

    Readers see the old file or the new one, never a part; a failed write removes its
    temporary file and leaves the old file as it was. The file is made readable by all
    (mode 0644).

    Args:
        path: the file to (re)place; its directory must exist.
        data: its new content.

    Raises:
        TypeError: when ``data`` is not bytes.
        OSError: when the file cannot be written.
    """
    path = Path(path)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "wb") as file:
            file.write(data)
        os.chmod(temporary, 0o644)  # mkstemp makes it private; the report is for reading
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def write_document(directory: str | PathLike[str], blocks: Iterable[Block]) -> Path:
    """Write the blocks as ``report.html`` and ``report.md`` (with ``figures/*.png``).

    Both pages are rendered before anything is written; then each figure goes to
    ``DIRECTORY/figures/NAME.png`` (the folder is made only when there are figures), the
    Markdown to ``report.md`` and the page to ``report.html``, last, each through
    :func:`write_atomic`.

    Args:
        directory: where to write (made if missing).
        blocks: the document (see :func:`render_html`).

    Returns:
        The path of ``report.html``.

    Raises:
        ValueError: when two figures share a name, or there is no heading.
        TypeError: when an item is not a block.
    """
    directory = Path(directory)
    blocks = _checked(blocks)
    figures = [block for block in blocks if isinstance(block, Figure)]
    names = [figure.name for figure in figures]
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise ValueError(f"figure name(s) {repeated} are used twice: each names one file")
    markdown = render_markdown(blocks).encode("utf-8")
    page = render_html(blocks).encode("utf-8")
    directory.mkdir(parents=True, exist_ok=True)
    if figures:
        folder = directory / FIGURES_DIR
        folder.mkdir(exist_ok=True)
        for figure in figures:
            write_atomic(folder / f"{figure.name}.png", figure.png)
    write_atomic(directory / MARKDOWN_FILE, markdown)
    target = directory / HTML_FILE
    write_atomic(target, page)
    return target
