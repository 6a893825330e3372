"""The generic report document (analysis.reports.document): blocks, rendering, writing."""

from __future__ import annotations

import base64
import doctest
import io

import matplotlib

matplotlib.use("Agg")

import matplotlib.image
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from analysis.reports import document
from analysis.reports import reproduce as report
from analysis.reports.document import PNG_SIGNATURE, Figure, Heading, Paragraph, ReportError, Table


def line_plot():
    _, ax = plt.subplots(figsize=(3, 2))
    ax.plot([0, 1, 2], [0, 1, 0])
    return ax


@pytest.fixture
def figure() -> Figure:
    plt.close("all")
    return document.draw_figure("a_line", "A line that goes up and down.", line_plot)


def blocks(figure: Figure) -> list:
    return [
        Heading(1, "Title <1>"),
        Paragraph("Some `code` & text."),
        Heading(2, "First", "first"),
        Table(pd.DataFrame({"name": ["a|b", "<i>"], "value": [1.5, float("nan")]}), "Two rows."),
        Heading(2, "Unlisted"),
        Heading(3, "Sub", "sub"),
        figure,
    ]


# --- blocks -----------------------------------------------------------------------------------


@pytest.mark.parametrize("level", [0, 7, True, 2.0])
def test_a_heading_refuses_a_bad_level(level):
    with pytest.raises(ValueError, match=r"Heading 'x': level"):
        Heading(level, "x")


@pytest.mark.parametrize("anchor", ["", "two words", 'quote"d', "-lead", "a/b"])
def test_a_heading_refuses_an_anchor_that_is_not_an_id(anchor):
    with pytest.raises(ValueError, match=rf"Heading 'x': anchor {anchor!r}"):
        Heading(2, "x", anchor)


@pytest.mark.parametrize("name", ["", "../up", "a b", "dir/file", ".hidden"])
def test_a_figure_refuses_a_name_that_is_not_a_file_name(name):
    with pytest.raises(ValueError, match="Figure name"):
        Figure(name, PNG_SIGNATURE + b"data", "caption")


def test_a_figure_refuses_bytes_that_are_not_png():
    with pytest.raises(ValueError, match="Figure 'f': png should be the bytes of a PNG file"):
        Figure("f", b"GIF89a", "caption")


def test_a_table_refuses_a_frame_that_is_not_a_data_frame():
    with pytest.raises(TypeError, match="Table 'rows': frame should be a pandas DataFrame"):
        Table([[1, 2]], "rows")


def test_report_error_is_the_same_class_in_both_modules():
    assert report.ReportError is ReportError


# --- drawing ----------------------------------------------------------------------------------


def test_draw_figure_encodes_a_png_and_closes_what_it_drew(figure):
    assert plt.get_fignums() == []
    image = matplotlib.image.imread(io.BytesIO(figure.png), format="png")
    assert image.shape[0] > 50 and image.shape[1] > 100
    again = document.draw_figure("a_line", "again", line_plot)
    assert again.png == figure.png  # no time stamp: the same drawing, the same bytes


def test_draw_figure_leaves_other_figures_open():
    plt.close("all")
    mine = plt.figure()
    document.draw_figure("a_line", "caption", line_plot)
    assert plt.get_fignums() == [mine.number]
    plt.close(mine)


def test_draw_figure_closes_its_figures_when_drawing_fails():
    plt.close("all")

    def fail():
        line_plot()
        raise RuntimeError("drawing failed")

    with pytest.raises(RuntimeError, match="drawing failed"):
        document.draw_figure("a_line", "caption", fail)
    assert plt.get_fignums() == []


def test_draw_figure_refuses_a_drawing_without_a_figure():
    with pytest.raises(TypeError, match=r"figure 'bad': the drawing returned int"):
        document.draw_figure("bad", "caption", lambda: 3)


# --- formatting -------------------------------------------------------------------------------


def test_number_and_with_ci():
    assert document.number(1 / 3) == "0.3333" and document.number(2, 0) == "2"
    assert document.number(None) == document.number(float("nan")) == "—"
    assert document.with_ci(1.0, 0.25, 2) == "1.00 ± 0.25"
    assert document.with_ci(1.0, float("nan")) == "1.0000"


def test_format_floats_formats_float_columns_only():
    frame = pd.DataFrame({"n": [1, 2], "x": [0.5, float("nan")], "s": ["a", "b"]})
    shown = document.format_floats(frame, 2)
    assert shown.to_dict("list") == {"n": [1, 2], "x": ["0.50", "—"], "s": ["a", "b"]}
    assert frame["x"].dtype == np.float64  # the original is left alone


# --- rendering --------------------------------------------------------------------------------


def test_render_html_titles_lists_and_escapes(figure):
    page = document.render_html(blocks(figure))
    assert "<title>Title &lt;1&gt;</title>" in page
    assert '<nav><ul><li><a href="#first">First</a></li></ul></nav>' in page  # anchored h2 only
    assert "<p>Some <code>code</code> &amp; text.</p>" in page
    assert "&lt;i&gt;" in page and "<i>" not in page
    assert '<h3 id="sub">Sub</h3>' in page and "<h2>Unlisted</h2>" in page
    data = page.split('src="data:image/png;base64,', 1)[1].split('"', 1)[0]
    assert base64.b64decode(data, validate=True) == figure.png
    assert 'alt="a_line"' in page and "—" in page  # the NaN cell


