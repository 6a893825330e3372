"""Names from users' files show as themselves in every report format, never as markup.

A strategy's name comes from a payoff file's header, a scenario's from a file name, a road's
from a road file: a name such as ``<script>alert(1)</script>`` must not become live HTML in
``report.md`` (which many Markdown renderers show unsanitised) or ``report.html``, nor change
a table, a heading or a figure. ``report.md`` is rendered here with markdown-it-py, a
CommonMark renderer, with raw HTML passed through as an unsanitising renderer would, and the
page it makes is read back.
"""

from __future__ import annotations

import json
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from markdown_it import MarkdownIt

import scenarios
from analysis.reports.document import (
    PNG_SIGNATURE,
    Figure,
    Heading,
    Paragraph,
    Table,
    render_html,
    render_markdown,
)
from analysis.reports.reproduce import write_report
from analysis.tournaments.run import run_tournament
from analysis.tournaments.spec import GameSource, Tournament

#: What users' names try: HTML, Markdown's constructs, matplotlib's mathematics.
HOSTILE = (
    "<script>alert(1)</script>",
    "<img src=x onerror=alert(2)>",
    "a|b",
    "`code` and ``",
    "# heading",
    "[link](javascript:alert(3))",
    "*em* _u_ ~~s~~",
    "$\\frac{$",
    "&lt;b&gt;entity&amp;",
    "1. item",
    "- item",
    "> quote",
    "back\\slash\\",
)
#: The tags a rendered report.md may hold: none of them comes from a name.
REPORT_TAGS = {
    "h1",
    "h2",
    "h3",
    "p",
    "table",
    "thead",
    "tbody",
    "tr",
    "th",
    "td",
    "code",
    "em",
    "img",
}


def markdown_page(text: str) -> str:
    """``text`` rendered by CommonMark with GFM tables, raw HTML let through (unsanitised)."""
    renderer = MarkdownIt("commonmark", {"html": True}).enable(["table", "strikethrough"])
    return renderer.render(text)


class Page(HTMLParser):
    """An HTML page's tags, their attributes, and the text of each element of interest."""

    def __init__(self, html: str, texts: tuple[str, ...] = ()) -> None:
        super().__init__(convert_charrefs=True)
        self.tags: list[str] = []
        self.attributes: list[tuple[str, str, str | None]] = []
        self.texts: dict[str, list[str]] = {tag: [] for tag in texts}
        self._open: list[tuple[str, list[str]]] = []
        self.feed(html)
        self.close()

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        self.attributes += [(tag, key, value) for key, value in attrs]
        if tag in self.texts:
            self._open.append((tag, []))

    def handle_endtag(self, tag):
        if self._open and self._open[-1][0] == tag:
            self.texts[tag].append("".join(self._open.pop()[1]))

    def handle_data(self, data):
        for _, parts in self._open:
            parts.append(data)

    def text(self) -> str:
        return " ".join(part for parts in self.texts.values() for part in parts)


# --- the Markdown renderer, against CommonMark ----------------------------------------------

PNG = PNG_SIGNATURE + b"rest"
# Names of printable characters and spaces (CommonMark trims spaces at a block's ends).
NAMES = st.text(
    st.characters(codec="utf-8", exclude_categories=("Cc", "Cs", "Zl", "Zp", "Zs")) | st.just(" "),
    min_size=1,
    max_size=12,
).filter(lambda name: name.strip(" "))


def spaced(texts: list[str]) -> list[str]:
    """Texts with their runs of spaces made one and their ends trimmed (as a page shows them)."""
    return [" ".join(text.split(" ")).strip(" ") for text in texts]


@settings(max_examples=300, deadline=None)
@given(name=NAMES | st.sampled_from(HOSTILE))
def test_a_name_shows_the_same_in_markdown_as_in_html(name):
    """The oracle: the report's own HTML, which escapes with ``html.escape``. Rendered by a
    CommonMark renderer, the Markdown shows the same text in the same elements, with code
    (backticks, in running text) where the HTML has code, and no other markup."""
    blocks = [
        Heading(2, name),
        Paragraph(name),
        Table(pd.DataFrame({name: [name]}), name),
        Figure("figure", PNG, name),
    ]
    tags = ("h2", "p", "th", "td", "em", "figcaption", "code")
    markdown = Page(markdown_page(render_markdown(blocks)), tags)
    html = Page(render_html(blocks), tags)
    assert set(markdown.tags) <= {"h2", "p", "table", "thead", "tbody", "tr", "th", "td", "img"} | {
        "em",
        "code",
    }
    assert [key for _, key, _ in markdown.attributes] == ["src", "alt"]
    for tag in ("h2", "th", "td"):
        assert spaced(markdown.texts[tag]) == spaced(html.texts[tag]) == [name.strip(" ")]
    assert spaced(markdown.texts["p"][:2]) == spaced(html.texts["p"][:2])  # paragraph, caption
    assert spaced(markdown.texts["em"]) == spaced(html.texts["figcaption"])
    assert "".join(markdown.texts["code"]).replace(" ", "") == "".join(html.texts["code"]).replace(
        " ", ""
    )


def test_code_spans_stay_code_and_the_rest_is_escaped():
    text = "The file `<x>.csv` holds <b>names</b> | `a|b`"
    page = Page(markdown_page(render_markdown([Paragraph(text)])), ("p", "code"))
    assert page.texts["code"] == ["<x>.csv", "a|b"]
    assert page.texts["p"] == ["The file <x>.csv holds <b>names</b> | a|b"]
    assert "b" not in page.tags


def test_a_name_breaks_no_line_of_a_markdown_table():
    frame = pd.DataFrame({"a\nb": ["x\r\ny|z", "`|`"], "c": ["\\", "<td>"]})
    page = Page(markdown_page(render_markdown([Table(frame, "caption")])), ("th", "td"))
    assert page.texts["th"] == ["a b", "c"]
    assert page.texts["td"] == ["x y|z", "\\", "`|`", "<td>"]


# --- whole reports from hostile files ---------------------------------------------------------


def check_report(directory: Path, names: tuple[str, ...]) -> None:
    """report.md and report.html show every name as text and hold no markup from a name."""
    markdown = (directory / "report.md").read_text(encoding="utf-8")
    for raw in ("<script", "<img src=x", "<svg", "</script>"):
        assert raw not in markdown
    page = Page(markdown_page(markdown), ("h2", "h3", "p", "th", "td", "em"))
    assert set(page.tags) <= REPORT_TAGS
    assert {key for tag, key, _ in page.attributes if tag != "img"} == set()
    for _tag, key, value in page.attributes:
        assert key in ("src", "alt") and not value.startswith("javascript")
    html = (directory / "report.html").read_text(encoding="utf-8")
    checked = Page(html, ("h2", "h3", "p", "th", "td", "figcaption"))
    assert not {"script", "svg", "iframe", "object"} & set(checked.tags)
    assert not [key for _, key, _ in checked.attributes if key.startswith("on")]
    for name in names:
        assert name in page.text(), name
        assert name in checked.text(), name


@pytest.fixture(scope="module")
def hostile_tournament(tmp_path_factory) -> Path:
    """A tournament on a payoff file named <svg onload=alert(9)>.csv, its names hostile."""
    folder = tmp_path_factory.mktemp("hostile")
    rows, cols = HOSTILE[:4], HOSTILE[4:]
    payoffs = np.random.default_rng(12).random((len(rows), len(cols))).round(3)
    game = folder / "<svg onload=alert(9)>.csv"
    lines = [
        ["driver", *cols],
        *([name, *map(str, row)] for name, row in zip(rows, payoffs, strict=True)),
    ]
    game.write_text(
        "".join(",".join('"' + c.replace('"', '""') + '"' for c in line) + "\n" for line in lines),
        encoding="utf-8",
    )
    tournament = Tournament(
        drivers=("hedge",),  # one learner a side: the report's figures take their time
        natures=("regret_matching",),
        scenarios=(GameSource("payoffs", str(game)),),
        iterations=40,
        seeds=1,
    )
    out = folder / "results"
    run_tournament(tournament, out)
    write_report(out)
    return out


def test_a_tournament_report_shows_hostile_names_as_text(hostile_tournament):
    check_report(hostile_tournament, (*HOSTILE, "<svg onload=alert(9)>"))


def test_a_hostile_name_is_drawn_as_text_in_the_figures(hostile_tournament):
    # "$\frac{$" made matplotlib's mathematics fail: the report had no figures, a traceback
    figures = sorted(path.name for path in (hostile_tournament / "figures").iterdir())
    assert "game_svg-onload-alert-9.png" in figures and len(figures) >= 6
    for name in figures:
        assert name.replace(".", "").replace("_", "").replace("-", "").isalnum()


def test_a_reproduce_report_shows_hostile_road_and_primitive_names_as_text(tmp_path):
    roads = ("<script>alert(1)</script>", "a|b", "# road")
    hostile = ("<img src=x onerror=alert(2)>", "*p*")
    primitives = (*scenarios.BASIS, *hostile)  # the claims look for the basis
    rng = np.random.default_rng(3)
    rows = [
        (road, region, iteration, primitive, float(weight), 0.5)
        for road in roads
        for region in range(2)
        for iteration in (1, 2)
        for primitive, weight in zip(
            primitives, rng.dirichlet(np.ones(len(primitives))), strict=True
        )
    ]
    columns = ["road", "region", "iteration", "primitive", "weight", "game_value"]
    pd.DataFrame(rows, columns=columns).to_parquet(tmp_path / "composition.parquet")
    rows = [
        (road, policy, seed, 100, float(rng.uniform()), float(rng.uniform()))
        for road in roads
        for policy in (*primitives, "composite")
        for seed in range(2)
    ]
    columns = ["road", "policy", "seed", "steps", "deviations_per_step", "collisions_per_step"]
    pd.DataFrame(rows, columns=columns).to_parquet(tmp_path / "assessment.parquet")
    run = {
        "seed": 0,
        "quick": True,
        "version": "<b>0</b>",
        "road_lengths": dict.fromkeys(roads, 10),
        "stages": {"<i>stage</i>": 1.0},
        "<script>key</script>": {"<u>": "`x`"},
    }
    (tmp_path / "run.json").write_text(json.dumps(run), encoding="utf-8")
    write_report(tmp_path)
    check_report(tmp_path, (*roads, *hostile, "<b>0</b>", "<script>key</script>"))