def test_render_markdown_escapes_cells_and_links_figures(figure):
    markdown = document.render_markdown(blocks(figure))
    assert markdown.startswith(
        "# Title &lt;1&gt;\n\nSome `code` &amp; text.\n\n## First\n\nTwo rows.\n"
    )
    assert "| a\\|b | 1.5 |" in markdown and "| &lt;i&gt; | — |" in markdown
    assert "![a_line](figures/a_line.png)\n\n*A line that goes up and down.*\n" in markdown


def test_render_html_needs_a_heading():
    with pytest.raises(ValueError, match="a document needs a heading"):
        document.render_html([Paragraph("no title")])


def test_rendering_refuses_what_is_not_a_block():
    with pytest.raises(TypeError, match="block 1 is a str, not a Heading"):
        document.render_markdown([Heading(1, "t"), "text"])


# --- writing ----------------------------------------------------------------------------------


def test_write_document_writes_the_figures_the_markdown_then_the_html(
    tmp_path, figure, monkeypatch
):
    written = []
    write = document.write_atomic
    monkeypatch.setattr(
        document, "write_atomic", lambda path, data: (written.append(path), write(path, data))
    )
    directory = tmp_path / "new" / "report"
    target = document.write_document(directory, blocks(figure))
    assert target == directory / "report.html"
    assert [path.relative_to(directory).as_posix() for path in written] == [
        "figures/a_line.png",
        "report.md",
        "report.html",
    ]
    assert (directory / "figures" / "a_line.png").read_bytes() == figure.png
    assert target.read_text(encoding="utf-8") == document.render_html(blocks(figure))
    assert (directory / "report.md").read_text(encoding="utf-8") == document.render_markdown(
        blocks(figure)
    )
    assert oct(target.stat().st_mode & 0o777) == "0o644"


def test_write_document_without_figures_makes_no_figures_folder(tmp_path):
    document.write_document(tmp_path, [Heading(1, "t"), Paragraph("p")])
    assert sorted(path.name for path in tmp_path.iterdir()) == ["report.html", "report.md"]


def test_write_document_writes_nothing_when_rendering_fails(tmp_path, figure, monkeypatch):
    def fail(blocks):
        raise RuntimeError("rendering failed")

    monkeypatch.setattr(document, "render_html", fail)
    with pytest.raises(RuntimeError, match="rendering failed"):
        document.write_document(tmp_path, blocks(figure))
    assert list(tmp_path.iterdir()) == []


def test_write_document_refuses_two_figures_of_one_name(tmp_path, figure):
    with pytest.raises(ValueError, match=r"figure name\(s\) \['a_line'\] are used twice"):
        document.write_document(tmp_path, [Heading(1, "t"), figure, figure])
    assert list(tmp_path.iterdir()) == []


# --- checked tables -----------------------------------------------------------------------------

COLUMNS = {"name": document.TEXT, "count": document.INTEGER, "share": document.NUMBER}


def test_read_table_converts_the_columns_and_keeps_the_others(tmp_path):
    path = tmp_path / "t.parquet"
    pd.DataFrame(
        {
            "name": pd.Categorical(["a", "b"]),
            "count": np.array([1, 2], dtype=np.int32),
            "share": np.array([1, 0], dtype=np.int8),  # integers are numbers too
            "extra": [True, False],
        }
    ).to_parquet(path)
    table = document.read_table(path, COLUMNS, ("name",))
    assert {column: str(table[column].dtype) for column in ("count", "share", "extra")} == {
        "count": "int64",
        "share": "float64",
        "extra": "bool",
    }
    assert not isinstance(table["name"].dtype, pd.CategoricalDtype)
    assert pd.api.types.is_string_dtype(table["name"].dtype)
    assert table["name"].tolist() == ["a", "b"]


def test_read_table_of_a_missing_file_is_none(tmp_path):
    assert document.read_table(tmp_path / "none.parquet", COLUMNS, ("name",)) is None


@pytest.mark.parametrize(
    ("column", "values", "kind"),
    [
        ("count", [True, False], "integers"),
        ("share", ["1", "2"], "numbers"),
        ("name", [1, 2], "text"),
    ],
)
def test_read_table_refuses_a_column_of_the_wrong_kind(tmp_path, column, values, kind):
    path = tmp_path / "t.parquet"
    frame = pd.DataFrame({"name": ["a", "b"], "count": [1, 2], "share": [0.5, 0.5]})
    frame.assign(**{column: values}).to_parquet(path)
    with pytest.raises(ReportError, match=rf"t\.parquet: column '{column}' should hold {kind}"):
        document.read_table(path, COLUMNS, ("name",))


def test_read_table_refuses_a_bad_schema(tmp_path):
    with pytest.raises(ValueError, match=r"key column\(s\) \['id'\] are not in the schema"):
        document.read_table(tmp_path / "t.parquet", COLUMNS, ("id",))
    path = tmp_path / "t.parquet"
    pd.DataFrame({"name": ["a"]}).to_parquet(path)
    with pytest.raises(ValueError, match="column 'name' has the unknown kind 'words'"):
        document.read_table(path, {"name": "words"}, ("name",))


def test_read_json_object(tmp_path):
    path = tmp_path / "run.json"
    assert document.read_json_object(path) is None
    path.write_text('{"a": [1, 2]}', encoding="utf-8")
    assert document.read_json_object(path) == {"a": [1, 2]}
    path.write_text('"text"', encoding="utf-8")
    with pytest.raises(ReportError, match=r"run\.json: should hold a JSON object, not str"):
        document.read_json_object(path)


def test_module_examples():
    result = doctest.testmod(document, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0
